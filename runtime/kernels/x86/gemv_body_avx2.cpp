// The AVX2 gemv body: four weight rows at a time, two ymm of 8 lanes per row (the 16
// lanes of gemv.h's dot product), so that eight independent sums share each load of x.
// Built with -mavx2 -mfma -ffp-contract=off (runtime/CMakeLists.txt); run only when the
// CPU reports AVX2 and FMA (kernels/dispatch.h). Nothing here but static functions and the
// exported GemvBody.
#include <immintrin.h>

#include "kernels/gemv_body.h"

namespace lwit {
namespace gemv_detail {
namespace {

constexpr int kLanes = 16;

// gemv.h's reduction tree over the 16 lanes (lo = lanes 0..7, hi = 8..15), then the tail.
float finish(__m256 lo, __m256 hi, float tail) {
  alignas(32) float a[kLanes];
  _mm256_store_ps(a, lo);
  _mm256_store_ps(a + 8, hi);
  float s8[8];
  for (int j = 0; j < 8; ++j) s8[j] = a[j] + a[j + 8];
  float s4[4];
  for (int j = 0; j < 4; ++j) s4[j] = s8[j] + s8[j + 4];
  return ((s4[0] + s4[2]) + (s4[1] + s4[3])) + tail;
}

// Rows w[0..R) of one group: out[q] = dot(w[q], x).
template <int R>
void dots(const float* const* w, const float* x, int cols, float* out) {
  __m256 lo[R], hi[R];
  for (int q = 0; q < R; ++q) lo[q] = hi[q] = _mm256_setzero_ps();
  int i = 0;
  for (; i + kLanes <= cols; i += kLanes) {
    const __m256 x_lo = _mm256_loadu_ps(x + i), x_hi = _mm256_loadu_ps(x + i + 8);
    for (int q = 0; q < R; ++q) {
      lo[q] = _mm256_add_ps(lo[q], _mm256_mul_ps(_mm256_loadu_ps(w[q] + i), x_lo));
      hi[q] = _mm256_add_ps(hi[q], _mm256_mul_ps(_mm256_loadu_ps(w[q] + i + 8), x_hi));
    }
  }
  for (int q = 0; q < R; ++q) {
    float tail = 0.0f;
    for (int k = i; k < cols; ++k) tail += w[q][k] * x[k];
    out[q] = finish(lo[q], hi[q], tail);
  }
}

#include "kernels/x86/gemv_body_rows.h"

void columns(const float* W, int64_t ldw, const float* x, int rows, float* y, int c0,
             int c1) {
  for (int c = c0; c < c1; ++c) y[c] = 0.0f;
  for (int r = 0; r < rows; ++r) {
    const float* w = W + r * ldw;
    const __m256 xr = _mm256_set1_ps(x[r]);
    int c = c0;
    for (; c + 8 <= c1; c += 8) {
      _mm256_storeu_ps(y + c, _mm256_add_ps(_mm256_loadu_ps(y + c), _mm256_mul_ps(_mm256_loadu_ps(w + c), xr)));
    }
    for (; c < c1; ++c) y[c] += w[c] * x[r];
  }
}

}  // namespace

const GemvBody kGemvBodyAvx2 = {"avx2", &rows, &columns};

}  // namespace gemv_detail
}  // namespace lwit
