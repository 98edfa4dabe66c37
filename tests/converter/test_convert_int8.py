"""lwit-convert --quantize int8 --calibration (SPEC section 8), fixtures model_ref and
model_int8_ref: the int8 file against the fp32 one (each quantised weight and bias within
half a step of the folded fp32 value after the activation equalisation, which keeps the fp32
function; everything else identical), the same inputs giving the same bytes, the
calibration rules, and the bad-input refusals (one line, no file)."""
import json
import os
import subprocess
import tempfile
import unittest
from pathlib import Path

import numpy as np

from lwit import calibration, calibration_frames, int8_equalize, int8_layers, lwt_format
from lwit import quantize_detector as qd
from lwit import quantize_policy as qp

FIX = Path(os.environ["LWIT_FIXTURES_DIR"]) / "model"
FIX8 = Path(os.environ["LWIT_FIXTURES_DIR"]) / "model_int8"
TMP_ROOT = os.environ.get("LWIT_BUILD_DIR")
CONVERTER = Path(__file__).resolve().parents[2] / "converters" / "lwit-convert"
CHECKPOINTS = ("--detector", FIX / "detector.pth", "--policy", FIX / "policy.pth", "--vocab", FIX / "vocab.txt")


def run(*args):
    return subprocess.run([str(CONVERTER), *map(str, args)], capture_output=True, text=True)


