"""lwt_format's layout 1 (FC panels, weights/FORMAT.md): packing against the element
formula written out here, the round trip through a file, and the refusals."""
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


if __name__ == "__main__":
    unittest.main()
