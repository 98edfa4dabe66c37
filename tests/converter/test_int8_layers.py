"""converters/lwit/int8_layers.py and lwt_format's layout 4: a quantised layer's tensors
(FORMAT.md "Quantisation") as the formulas say, written and read back, byte-identical for
the same inputs, and the quantised layer close to the float one it stands for.
(That the C++ reader accepts them: tests/weights test_model_file, int8_layer.lwt.)"""
import os
import tempfile
import unittest
from pathlib import Path

import numpy as np

from lwit import int8_layers as il
from lwit import int8_scheme, lwt_format

TMP_ROOT = os.environ.get("LWIT_BUILD_DIR")


def conv_layer(seed=1, shape=(5, 3, 3, 3)):
    rng = np.random.default_rng(seed)
    w = rng.standard_normal(shape).astype(np.float32) * 0.1
    b = rng.standard_normal(shape[0]).astype(np.float32) * 0.2
    return w, b


class LayerTensorsTest(unittest.TestCase):
    def test_formulas(self):
        w, b = conv_layer()
        a_in, a_out = il.Activation(0.02, 3), il.Activation(0.05, 0)
        t, layouts = il.layer_tensors("test.conv", w, b, a_in, a_out)
        self.assertEqual(layouts, {"test.conv.weight": lwt_format.LAYOUT_INT8_ROWS4})
        q, s = t["test.conv.weight"], t["test.conv.weight.scale"]
        self.assertEqual(q.dtype, np.int8)
        self.assertEqual(q.shape, w.shape)
        np.testing.assert_array_equal(s, (np.abs(w).reshape(5, -1).max(1) / np.float64(127)).astype(np.float32))
        self.assertEqual(int(np.abs(q.reshape(5, -1)).max(1).min()), 127)  # each row uses the range
        self.assertTrue(np.all(np.abs(q.astype(np.float64) * s[:, None, None, None] - w) <= s[:, None, None, None] / 2 + 1e-9))
        real = np.float64(a_in.scale) * s.astype(np.float64) / np.float64(a_out.scale)
        m, sh = t["test.conv.weight.multiplier"], t["test.conv.weight.shift"]
        self.assertTrue(np.all(np.abs(m * 2.0 ** -sh.astype(np.float64) / real - 1) < 2.0 ** -30))
        np.testing.assert_array_equal(t["test.conv.weight.row_sums"], q.reshape(5, -1).sum(1))
        bias = t["test.conv.bias"]
        self.assertEqual(bias.dtype, np.int32)
        np.testing.assert_array_equal(bias, np.round(b / (np.float64(a_in.scale) * s.astype(np.float64))))
        self.assertEqual(t["test.conv.input_scale"].tolist(), [np.float32(0.02)])
        self.assertEqual(t["test.conv.input_zero_point"].tolist(), [3])
        self.assertEqual(t["test.conv.output_zero_point"].dtype, np.int32)
        self.assertNotIn("test.conv.res.multiplier", t)

    def test_residual(self):
        w, b = conv_layer()
        a_in, a_out, a_r = il.Activation(0.02, 0), il.Activation(0.05, 100), il.Activation(0.07, 128)
        t, _ = il.layer_tensors("test.conv", w, b, a_in, a_out, residual=a_r)
        r = np.float64(a_r.scale) / (np.float64(a_in.scale) * t["test.conv.weight.scale"].astype(np.float64))
        m, sh = t["test.conv.res.multiplier"], t["test.conv.res.shift"]
        self.assertTrue(np.all(np.abs(m * 2.0 ** -sh.astype(np.float64) / r - 1) < 2.0 ** -30))
        self.assertEqual(t["test.conv.res.input_zero_point"].tolist(), [128])
        # The residual term is x rescaled to the accumulator's unit, rounded.
        x = np.arange(256, dtype=np.uint8)
        term = int8_scheme.residual_term(x[None, :], 128, m[:, None], sh[:, None])
        np.testing.assert_allclose(term, (x[None, :].astype(np.float64) - 128) * r[:, None], atol=0.5 + 1e-6)

    def test_quantised_layer_is_close_to_the_float_one(self):
        """A 1x1 conv as a GEMM on random u8 input: the integer result within about one
        output step (plus the weights' rounding) of the float layer on the same input."""
        rng = np.random.default_rng(5)
        w = (rng.standard_normal((8, 37)) * 0.2).astype(np.float32)
        b = (rng.standard_normal(8) * 0.5).astype(np.float32)
        a_in, a_out = il.Activation(0.03, 10), il.Activation(0.08, 60)
        t, _ = il.layer_tensors("l", w, b, a_in, a_out)
        x = rng.integers(0, 256, size=(37, 50)).astype(np.uint8)
        acc = int8_scheme.int8_gemm(t["l.weight"], x, a_in.zero_point, t["l.bias"])
        got = int8_scheme.requantize(acc, t["l.weight.multiplier"][:, None], t["l.weight.shift"][:, None],
                                     a_out.zero_point)
        want = w.astype(np.float64) @ a_in.dequantize(x).astype(np.float64) + b[:, None]
        inside = (want > a_out.dequantize(0) + 0.1) & (want < a_out.dequantize(255) - 0.1)
        err = np.abs(a_out.dequantize(got) - want)[inside]
        self.assertLess(err.max(), 1.5 * a_out.scale)

    def test_zero_rows_and_bad_values(self):
        w = np.zeros((3, 4), np.float32)
        w[1] = [0.5, -1.0, 0.25, 0.0]
        s = il.weight_scales(w)
        self.assertEqual(s.tolist(), [s[1]] * 3)
        self.assertTrue(np.all(il.weight_scales(np.zeros((2, 2), np.float32)) == 1.0))
        with self.assertRaisesRegex(ValueError, "does not fit int32"):
            il.layer_tensors("l", w, np.array([0, 1e9, 0], np.float32), il.Activation(1e-6, 0), il.Activation(1, 0))
        with self.assertRaisesRegex(ValueError, "zero point"):
            il.Activation(0.1, 256)
        with self.assertRaisesRegex(ValueError, "scale"):
            il.Activation(0.0, 0)

    def test_from_range(self):
        a = il.Activation.from_range(0.0, 5.1)
        self.assertEqual(a.zero_point, 0)
        self.assertEqual(a.scale, np.float32(0.02))
        a = il.Activation.from_range(-1.0, 3.0)
        self.assertEqual(a.zero_point, 64)
        self.assertEqual(int(a.quantize(0.0)), 64)
        a = il.Activation.from_range(1.0, 3.0)  # widened to hold 0
        self.assertEqual(a.zero_point, 0)
        self.assertEqual(il.Activation.from_range(0.0, 0.0).scale, np.float32(1 / 255))


