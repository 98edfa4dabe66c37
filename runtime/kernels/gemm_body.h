// What the blocked GEMM driver (gemm_packed.cpp) hands to a compiled body of the
// micro-kernel, and what a body tells the driver. One body per instruction set, all from
// gemm_microkernel.h: gemm_body_plain.cpp, and kernels/simd/gemm_body.cpp compiled once
// per vector ISA with its own flags; kernel_table() (kernels/kernel_table.h) says which runs.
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

// The plain body (the vector ones: kernels/isa_bodies.h).
extern const GemmBody kGemmBodyPlain;

}  // namespace gemm_detail
}  // namespace lwit
