// The blocked GEMM driver shared by gemm, conv2d and conv_transpose2d: the B operand
// comes from a packer (a plain matrix, a transposed one, or pixels gathered from an
// image by implicit im2col), or is already packed (gemm_prepacked_b: FC weights packed
// at conversion), so every layer runs the same micro-kernel and numerics.
#pragma once

#include "core/arena.h"
#include "kernels/gemm.h"
#include "lwit/executor.h"
#include "lwit/status.h"

namespace lwit {
namespace gemm_detail {

// Writes the panel of B rows [k0, k0 + kc) and columns [n0, n0 + cols) (cols <= kNr) as
// dst[k * kNr + j], zero-filling columns j >= cols.
struct PackB {
  void (*pack_panel)(const void* ctx, int k0, int kc, int n0, int cols, float* dst) = nullptr;
  const void* ctx = nullptr;
};

// C[M x N] = A[M x K] (row-major, lda) . B (via pack) with the gemm.h epilogue and numerics.
Status gemm_packed(int M, int N, int K, const float* A, int lda, const PackB& pack, float* C,
                   int ldc, const GemmEpilogue& epilogue, Arena& scratch, Executor& executor);

// The same with B already packed over the whole K: panel q (columns [q * kNr, q * kNr +
// kNr)) at packed_b + q * K * kNr, K x kNr k-major (gemm.h gemm_prepacked_b), 64-byte
// aligned. Packs nothing and takes no scratch.
Status gemm_prepacked(int M, int N, int K, const float* A, int lda, const float* packed_b,
                      float* C, int ldc, const GemmEpilogue& epilogue, Executor& executor);

}  // namespace gemm_detail
}  // namespace lwit
