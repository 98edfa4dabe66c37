#include "kernels/gemm_packed.h"

#include <cstdint>

#include "kernels/gemm_body.h"
#include "kernels/kernel_table.h"

namespace lwit {
namespace gemm_detail {
namespace {

static_assert(kGemmNc % kNr == 0, "the packed block holds whole panels");
static_assert(kGemmPrepackedNc % kNr == 0, "a prepacked block is whole panels");

// Panels of one work item: enough columns to reuse the A rows from L1, few enough that
// small layers still split into several items per thread.
constexpr int kPanelsPerItem = 4;

Status check_operands(int M, int N, int K, const float* A, int lda, float* C, int ldc,
                      const GemmEpilogue& epilogue) {
  if (M < 1 || N < 1 || K < 1 || lda < K || ldc < N || !A || !C) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "gemm: bad operands (M=%d N=%d K=%d lda=%d ldc=%d)", M, N, K, lda, ldc);
  }
  if ((epilogue.bias_axis != BiasAxis::kNone && !epilogue.bias) ||
      (epilogue.residual && epilogue.ldr < N)) {
    return Status::Error(StatusCode::kInvalidArgument, "gemm: bias or residual missing/bad ldr");
  }
  return Status::Ok();
}

// The block loop: for each kGemmNc x kGemmKc block of B (K blocks in order, so every C
// element sums its K terms in order), `pack` (when given) fills the block's panels, then
// the body runs every (row block, panel group) item. p.packed / p.panel_stride locate the
// block's first panel: set here for the scratch block, by `locate` for a prepacked B.
// panel_major orders the items panel group first: a prepacked B block is read from memory,
// not freshly packed into L2, so each thread keeps only its own panel groups there (row-major
// order thrashes L2 on fc6). Packed blocks keep row order.
template <typename Pack, typename Locate>
void run_blocks(GemmBlock& p, Executor& executor, int block_n, int block_k, bool panel_major,
                const Pack& pack, const Locate& locate) {
  const GemmBody& body = *kernels::kernel_table().gemm;
  const int row_blocks = (p.M + body.mr - 1) / body.mr;
  for (p.n0 = 0; p.n0 < p.N; p.n0 += block_n) {
    p.nc = p.N - p.n0 < block_n ? p.N - p.n0 : block_n;
    const int panels = (p.nc + kNr - 1) / kNr;
    const int groups = (panels + kPanelsPerItem - 1) / kPanelsPerItem;
    for (p.k0 = 0; p.k0 < p.K; p.k0 += block_k) {
      p.kc = p.K - p.k0 < block_k ? p.K - p.k0 : block_k;
      locate(p);
      pack(p, panels);
      parallel_for(executor, int64_t(row_blocks) * groups, 1, [&](int64_t begin, int64_t end) {
        for (int64_t item = begin; item < end; ++item) {
          const int i0 = int(panel_major ? item % row_blocks : item / groups) * body.mr;
          const int first = int(panel_major ? item / row_blocks : item % groups) * kPanelsPerItem;
          const int last = first + kPanelsPerItem < panels ? first + kPanelsPerItem : panels;
          body.run(p, i0, first, last);
        }
      });
    }
  }
}

}  // namespace

Status gemm_packed(int M, int N, int K, const float* A, int lda, const PackB& pack, float* C,
                   int ldc, const GemmEpilogue& epilogue, Arena& scratch, Executor& executor) {
  LWIT_RETURN_IF_ERROR(check_operands(M, N, K, A, lda, C, ldc, epilogue));
  if (!pack.pack_panel) {
    return Status::Error(StatusCode::kInvalidArgument, "gemm: no packer for B");
  }
  const std::size_t mark = scratch.mark();
  float* packed = scratch.alloc<float>(std::size_t(kGemmKc) * kGemmNc);
  if (!packed) {
    return Status::Error(StatusCode::kWorkspaceTooSmall, "gemm: needs %zu scratch bytes",
                         gemm_scratch_bytes());
  }
  GemmBlock p{M, N, K, A, lda, C, ldc, &epilogue, packed, 0, 0, 0, 0, 0};
  run_blocks(
      p, executor, kGemmNc, kGemmKc, /*panel_major=*/false,
      [&](const GemmBlock& b, int panels) {
        parallel_for(executor, panels, 1, [&](int64_t begin, int64_t end) {
          for (int64_t q = begin; q < end; ++q) {
            const int j0 = b.n0 + int(q) * kNr;
            const int cols = b.n0 + b.nc - j0 < kNr ? b.n0 + b.nc - j0 : kNr;
            pack.pack_panel(pack.ctx, b.k0, b.kc, j0, cols, packed + q * b.kc * kNr);
          }
        });
      },
      [](GemmBlock& b) { b.panel_stride = long(b.kc) * kNr; });
  scratch.release(mark);
  return Status::Ok();
}

Status gemm_prepacked(int M, int N, int K, const float* A, int lda, const float* packed_b,
                      float* C, int ldc, const GemmEpilogue& epilogue, Executor& executor) {
  LWIT_RETURN_IF_ERROR(check_operands(M, N, K, A, lda, C, ldc, epilogue));
  if (!packed_b || reinterpret_cast<std::uintptr_t>(packed_b) % 64 != 0) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "gemm: prepacked B at %p is not 64-byte aligned", static_cast<const void*>(packed_b));
  }
  GemmBlock p{M, N, K, A, lda, C, ldc, &epilogue, packed_b, 0, 0, 0, 0, long(K) * kNr};
  run_blocks(
      p, executor, kGemmPrepackedNc, kGemmPrepackedKc, /*panel_major=*/true, [](const GemmBlock&, int) {},
      [&](GemmBlock& b) { b.packed = packed_b + (long(b.n0 / kNr) * K + b.k0) * kNr; });
  return Status::Ok();
}

}  // namespace gemm_detail
}  // namespace lwit
