"""lwit.int8_reference (the simulation of the int8 detector's layers) against the numpy
statement of the scheme (int8_scheme) computed here independently: a 3x3 conv as an
explicit im2col GEMM with the residual term, a linear layer and the deconvolution, code for
code; the weights-only variant against the fp32 layer on dequantised weights; a layer kept
fp32 and the per-channel output means observed for the empirical bias correction."""
import unittest

import numpy as np
import torch
import torch.nn.functional as F

from lwit import int8_layers as il
from lwit import int8_scheme as q
from lwit.int8_reference import SimLayer


def im2col(x, k, pad, zp):
    """[C*k*k, H*W] patches of a C x H x W u8 array, padded with the zero point."""
    c, h, w = x.shape
    xp = np.full((c, h + 2 * pad, w + 2 * pad), zp, np.int64)
    xp[:, pad:pad + h, pad:pad + w] = x
    cols = np.zeros((c, k, k, h, w), np.int64)
    for ky in range(k):
        for kx in range(k):
            cols[:, ky, kx] = xp[:, ky:ky + h, kx:kx + w]
    return cols.reshape(c * k * k, h * w)


class SimLayerTest(unittest.TestCase):
    def layer(self, w, residual=None, relu=True):
        rng = np.random.default_rng(2)
        b = (rng.standard_normal(w.shape[0]) * 0.3).astype(np.float32)
        a_in, a_out = il.Activation(0.04, 9), il.Activation(0.06, 20 if not relu else 0)
        t, _ = il.layer_tensors("l", w, b, a_in, a_out, residual=residual)
        return t, a_in, a_out

    def test_conv_with_residual_code_for_code(self):
        rng = np.random.default_rng(1)
        w = (rng.standard_normal((6, 5, 3, 3)) * 0.2).astype(np.float32)
        r = il.Activation(0.05, 100)
        t, a_in, a_out = self.layer(w, residual=r)
        sim = SimLayer(t, "l", "conv", padding=1)
        sim.relu = True
        x = rng.integers(0, 256, (5, 7, 9))
        xr = rng.integers(0, 256, (6, 7, 9))
        got = sim(torch.from_numpy(a_in.dequantize(x)[None]), residual=torch.from_numpy(r.dequantize(xr)[None]))
        acc = q.int8_gemm(t["l.weight"].reshape(6, -1), im2col(x, 3, 1, a_in.zero_point), a_in.zero_point, t["l.bias"])
        acc = q.wrap_int32(acc + q.residual_term(xr.reshape(6, -1), r.zero_point, t["l.res.multiplier"][:, None],
                                                 t["l.res.shift"][:, None]))
        want = q.requantize(acc, t["l.weight.multiplier"][:, None], t["l.weight.shift"][:, None], a_out.zero_point)
        np.testing.assert_array_equal(a_out.quantize(got.numpy()[0]).reshape(6, -1), want)

    def test_linear_code_for_code(self):
        rng = np.random.default_rng(3)
        w = (rng.standard_normal((8, 37)) * 0.2).astype(np.float32)
        t, a_in, a_out = self.layer(w, relu=False)
        sim = SimLayer(t, "l", "linear")
        x = rng.integers(0, 256, (4, 37))
        got = sim(torch.from_numpy(a_in.dequantize(x)))
        acc = q.int8_gemm(t["l.weight"], x.T, a_in.zero_point, t["l.bias"])
        want = q.requantize(acc, t["l.weight.multiplier"][:, None], t["l.weight.shift"][:, None], a_out.zero_point)
        np.testing.assert_array_equal(a_out.quantize(got.numpy()).T, want)

    def test_deconv_code_for_code(self):
        """conv5_mask: PyTorch [in, out, 2, 2] stored [out, 2, 2, in]; output (o, 2y+dy, 2x+dx)
        is row (o, dy, dx) of the GEMM over the input channels at (y, x)."""
        rng = np.random.default_rng(4)
        wt = (rng.standard_normal((5, 3, 2, 2)) * 0.2).astype(np.float32)  # [in, out, kh, kw]
        t, a_in, a_out = self.layer(np.ascontiguousarray(np.transpose(wt, (1, 2, 3, 0))))
        sim = SimLayer(t, "l", "deconv")
        sim.relu = True
        x = rng.integers(0, 256, (5, 4, 3))
        got = a_out.quantize(sim(torch.from_numpy(a_in.dequantize(x)[None])).numpy()[0])
        w8 = t["l.weight"]  # [out, 2, 2, in]
        for o in range(3):
            for dy in range(2):
                for dx in range(2):
                    acc = q.int8_gemm(w8[o:o + 1, dy, dx, :], x.reshape(5, -1), a_in.zero_point, t["l.bias"][o:o + 1])
                    want = q.requantize(acc, t["l.weight.multiplier"][o], t["l.weight.shift"][o], a_out.zero_point)
                    np.testing.assert_array_equal(got[o, dy::2, dx::2].reshape(1, -1), want)

    def test_weights_only(self):
        rng = np.random.default_rng(5)
        w = (rng.standard_normal((4, 3, 3, 3)) * 0.2).astype(np.float32)
        t, a_in, _ = self.layer(w)
        sim = SimLayer(t, "l", "conv", padding=1, weights_only=True)
        sim.relu = True
        x = torch.from_numpy(rng.standard_normal((1, 3, 6, 6)).astype(np.float32))
        wd = t["l.weight"].astype(np.float32) * t["l.weight.scale"][:, None, None, None]
        bd = t["l.bias"] * (np.float64(a_in.scale) * t["l.weight.scale"].astype(np.float64))
        want = F.relu(F.conv2d(x.double(), torch.from_numpy(wd).double(), torch.from_numpy(bd), padding=1))
        np.testing.assert_allclose(sim(x).numpy(), want.numpy(), rtol=1e-5, atol=1e-6)

    def test_kept_fp32_and_observed(self):
        """keep: the layer runs in fp32 on its fp32 weight and bias (residual added before the
        ReLU); observe: each call adds its own output's per-channel sum (before the residual)
        and count, in int8 as acc * input scale * weight scale."""
        rng = np.random.default_rng(6)
        w = (rng.standard_normal((4, 3, 3, 3)) * 0.2).astype(np.float32)
        b = rng.standard_normal(4).astype(np.float32)
        t, a_in, _ = self.layer(w)
        x = torch.from_numpy(rng.standard_normal((1, 3, 6, 6)).astype(np.float32))
        res = torch.from_numpy(rng.standard_normal((1, 4, 6, 6)).astype(np.float32))
        observed = {}
        sim = SimLayer(t, "l", "conv", padding=1, keep={"l": (w, b)}, observe=observed)
        sim.relu = True
        pre = F.conv2d(x.double(), torch.from_numpy(w).double(), torch.from_numpy(b).double(), padding=1)
        np.testing.assert_allclose(sim(x, residual=res).numpy(), F.relu(pre + res.double()).numpy(), rtol=1e-6, atol=1e-6)
        np.testing.assert_allclose(observed["l"][0], pre.sum((0, 2, 3)).numpy(), rtol=1e-9)
        self.assertEqual(observed["l"][1], 36)
        observed.clear()
        sim = SimLayer(t, "l", "conv", padding=1, observe=observed)
        codes = rng.integers(0, 256, (3, 6, 6))
        sim(torch.from_numpy(a_in.dequantize(codes)[None]))
        acc = q.int8_gemm(t["l.weight"].reshape(4, -1), im2col(codes, 3, 1, a_in.zero_point), a_in.zero_point, t["l.bias"])
        unit = np.float64(a_in.scale) * t["l.weight.scale"].astype(np.float64)
        np.testing.assert_allclose(observed["l"][0], acc.sum(1) * unit, rtol=1e-12)
        self.assertEqual(observed["l"][1], 36)


if __name__ == "__main__":
    unittest.main()
