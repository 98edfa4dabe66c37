// One step of torch.nn.LSTMCell (gate order i, f, g, o):
//   gates = W_ih x + b_ih + W_hh h + b_hh
//   c' = sigmoid(f) * c + sigmoid(i) * tanh(g);  h' = sigmoid(o) * tanh(c')
// Weights in PyTorch layout (W_ih [4H x I], W_hh [4H x H]), used in place.
// Never allocates, never throws.
#pragma once

#include "lwit/executor.h"

namespace lwit {

struct LstmCellWeights {
  const float* w_ih = nullptr;  // 4H x I
  const float* w_hh = nullptr;  // 4H x H
  const float* b_ih = nullptr;  // 4H
  const float* b_hh = nullptr;  // 4H
  int input = 0;                // I
  int hidden = 0;               // H
};

// x == nullptr means a zero input (W_ih x is skipped). gates: 4H floats of scratch.
// h_out/c_out may be h/c (the update is done after all gates are computed); they must
// not alias x or gates.
void lstm_cell(const LstmCellWeights& w, const float* x, const float* h, const float* c,
               float* h_out, float* c_out, float* gates, Executor& executor);

// lstm_cell with W_ih x given (input_gates, 4H floats, e.g. from a table of embedding
// products; nullptr = zero input): the same numbers lstm_cell computes when input_gates
// holds gemv()'s W_ih x.
void lstm_cell_input_gates(const LstmCellWeights& w, const float* input_gates, const float* h,
                           const float* c, float* h_out, float* c_out, float* gates,
                           Executor& executor);

// The pointwise half of lstm_cell: gates (4H) hold W_ih x + W_hh h + b_hh; adds b_ih and
// updates the state. For callers that assemble the gate sums themselves.
void lstm_pointwise(const float* gates, const float* b_ih, const float* c, float* h_out,
                    float* c_out, int H);

}  // namespace lwit
