// Dense matrix product with a fused epilogue, the one kernel under every convolution
// and fully-connected layer of the detector:
//
//   C[M x N] = relu?( A[M x K] . op(B) + bias + residual )
//
// All matrices are row-major with explicit leading dimensions (elements, not bytes).
//   trans_b == false: B is K x N (ldb >= N)    -- conv: W[O x C*kh*kw] . col[C*kh*kw x HW]
//   trans_b == true : B is N x K (ldb >= K), op(B) = B^T
//                     -- FC as PyTorch stores it: y[batch x out] = x[batch x in] . W^T, W = [out x in]
//
// Numerics (the contract every optimized body keeps): each C element is
//   acc = 0; for k = 0..K-1 in order: acc = fma(A[i,k], opB[k,j], acc);
//   v = acc + bias; v = v + residual; if relu: v = max(v, 0)
// so the result is bit-identical to reference::gemm and to itself for any thread count
// (the K loop is never split across threads, only rows/columns of C are).
//
// Scratch: gemm_scratch_bytes() bytes are taken from `scratch` for the call and released
// before it returns (one packed block of B; the bound does not depend on M, N, K, the
// executor or the thread count). Never allocates on the heap, never throws.
#pragma once

#include <cstddef>

#include "core/arena.h"
#include "lwit/executor.h"
#include "lwit/status.h"

namespace lwit {

enum class BiasAxis {
  kNone,    // no bias
  kPerRow,  // bias[M]: one per row of C (conv: per output channel)
  kPerCol,  // bias[N]: one per column of C (FC with rows = batch: per output feature)
};

struct GemmEpilogue {
  const float* bias = nullptr;
  BiasAxis bias_axis = BiasAxis::kNone;
  const float* residual = nullptr;  // M x N, leading dimension ldr; added after the bias
  int ldr = 0;
  bool relu = false;                // applied last
};

// Blocking of the optimized body: B is packed kGemmKc x kGemmNc at a time (in panels
// of kGemmPanel columns, the micro-kernel width). Fixed per build so that the scratch size
// is a compile-time constant.
constexpr int kGemmKc = 256;
constexpr int kGemmNc = 512;
constexpr int kGemmPanel = 32;
// The prepacked path (gemm_prepacked_b) takes no scratch, so its blocks are sized for the
// caches alone: kc 512 halves the C reloads and the per-block barriers of 256 (fc6, 1000
// rows: BM_BoxHead ~17% faster, loaded machine). Any block size sums every C element's K
// terms in the same order (partial sums go through C between K blocks), so this changes
// speed only, never a result.
constexpr int kGemmPrepackedKc = 512;
constexpr int kGemmPrepackedNc = 512;

// Bytes of scratch gemm() (and every kernel built on it) takes from the arena, alignment
// slack included.
constexpr std::size_t gemm_scratch_bytes() {
  return std::size_t(kGemmKc) * kGemmNc * sizeof(float) + 64;
}

// Returns kInvalidArgument on bad sizes/pointers, kWorkspaceTooSmall if `scratch` cannot
// give gemm_scratch_bytes(). M, N, K >= 1. C must not alias A, B, bias or residual
// (partial sums are stored in C between blocks of K).
Status gemm(int M, int N, int K, const float* A, int lda, const float* B, int ldb, bool trans_b,
            float* C, int ldc, const GemmEpilogue& epilogue, Arena& scratch, Executor& executor);

// Floats of B [K x N] prepacked as gemm_prepacked_b() reads it: whole panels of kGemmPanel
// columns (the last one zero-padded).
constexpr std::size_t gemm_prepacked_b_floats(int N, int K) {
  return std::size_t((N + kGemmPanel - 1) / kGemmPanel) * kGemmPanel * std::size_t(K);
}

// As gemm(), with B already in the panels the body reads, so nothing is packed or copied
// and no scratch is taken: op(B)[k][j] is packed_b[(j / kGemmPanel * K + k) * kGemmPanel +
// j % kGemmPanel] (panel p = columns [32p, 32p + 32) as K x 32, k-major; the columns of the
// last panel past N are never read into C, zeros by convention). For an FC weight W [N x K]
// (op(B) = W^T) this is the weight file's layout 1 (weights/FORMAT.md). packed_b must be
// 64-byte aligned (the mapped file's tensors are). Same numerics as gemm(): bit-identical
// to gemm(..., W, K, trans_b = true, ...) and to reference::gemm, for any thread count.
Status gemm_prepacked_b(int M, int N, int K, const float* A, int lda, const float* packed_b,
                        float* C, int ldc, const GemmEpilogue& epilogue, Executor& executor);

}  // namespace lwit
