"""The integer LSTM cell of the int8 policy (weights/FORMAT.md "Integer LSTM"), in numpy: the
int8 reference of runtime/kernels/int8/int8_lstm_cell.h. Exact integer arithmetic (int64)
throughout, so it equals the C++ kernel bit for bit on the same inputs.

One step of torch.nn.LSTMCell (gates i, f, g, o) in TFLite's integer manner:
- x and h are u8 codes with a zero point per tensor (h's quantisation is the cell's output
  quantisation, read back at the next step); W_ih and W_hh are s8 per output channel;
- the two int32 accumulators (W_ih x, and W_hh h + the combined bias) are requantised to
  Q3.12 int16 by their per-row multiplier and shift with the one rounding rule
  (int8_scheme.requantize's), summed and saturated to int16;
- sigmoid and tanh of a Q3.12 value: a 513-entry Q0.15 table (TABLE_*), linearly
  interpolated in integers (lut_lookup);
- the cell state is int16 with a power-of-two scale 2^-cell_shift (cell_shift in [8, 15]);
- h' = o * tanh(c') as Q0.30, requantised to h's u8 codes by one multiplier and shift."""
import numpy as np

from . import lwt_format
from .int8_layers import (Activation, activation_tensors, quantize_bias, quantize_weight,
                          read_activation, weight_scales)
from .int8_scheme import int8_gemm, quantize_multiplier

GATE_FRAC = 12  # gate pre-activations: Q3.12, i.e. [-8, 8)
ACT_FRAC = 15  # sigmoid / tanh outputs: Q0.15
LUT_SIZE = 513  # 512 intervals of 2^7 codes over int16, plus the end point
CELL_SHIFT_RANGE = (8, 15)  # c = c_q * 2^-cell_shift: |c| < 2^(15 - cell_shift) in [1, 128]
INT16_MIN, INT16_MAX = -(2 ** 15), 2 ** 15 - 1


def _table(fn):
    """round_half_even(2^15 * fn(x_k)) clamped to int16, at x_k = (k - 256) / 32, k = 0..512
    (the Q3.12 codes (k - 256) * 2^7), computed in float64."""
    x = (np.arange(LUT_SIZE, dtype=np.float64) - 256.0) * 2.0 ** 7 / 2.0 ** GATE_FRAC
    return np.clip(np.round(fn(x) * 2.0 ** ACT_FRAC), INT16_MIN, INT16_MAX).astype(np.int64)


TABLE_SIGMOID = _table(lambda x: 1.0 / (1.0 + np.exp(-x)))
TABLE_TANH = _table(np.tanh)


def round_shift(v, shift):
    """v / 2^shift rounded half toward +infinity (the one rounding rule), shift >= 1, int64."""
    shift = np.asarray(shift, np.int64)
    return (np.asarray(v, np.int64) + (np.int64(1) << (shift - 1))) >> shift


def sat16(v):
    return np.clip(np.asarray(v, np.int64), INT16_MIN, INT16_MAX)


def lut_lookup(v, table):
    """table(v) for Q3.12 int16 codes v: the entry of v's interval of 128 codes plus the
    slope to the next entry times v's offset in it, / 128 by the rounding rule (Q0.15)."""
    v = np.asarray(v, np.int64)
    index = 256 + (v >> 7)
    offset = v & 127
    base = table[index]
    return base + round_shift((table[index + 1] - base) * offset, 7)


def cell_to_q312(c, cell_shift):
    """An int16 cell state (2^-cell_shift) as a Q3.12 int16: rounded down to 12 fractional
    bits, or shifted up and saturated."""
    c = np.asarray(c, np.int64)
    if cell_shift > GATE_FRAC:
        return round_shift(c, cell_shift - GATE_FRAC)
    return sat16(c << (GATE_FRAC - cell_shift))


def cell_shift_for(c_max):
    """The cell state's fractional bits: the most that still hold |c| <= c_max, in [8, 15]."""
    m = int(np.ceil(np.log2(max(float(c_max), 1e-30))))
    return int(np.clip(15 - m, *CELL_SHIFT_RANGE))


