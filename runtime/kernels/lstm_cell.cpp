#include "kernels/lstm_cell.h"

#include <cmath>

#include "kernels/gemv.h"
#include "kernels/softmax.h"

namespace lwit {

void lstm_cell(const LstmCellWeights& w, const float* x, const float* h, const float* c,
               float* h_out, float* c_out, float* gates, Executor& executor) {
  const int H = w.hidden;
  gemv(4 * H, H, w.w_hh, H, h, w.b_hh, gates, false, executor);
  if (x != nullptr) gemv(4 * H, w.input, w.w_ih, w.input, x, nullptr, gates, true, executor);
  lstm_pointwise(gates, w.b_ih, c, h_out, c_out, H);
}

void lstm_cell_input_gates(const LstmCellWeights& w, const float* input_gates, const float* h,
                           const float* c, float* h_out, float* c_out, float* gates,
                           Executor& executor) {
  const int H = w.hidden;
  gemv(4 * H, H, w.w_hh, H, h, w.b_hh, gates, false, executor);
  if (input_gates != nullptr) {
    for (int r = 0; r < 4 * H; ++r) gates[r] += input_gates[r];  // as gemv's accumulate
  }
  lstm_pointwise(gates, w.b_ih, c, h_out, c_out, H);
}

void lstm_pointwise(const float* gates, const float* b_ih, const float* c, float* h_out,
                    float* c_out, int H) {
  const float* b = b_ih;
  for (int j = 0; j < H; ++j) {
    const float i = sigmoid(gates[j] + b[j]);
    const float f = sigmoid(gates[H + j] + b[H + j]);
    const float g = std::tanh(gates[2 * H + j] + b[2 * H + j]);
    const float o = sigmoid(gates[3 * H + j] + b[3 * H + j]);
    const float c_new = f * c[j] + i * g;
    c_out[j] = c_new;
    h_out[j] = o * std::tanh(c_new);
  }
}

}  // namespace lwit
