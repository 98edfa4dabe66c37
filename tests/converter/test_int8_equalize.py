"""converters/lwit/int8_equalize.py: the channel scales, and that the equalised detector is
the same fp32 function (a random torchvision detector's FPN maps, box head and mask head
outputs equal within float rounding, with strongly differing scales), each producer's
rows and bias scaled by s and each consumer's input columns divided by s."""
import unittest

import numpy as np
import torch

from lwit import calibration, int8_equalize as eq
from lwit.detector import build_detector, detector_tensors


class ScalesTest(unittest.TestCase):
    def test_channel_scales(self):
        s = eq.channel_scales([4.0, 1.0, 0.0, 0.001, 2.0], alpha=0.5, s_max=16.0)
        np.testing.assert_allclose(s, [1.0, 2.0, 1.0, 16.0, 2 ** 0.5])
        np.testing.assert_allclose(eq.channel_scales([4.0, 1.0], alpha=1.0), [1.0, 4.0])
        np.testing.assert_array_equal(eq.channel_scales([0.0, 0.0]), [1.0, 1.0])

    def test_unobserved_producer_unchanged(self):
        t = {"detector.roi_heads.box_head.fc6.weight": np.ones((3, 4), np.float32),
             "detector.roi_heads.box_head.fc6.bias": np.ones(3, np.float32),
             "detector.roi_heads.box_head.fc7.weight": np.ones((2, 3), np.float32)}
        only = [("roi_heads.box_head.fc6", "roi_heads.box_head.fc7", 1)]
        orig = eq.pairs
        eq.pairs = lambda: only
        try:
            out, scales = eq.equalized(t, {})
        finally:
            eq.pairs = orig
        np.testing.assert_array_equal(scales["roi_heads.box_head.fc6"], [1.0, 1.0, 1.0])
        np.testing.assert_array_equal(out["detector.roi_heads.box_head.fc7.weight"], t["detector.roi_heads.box_head.fc7.weight"])

    def test_pairs(self):
        p = eq.pairs()
        self.assertEqual(len(p), 2 * 16 + 1 + 4)
        self.assertIn(("roi_heads.mask_head.3.0", "roi_heads.mask_predictor.conv5_mask", 0), p)


class SameFunctionTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        torch.manual_seed(7)
        model = build_detector()
        for m in model.modules():  # non-trivial BatchNorm statistics, so the folded biases are not 0
            if isinstance(m, torch.nn.BatchNorm2d):
                m.running_mean.uniform_(-0.5, 0.5)
                m.running_var.uniform_(0.5, 2.0)
        cls.tensors = detector_tensors(model.state_dict())
        rng = np.random.default_rng(8)
        maxima = {p: rng.uniform(0.01, 10.0, cls.tensors[f"detector.{p}.bias"].shape[0]) for p, _, _ in eq.pairs()}
        cls.eq, cls.scales = eq.equalized(cls.tensors, maxima, alpha=1.0, s_max=64.0)
        cls.a, cls.b = calibration.folded_model(cls.tensors), calibration.folded_model(cls.eq)

    def close(self, x, y):
        x, y = x.double(), y.double()
        self.assertLess(float((x - y).norm() / x.norm()), 1e-5)

    def test_scales_differ_strongly(self):
        s = np.concatenate(list(self.scales.values()))
        self.assertGreater(s.max(), 50.0)
        self.assertEqual(s.min(), 1.0)

    def test_fpn_maps_equal(self):
        x = torch.randn(1, 3, 128, 160, generator=torch.Generator().manual_seed(9))
        with torch.no_grad():
            fa, fb = self.a.backbone(x), self.b.backbone(x)
        for k in fa:
            self.close(fa[k], fb[k])

    def test_box_and_mask_heads_equal(self):
        g = torch.Generator().manual_seed(10)
        box, mask = torch.randn(6, 256, 7, 7, generator=g).relu(), torch.randn(2, 256, 14, 14, generator=g).relu()
        with torch.no_grad():
            self.close(self.a.roi_heads.box_head(box), self.b.roi_heads.box_head(box))
            ma = self.a.roi_heads.mask_predictor.conv5_mask(self.a.roi_heads.mask_head(mask))
            mb = self.b.roi_heads.mask_predictor.conv5_mask(self.b.roi_heads.mask_head(mask))
            self.close(ma, mb)

    def test_rows_and_columns(self):
        p, c = "detector.backbone.body.layer2.1.conv1", "detector.backbone.body.layer2.1.conv2"
        s = self.scales["backbone.body.layer2.1.conv1"]
        np.testing.assert_allclose(self.eq[f"{p}.weight"], self.tensors[f"{p}.weight"] * s[:, None, None, None], rtol=1e-6)
        np.testing.assert_allclose(self.eq[f"{p}.bias"], self.tensors[f"{p}.bias"] * s, rtol=1e-6)
        s2 = self.scales["backbone.body.layer2.1.conv2"]  # conv2 is also the next pair's producer
        np.testing.assert_allclose(self.eq[f"{c}.weight"],
                                   self.tensors[f"{c}.weight"] / s[None, :, None, None] * s2[:, None, None, None], rtol=1e-5)
        untouched = [k for k in self.tensors if not any(k.startswith(f"detector.{n}.") for pair in eq.pairs() for n in pair[:2])]
        for k in untouched:
            self.assertIs(self.eq[k], self.tensors[k], k)


if __name__ == "__main__":
    unittest.main()
