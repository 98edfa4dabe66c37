"""The trained-like detector fixture (fixture trained_detector_ref,
converters/lwit/fixtures/trained_detector.py): conditioned as issue 14 asks (data-dependent
BatchNorm statistics, residual branches started small) and its fp32 detections find the
objects of held-out synthetic scenes."""
import json
import os
import unittest
from pathlib import Path

import torch

from lwit.fixtures import trained_detector as td

FIX = Path(os.environ["LWIT_FIXTURES_DIR"]) / "trained_detector"


class TrainedDetectorFixtureTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.sd = torch.load(FIX / "detector.pth", weights_only=True)
        cls.check = json.loads((FIX / "check.json").read_text())

    def test_conditioning(self):
        bn3 = [k for k in self.sd if k.endswith(".bn3.weight")]
        self.assertEqual(len(bn3), 16)
        for k in bn3:
            g = self.sd[k]
            self.assertTrue(torch.all((g > 0.05) & (g < 0.15)), k)  # ~RESIDUAL_GAMMA
        means = [k for k in self.sd if k.endswith("running_mean")]
        self.assertEqual(len(means), 53)
        for k in means:  # statistics of data, not the identity BatchNorm
            self.assertGreater(float(self.sd[k].abs().max()), 0.0, k)
            self.assertFalse(torch.allclose(self.sd[k.replace("mean", "var")], torch.ones(1)), k)

    def test_fp32_detections_find_most_objects(self):
        """At least half of the held-out scenes' objects are found (a detection with score
        >= 0.5, the same label, IoU >= 0.5). Measured: 11 of 18 (0.61), precision 0.24: the
        issue's aim, a detector that finds nearly all of them, is not reached yet
        (converters/README.md)."""
        c = self.check
        print(f"fp32 on held-out scenes: {c}")
        self.assertGreaterEqual(c["objects"], 15)
        self.assertGreaterEqual(c["recall"], 0.5)

if __name__ == "__main__":
    unittest.main()
