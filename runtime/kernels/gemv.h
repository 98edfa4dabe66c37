// Matrix-vector products of the policy (fully-connected layers applied to one vector or
// to a few rows at a time), with PyTorch's weight layout W[rows x cols] (out x in).
//
// Numerics: every output element is one dot product computed by dot() below (16 partial
// sums over the columns, reduced in a fixed order), whatever the executor: work is split
// over output rows only, so results are bit-identical for any thread count. gemv() runs
// the body of kernels/kernel_table.h (plain, AVX2, AVX-512, NEON: kernels/gemv_body.h):
// the same numbers, bit for bit (no FMA contraction in these files).
// Never allocates, never throws.
#pragma once

#include "lwit/executor.h"

namespace lwit {

// sum_i a[i] * b[i] in the fixed order described above.
float dot(const float* a, const float* b, int n);

// Name of the body gemv() runs now ("plain", "avx2", "avx512", "neon").
const char* gemv_body_name();

// y[r] = (accumulate ? y[r] : 0) + dot(W[r], x) + (bias ? bias[r] : 0), r < rows.
// W rows are ldw floats apart. y must not alias x or W.
void gemv(int rows, int cols, const float* W, int ldw, const float* x, const float* bias,
          float* y, bool accumulate, Executor& executor);

// y[c] = sum_r W[r][c] x[r], c < cols (W^T x; rows accumulated in order r = 0, 1, ...).
void gemv_t(int rows, int cols, const float* W, int ldw, const float* x, float* y,
            Executor& executor);

// Y[i][r] = relu?(W[r] . X[i] + bias[r]) for i < n rows of X (a linear layer on a few
// rows). X rows are ldx apart, Y rows ldy apart. Rows of X go four at a time (sharing the
// weight loads; the compiler may contract that body differently from dot(), so results can
// differ from gemv() in the last bit, but never with the thread count).
void linear_rows(int n, int rows, int cols, const float* X, int ldx, const float* W, int ldw,
                 const float* bias, bool relu, float* Y, int ldy, Executor& executor);

}  // namespace lwit
