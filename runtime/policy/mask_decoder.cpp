#include "policy/mask_decoder.h"

#include <cmath>
#include <cstring>

#include "kernels/gemm.h"
#include "kernels/gemv.h"
#include "kernels/softmax.h"

namespace lwit {

bool mask_decoder(const PolicyWeights& w, const float* x_t, int ld, int n, const float* s,
                  const float* q_a, const float* q_o, float* p_mask, Arena& scratch,
                  Executor& executor) {
  const std::size_t mark = scratch.mark();
  // Feature-major (kD x n, n floats apart) except the attention weights (n x n, kN apart).
  float* q = scratch.alloc<float>(kN * kD);
  float* k = scratch.alloc<float>(kN * kD);
  float* v = scratch.alloc<float>(kN * kD);
  float* attended = scratch.alloc<float>(kN * kD);
  float* x_hat = scratch.alloc<float>(kN * kD);
  float* weights = scratch.alloc<float>(kN * kN);
  float* guide = scratch.alloc<float>(kMaskGuide);
  float* u = scratch.alloc<float>(kD);
  if (scratch.failed()) return false;

  // out = relu?(W . in + b) over the n columns of in (its rows ld_in apart). Through gemm
  // (its scratch is taken after ours, and reserved by the caller); cannot fail on these sizes.
  auto linear = [&](const PolicyWeights::Linear& l, const float* in, int ld_in, bool relu, float* out) {
    GemmEpilogue ep;
    ep.bias = l.bias;
    ep.bias_axis = BiasAxis::kPerRow;
    ep.relu = relu;
    gemm(kD, n, kD, l.weight, kD, in, ld_in, false, out, n, ep, scratch, executor);
  };
  linear(w.mdec_query, x_t, ld, false, q);
  linear(w.mdec_key, x_t, ld, false, k);
  linear(w.mdec_value, x_t, ld, false, v);

  // weights[i][j] = softmax_j(q_i . k_j / sqrt(d)): Q (row-major, the transpose of q, into
  // the attended buffer before its use) times k.
  float* q_rows = attended;
  for (int c = 0; c < kD; ++c) {
    for (int i = 0; i < n; ++i) q_rows[i * kD + c] = q[c * n + i];
  }
  gemm(n, n, kD, q_rows, kD, k, n, false, weights, kN, GemmEpilogue(), scratch, executor);
  const float scale = std::sqrt(static_cast<float>(kD));
  for (int i = 0; i < n; ++i) {
    float* row = weights + i * kN;
    for (int j = 0; j < n; ++j) row[j] /= scale;
    softmax(row, n, row);
  }
  // attended[c][i] = sum_j v[c][j] weights[i][j]: V . weights^T.
  gemm(kD, n, n, v, n, weights, kN, true, attended, n, GemmEpilogue(), scratch, executor);
  linear(w.mdec_fc, attended, n, true, x_hat);  // ReLU(A W^T + b) ...
  for (int c = 0; c < kD; ++c) {                // ... + X (after the ReLU)
    const float* xc = x_t + static_cast<int64_t>(c) * ld;
    float* out = x_hat + c * n;
    for (int i = 0; i < n; ++i) out[i] += xc[i];
  }

  // p^m_n = sigmoid(g . (W_m x_hat_n)) = sigmoid((W_m^T g) . x_hat_n): W_m^T g once.
  std::memcpy(guide, s, kD * sizeof(float));
  std::memcpy(guide + kD, q_a, kNA * sizeof(float));
  std::memcpy(guide + kD + kNA, q_o, kNO * sizeof(float));
  gemv_t(kMaskGuide, kD, w.mdec_bilinear, kD, guide, u, executor);
  for (int i = 0; i < n; ++i) p_mask[i] = 0.0f;
  for (int c = 0; c < kD; ++c) {
    const float* xc = x_hat + c * n;
    for (int i = 0; i < n; ++i) p_mask[i] += xc[i] * u[c];
  }
  for (int i = 0; i < n; ++i) p_mask[i] = sigmoid(p_mask[i]);
  scratch.release(mark);
  return true;
}

}  // namespace lwit
