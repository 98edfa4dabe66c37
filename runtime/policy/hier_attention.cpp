#include "policy/hier_attention.h"

#include <cstring>

#include "kernels/gemv.h"
#include "kernels/softmax.h"

namespace lwit {

void hier_attention_keys(const PolicyWeights& w, const float* s, PolicyEpisodeState& state,
                         Executor& executor) {
  for (int k = 0; k < kK; ++k) {
    gemv(kD, kD, w.view_weight + static_cast<int64_t>(k) * kD * kD, kD, s, nullptr,
         state.instr_view_keys[k], false, executor);
  }
  gemv(kD, kD, w.gate_weight, kD, s, nullptr, state.instr_gate_key, false, executor);
}

bool hier_attention(const ProjectedViews& views, const PolicyEpisodeState& state, float* v_t,
                    float* view_gate, Arena& scratch) {
  const std::size_t mark = scratch.mark();
  float* alpha = scratch.alloc<float>(kN);
  float* per_view = scratch.alloc<float>(kK * kD);  // v^k
  if (scratch.failed()) return false;
  const int ld = views.columns;
  for (int k = 0; k < kK; ++k) {
    float* vk = per_view + k * kD;
    std::memset(vk, 0, kD * sizeof(float));  // v^k = 0 for an empty view
    const int n = views.count[k];
    if (n == 0) continue;
    const float* v = views.features_t + views.first[k];  // column i of view k: v[c * ld + i]
    const float* key = state.instr_view_keys[k];         // W_s^k s
    // alpha_i = v^k_i . key, accumulated over the features in order (row by row of v).
    for (int i = 0; i < n; ++i) alpha[i] = 0.0f;
    for (int c = 0; c < kD; ++c) {
      const float* row = v + static_cast<int64_t>(c) * ld;
      for (int i = 0; i < n; ++i) alpha[i] += row[i] * key[c];
    }
    softmax(alpha, n, alpha);  // over the valid detections only
    for (int i = 0; i < n; ++i) alpha[i] *= views.scores[k][i];
    for (int c = 0; c < kD; ++c) {  // v^k = sum_i alpha_i rho_i v^k_i, detections in order
      const float* row = v + static_cast<int64_t>(c) * ld;
      float sum = 0.0f;
      for (int i = 0; i < n; ++i) sum += alpha[i] * row[i];
      vk[c] = sum;
    }
  }
  std::memset(v_t, 0, kD * sizeof(float));
  for (int k = 0; k < kK; ++k) {
    const float* vk = per_view + k * kD;
    view_gate[k] = sigmoid(dot(vk, state.instr_gate_key, kD));  // W_g s
    for (int j = 0; j < kD; ++j) v_t[j] += view_gate[k] * vk[j];
  }
  scratch.release(mark);
  return true;
}

}  // namespace lwit
