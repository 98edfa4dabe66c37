"""lwt_format's layout 1 (FC panels) and layout 2 (Winograd F(4,3) weights), weights/FORMAT.md:
packing against the formulas written out here, the round trip through a file, and the
refusals. (That layout 2 is bit for bit the C++ transform: tests/detector/test_winograd_weights.)"""
import os
import tempfile
import unittest
from pathlib import Path

import numpy as np

from lwit import lwt_format as fmt

TMP_ROOT = os.environ.get("LWIT_BUILD_DIR")


def stored_index(o, i, cols):
    """FORMAT.md: element (o, i) of [out, in] is at ((o div 32) * in + i) * 32 + o mod 32."""
    return ((o // 32) * cols + i) * 32 + o % 32


class FcPanelsTest(unittest.TestCase):
    def test_formula(self):
        for rows, cols in [(1, 1), (31, 3), (32, 5), (33, 2), (119, 7), (64, 1)]:
            w = np.random.default_rng(rows * 100 + cols).standard_normal((rows, cols)).astype(np.float32)
            flat = fmt.pack_fc_panels(w).reshape(-1)
            panels = -(-rows // 32)
            self.assertEqual(flat.size, panels * 32 * cols)
            expected = np.zeros(panels * 32 * cols, dtype=np.float32)
            for o in range(rows):
                for i in range(cols):
                    expected[stored_index(o, i, cols)] = w[o, i]
            np.testing.assert_array_equal(flat, expected)
            np.testing.assert_array_equal(fmt.unpack_fc_panels(flat, (rows, cols)), w)

    def test_file_round_trip(self):
        w = np.arange(119 * 5, dtype=np.float32).reshape(119, 5) - 100.0
        b = np.arange(119, dtype=np.float32)
        tensors = {"detector.x.weight": w, "detector.x.bias": b}
        tensors.update(fmt.metadata_tensors(["<unk>"]))
        with tempfile.TemporaryDirectory(dir=TMP_ROOT) as tmp:
            path = Path(tmp) / "fc.lwt"
            fmt.write_lwt(path, fmt.default_meta(1), tensors, layouts={"detector.x.weight": 1})
            _, read, layouts = fmt.read_lwt(path)
            self.assertEqual(layouts["detector.x.weight"], 1)
            self.assertEqual(layouts["detector.x.bias"], 0)
            np.testing.assert_array_equal(read["detector.x.weight"], w)
            np.testing.assert_array_equal(read["detector.x.bias"], b)
            _, raw, _ = fmt.read_lwt(path, unpack=False)
            self.assertEqual(raw["detector.x.weight"].nbytes, 4 * 32 * 5 * 4)  # 4 panels of 32 x 5
            np.testing.assert_array_equal(raw["detector.x.weight"], fmt.pack_fc_panels(w).reshape(-1))

    def test_refusals(self):
        with self.assertRaisesRegex(ValueError, "needs a 2-D array"):
            fmt.pack_fc_panels(np.zeros((2, 3, 4), dtype=np.float32))
        bad = fmt.pack_fc_panels(np.ones((33, 2), dtype=np.float32)).reshape(-1).copy()
        bad[stored_index(40, 1, 2)] = 1.0  # a padding row
        with self.assertRaisesRegex(ValueError, "padding rows are not zero"):
            fmt.unpack_fc_panels(bad, (33, 2))
        with self.assertRaisesRegex(ValueError, "layout 1 of \\[33, 2\\] needs 128"):
            fmt.unpack_fc_panels(bad[:-1], (33, 2))
        meta = fmt.default_meta(1)
        with tempfile.TemporaryDirectory(dir=TMP_ROOT) as tmp:
            with self.assertRaisesRegex(ValueError, "tensor a.b: layout 1 .* needs a 2-D array"):
                fmt.write_lwt(Path(tmp) / "x.lwt", meta, {"a.b": np.zeros(3, dtype=np.float32)},
                              layouts={"a.b": 1})
            with self.assertRaisesRegex(ValueError, "layouts given for absent tensors: a.c"):
                fmt.write_lwt(Path(tmp) / "x.lwt", meta, {"a.b": np.zeros(3, dtype=np.float32)},
                              layouts={"a.c": 1})


# G of F(4x4, 3x3) (Lavin & Gray 2016), as FORMAT.md writes it.
G_F4 = np.array([[1 / 4, 0, 0], [-1 / 6, -1 / 6, -1 / 6], [-1 / 6, 1 / 6, -1 / 6],
                 [1 / 24, 1 / 12, 1 / 6], [1 / 24, -1 / 12, 1 / 6], [0, 0, 1]])


class WinogradF4Test(unittest.TestCase):
    def test_formula(self):
        """U[6r + c][o][i] = (G g G^T)[r, c] of filter (o, i), within float32 rounding of the
        float64 product; planes of out x in + 16 floats, the 16 zero."""
        for out, inp in [(1, 1), (3, 2), (5, 17), (16, 16)]:
            w = np.random.default_rng(out * 100 + inp).standard_normal((out, inp, 3, 3)).astype(np.float32)
            flat = fmt.pack_winograd_f4(w)
            self.assertEqual(flat.dtype, np.float32)
            self.assertEqual(flat.size, 36 * (out * inp + 16))
            rows = flat.reshape(36, out * inp + 16)
            self.assertTrue((rows[:, out * inp:] == 0).all())
            want = np.einsum("rk,oikl,cl->rcoi", G_F4, w.astype(np.float64), G_F4).reshape(36, out, inp)
            got = rows[:, :out * inp].reshape(36, out, inp)
            np.testing.assert_allclose(got, want, rtol=0, atol=4e-7 * np.abs(w).max())
            np.testing.assert_array_equal(fmt.unpack_winograd_f4(flat, w.shape), got)

    def test_float32_operations(self):
        """Each output is the float32 expression of Transforms<4>::filter, not a float64 one
        rounded once: point (3, 3) of a filter written out scalar by scalar."""
        f = np.float32
        w = np.random.default_rng(7).standard_normal((2, 3, 3, 3)).astype(np.float32)
        got = fmt.winograd_f4_planes(w)[3 * 6 + 3]

        def y3(g0, g1, g2):
            return (f(1) / f(24) * g0 + f(1) / f(12) * g1) + f(1) / f(6) * g2
        for o in range(2):
            for i in range(3):
                g = w[o, i]
                cols = [y3(g[0, kx], g[1, kx], g[2, kx]) for kx in range(3)]
                want = y3(*cols)
                self.assertEqual(type(want), np.float32)
                self.assertEqual(got[o, i].tobytes(), want.tobytes())

    def test_file_round_trip(self):
        w = np.random.default_rng(3).standard_normal((4, 3, 3, 3)).astype(np.float32)
        tensors = {"detector.c.weight": w, "detector.c.weight_wf4": w}
        tensors.update(fmt.metadata_tensors(["<unk>"]))
        with tempfile.TemporaryDirectory(dir=TMP_ROOT) as tmp:
            path = Path(tmp) / "wf4.lwt"
            fmt.write_lwt(path, fmt.default_meta(1), tensors,
                          layouts={"detector.c.weight_wf4": fmt.LAYOUT_WINOGRAD_F4})
            _, read, layouts = fmt.read_lwt(path)
            self.assertEqual(layouts["detector.c.weight_wf4"], 2)
            self.assertEqual(layouts["detector.c.weight"], 0)
            np.testing.assert_array_equal(read["detector.c.weight"], w)
            np.testing.assert_array_equal(read["detector.c.weight_wf4"], fmt.winograd_f4_planes(w))
            _, raw, _ = fmt.read_lwt(path, unpack=False)
            self.assertEqual(raw["detector.c.weight_wf4"].nbytes, 36 * (12 + 16) * 4)
            np.testing.assert_array_equal(raw["detector.c.weight_wf4"], fmt.pack_winograd_f4(w))

    def test_refusals(self):
        with self.assertRaisesRegex(ValueError, r"needs a float32 \[out, in, 3, 3\], not float32 \[2, 3, 2, 2\]"):
            fmt.pack_winograd_f4(np.zeros((2, 3, 2, 2), dtype=np.float32))
        with self.assertRaisesRegex(ValueError, "not float64"):
            fmt.pack_winograd_f4(np.zeros((2, 3, 3, 3)))
        bad = fmt.pack_winograd_f4(np.ones((2, 1, 3, 3), dtype=np.float32)).copy()
        bad[2] = 1.0  # a padding float of plane 0
        with self.assertRaisesRegex(ValueError, "layout 2 padding is not zero"):
            fmt.unpack_winograd_f4(bad, (2, 1, 3, 3))
        with self.assertRaisesRegex(ValueError, "needs 36 x \\(2 x 1 \\+ 16\\)"):
            fmt.unpack_winograd_f4(bad[:-1], (2, 1, 3, 3))
        with tempfile.TemporaryDirectory(dir=TMP_ROOT) as tmp:
            with self.assertRaisesRegex(ValueError, "tensor a.b: layout 2 .* needs a float32"):
                fmt.write_lwt(Path(tmp) / "x.lwt", fmt.default_meta(1), {"a.b": np.zeros(3, dtype=np.float32)},
                              layouts={"a.b": 2})


if __name__ == "__main__":
    unittest.main()