class Int8LstmCell:
    """The quantised parameters of one LSTM cell (what a file would hold, FORMAT.md)."""

    def __init__(self, w_ih, w_hh, b_ih, b_hh, act_x, act_h, cell_shift):
        w_ih, w_hh = np.asarray(w_ih, np.float32), np.asarray(w_hh, np.float32)
        self.hidden, self.input = w_hh.shape[1], w_ih.shape[1]
        if w_ih.shape[0] != 4 * self.hidden or w_hh.shape[0] != 4 * self.hidden:
            raise ValueError(f"LSTM weights {list(w_ih.shape)} / {list(w_hh.shape)} are not [4H, I] / [4H, H]")
        if not CELL_SHIFT_RANGE[0] <= cell_shift <= CELL_SHIFT_RANGE[1]:
            raise ValueError(f"cell_shift {cell_shift} outside {list(CELL_SHIFT_RANGE)}")
        self.act_x, self.act_h, self.cell_shift = act_x, act_h, int(cell_shift)
        self.ih_scale, self.hh_scale = weight_scales(w_ih), weight_scales(w_hh)
        self.w_ih, self.w_hh = quantize_weight(w_ih, self.ih_scale), quantize_weight(w_hh, self.hh_scale)
        q312 = np.float64(2 ** GATE_FRAC)
        self.ih_mult, self.ih_shift = quantize_multiplier(
            np.float64(act_x.scale) * self.ih_scale.astype(np.float64) * q312)
        self.hh_mult, self.hh_shift = quantize_multiplier(
            np.float64(act_h.scale) * self.hh_scale.astype(np.float64) * q312)
        b = np.asarray(b_ih, np.float32) + np.asarray(b_hh, np.float32)  # float32, as torch adds them
        self.bias = quantize_bias("LSTM bias_ih + bias_hh", b, act_h.scale, self.hh_scale)
        self.h_mult, self.h_shift = (int(v) for v in quantize_multiplier(
            2.0 ** -(2 * ACT_FRAC) / np.float64(act_h.scale)))

    @staticmethod
    def from_torch(cell, x_range, h_range, c_max):
        """From a torch.nn.LSTMCell and calibration ranges: [lo, hi] of x and of h (h's
        clipped to [-1, 1], where o * tanh(c) lies) and max |c|."""
        h_lo, h_hi = max(float(h_range[0]), -1.0), min(float(h_range[1]), 1.0)
        sd = {k: v.detach().numpy() for k, v in cell.state_dict().items()}
        return Int8LstmCell(sd["weight_ih"], sd["weight_hh"], sd["bias_ih"], sd["bias_hh"],
                            Activation.from_range(*x_range), Activation.from_range(h_lo, h_hi),
                            cell_shift_for(c_max))

    def gates(self, x, h):
        """The 4H Q3.12 gate pre-activations of codes x (u8 [I], or None: a zero input) and h."""
        acc_h = int8_gemm(self.w_hh, np.asarray(h)[:, None], self.act_h.zero_point, self.bias)[:, 0]
        g = round_shift(acc_h * self.hh_mult.astype(np.int64), self.hh_shift)
        if x is not None:
            acc_x = int8_gemm(self.w_ih, np.asarray(x)[:, None], self.act_x.zero_point)[:, 0]
            g = g + round_shift(acc_x * self.ih_mult.astype(np.int64), self.ih_shift)
        return sat16(g)

    def step(self, x, h, c):
        """One integer step: (h' u8 [H], c' int16 [H]) from codes x (or None), h u8, c int16."""
        H = self.hidden
        g = self.gates(x, h)
        i, f = lut_lookup(g[:H], TABLE_SIGMOID), lut_lookup(g[H:2 * H], TABLE_SIGMOID)
        gg, o = lut_lookup(g[2 * H:3 * H], TABLE_TANH), lut_lookup(g[3 * H:], TABLE_SIGMOID)
        c = np.asarray(c, np.int64)
        c_new = sat16(round_shift(f * c, ACT_FRAC) + round_shift(i * gg, 2 * ACT_FRAC - self.cell_shift))
        t = lut_lookup(cell_to_q312(c_new, self.cell_shift), TABLE_TANH)
        v = round_shift((o * t) * self.h_mult, self.h_shift) + self.act_h.zero_point
        return np.clip(v, 0, 255).astype(np.uint8), c_new.astype(np.int16)

    def sequence(self, xs, h, c):
        """step over the rows of xs (codes [T, I]); returns (hs u8 [T, H], cs int16 [T, H])."""
        hs, cs = [], []
        for x in xs:
            h, c = self.step(x, h, c)
            hs.append(h)
            cs.append(c)
        return np.stack(hs), np.stack(cs)

    def tensors(self, cell, w_ih, w_hh, bias):
        """{name: array} and {name: layout} a file would hold for this cell (FORMAT.md
        "Integer LSTM"): cell is the cell's prefix (e.g. adec.lstm, enc_goal.l0), w_ih / w_hh
        / bias the names of its weights and of the stored bias (e.g. adec.lstm.weight_ih,
        adec.lstm.weight_hh, adec.lstm.bias_hh)."""
        out = {}
        for x, q, scale, mult, shift in ((w_ih, self.w_ih, self.ih_scale, self.ih_mult, self.ih_shift),
                                         (w_hh, self.w_hh, self.hh_scale, self.hh_mult, self.hh_shift)):
            out[x] = q
            out[f"{x}.scale"] = scale
            out[f"{x}.multiplier"] = mult
            out[f"{x}.shift"] = shift
            out[f"{x}.row_sums"] = q.astype(np.int64).sum(axis=1).astype(np.int32)
        out[bias] = self.bias
        out.update(activation_tensors(f"{cell}.input", self.act_x))
        out.update(activation_tensors(f"{cell}.output", self.act_h))
        out[f"{cell}.output.multiplier"] = np.array([self.h_mult], np.int32)
        out[f"{cell}.output.shift"] = np.array([self.h_shift], np.int32)
        out[f"{cell}.cell.shift"] = np.array([self.cell_shift], np.int32)
        return out, {w_ih: lwt_format.LAYOUT_INT8_ROWS4, w_hh: lwt_format.LAYOUT_INT8_ROWS4}

    @staticmethod
    def from_tensors(tensors, cell, w_ih, w_hh, bias):
        """The cell a file's tensors describe (the inverse of tensors(); the simulation then
        reads its scales and multipliers from the file, as the int8 reference must)."""
        q = Int8LstmCell.__new__(Int8LstmCell)
        q.w_ih, q.w_hh = np.asarray(tensors[w_ih], np.int8), np.asarray(tensors[w_hh], np.int8)
        q.hidden, q.input = q.w_hh.shape[1], q.w_ih.shape[1]
        q.ih_scale, q.hh_scale = tensors[f"{w_ih}.scale"], tensors[f"{w_hh}.scale"]
        q.ih_mult, q.ih_shift = tensors[f"{w_ih}.multiplier"], tensors[f"{w_ih}.shift"]
        q.hh_mult, q.hh_shift = tensors[f"{w_hh}.multiplier"], tensors[f"{w_hh}.shift"]
        q.bias = tensors[bias]
        q.act_x, q.act_h = read_activation(tensors, f"{cell}.input"), read_activation(tensors, f"{cell}.output")
        q.h_mult, q.h_shift = int(tensors[f"{cell}.output.multiplier"][0]), int(tensors[f"{cell}.output.shift"][0])
        q.cell_shift = int(tensors[f"{cell}.cell.shift"][0])
        if not CELL_SHIFT_RANGE[0] <= q.cell_shift <= CELL_SHIFT_RANGE[1]:
            raise ValueError(f"{cell}.cell.shift: {q.cell_shift} outside {list(CELL_SHIFT_RANGE)}")
        return q

    # Real values <-> codes of x, h and c.
    def quantize_x(self, x):
        return self.act_x.quantize(x)

    def quantize_h(self, h):
        return self.act_h.quantize(h)

    def quantize_c(self, c):
        return sat16(np.round(np.asarray(c, np.float64) * 2.0 ** self.cell_shift)).astype(np.int16)

    def dequantize_h(self, q):
        return self.act_h.dequantize(q)

    def dequantize_c(self, q):
        return np.asarray(q, np.float32) * np.float32(2.0 ** -self.cell_shift)


def c_header():
    """The C++ tables (runtime/kernels/int8/int8_lstm_tables.h's arrays) from TABLE_*."""
    def rows(t):
        return "\n".join("    " + ", ".join(str(int(v)) for v in t[k:k + 12]) + ","
                         for k in range(0, LUT_SIZE, 12))
    return (f"constexpr int16_t kInt8LstmSigmoidTable[{LUT_SIZE}] = {{\n{rows(TABLE_SIGMOID)}\n}};\n"
            f"constexpr int16_t kInt8LstmTanhTable[{LUT_SIZE}] = {{\n{rows(TABLE_TANH)}\n}};\n")


if __name__ == "__main__":
    print(c_header(), end="")
