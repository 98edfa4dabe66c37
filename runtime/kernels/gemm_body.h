// What the blocked GEMM driver (gemm_packed.cpp) hands to a compiled body of the
// micro-kernel, and what a body tells the driver. One body per instruction set
// (gemm_body_plain.cpp, x86/gemm_body_avx2.cpp, x86/gemm_body_avx512.cpp,
// arm/gemm_body_neon.cpp), each its own translation unit built with its own flags;
// kernels/dispatch.h picks one at run time.
//
// Plain data only (no constructors, no inline functions shared with the bodies): a body
// compiled with -mavx512f must not emit a weak copy of a function that generic code
// could end up calling on a CPU without AVX-512.
#pragma once

#include "kernels/gemm.h"

namespace lwit {
namespace gemm_detail {

// Width of a packed panel of B (columns), the same for every body: the packers
// (gemm.cpp, conv2d.cpp) write panels of kNr columns, k-major; a body covers a panel
// with one or more column chunks of its vector width.
constexpr int kNr = kGemmPanel;

// The current kc x nc block of B, packed as panels, and the whole problem around it.
struct GemmBlock {
  int M, N, K;
  const float* A;
  int lda;
  float* C;
  int ldc;
  const GemmEpilogue* epilogue;
  const float* packed;  // panel q of the block at packed + q * panel_stride
  int n0, nc, k0, kc;
  long panel_stride;    // floats: kc * kNr in the scratch block, K * kNr when prepacked
};

struct GemmBody {
  const char* name;
  int mr;  // rows of C per work item (the micro-tile height)
  // C rows [i0, i0 + mr) (clipped to M) x panels [first_panel, end_panel) of the block:
  // accumulates A . B over the block's K range; the last K block applies the epilogue.
  void (*run)(const GemmBlock& block, int i0, int first_panel, int end_panel);
};

// The bodies compiled into this build (their translation units exist per target).
extern const GemmBody kGemmBodyPlain;
extern const GemmBody kGemmBodyAvx2;
extern const GemmBody kGemmBodyAvx512;
extern const GemmBody kGemmBodyNeon;

// The body gemm_packed() runs (kernels/dispatch.h chooses it).
const GemmBody& active_gemm_body();

}  // namespace gemm_detail
}  // namespace lwit
