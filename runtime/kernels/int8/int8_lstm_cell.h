// One step of the integer LSTM cell (torch.nn.LSTMCell's gates i, f, g, o in TFLite's
// integer manner; weights/FORMAT.md "Integer LSTM" states the scheme, and
// converters/lwit/int8_lstm.py is its reference, equal bit for bit):
//
//   g   = sat16(r(W_ih (x - zx) * mult_ih) + r((W_hh (h - zh) + bias) * mult_hh))  Q3.12
//   i, f, o = sigmoid(g), tanh(g) for the g gate: 513-entry tables, interpolated  Q0.15
//   c'  = sat16(r(f c, 15) + r(i g, 30 - cell_shift))                 int16, 2^-cell_shift
//   h'  = clamp(zh + r(o tanh(c') * mult_h, shift_h), 0, 255)                          u8
//
// r(v, s) = (v + 2^(s-1)) >> s, the int8 GEMM's one rounding rule. The two matrix-vector
// products are int8_gemm_xt_compact calls (int32 outputs), so they run on the active
// int8 body and split over the executor's threads; the pointwise part is plain integer C++,
// the same on every body. Hence the same bits on every CPU, body and thread count.
// Never allocates, never throws.
#pragma once

#include <cstddef>
#include <cstdint>

#include "core/arena.h"
#include "kernels/int8/int8_gemm.h"
#include "lwit/executor.h"
#include "lwit/status.h"

namespace lwit {

constexpr int kInt8LstmMinCellShift = 8;
constexpr int kInt8LstmMaxCellShift = 15;

struct Int8LstmCellWeights {
  int input = 0;   // I
  int hidden = 0;  // H
  Int8Weights w_ih;  // s8 [4H x I] (rows padded as int8_gemm.h requires), with row sums
  Int8Weights w_hh;  // s8 [4H x H]
  const int32_t* bias = nullptr;  // [4H]: b_ih + b_hh in W_hh's accumulator unit, or null
  const int32_t* ih_multiplier = nullptr;  // [4H]: x's accumulator -> Q3.12
  const int32_t* ih_shift = nullptr;       // [4H], 1..62
  const int32_t* hh_multiplier = nullptr;  // [4H]: h's accumulator -> Q3.12
  const int32_t* hh_shift = nullptr;       // [4H], 1..62
  int32_t input_zero_point = 0;  // zx: x's codes
  int32_t h_zero_point = 0;      // zh: h's codes, in and out
  int32_t h_multiplier = 0;      // Q0.30 o * tanh(c') -> h's codes
  int32_t h_shift = 1;           // 1..62
  int32_t cell_shift = 15;       // c = c_q * 2^-cell_shift, 8..15
};

// Scratch of one call for hidden size H, `batch` cells and I = input: the two int32 gate
// accumulators, the int16 gates and the int8 GEMM's block (int8_gemm_scratch_bytes of the
// longer product; at most kInt8GemmScratchBytes, the default's), each 64-byte aligned.
constexpr std::size_t int8_lstm_cell_scratch_bytes(int hidden, int batch = 1, int input = kInt8MaxK) {
  return int8_gemm_scratch_bytes(batch, input > hidden ? input : hidden) +
         2 * (std::size_t(16) * std::size_t(hidden) * std::size_t(batch) + kAlignment) +
         (std::size_t(8) * std::size_t(hidden) + kAlignment);
}

// x: I codes, or nullptr for a zero input (the same as every code at zx: W_ih x is
// skipped). h: H codes; c: H int16. h_out / c_out may be h / c (the state is updated after
// every gate is computed); they must not alias x. Errors (bad sizes, null weights, shifts
// or zero points out of range, scratch too small) are kInvalidArgument /
// kWorkspaceTooSmall with the offending value.
Status int8_lstm_cell(const Int8LstmCellWeights& w, const uint8_t* x, const uint8_t* h,
                      const int16_t* c, uint8_t* h_out, int16_t* c_out, Arena& scratch,
                      Executor& executor);

// `batch` independent cells with the same weights (e.g. the encoder's sequences side by
// side): x [batch x I] (or nullptr), h and h_out [batch x H], c and c_out [batch x H], row
// b being cell b; each row's result is int8_lstm_cell's on that row. The products are
// one GEMM of `batch` columns each, so a batch costs about what one cell does while
// batch <= 32 (the GEMM's panel width).
Status int8_lstm_cells(const Int8LstmCellWeights& w, int batch, const uint8_t* x,
                       const uint8_t* h, const int16_t* c, uint8_t* h_out, int16_t* c_out,
                       Arena& scratch, Executor& executor);

// int8_lstm_cell with W_ih (x - zx) given as its int32 accumulators acc_ih [4H] (e.g. a
// table of an embedding row's products), or nullptr for a zero input: the same bits as
// int8_lstm_cell on that x. Scratch: int8_lstm_cell_scratch_bytes(H, 1, H).
Status int8_lstm_cell_input_acc(const Int8LstmCellWeights& w, const int32_t* acc_ih,
                                const uint8_t* h, const int16_t* c, uint8_t* h_out,
                                int16_t* c_out, Arena& scratch, Executor& executor);

// The pointwise half: gates (4H) are the Q3.12 pre-activations; c -> c_out, h codes -> h_out
// (may alias c / nothing else). For callers that assemble the gates themselves.
void int8_lstm_pointwise(const int16_t* gates, const int16_t* c, int H, int32_t cell_shift,
                         int32_t h_zero_point, int32_t h_multiplier, int32_t h_shift,
                         uint8_t* h_out, int16_t* c_out);

// The interpolated tables (FORMAT.md): sigmoid / tanh of a Q3.12 code, in Q0.15.
int16_t int8_lstm_sigmoid(int16_t v);
int16_t int8_lstm_tanh(int16_t v);

}  // namespace lwit
