// What gemv() (kernels/gemv.h) hands to a compiled body, one per instruction set
// (gemv.cpp holds the plain one; kernels/simd/gemv_body.cpp, over the vector layer
// kernels/simd/vec.h, is compiled once per vector ISA with its own flags); gemv() runs
// the body of kernel_table() (kernels/kernel_table.h).
//
// Every body computes the same numbers as the plain one, bit for bit: each output is
// gemv.h's dot product (16 lanes over the 16-aligned part of the columns, each lane a
// running sum of products in column order, a separate multiply and add: the bodies and
// gemv.cpp are built with -ffp-contract=off; then the sequential tail and the fixed
// reduction tree). Plain data only, as gemm_body.h (no inline code shared with an
// ISA-flagged file).
#pragma once

#include <cstdint>

namespace lwit {
namespace gemv_detail {

struct GemvBody {
  const char* name;
  // y[r] = (accumulate ? y[r] : 0) + dot(W[r], x) + (bias ? bias[r] : 0), r in [r0, r1).
  void (*rows)(const float* W, int64_t ldw, const float* x, int cols, const float* bias, float* y,
               bool accumulate, int64_t r0, int64_t r1);
  // y[c] = sum_r W[r][c] x[r] for c in [c0, c1), r = 0, 1, ... rows - 1 in order (one
  // running sum per column: the same bits at any vector width).
  void (*columns)(const float* W, int64_t ldw, const float* x, int rows, float* y, int c0, int c1);
};

extern const GemvBody kGemvBodyPlain;  // the vector ones: kernels/isa_bodies.h

}  // namespace gemv_detail
}  // namespace lwit
