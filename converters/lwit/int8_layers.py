"""The tensors of one quantised layer in the weight file (weights/FORMAT.md "Quantisation"):
the i8 weight (layout 4), its per-channel scales, requantisation multipliers and shifts,
row sums, the int32 bias, the input's and output's scale and zero point, and, for a layer
that adds a residual tensor into its accumulator, that tensor's parameters.

Every derived integer is computed from the float32 values that the file stores (in
float64), so a reader of the file can recompute and check them (the int8 reference does)."""
import numpy as np

from . import int8_scheme, lwt_format

Q_MAX = 127  # weights are symmetric in [-127, 127]: -128 is never used
INT32_MIN, INT32_MAX = -2 ** 31, 2 ** 31 - 1


class Activation:
    """The quantisation of one activation tensor: u8, real = scale * (q - zero_point)."""

    def __init__(self, scale, zero_point):
        self.scale = np.float32(scale)
        self.zero_point = int(zero_point)
        if not (np.isfinite(self.scale) and self.scale > 0):
            raise ValueError(f"activation scale {scale} must be finite and > 0")
        if not 0 <= self.zero_point <= 255:
            raise ValueError(f"activation zero point {zero_point} must be in [0, 255]")

    @staticmethod
    def from_range(lo, hi):
        """The u8 quantisation of the real range [lo, hi], widened to hold 0 exactly
        (zero padding and ReLU's 0 are then exact codes)."""
        lo, hi = min(float(lo), 0.0), max(float(hi), 0.0)
        if hi - lo <= 0.0 or not np.isfinite(hi - lo):
            hi = lo + 1.0  # an all-zero tensor: any scale represents it
        scale = np.float32((hi - lo) / 255.0)
        zero_point = int(np.clip(np.round(-lo / np.float64(scale)), 0, 255))
        return Activation(scale, zero_point)

    def quantize(self, x):
        """u8 codes of a real array: round half to even, clamped to [0, 255]."""
        q = np.round(np.asarray(x, np.float64) / np.float64(self.scale)) + self.zero_point
        return np.clip(q, 0, 255).astype(np.uint8)

    def dequantize(self, q):
        return (np.asarray(q, np.float32) - np.float32(self.zero_point)) * self.scale


def weight_scales(w):
    """Per-output-channel scales max|w[o]| / 127 (float32). A channel whose weights are all
    zero takes the layer's largest scale (any positive value would do: its codes are 0;
    a typical one keeps its bias representable), 1 if the whole layer is zero."""
    w = np.asarray(w, np.float32)
    amax = np.abs(w.reshape(w.shape[0], -1)).max(axis=1).astype(np.float64)
    scales = amax / Q_MAX
    fallback = scales.max() if scales.max() > 0 else 1.0
    return np.where(scales > 0, scales, fallback).astype(np.float32)


def quantize_weight(w, scales):
    """s8 codes round(w / scale[o]) (half to even) clamped to [-127, 127]."""
    w = np.asarray(w, np.float64)
    s = np.asarray(scales, np.float64).reshape((-1,) + (1,) * (w.ndim - 1))
    return np.clip(np.round(w / s), -Q_MAX, Q_MAX).astype(np.int8)


def quantize_bias(name, b, in_scale, w_scales):
    """int32 bias round(b / (input scale * scale[o])); one that does not fit is refused."""
    unit = np.float64(in_scale) * np.asarray(w_scales, np.float64)
    q = np.round(np.asarray(b, np.float64) / unit)
    bad = np.flatnonzero((q < INT32_MIN) | (q > INT32_MAX))
    if bad.size:
        o = int(bad[0])
        raise ValueError(f"{name}: bias {float(b[o])} of channel {o} does not fit int32 at input scale "
                         f"{float(in_scale)} and weight scale {float(w_scales[o])}")
    return q.astype(np.int32)


def layer_tensors(layer, w, b, act_in, act_out, residual=None, rounding=None):
    """{name: array} and {name: layout} of the quantised layer `layer` (a file name prefix,
    e.g. detector.backbone.body.conv1) with float32 weight w [out, ...] (rows = output
    channels) and bias b [out]. act_in, act_out: Activation. residual: the Activation of a
    tensor added into the accumulator before requantisation (FORMAT.md), or None.
    rounding: None (codes to nearest, bias as given) or a function (w, b, scales) ->
    (s8 codes, bias) choosing them otherwise (int8_rounding.round_layer)."""
    w = np.asarray(w, np.float32)
    x = f"{layer}.weight"
    scales = weight_scales(w)
    if rounding is None:
        q = quantize_weight(w, scales)
    else:
        q, b = rounding(w, b, scales)
        q = np.asarray(q)
        if q.dtype != np.int8 or q.shape != w.shape or np.any(q == -128):
            raise ValueError(f"{x}: rounding gave {q.dtype} {list(q.shape)} codes, not int8 {list(w.shape)} in [-127, 127]")
    real = np.float64(act_in.scale) * scales.astype(np.float64) / np.float64(act_out.scale)
    try:
        mult, shift = int8_scheme.quantize_multiplier(real)
    except ValueError as e:
        raise ValueError(f"{x}: {e}")
    out = {
        x: q,
        f"{x}.scale": scales,
        f"{x}.multiplier": mult,
        f"{x}.shift": shift,
        f"{x}.row_sums": q.reshape(q.shape[0], -1).astype(np.int64).sum(axis=1).astype(np.int32),
        f"{layer}.bias": quantize_bias(f"{layer}.bias", b, act_in.scale, scales),
    }
    out.update(activation_tensors(f"{layer}.input", act_in))
    out.update(activation_tensors(f"{layer}.output", act_out))
    if residual is not None:
        r = np.float64(residual.scale) / (np.float64(act_in.scale) * scales.astype(np.float64))
        try:
            rmult, rshift = int8_scheme.quantize_multiplier(r)
        except ValueError as e:
            raise ValueError(f"{layer}.res: {e}")
        out.update(activation_tensors(f"{layer}.res.input", residual))
        out[f"{layer}.res.multiplier"] = rmult
        out[f"{layer}.res.shift"] = rshift
    return out, {x: lwt_format.LAYOUT_INT8_ROWS4}


def activation_tensors(prefix, act):
    """<prefix>_scale f32 [1] and <prefix>_zero_point i32 [1]."""
    return {f"{prefix}_scale": np.array([act.scale], np.float32),
            f"{prefix}_zero_point": np.array([act.zero_point], np.int32)}


def read_activation(tensors, prefix):
    """The Activation stored under <prefix>_scale / <prefix>_zero_point."""
    return Activation(tensors[f"{prefix}_scale"][0], tensors[f"{prefix}_zero_point"][0])
