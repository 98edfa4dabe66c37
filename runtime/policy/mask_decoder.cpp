#include "policy/mask_decoder.h"

#include <cmath>
#include <cstring>

#include "kernels/gemm.h"
#include "kernels/gemv.h"
#include "kernels/softmax.h"

namespace lwit {

void mask_decoder_tables(const PolicyWeights& w, PolicyTables* tables, Executor& executor) {
  float column[kD];
  for (int a = 0; a < kD; ++a) {  // row a of W_q^T W_k = sum_c W_q[c][a] W_k[c][.]
    for (int c = 0; c < kD; ++c) column[c] = w.mdec_query.weight[c * kD + a];
    gemv_t(kD, kD, w.mdec_key.weight, kD, column, tables->mdec_query_key[a], executor);
  }
  gemv_t(kD, kD, w.mdec_key.weight, kD, w.mdec_query.bias, tables->mdec_key_bias, executor);
  for (int a = 0; a < kD; ++a) {  // row a of W W_v = sum_c W[a][c] W_v[c][.]
    gemv_t(kD, kD, w.mdec_value.weight, kD, w.mdec_fc.weight + a * kD, tables->mdec_fc_value[a],
           executor);
  }
  gemv(kD, kD, w.mdec_fc.weight, kD, w.mdec_value.bias, w.mdec_fc.bias, tables->mdec_fc_bias, false,
       executor);
}

Status mask_decoder(const PolicyWeights& w, const PolicyTables& tables, const float* x_t, int ld,
                    int n, const float* s, const float* q_a, const float* q_o, float* p_mask,
                    Arena& scratch, Executor& executor) {
  const ArenaScope scope(scratch);
  // Feature-major (kD x n, n floats apart) except x_rows (n x kD) and the attention
  // weights (n x n, kN apart).
  float* keys = scratch.alloc<float>(kN * kD);      // W_q^T W_k X
  float* x_rows = scratch.alloc<float>(kN * kD);    // X^T
  float* attended = scratch.alloc<float>(kN * kD);  // X weights^T
  float* x_hat = scratch.alloc<float>(kN * kD);
  float* weights = scratch.alloc<float>(kN * kN);
  float* key_bias = scratch.alloc<float>(kN);       // (W_k^T b_q) . x_j
  float* guide = scratch.alloc<float>(kMaskGuide);
  float* u = scratch.alloc<float>(kD);
  if (scratch.failed()) {
    return Status::Error(StatusCode::kWorkspaceTooSmall, "mask decoder: workspace too small");
  }

  // Through gemm (its scratch is taken after ours).
  GemmEpilogue none;
  LWIT_RETURN_IF_ERROR(gemm(kD, n, kD, &tables.mdec_query_key[0][0], kD, x_t, ld, false, keys,
                            n, none, scratch, executor));
  // weights[i][j] = softmax_j((x_i . keys_j + key_bias_j) / sqrt(d))
  //              = softmax_j(q_i . k_j / sqrt(d)).
  for (int c = 0; c < kD; ++c) {
    const float* xc = x_t + static_cast<int64_t>(c) * ld;
    for (int i = 0; i < n; ++i) x_rows[i * kD + c] = xc[i];
  }
  LWIT_RETURN_IF_ERROR(
      gemm(n, n, kD, x_rows, kD, keys, n, false, weights, kN, none, scratch, executor));
  gemv_t(kD, n, x_t, ld, tables.mdec_key_bias, key_bias, serial_executor());
  const float scale = std::sqrt(static_cast<float>(kD));
  for (int i = 0; i < n; ++i) {
    float* row = weights + i * kN;
    for (int j = 0; j < n; ++j) row[j] = (row[j] + key_bias[j]) / scale;
    softmax(row, n, row);
  }
  // attended[c][i] = sum_j x_t[c][j] weights[i][j]: X . weights^T.
  LWIT_RETURN_IF_ERROR(
      gemm(kD, n, n, x_t, ld, weights, kN, true, attended, n, none, scratch, executor));
  // X^ = ReLU(W A^T + b) + X = ReLU((W W_v) attended + (W b_v + b)) + X (after the ReLU).
  GemmEpilogue fc;
  fc.bias = tables.mdec_fc_bias;
  fc.bias_axis = BiasAxis::kPerRow;
  fc.relu = true;
  LWIT_RETURN_IF_ERROR(gemm(kD, n, kD, &tables.mdec_fc_value[0][0], kD, attended, n, false,
                            x_hat, n, fc, scratch, executor));
  for (int c = 0; c < kD; ++c) {
    const float* xc = x_t + static_cast<int64_t>(c) * ld;
    float* out = x_hat + c * n;
    for (int i = 0; i < n; ++i) out[i] += xc[i];
  }

  // p^m_n = sigmoid(g . (W_m x_hat_n)) = sigmoid((W_m^T g) . x_hat_n): W_m^T g once.
  std::memcpy(guide, s, kD * sizeof(float));
  std::memcpy(guide + kD, q_a, kNA * sizeof(float));
  std::memcpy(guide + kD + kNA, q_o, kNO * sizeof(float));
  gemv_t(kMaskGuide, kD, w.mdec_bilinear, kD, guide, u, executor);
  gemv_t(kD, n, x_hat, n, u, p_mask, serial_executor());  // p_mask[i] = x_hat_i . u
  for (int i = 0; i < n; ++i) p_mask[i] = sigmoid(p_mask[i]);
  return Status::Ok();
}

}  // namespace lwit
