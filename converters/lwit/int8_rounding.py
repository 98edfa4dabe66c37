"""Weight rounding and bias correction of the int8 detector's layers (SPEC section 8), from
each quantised layer's input statistics on the calibration frames. The integer scheme and
the file layout are unchanged: only which s8 code each weight gets, and the int32 bias.

- Inputs: per layer, the mean E[x] and (for K <= GPTQ_MAX_K) the second moment E[x x^T] of
  its input columns x (K values: a conv's im2col patch in the weight's (C, kh, kw) order, a
  linear layer's input row, the deconvolution's input pixel), over a deterministic strided
  subset of at most ROWS_PER_CALL columns per call.
- "gptq" rounding: the per-channel scales stay max|w[o]| / 127; the codes are chosen column
  by column, each column's rounding error spread onto the columns not yet rounded through
  the inverse of the (damped) second moment, so that the layer's output on the calibration
  inputs moves least (Frantar et al. 2022, GPTQ; OBS with a fixed grid).
- Bias correction: the expected output error of the rounded weights, (w - q * scale) E[x],
  is added to the float bias before it is quantised to int32 (Nagel et al. 2019)."""
import hashlib

import numpy as np
import torch
import torch.nn.functional as F

from .int8_layers import Q_MAX

ROWS_PER_CALL = 1024  # input columns kept per layer call
GPTQ_MAX_K = 4608  # layers with a longer row (fc6: 12544) round to nearest
DAMP = 0.01  # of the mean diagonal, added to the second moment's diagonal
BLOCK = 128  # columns per lazy-update block


