// int8_lstm_cell(): two one-column int8 GEMMs into int32, then the integer pointwise step
// (weights/FORMAT.md "Integer LSTM"; converters/lwit/int8_lstm.py writes the same steps).
#include "kernels/int8/int8_lstm_cell.h"

#include "kernels/int8/int8_lstm_tables.h"

namespace lwit {
namespace {

constexpr int64_t kInt16Min = -32768, kInt16Max = 32767;

// v / 2^s rounded half toward +infinity (the int8 GEMM's rounding rule), s >= 1; >> on
// int64 is arithmetic (floor) on GCC and Clang, as in int8_requant.h.
inline int64_t round_shift(int64_t v, int s) { return (v + (int64_t(1) << (s - 1))) >> s; }

inline int64_t sat16(int64_t v) { return v < kInt16Min ? kInt16Min : (v > kInt16Max ? kInt16Max : v); }

// The table at a Q3.12 code: its interval's entry plus the interpolated slope (Q0.15).
inline int16_t lookup(int16_t v, const int16_t* table) {
  const int index = 256 + (int(v) >> 7);
  const int offset = int(v) & 127;
  const int base = table[index];
  return int16_t(base + round_shift(int64_t(table[index + 1] - base) * offset, 7));
}

// A cell state of 2^-cell_shift units as a Q3.12 code.
inline int16_t cell_to_q312(int64_t c, int cell_shift) {
  if (cell_shift > 12) return int16_t(round_shift(c, cell_shift - 12));
  return int16_t(sat16(c * (int64_t(1) << (12 - cell_shift))));
}

Status check(const Int8LstmCellWeights& w, const uint8_t* h, const int16_t* c,
             const uint8_t* h_out, const int16_t* c_out) {
  if (w.input < 1 || w.hidden < 1 || !w.w_ih.data || !w.w_hh.data || !w.ih_multiplier ||
      !w.ih_shift || !w.hh_multiplier || !w.hh_shift || !h || !c || !h_out || !c_out) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "int8 lstm cell: bad sizes (I=%d H=%d) or a null operand", w.input,
                         w.hidden);
  }
  if (w.cell_shift < kInt8LstmMinCellShift || w.cell_shift > kInt8LstmMaxCellShift ||
      w.h_shift < 1 || w.h_shift > 62 || w.h_multiplier < 0 || w.h_zero_point < 0 ||
      w.h_zero_point > 255) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "int8 lstm cell: cell_shift %d (8..15), h shift %d (1..62), h "
                         "multiplier %d or h zero point %d (0..255) out of range",
                         w.cell_shift, w.h_shift, w.h_multiplier, w.h_zero_point);
  }
  for (int r = 0; r < 4 * w.hidden; ++r) {
    const bool bad = w.ih_multiplier[r] < 0 || w.ih_shift[r] < 1 || w.ih_shift[r] > 62 ||
                     w.hh_multiplier[r] < 0 || w.hh_shift[r] < 1 || w.hh_shift[r] > 62;
    if (bad) {
      return Status::Error(StatusCode::kInvalidArgument,
                           "int8 lstm cell: gate row %d: multiplier or shift out of range", r);
    }
  }
  return Status::Ok();
}

// acc[batch x M] (row b: cell b) = W (v_b - zero_point) (+ bias), v [batch x K]: one GEMM of
// `batch` columns through the active int8 body.
Status matvecs(int M, int K, int batch, const Int8Weights& W, const uint8_t* v,
               int32_t zero_point, const int32_t* bias, int32_t* acc, Arena& scratch,
               Executor& executor) {
  Int8Requant rq;
  rq.bias = bias;
  rq.input_zero_point = zero_point;
  Int8Output out;
  out.i32 = acc;
  out.ld = M;
  out.transposed = true;
  return int8_gemm_xt_compact(M, batch, K, W, v, K, rq, out, scratch, executor);
}

}  // namespace

int16_t int8_lstm_sigmoid(int16_t v) { return lookup(v, int8_detail::kInt8LstmSigmoidTable); }

int16_t int8_lstm_tanh(int16_t v) { return lookup(v, int8_detail::kInt8LstmTanhTable); }

void int8_lstm_pointwise(const int16_t* gates, const int16_t* c, int H, int32_t cell_shift,
                         int32_t h_zero_point, int32_t h_multiplier, int32_t h_shift,
                         uint8_t* h_out, int16_t* c_out) {
  for (int j = 0; j < H; ++j) {
    const int64_t i = int8_lstm_sigmoid(gates[j]);
    const int64_t f = int8_lstm_sigmoid(gates[H + j]);
    const int64_t g = int8_lstm_tanh(gates[2 * H + j]);
    const int64_t o = int8_lstm_sigmoid(gates[3 * H + j]);
    const int64_t c_new = sat16(round_shift(f * c[j], 15) + round_shift(i * g, 30 - cell_shift));
    const int64_t t = int8_lstm_tanh(cell_to_q312(c_new, cell_shift));
    int64_t v = round_shift(o * t * h_multiplier, h_shift) + h_zero_point;  // o t: Q0.30
    v = v < 0 ? 0 : (v > 255 ? 255 : v);
    c_out[j] = int16_t(c_new);
    h_out[j] = uint8_t(v);
  }
}