class FileTest(unittest.TestCase):
    def write(self, path, seed=1):
        w, b = conv_layer(seed)
        t, layouts = il.layer_tensors("detector.test.conv", w, b, il.Activation(0.02, 3),
                                      il.Activation(0.05, 0), residual=il.Activation(0.1, 7))
        t.update(lwt_format.metadata_tensors(["<unk>"]))
        lwt_format.write_lwt(path, lwt_format.default_meta(1, quantization=1), t, layouts=layouts)
        return t

    def test_round_trip_and_layout(self):
        with tempfile.TemporaryDirectory(dir=TMP_ROOT) as tmp:
            p = Path(tmp) / "q.lwt"
            t = self.write(p)
            meta, back, layouts = lwt_format.read_lwt(p)
            self.assertEqual(meta["quantization"], 1)
            self.assertEqual(layouts["detector.test.conv.weight"], 4)
            for name, a in t.items():
                np.testing.assert_array_equal(back[name], a, err_msg=name)
                self.assertEqual(back[name].dtype, a.dtype, name)
            raw = lwt_format.read_lwt(p, unpack=False)[1]["detector.test.conv.weight"]
            self.assertEqual(raw.size, 5 * 28)  # K = 27 padded to 28
            rows = raw.reshape(5, 28)
            np.testing.assert_array_equal(rows[:, :27], t["detector.test.conv.weight"].reshape(5, 27))
            self.assertTrue(np.all(rows[:, 27] == 0))

    def test_byte_identical(self):
        with tempfile.TemporaryDirectory(dir=TMP_ROOT) as tmp:
            a, b = Path(tmp) / "a.lwt", Path(tmp) / "b.lwt"
            self.write(a)
            self.write(b)
            self.assertEqual(a.read_bytes(), b.read_bytes())

    def test_unpack_refuses_bad_padding(self):
        stored = np.zeros(2 * 8, np.int8)
        stored[7] = 1
        with self.assertRaisesRegex(ValueError, "padding is not zero"):
            lwt_format.unpack_int8_rows4(stored, (2, 5))
        with self.assertRaisesRegex(ValueError, "needs 2 x 8"):
            lwt_format.unpack_int8_rows4(stored[:15], (2, 5))


if __name__ == "__main__":
    unittest.main()