class Int8FileTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.meta, cls.q, cls.layouts = lwt_format.read_lwt(FIX8 / "model.lwt")
        _, cls.f, _ = lwt_format.read_lwt(FIX / "model.lwt")
        det = {k: v for k, v in cls.f.items() if k.startswith("detector.")}
        views = calibration_frames.calibration_views([str(FIX8 / "calibration")])
        maxima = int8_equalize.channel_maxima(calibration.folded_model(det), views)
        cls.eq, _ = int8_equalize.equalized(det, maxima)  # the fp32 values the int8 ones stand for

    def test_meta_and_size(self):
        self.assertEqual(self.meta["quantization"], 1)
        size = (FIX8 / "model.lwt").stat().st_size
        det_bytes = sum(a.nbytes for k, a in self.q.items() if k.startswith("detector."))
        self.assertLess(det_bytes, 50e6)  # 44 M weights in s8, a few fp32 heads
        print(f"int8 file {size} bytes, detector tensors {det_bytes} bytes")

    def test_weights_and_biases_within_half_a_step(self):
        layers = qd.quantized_layer_names()
        self.assertEqual(len(layers), 69)
        for name in layers:
            w8, scale = self.q[f"{name}.weight"], self.q[f"{name}.weight.scale"].astype(np.float64)
            self.assertEqual(w8.dtype, np.int8, name)
            self.assertEqual(self.layouts[f"{name}.weight"], lwt_format.LAYOUT_INT8_ROWS4, name)
            w = self.eq[f"{name}.weight"]
            if name.endswith(qd.DECONV):
                w = np.transpose(w, (1, 2, 3, 0))
            s = scale.reshape((-1,) + (1,) * (w.ndim - 1))
            self.assertTrue(np.all(np.abs(w8 * s - w) <= s / 2 * (1 + 1e-6) + 1e-30), name)
            unit = np.float64(self.q[f"{name}.input_scale"][0]) * scale
            b8 = self.q[f"{name}.bias"]
            self.assertEqual(b8.dtype, np.int32, name)
            self.assertTrue(np.all(np.abs(b8 * unit - self.eq[f"{name}.bias"]) <= unit / 2 * (1 + 1e-6)), name)

    def test_policy_weights_within_half_a_step(self):
        """vis_proj and the seven LSTM cells are s8 (layout 4) with an int32 bias, and no fp32
        copy of any of their tensors is left (FORMAT.md "The int8 policy")."""
        for key in qp.quantized_keys():
            if key.endswith("bias_ih") or "bias_ih_l" in key:
                self.assertNotIn(f"policy.{key}", self.q)
        checks = [("policy.vis_proj.weight", "policy.vis_proj.weight")]
        checks += [(f"policy.{w}", f"policy.{w}") for _, w_ih, w_hh, _, _ in qp.cells() for w in (w_ih, w_hh)]
        for name, fp32 in checks:
            w8, scale = self.q[name], self.q[f"{name}.scale"].astype(np.float64)
            self.assertEqual(w8.dtype, np.int8, name)
            self.assertEqual(self.layouts[name], lwt_format.LAYOUT_INT8_ROWS4, name)
            self.assertTrue(np.all(np.abs(w8 * scale[:, None] - self.f[fp32]) <= scale[:, None] / 2 * (1 + 1e-6)), name)
        for cell, _, w_hh, b_ih, b_hh in qp.cells():
            unit = np.float64(self.q[f"policy.{cell}.output_scale"][0]) * self.q[f"policy.{w_hh}.scale"].astype(np.float64)
            b = self.f[f"policy.{b_ih}"] + self.f[f"policy.{b_hh}"]
            self.assertEqual(self.q[f"policy.{b_hh}"].dtype, np.int32, cell)
            self.assertTrue(np.all(np.abs(self.q[f"policy.{b_hh}"] * unit - b) <= unit / 2 * (1 + 1e-5)), cell)
            self.assertTrue(8 <= self.q[f"policy.{cell}.cell.shift"][0] <= 15, cell)
        for enc in ("enc_goal", "enc_instr"):  # layer 1 reads layer 0's h codes
            for what in ("scale", "zero_point"):
                self.assertEqual(self.q[f"policy.{enc}.l1.input_{what}"][0], self.q[f"policy.{enc}.l0.output_{what}"][0])

    def test_everything_else_is_the_fp32_files(self):
        quantised = set(qd.quantized_layer_names()) | {"policy." + qp.VIS_PROJ}
        quantised |= {f"policy.{cell}" for cell, *_ in qp.cells()}
        policy_keys = {f"policy.{k}" for k in qp.quantized_keys()}
        for k, a in self.f.items():
            if k.endswith(lwt_format.WINOGRAD_F4_SUFFIX):
                self.assertNotIn(k, self.q)
                continue
            if k.rsplit(".", 1)[0] in quantised or k in policy_keys:
                continue
            np.testing.assert_array_equal(self.q[k], a, err_msg=k)
        extra = [k for k in self.q if k not in self.f and k.rsplit(".", 1)[0] not in quantised
                 and not any(k.startswith(layer + ".") for layer in quantised)
                 and not any(k.startswith(p + ".") for p in policy_keys)]
        self.assertEqual(extra, [])

    def test_same_inputs_same_bytes(self):
        with tempfile.TemporaryDirectory(dir=TMP_ROOT) as tmp:
            out = Path(tmp) / "again.lwt"
            r = run(*CHECKPOINTS, "--quantize", "int8", "--calibration", FIX8 / "calibration", "-o", out)
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertIn("calibrated frame 1/1", r.stdout)
            self.assertIn("69 detector layers quantised", r.stdout)
            self.assertIn("policy vis_proj and 7 LSTM cells quantised", r.stdout)
            self.assertIn("wrote 944/944 tensors", r.stdout)
            self.assertEqual(out.read_bytes(), (FIX8 / "model.lwt").read_bytes())


class RulesTest(unittest.TestCase):
    def stats(self, values):
        s = calibration.Stats()
        import torch
        s.add(torch.from_numpy(np.asarray(values, np.float32)))
        return s

    def test_rules(self):
        rng = np.random.default_rng(1)
        x = np.abs(rng.standard_normal(40000))
        x[12344] = 1000.0  # one outlier: in the exact max, not in the sample
        s = self.stats(x)
        self.assertEqual(calibration.choose_range(s, "max"), (0.0, 1000.0))
        lo, hi = calibration.choose_range(s, "percentile")
        self.assertEqual(lo, 0.0)
        self.assertTrue(3.0 < hi < 5.0, hi)
        lo, hi = calibration.choose_range(s, "mse")
        self.assertTrue(2.0 < hi < 50.0, hi)
        # Without outliers, the MSE range of a uniform sample is its whole range.
        self.assertAlmostEqual(calibration.choose_range(self.stats(np.linspace(0, 1, 4000)), "mse")[1], 1.0)
        with self.assertRaisesRegex(ValueError, "unknown calibration rule"):
            calibration.choose_range(s, "entropy")

    def test_empty_tensors_are_skipped(self):
        import torch
        s = self.stats([1.0, 3.0])
        s.add(torch.zeros(0, 256, 14, 14))  # the mask head's input on a view without detections
        self.assertEqual((s.lo, s.hi, s.count), (1.0, 3.0, 2))

    def test_ranges_hold_zero(self):
        s = self.stats(np.linspace(2.0, 3.0, 100))
        for rule in calibration.RULES:
            self.assertEqual(calibration.choose_range(s, rule)[0], 0.0, rule)
        a = int8_layers.Activation.from_range(*calibration.choose_range(self.stats(np.linspace(-1, 3, 100)), "max"))
        self.assertEqual(a.zero_point, 64)


class BadInputTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory(dir=TMP_ROOT)
        cls.dir = Path(cls.tmp.name)

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def episode(self, name, frames, images=None):
        d = self.dir / name
        d.mkdir()
        (d / "episode.json").write_text(json.dumps({"goal": "g", "instructions": ["i"], "frames": frames}))
        for file, data in (images or {}).items():
            (d / file).write_bytes(data)
        return d

    def refused(self, args, message):
        out_dir = self.dir / ("out_" + str(len(os.listdir(self.dir))))
        out_dir.mkdir()
        out = out_dir / "q.lwt"
        r = run(*CHECKPOINTS, *args, "-o", out)
        self.assertEqual(r.returncode, 1, r.stdout + r.stderr)
        self.assertTrue(r.stderr.startswith("lwit-convert: error: "), r.stderr)
        self.assertEqual(r.stderr.count("\n"), 1, r.stderr)  # one line
        self.assertIn(message, r.stderr)
        self.assertEqual(os.listdir(out_dir), [], "no output (nor temporary) file is left")

    def png(self, size=(300, 300), mode="RGB"):
        from io import BytesIO
        from PIL import Image
        buf = BytesIO()
        Image.new(mode, size).save(buf, "PNG")
        return buf.getvalue()

    def views(self, image="v.png"):
        return {v: image for v in ("center", "left", "right", "up", "down")}

    def test_option_combinations(self):
        cal = str(FIX8 / "calibration")
        self.refused(["--quantize", "int8"], "--quantize int8 needs --calibration")
        self.refused(["--calibration", cal], "--calibration is only used with --quantize int8")
        self.refused(["--quantize", "int4", "--calibration", cal], "--quantize 'int4': unknown precision")
        self.refused(["--quantize", "int8", "--calibration", cal, "--calibration-rule", "kl"],
                     "--calibration-rule 'kl': unknown (one of max, percentile, mse)")
        self.refused(["--calibration-rule", "max"], "--calibration-rule is only used with --quantize int8")

    def test_bad_episodes(self):
        q = ["--quantize", "int8", "--calibration"]
        self.refused(q + [str(self.dir / "absent")], "absent: not a directory")
        empty = self.dir / "empty"
        empty.mkdir()
        self.refused(q + [str(empty)], "episode.json: not found")
        d = self.episode("wrong_size", [self.views()], {"v.png": self.png((64, 48))})
        self.refused(q + [str(d)], "v.png: image is 64x48, expected 300x300")
        d = self.episode("grey", [self.views()], {"v.png": self.png(mode="L")})
        self.refused(q + [str(d)], "v.png: image mode L, expected RGB")
        d = self.episode("garbage", [self.views()], {"v.png": b"\x89PNG\r\n\x1a\nnot really"})
        self.refused(q + [str(d)], "v.png: cannot read the image")
        d = self.episode("missing", [self.views("nope.png")])
        self.refused(q + [str(d)], "nope.png: not found")
        d = self.episode("escape", [self.views("../x.png")])
        self.refused(q + [str(d)], "has a '..' component")
        d = self.episode("byo", [{"detections": {"center": "c"}}])
        self.refused(q + [str(d)], "no image frames in")
        # A bad frame in a later episode is found before any work, too.
        self.refused(q + [str(FIX8 / "calibration"), str(self.dir / "wrong_size")], "expected 300x300")


if __name__ == "__main__":
    unittest.main()