Status int8_lstm_cell(const Int8LstmCellWeights& w, const uint8_t* x, const uint8_t* h,
                      const int16_t* c, uint8_t* h_out, int16_t* c_out, Arena& scratch,
                      Executor& executor) {
  return int8_lstm_cells(w, 1, x, h, c, h_out, c_out, scratch, executor);
}

namespace {

// The gates of `batch` cells from their accumulators (acc_ih null: a zero input), then the
// pointwise step of each.
void finish_cells(const Int8LstmCellWeights& w, int batch, const int32_t* acc_hh,
                  const int32_t* acc_ih, const int16_t* c, uint8_t* h_out, int16_t* c_out,
                  int16_t* gates) {
  const int H = w.hidden, M = 4 * H;
  for (int b = 0; b < batch; ++b) {
    const int32_t* ah = acc_hh + std::size_t(b) * M;
    const int32_t* ai = acc_ih ? acc_ih + std::size_t(b) * M : nullptr;
    for (int r = 0; r < M; ++r) {
      int64_t g = round_shift(int64_t(ah[r]) * w.hh_multiplier[r], w.hh_shift[r]);
      if (ai != nullptr) g += round_shift(int64_t(ai[r]) * w.ih_multiplier[r], w.ih_shift[r]);
      gates[r] = int16_t(sat16(g));
    }
    const std::size_t row = std::size_t(b) * H;
    int8_lstm_pointwise(gates, c + row, H, w.cell_shift, w.h_zero_point, w.h_multiplier,
                        w.h_shift, h_out + row, c_out + row);
  }
}

// The recurrent half's scratch and product, shared by both entry points.
Status recurrent(const Int8LstmCellWeights& w, int batch, const uint8_t* h, const int16_t* c,
                 const uint8_t* h_out, const int16_t* c_out, bool with_x, Arena& scratch,
                 Executor& executor, int32_t** acc_hh, int32_t** acc_ih, int16_t** gates) {
  LWIT_RETURN_IF_ERROR(check(w, h, c, h_out, c_out));
  if (batch < 1) {
    return Status::Error(StatusCode::kInvalidArgument, "int8 lstm cell: batch %d < 1", batch);
  }
  const int H = w.hidden, M = 4 * H;
  *acc_hh = scratch.alloc<int32_t>(std::size_t(M) * batch);
  *acc_ih = scratch.alloc<int32_t>(std::size_t(M) * batch);
  *gates = scratch.alloc<int16_t>(std::size_t(M));
  if (scratch.failed()) {
    return Status::Error(StatusCode::kWorkspaceTooSmall, "int8 lstm cell: needs %zu scratch bytes",
                         int8_lstm_cell_scratch_bytes(H, batch, with_x ? w.input : H));
  }
  return matvecs(M, H, batch, w.w_hh, h, w.h_zero_point, w.bias, *acc_hh, scratch, executor);
}

}  // namespace

Status int8_lstm_cells(const Int8LstmCellWeights& w, int batch, const uint8_t* x,
                       const uint8_t* h, const int16_t* c, uint8_t* h_out, int16_t* c_out,
                       Arena& scratch, Executor& executor) {
  ArenaScope scope(scratch);
  int32_t *acc_hh = nullptr, *acc_ih = nullptr;
  int16_t* gates = nullptr;
  LWIT_RETURN_IF_ERROR(recurrent(w, batch, h, c, h_out, c_out, true, scratch, executor, &acc_hh,
                                 &acc_ih, &gates));
  if (x != nullptr) {
    LWIT_RETURN_IF_ERROR(matvecs(4 * w.hidden, w.input, batch, w.w_ih, x, w.input_zero_point,
                                 nullptr, acc_ih, scratch, executor));
  }
  finish_cells(w, batch, acc_hh, x != nullptr ? acc_ih : nullptr, c, h_out, c_out, gates);
  return Status::Ok();
}

Status int8_lstm_cell_input_acc(const Int8LstmCellWeights& w, const int32_t* acc_ih,
                                const uint8_t* h, const int16_t* c, uint8_t* h_out,
                                int16_t* c_out, Arena& scratch, Executor& executor) {
  ArenaScope scope(scratch);
  int32_t *acc_hh = nullptr, *unused = nullptr;
  int16_t* gates = nullptr;
  LWIT_RETURN_IF_ERROR(recurrent(w, 1, h, c, h_out, c_out, false, scratch, executor, &acc_hh,
                                 &unused, &gates));
  finish_cells(w, 1, acc_hh, acc_ih, c, h_out, c_out, gates);
  return Status::Ok();
}

}  // namespace lwit