class LayerInputs:
    """Sum, count and (optionally) sum of outer products of one layer's input columns."""

    def __init__(self, k, second_moment):
        self.k, self.n = k, 0
        self.sum = np.zeros(k, np.float64)
        self.outer = np.zeros((k, k), np.float64) if second_moment else None
        self.out_sum, self.out_n = 0.0, 0  # the layer's output, per channel (empirical correction)
        self.codes = {}  # gptq_codes by weight, for a layer rounded more than once

    def add(self, cols):
        """cols: torch [n, K]; a strided subset of at most ROWS_PER_CALL rows is kept."""
        step = max(1, -(-cols.shape[0] // ROWS_PER_CALL))
        c = cols[step // 2::step].float()
        self.n += c.shape[0]
        self.sum += c.double().sum(0).numpy()
        if self.outer is not None:
            self.outer += (c.t() @ c).double().numpy()

    def add_output(self, y):
        """y: the layer's output, channels in dim 1 (conv) or last (linear)."""
        dims = [d for d in range(y.ndim) if d != (1 if y.ndim > 2 else y.ndim - 1)]
        self.out_sum = self.out_sum + y.double().sum(dims).numpy()
        self.out_n += y.numel() // y.shape[1 if y.ndim > 2 else -1]

    def output_mean(self):
        return self.out_sum / max(self.out_n, 1)

    def mean(self):
        return self.sum / max(self.n, 1)

    def second_moment(self):
        return None if self.outer is None else self.outer / max(self.n, 1)


def columns(module, x):
    """The input columns [n, K] of a Conv2d, Linear or (stride 2, kernel 2) ConvTranspose2d."""
    if isinstance(module, torch.nn.Conv2d):
        u = F.unfold(x, module.kernel_size, module.dilation, module.padding, module.stride)
        return u.transpose(1, 2).reshape(-1, u.shape[1])
    if isinstance(module, torch.nn.ConvTranspose2d):
        return x.permute(0, 2, 3, 1).reshape(-1, x.shape[1])
    return x.reshape(-1, x.shape[-1])


def attach(model, layers):
    """Forward pre-hooks collecting {layer: LayerInputs} of the named modules; and the handles."""
    inputs, handles = {}, []
    for name in layers:
        m = model.get_submodule(name)
        k = m.in_channels if isinstance(m, torch.nn.ConvTranspose2d) else (
            m.in_features if isinstance(m, torch.nn.Linear) else
            m.in_channels * m.kernel_size[0] * m.kernel_size[1])
        inputs[name] = LayerInputs(k, second_moment=k <= GPTQ_MAX_K)

        def hook(mod, inp, s=inputs[name]):
            s.add(columns(mod, inp[0].detach()))

        def out_hook(mod, inp, out, s=inputs[name]):
            s.add_output(out.detach())
        handles.append(m.register_forward_pre_hook(hook))
        handles.append(m.register_forward_hook(out_hook))
    return inputs, handles


def gptq_codes(w, scales, h):
    """s8 codes [rows, K] of w (float [rows, K]) on the grid scales[row] * [-127, 127], chosen
    in column order to minimise the output error on inputs of second moment h [K, K]."""
    w = np.array(w, np.float64)
    s = np.asarray(scales, np.float64)[:, None]
    k = w.shape[1]
    h = np.array(h, np.float64)
    diag = np.diag(h).copy()
    dead = diag <= 0  # inputs always 0 on calibration: nothing to learn, round to nearest
    h[dead, :], h[:, dead] = 0.0, 0.0
    h[np.diag_indices(k)] += np.where(dead, 1.0, 0.0) + DAMP * max(diag.mean(), 1e-30)
    u = np.linalg.cholesky(np.linalg.inv(h)).T  # upper: inv(h) = u^T u
    q = np.zeros(w.shape, np.int8)
    for i1 in range(0, k, BLOCK):
        i2 = min(i1 + BLOCK, k)
        wb, err = w[:, i1:i2].copy(), np.zeros((w.shape[0], i2 - i1))
        for i in range(i2 - i1):
            c = np.clip(np.round(wb[:, i:i + 1] / s), -Q_MAX, Q_MAX)
            q[:, i1 + i] = c[:, 0]
            e = (wb[:, i:i + 1] - c * s) / u[i1 + i, i1 + i]
            wb[:, i:] -= e * u[i1 + i, i1 + i:i2][None, :]
            err[:, i] = e[:, 0]
        w[:, i2:] -= err @ u[i1:i2, i2:]
    return q


def rows_of(w, deconv):
    """The weight as rows [rows, K] matching the input columns: [out, K] for a conv or
    linear layer; [out * 4, in] for the deconvolution stored [out, 2, 2, in]."""
    w = np.asarray(w, np.float64)
    return w.reshape(-1, w.shape[-1]) if deconv else w.reshape(w.shape[0], -1)


def round_layer(w, b, scales, inputs, rounding, bias_correction, deconv=False):
    """(s8 codes shaped like w, float64 bias) of one layer: codes by `rounding` ("nearest" or
    "gptq", which needs inputs' second moment; nearest where there is none), and the bias
    corrected for the codes' expected output error on the inputs if bias_correction."""
    rows = rows_of(w, deconv)
    taps = rows.shape[0] // w.shape[0]
    row_scales = np.repeat(np.asarray(scales, np.float64), taps)
    h = inputs.second_moment() if inputs is not None else None
    if rounding == "gptq" and h is not None:
        key = hashlib.sha256(rows.tobytes() + row_scales.tobytes()).digest()
        if key not in inputs.codes:  # the same layer quantised again (other activation ranges)
            inputs.codes[key] = gptq_codes(rows, row_scales, h)
        q = inputs.codes[key]
    elif rounding in ("nearest", "gptq"):
        q = np.clip(np.round(rows / row_scales[:, None]), -Q_MAX, Q_MAX).astype(np.int8)
    else:
        raise ValueError(f"unknown weight rounding {rounding!r} (nearest or gptq)")
    b = np.asarray(b, np.float64)
    if bias_correction and inputs is not None:
        err = (rows - q.astype(np.float64) * row_scales[:, None]) @ inputs.mean()
        b = b + err.reshape(w.shape[0], taps).mean(axis=1)
    return q.reshape(w.shape), b
