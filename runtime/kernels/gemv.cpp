#include "kernels/gemv.h"

#include <cstdint>

#include "kernels/gemv_body.h"
#include "kernels/kernel_table.h"

namespace lwit {
namespace {

constexpr int kLanes = 16;  // partial sums of dot(): wide enough for two AVX2 / four NEON registers

// Reduces the lanes in a fixed tree order.
inline float reduce_lanes(const float* acc) {
  float s8[8];
  for (int j = 0; j < 8; ++j) s8[j] = acc[j] + acc[j + 8];
  float s4[4];
  for (int j = 0; j < 4; ++j) s4[j] = s8[j] + s8[j + 4];
  return (s4[0] + s4[2]) + (s4[1] + s4[3]);
}

// Four dot products of one weight row with four input rows (shares the weight loads),
// with the lane structure of dot().
inline void dot4(const float* w, const float* x0, const float* x1, const float* x2,
                 const float* x3, int n, float* out) {
  float a0[kLanes] = {}, a1[kLanes] = {}, a2[kLanes] = {}, a3[kLanes] = {};
  int i = 0;
  for (; i + kLanes <= n; i += kLanes) {
    for (int j = 0; j < kLanes; ++j) {
      const float wj = w[i + j];
      a0[j] += wj * x0[i + j];
      a1[j] += wj * x1[i + j];
      a2[j] += wj * x2[i + j];
      a3[j] += wj * x3[i + j];
    }
  }
  float t0 = 0, t1 = 0, t2 = 0, t3 = 0;
  for (; i < n; ++i) {
    t0 += w[i] * x0[i];
    t1 += w[i] * x1[i];
    t2 += w[i] * x2[i];
    t3 += w[i] * x3[i];
  }
  out[0] = reduce_lanes(a0) + t0;
  out[1] = reduce_lanes(a1) + t1;
  out[2] = reduce_lanes(a2) + t2;
  out[3] = reduce_lanes(a3) + t3;
}

}  // namespace

float dot(const float* a, const float* b, int n) {
  float acc[kLanes] = {};
  int i = 0;
  for (; i + kLanes <= n; i += kLanes) {
    for (int j = 0; j < kLanes; ++j) acc[j] += a[i + j] * b[i + j];
  }
  float tail = 0;
  for (; i < n; ++i) tail += a[i] * b[i];
  return reduce_lanes(acc) + tail;
}

namespace gemv_detail {
namespace {

void plain_rows(const float* W, int64_t ldw, const float* x, int cols, const float* bias, float* y,
                bool accumulate, int64_t r0, int64_t r1) {
  for (int64_t r = r0; r < r1; ++r) {
    float v = dot(W + r * ldw, x, cols);
    if (bias) v += bias[r];
    y[r] = accumulate ? y[r] + v : v;
  }
}

void plain_columns(const float* W, int64_t ldw, const float* x, int rows, float* y, int c0,
                   int c1) {
  for (int c = c0; c < c1; ++c) y[c] = 0.0f;
  for (int r = 0; r < rows; ++r) {
    const float xr = x[r];
    const float* w = W + r * ldw;
    for (int c = c0; c < c1; ++c) y[c] += w[c] * xr;
  }
}

const GemvBody& active_body() { return *kernels::kernel_table().gemv; }

}  // namespace

const GemvBody kGemvBodyPlain = {"plain", &plain_rows, &plain_columns};

}  // namespace gemv_detail

const char* gemv_body_name() { return gemv_detail::active_body().name; }

void gemv(int rows, int cols, const float* W, int ldw, const float* x, const float* bias,
          float* y, bool accumulate, Executor& executor) {
  const gemv_detail::GemvBody& body = gemv_detail::active_body();
  // ~64 rows per work item: enough work to be worth a thread hand-off.
  parallel_for(executor, rows, 64, [&](int64_t begin, int64_t end) {
    body.rows(W, ldw, x, cols, bias, y, accumulate, begin, end);
  });
}

void gemv_t(int rows, int cols, const float* W, int ldw, const float* x, float* y,
            Executor& executor) {
  const gemv_detail::GemvBody& body = gemv_detail::active_body();
  // Work items are blocks of 64 columns; a thread takes its blocks as one strip, so that
  // each row of W is read once per thread (each y[c] accumulates rows in order).
  const int64_t blocks = (cols + 63) / 64;
  parallel_for(executor, blocks, 1, [&](int64_t begin, int64_t end) {
    const int c0 = static_cast<int>(begin * 64);
    const int c1 = end * 64 < cols ? static_cast<int>(end * 64) : cols;
    body.columns(W, ldw, x, rows, y, c0, c1);
  });
}

void linear_rows(int n, int rows, int cols, const float* X, int ldx, const float* W, int ldw,
                 const float* bias, bool relu, float* Y, int ldy, Executor& executor) {
  // Work items are blocks of 16 weight rows; inside, input rows go four at a time so that
  // each weight row is loaded once per four inputs.
  const int64_t blocks = (rows + 15) / 16;
  auto finish = [bias, relu](float v, int r) {
    v += bias ? bias[r] : 0.0f;
    return relu && v < 0.0f ? 0.0f : v;
  };
  parallel_for(executor, blocks, 1, [&](int64_t begin, int64_t end) {
    for (int64_t b = begin; b < end; ++b) {
      const int r0 = static_cast<int>(b * 16);
      const int r1 = r0 + 16 < rows ? r0 + 16 : rows;
      int i = 0;
      for (; i + 4 <= n; i += 4) {
        const float* x0 = X + static_cast<int64_t>(i) * ldx;
        for (int r = r0; r < r1; ++r) {
          float out[4];
          dot4(W + static_cast<int64_t>(r) * ldw, x0, x0 + ldx, x0 + 2 * static_cast<int64_t>(ldx),
               x0 + 3 * static_cast<int64_t>(ldx), cols, out);
          for (int q = 0; q < 4; ++q) Y[static_cast<int64_t>(i + q) * ldy + r] = finish(out[q], r);
        }
      }
      for (; i < n; ++i) {  // the last rows one at a time
        const float* xi = X + static_cast<int64_t>(i) * ldx;
        for (int r = r0; r < r1; ++r) {
          Y[static_cast<int64_t>(i) * ldy + r] = finish(dot(W + static_cast<int64_t>(r) * ldw, xi, cols), r);
        }
      }
    }
  });
}

}  // namespace lwit
