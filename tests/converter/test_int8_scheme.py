"""converters/lwit/int8_scheme.py: the numpy int8 reference follows the kernels' rule
(runtime/kernels/int8/int8_gemm.h): the same rounding cases as the C++ test
(tests/kernels/test_int8_gemm.cpp "the one rounding rule at its edges"), an exact
brute-force cross-check with Python integers, int32 wrapping, multipliers and layout 4."""
import random
import unittest

import numpy as np

from lwit import int8_scheme as q


def brute_requantize(acc, mult, shift, zo, lo, hi):
    """The rule with Python's unbounded integers and explicit floor division."""
    v = (acc * mult + (1 << (shift - 1))) // (1 << shift) + zo
    return max(lo, min(hi, v))


class RequantizeTest(unittest.TestCase):
    def test_the_cases_of_the_cpp_test(self):
        cases = [((5, 1 << 30, 31, 100, 0, 255), 103), ((-5, 1 << 30, 31, 100, 0, 255), 98),
                 ((-7, 1 << 30, 31, 100, 0, 255), 97), ((7, 1 << 30, 31, 100, 0, 255), 104),
                 ((2 ** 31 - 1, 2 ** 31 - 1, 62, 0, 0, 255), 1),
                 ((-2 ** 31, 2 ** 31 - 1, 1, 128, 0, 255), 0), ((1000, 1 << 30, 32, 10, 10, 60), 60)]
        for (acc, mult, shift, zo, lo, hi), want in cases:
            self.assertEqual(int(q.requantize(acc, mult, shift, zo, lo, hi)), want)
            self.assertEqual(brute_requantize(acc, mult, shift, zo, lo, hi), want)

    def test_random_against_python_integers(self):
        rng = random.Random(7)
        accs, mults, shifts = [], [], []
        for _ in range(20000):
            accs.append(rng.randint(-2 ** 31, 2 ** 31 - 1))
            mults.append(rng.randint(0, 2 ** 31 - 1))
            shifts.append(rng.randint(1, 62))
        got = q.requantize(np.array(accs), np.array(mults), np.array(shifts), 37, 5, 250)
        want = [brute_requantize(a, m, s, 37, 5, 250) for a, m, s in zip(accs, mults, shifts)]
        self.assertEqual(got.tolist(), want)


class GemmTest(unittest.TestCase):
    def test_exact_and_wrapping(self):
        rng = np.random.default_rng(3)
        w = rng.integers(-128, 128, size=(5, 37)).astype(np.int8)
        x = rng.integers(0, 256, size=(37, 9)).astype(np.uint8)
        bias = rng.integers(-1000, 1000, size=5).astype(np.int32)
        acc = q.int8_gemm(w, x, 17, bias)
        for o in range(5):
            for j in range(9):
                self.assertEqual(acc[o, j], sum(int(w[o, k]) * (int(x[k, j]) - 17) for k in range(37)) + int(bias[o]))
        # The largest sum there is fits; a bias past it wraps as the kernels' int32 sums do.
        w = np.full((1, q.MAX_K), -128, dtype=np.int8)
        x = np.full((q.MAX_K, 1), 255, dtype=np.uint8)
        self.assertEqual(int(q.int8_gemm(w, x, 0)[0, 0]), -128 * 255 * q.MAX_K)
        self.assertEqual(int(q.int8_gemm(w, x, 0, np.array([-2 ** 30], dtype=np.int32))[0, 0]),
                         -128 * 255 * q.MAX_K - 2 ** 30 + 2 ** 32)


class MultiplierTest(unittest.TestCase):
    def test_range_and_accuracy(self):
        for real in [1e-6, 0.0003, 0.25, 0.5, 0.7, 1.0, 1.5, 3.99, 1000.0, 1 - 2 ** -40]:
            mult, shift = q.quantize_multiplier(real)
            self.assertTrue(2 ** 30 <= int(mult) < 2 ** 31, (real, mult))
            self.assertTrue(1 <= int(shift) <= 62)
            self.assertLessEqual(abs(int(mult) * 2.0 ** -int(shift) / real - 1), 2.0 ** -30)
        for bad in [0.0, -1.0, float("nan"), float("inf"), 2.0 ** 40]:
            with self.assertRaises(ValueError):
                q.quantize_multiplier(bad)


class Layout4Test(unittest.TestCase):
    def test_rows_padded_to_four(self):
        w = (np.arange(2 * 3 * 7 * 7) % 200 - 100).astype(np.int8).reshape(2, 3, 7, 7)
        packed = q.pack_int8_rows4(w)
        self.assertEqual(packed.shape, (2, 148))  # FORMAT.md: [64, 3, 7, 7] -> 64 x 148 bytes
        flat = packed.reshape(-1)
        for o in range(2):
            for k in range(147):
                self.assertEqual(flat[o * 148 + k], w.reshape(2, -1)[o, k])
            self.assertEqual(flat[o * 148 + 147], 0)
        with self.assertRaises(ValueError):
            q.pack_int8_rows4(np.zeros((3,), dtype=np.int8))
        with self.assertRaises(ValueError):
            q.pack_int8_rows4(np.zeros((3, 4), dtype=np.float32))


if __name__ == "__main__":
    unittest.main()
