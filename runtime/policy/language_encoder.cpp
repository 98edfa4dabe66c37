#include "policy/language_encoder.h"

#include <cstring>

#include "kernels/gemv.h"
#include "kernels/lstm_cell.h"

namespace lwit {
namespace {

// One LSTM layer step for the first `active` rows: gates = W_hh h + b_hh, += W_ih x, then
// the pointwise update (the same operations, in the same order, as lstm_cell()).
void layer_step(const PolicyWeights::Lstm& l, int input, int active, const float* x, float* h,
                float* c, float* gates, float* gates_ih, Executor& executor) {
  linear_rows(active, 4 * kD, kD, h, kD, l.w_hh, kD, l.b_hh, false, gates, 4 * kD, executor);
  linear_rows(active, 4 * kD, input, x, input, l.w_ih, input, nullptr, false, gates_ih, 4 * kD,
              executor);
  for (int i = 0; i < active; ++i) {
    float* g = gates + static_cast<int64_t>(i) * 4 * kD;
    const float* gi = gates_ih + static_cast<int64_t>(i) * 4 * kD;
    for (int j = 0; j < 4 * kD; ++j) g[j] = g[j] + gi[j];
    lstm_pointwise(g, l.b_ih, c + i * kD, h + i * kD, c + i * kD, kD);
  }
}

}  // namespace

void longest_first(const int* counts, int n, int* order) {
  for (int i = 0; i < n; ++i) order[i] = i;
  for (int i = 1; i < n; ++i) {
    for (int j = i; j > 0 && counts[order[j]] > counts[order[j - 1]]; --j) {
      const int t = order[j];
      order[j] = order[j - 1];
      order[j - 1] = t;
    }
  }
}

void encode_sequences(const PolicyWeights& w, const PolicyWeights::Lstm* layers,
                      const int32_t* const* ids, const int* counts, int n, float* out,
                      LanguageEncoderScratch* scratch, Executor& executor) {
  float* h0 = scratch->h0;
  float* c0 = scratch->c0;
  float* h1 = scratch->h1;
  float* c1 = scratch->c1;
  float* x = scratch->x;
  float* gates = scratch->gates;
  float* gates_ih = scratch->gates_ih;
  std::memset(h0, 0, sizeof(float) * n * kD);
  std::memset(c0, 0, sizeof(float) * n * kD);
  std::memset(h1, 0, sizeof(float) * n * kD);
  std::memset(c1, 0, sizeof(float) * n * kD);

  int order[kMaxSequences];
  longest_first(counts, n, order);
  const int longest = n > 0 ? counts[order[0]] : 0;
  for (int t = 0; t < longest; ++t) {
    int active = 0;
    while (active < n && counts[order[active]] > t) ++active;
    for (int i = 0; i < active; ++i) {
      std::memcpy(x + i * kE, w.emb_word + static_cast<int64_t>(ids[order[i]][t]) * kE,
                  kE * sizeof(float));
    }
    layer_step(layers[0], kE, active, x, h0, c0, gates, gates_ih, executor);
    layer_step(layers[1], kD, active, h0, h1, c1, gates, gates_ih, executor);
  }
  for (int i = 0; i < n; ++i) std::memcpy(out + order[i] * kD, h1 + i * kD, kD * sizeof(float));
}

}  // namespace lwit
