"""converters/lwit/int8_rounding.py: the input columns each layer kind sees, GPTQ weight
rounding (on the per-channel grid, nearest when inputs are uncorrelated, less output error
than nearest on correlated inputs, deterministic) and bias correction (no mean output error
on the calibration inputs), and layer_tensors with a rounding function."""
import unittest

import numpy as np
import torch
import torch.nn.functional as F

from lwit import int8_layers as il
from lwit import int8_rounding as r


def correlated_inputs(rng, n, k):
    """ReLU'd inputs with strongly correlated columns, as a conv's patches are."""
    x = rng.standard_normal((n, k // 4)) @ rng.standard_normal((k // 4, k)) + 0.3 * rng.standard_normal((n, k))
    return np.maximum(x, 0).astype(np.float32).astype(np.float64)  # LayerInputs keeps float32


def inputs_of(x, second_moment=True):
    li = r.LayerInputs(x.shape[1], second_moment)
    for part in np.array_split(x, 3):
        li.add(torch.from_numpy(part))
    return li


class ColumnsTest(unittest.TestCase):
    def test_conv_columns_times_weight_rows_is_the_conv(self):
        torch.manual_seed(1)
        conv = torch.nn.Conv2d(5, 7, 3, stride=2, padding=1, bias=False).double()
        x = torch.randn(2, 5, 9, 11, dtype=torch.float64)
        cols = r.columns(conv, x)
        w = r.rows_of(conv.weight.detach().numpy(), deconv=False)
        y = conv(x).detach().permute(0, 2, 3, 1).reshape(-1, 7).numpy()
        np.testing.assert_allclose(cols.numpy() @ w.T, y, atol=1e-12)

    def test_deconv_columns_times_weight_rows_are_its_taps(self):
        torch.manual_seed(2)
        deconv = torch.nn.ConvTranspose2d(4, 3, 2, stride=2, bias=False).double()
        x = torch.randn(1, 4, 3, 5, dtype=torch.float64)
        stored = np.transpose(deconv.weight.detach().numpy(), (1, 2, 3, 0))  # the file's [out, 2, 2, in]
        rows = r.rows_of(stored, deconv=True)  # [out * 4, in]
        taps = (r.columns(deconv, x).numpy() @ rows.T).reshape(3, 5, 3, 2, 2)  # [h, w, out, a, b]
        y = deconv(x).detach().numpy()[0]  # [out, 2h, 2w]
        np.testing.assert_allclose(np.transpose(taps, (2, 0, 3, 1, 4)).reshape(3, 6, 10), y, atol=1e-12)

    def test_linear_columns_and_strided_subset(self):
        lin = torch.nn.Linear(6, 2)
        x = torch.arange(3000 * 6, dtype=torch.float32).reshape(3000, 6)
        self.assertEqual(r.columns(lin, x).shape, (3000, 6))
        li = r.LayerInputs(6, second_moment=False)
        li.add(x)
        self.assertEqual(li.n, 1000)  # 3000 rows, every 3rd from the 2nd
        np.testing.assert_allclose(li.mean(), x[1::3].double().mean(0).numpy())
        self.assertIsNone(li.second_moment())


class RoundingTest(unittest.TestCase):
    def setUp(self):
        rng = np.random.default_rng(3)
        self.w = rng.standard_normal((24, 96)) * 0.05
        self.scales = il.weight_scales(self.w).astype(np.float64)
        self.x = correlated_inputs(rng, 4000, 96)
        self.calib, self.test = self.x[:2000], self.x[2000:]

    def output_error(self, q, x, b=0.0):
        return x @ (self.w - q * self.scales[:, None]).T - b

    def test_uncorrelated_inputs_round_to_nearest(self):
        q = r.gptq_codes(self.w, self.scales, np.eye(96) * 2.0)
        np.testing.assert_array_equal(q, il.quantize_weight(self.w, self.scales))

    def test_gptq_codes_on_the_grid_with_less_output_error(self):
        li = inputs_of(self.calib)
        q, b = r.round_layer(self.w, np.zeros(24), self.scales, li, "gptq", bias_correction=False)
        self.assertEqual(q.dtype, np.int8)
        self.assertLessEqual(int(np.abs(q.astype(int)).max()), 127)
        np.testing.assert_array_equal(b, 0.0)
        nearest = il.quantize_weight(self.w, self.scales)
        self.assertTrue(np.any(q != nearest))
        e_gptq = np.sqrt(np.mean(self.output_error(q, self.test) ** 2))
        e_near = np.sqrt(np.mean(self.output_error(nearest, self.test) ** 2))
        self.assertLess(e_gptq, 0.95 * e_near)  # held-out inputs of the same distribution
        q2, _ = r.round_layer(self.w, np.zeros(24), self.scales, inputs_of(self.calib), "gptq", False)
        self.assertEqual(q.tobytes(), q2.tobytes())

    def test_bias_correction_removes_the_mean_error_on_calibration_inputs(self):
        li = inputs_of(self.calib, second_moment=False)  # no second moment: codes to nearest
        b0 = np.linspace(-1, 1, 24)
        q, b = r.round_layer(self.w, b0, self.scales, li, "gptq", bias_correction=True)
        np.testing.assert_array_equal(q, il.quantize_weight(self.w, self.scales))
        before = np.abs(self.output_error(q, self.calib).mean(0))
        after = np.abs(self.output_error(q, self.calib, b - b0).mean(0))
        self.assertGreater(before.max(), 1e-4)
        self.assertLess(after.max(), 1e-12)

    def test_deconv_bias_correction_averages_the_taps(self):
        rng = np.random.default_rng(4)
        w = rng.standard_normal((3, 2, 2, 8))  # [out, 2, 2, in]
        scales = il.weight_scales(w).astype(np.float64)
        x = np.abs(rng.standard_normal((500, 8))).astype(np.float32).astype(np.float64)
        q, b = r.round_layer(w, np.zeros(3), scales, inputs_of(x), "nearest", True, deconv=True)
        err = (w - q * scales[:, None, None, None]).reshape(3, 4, 8) @ x.mean(0)
        np.testing.assert_allclose(b, err.mean(1), atol=1e-15)

    def test_unknown_rounding_refused(self):
        with self.assertRaisesRegex(ValueError, "unknown weight rounding 'stochastic'"):
            r.round_layer(self.w, np.zeros(24), self.scales, None, "stochastic", False)


class LayerTensorsRoundingTest(unittest.TestCase):
    def test_codes_and_bias_from_the_rounding_function(self):
        rng = np.random.default_rng(5)
        w, b = rng.standard_normal((4, 3, 3, 3)).astype(np.float32), np.ones(4, np.float32)
        a_in, a_out = il.Activation(0.02, 0), il.Activation(0.05, 0)
        codes = np.full(w.shape, 3, np.int8)
        t, _ = il.layer_tensors("x", w, b, a_in, a_out, rounding=lambda w, b, s: (codes, b * 2))
        np.testing.assert_array_equal(t["x.weight"], codes)
        np.testing.assert_array_equal(t["x.weight.row_sums"], [81] * 4)
        unit = np.float64(a_in.scale) * t["x.weight.scale"].astype(np.float64)
        np.testing.assert_array_equal(t["x.bias"], np.round(2.0 / unit))
        for bad in (codes.astype(np.int16), codes[:2], np.full(w.shape, -128, np.int8)):
            with self.assertRaisesRegex(ValueError, "x.weight: rounding gave"):
                il.layer_tensors("x", w, b, a_in, a_out, rounding=lambda w, b, s, q=bad: (q, b))


if __name__ == "__main__":
    unittest.main()
