#include "kernels/gemm.h"

#include "kernels/gemm_body.h"
#include "kernels/gemm_packed.h"

namespace lwit {
namespace {

using gemm_detail::kNr;

struct MatrixB {
  const float* B;
  int ldb;
};

// B is K x N: panel rows are contiguous runs of B's rows.
void pack_rows(const void* ctx, int k0, int kc, int n0, int cols, float* dst) {
  const MatrixB& m = *static_cast<const MatrixB*>(ctx);
  for (int k = 0; k < kc; ++k) {
    const float* src = m.B + long(k0 + k) * m.ldb + n0;
    float* d = dst + long(k) * kNr;
    for (int j = 0; j < cols; ++j) d[j] = src[j];
    for (int j = cols; j < kNr; ++j) d[j] = 0.0f;
  }
}

// B is N x K (op(B) = B^T): each panel column is a contiguous run of one row of B.
void pack_transposed(const void* ctx, int k0, int kc, int n0, int cols, float* dst) {
  const MatrixB& m = *static_cast<const MatrixB*>(ctx);
  for (int j = 0; j < kNr; ++j) {
    if (j < cols) {
      const float* src = m.B + long(n0 + j) * m.ldb + k0;
      for (int k = 0; k < kc; ++k) dst[long(k) * kNr + j] = src[k];
    } else {
      for (int k = 0; k < kc; ++k) dst[long(k) * kNr + j] = 0.0f;
    }
  }
}

}  // namespace

Status gemm(int M, int N, int K, const float* A, int lda, const float* B, int ldb, bool trans_b,
            float* C, int ldc, const GemmEpilogue& epilogue, Arena& scratch, Executor& executor) {
  if (!B || ldb < (trans_b ? K : N)) {
    return Status::Error(StatusCode::kInvalidArgument, "gemm: bad B operand (ldb=%d)", ldb);
  }
  const MatrixB matrix{B, ldb};
  gemm_detail::PackB pack;
  pack.pack_panel = trans_b ? &pack_transposed : &pack_rows;
  pack.ctx = &matrix;
  return gemm_detail::gemm_packed(M, N, K, A, lda, pack, C, ldc, epilogue, scratch, executor);
}

Status gemm_prepacked_b(int M, int N, int K, const float* A, int lda, const float* packed_b,
                        float* C, int ldc, const GemmEpilogue& epilogue, Executor& executor) {
  return gemm_detail::gemm_prepacked(M, N, K, A, lda, packed_b, C, ldc, epilogue, executor);
}

}  // namespace lwit
