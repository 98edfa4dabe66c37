// Naive int8 GEMM and convolution: the ground truth of kernels/int8/int8_gemm.h (same
// contract, plain loops). It subtracts the zero point from every activation (the bodies go
// through the weights' row sums instead), sums in int64 and wraps to int32 at the end, and
// rounds by an explicit floor division, so it checks the bodies' arithmetic rather than
// sharing it.
#pragma once

#include <cstdint>

#include "kernels/int8/int8_gemm.h"

namespace lwit {
namespace reference {

// X[k, j] at X[k * k_stride + j * j_stride]: int8_gemm is (ldx, 1), int8_gemm_xt (1, ldxt).
void int8_gemm(int M, int N, int K, const int8_t* W, int ldw, const uint8_t* X, long k_stride,
               long j_stride, const Int8Requant& rq, const Int8Output& out);

// The requantisation rule of int8_gemm.h for one value.
uint8_t int8_requantize(int32_t acc, int32_t mult, int32_t shift, int32_t zo, int32_t lo,
                        int32_t hi);

// Direct convolution: out[o, y, x] from the u8 image, padding = zx (contributes nothing).
void int8_conv2d(const Conv2dShape& s, const uint8_t* input, const int8_t* W, int ldw,
                 const Int8Requant& rq, const Int8Output& out);

}  // namespace reference
}  // namespace lwit
