"""The integer scheme of the int8 kernels (runtime/kernels/int8/int8_gemm.h, weights/FORMAT.md
"Quantisation") in numpy: the int8 reference the converter's calibration and the agreement
tests will use. Every function is exact integer arithmetic (int64), so it equals the C++
kernels bit for bit on the same inputs.

- weights: s8, symmetric, per output channel; activations: u8 with a zero point;
- acc = sum_k w[o, k] * (x[k] - zx) + bias[o], as two's-complement int32;
- out = clamp(zo + ((acc * mult[o] + 2^(shift[o]-1)) >> shift[o]), lo, hi): round half toward
  +infinity (TFLite's single rounding), mult in [0, 2^31), shift in [1, 62]."""
import numpy as np

MAX_K = 65536  # kInt8MaxK: |sum of products| < 2^31


def quantize_multiplier(real):
    """(mult, shift) with mult in [2^30, 2^31) and mult * 2^-shift the nearest such value to
    `real` (> 0), shift in [1, 62]; for one value or an array of them."""
    real = np.asarray(real, dtype=np.float64)
    if not np.all(np.isfinite(real)) or np.any(real <= 0):
        raise ValueError("a requantisation multiplier must be finite and > 0")
    mantissa, exponent = np.frexp(real)  # real = mantissa * 2^exponent, mantissa in [0.5, 1)
    mult = np.round(mantissa * 2.0 ** 31).astype(np.int64)
    shift = 31 - exponent.astype(np.int64)
    carry = mult == 2 ** 31  # the mantissa rounded up to 1.0
    mult = np.where(carry, 2 ** 30, mult)
    shift = np.where(carry, shift - 1, shift)
    if np.any(shift < 1) or np.any(shift > 62):
        raise ValueError(f"a requantisation multiplier of {real} needs a shift outside [1, 62]")
    return mult.astype(np.int32), shift.astype(np.int32)


def wrap_int32(v):
    """Two's-complement wrap of an int64 array to int32 values."""
    v = np.asarray(v, dtype=np.int64)
    return ((v + 2 ** 31) % 2 ** 32 - 2 ** 31).astype(np.int64)


def requantize(acc, mult, shift, zo, lo=0, hi=255):
    """u8 outputs of the int32 accumulators acc; mult and shift (one per output channel)
    broadcast against acc, e.g. as [out, 1] for an acc [out, n]."""
    acc = np.asarray(acc, dtype=np.int64)
    mult = np.asarray(mult, dtype=np.int64)
    shift = np.asarray(shift, dtype=np.int64)
    v = (acc * mult + (np.int64(1) << (shift - 1))) >> shift  # numpy >> on int64: floor
    return np.clip(v + zo, lo, hi).astype(np.uint8)


def residual_term(x, zx, mult, shift):
    """The residual tensor's contribution to a layer's accumulators (FORMAT.md
    "Quantisation", residual): ((x - zx) * mult[o] + 2^(shift[o]-1)) >> shift[o], i.e. x
    rescaled to the accumulator's unit with the one rounding rule; x u8, mult and shift
    broadcast against x as in requantize."""
    v = (np.asarray(x, np.int64) - int(zx)) * np.asarray(mult, np.int64)
    shift = np.asarray(shift, np.int64)
    return (v + (np.int64(1) << (shift - 1))) >> shift


def int8_gemm(w, x, zx, bias=None):
    """acc [out, n] (int64 values of int32) of w s8 [out, K] and x u8 [K, n]."""
    w = np.asarray(w, dtype=np.int64)
    x = np.asarray(x, dtype=np.int64) - int(zx)
    if w.shape[1] > MAX_K:
        raise ValueError(f"K = {w.shape[1]} exceeds {MAX_K}")
    acc = w @ x
    if bias is not None:
        acc = acc + np.asarray(bias, dtype=np.int64)[:, None]
    return wrap_int32(acc)


def pack_int8_rows4(w):
    """An i8 weight [out, ...] in layout 4 (int8-rows4): [out, round_up(K, 4)], each row's K
    values then zeros."""
    w = np.asarray(w)
    if w.dtype != np.int8 or not 2 <= w.ndim <= 4:
        raise ValueError(f"layout 4 (int8-rows4) needs an int8 of 2 to 4 dims, not {w.dtype} {list(w.shape)}")
    rows = w.reshape(w.shape[0], -1)
    k = rows.shape[1]
    out = np.zeros((rows.shape[0], (k + 3) // 4 * 4), dtype=np.int8)
    out[:, :k] = rows
    return out
