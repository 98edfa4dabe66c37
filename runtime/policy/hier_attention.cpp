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

void hier_attention(const ProjectedViews& views, const PolicyEpisodeState& state, float* v_t,
                    float* view_gate, HierAttentionScratch* scratch) {
  float* alpha = scratch->alpha;
  float* per_view = &scratch->per_view[0][0];
  const int ld = views.columns;
  for (int k = 0; k < kK; ++k) {
    float* vk = per_view + k * kD;
    const int n = views.count[k];
    if (n == 0) {  // v^k = 0 for an empty view
      std::memset(vk, 0, kD * sizeof(float));
      continue;
    }
    const float* v = views.features_t + views.first[k];  // column i of view k: v[c * ld + i]
    const float* key = state.instr_view_keys[k];         // W_s^k s
    // alpha_i = v^k_i . key = (V^T key)_i; v^k = sum_i alpha_i rho_i v^k_i = V (alpha rho),
    // with V the view's kD x n block of features_t. A few microseconds: on the caller's thread.
    gemv_t(kD, n, v, ld, key, alpha, serial_executor());
    softmax(alpha, n, alpha);  // over the valid detections only
    for (int i = 0; i < n; ++i) alpha[i] *= views.scores[k][i];
    gemv(kD, n, v, ld, alpha, nullptr, vk, false, serial_executor());
  }
  std::memset(v_t, 0, kD * sizeof(float));
  for (int k = 0; k < kK; ++k) {
    const float* vk = per_view + k * kD;
    view_gate[k] = sigmoid(dot(vk, state.instr_gate_key, kD));  // W_g s
    for (int j = 0; j < kD; ++j) v_t[j] += view_gate[k] * vk[j];
  }
}

}  // namespace lwit
