// The AVX-512 gemv body: four weight rows at a time, one zmm of 16 lanes per row (the
// lanes of gemv.h's dot product), so that four independent sums share each load of x.
// Built with -mavx512f -ffp-contract=off (runtime/CMakeLists.txt); run only when the
// CPU reports AVX-512F (kernels/dispatch.h). Nothing here but static functions and the
// exported GemvBody.
#include <immintrin.h>

#include "kernels/gemv_body.h"

namespace lwit {
namespace gemv_detail {
namespace {

constexpr int kLanes = 16;

// gemv.h's reduction tree over the 16 lanes, then the tail.
float finish(__m512 acc, float tail) {
  alignas(64) float a[kLanes];
  _mm512_store_ps(a, acc);
  float s8[8];
  for (int j = 0; j < 8; ++j) s8[j] = a[j] + a[j + 8];
  float s4[4];
  for (int j = 0; j < 4; ++j) s4[j] = s8[j] + s8[j + 4];
  return ((s4[0] + s4[2]) + (s4[1] + s4[3])) + tail;
}

// Rows w[0..R) of one group: out[q] = dot(w[q], x).
template <int R>
void dots(const float* const* w, const float* x, int cols, float* out) {
  __m512 acc[R];
  for (int q = 0; q < R; ++q) acc[q] = _mm512_setzero_ps();
  int i = 0;
  for (; i + kLanes <= cols; i += kLanes) {
    const __m512 xv = _mm512_loadu_ps(x + i);
    for (int q = 0; q < R; ++q) {
      acc[q] = _mm512_add_ps(acc[q], _mm512_mul_ps(_mm512_loadu_ps(w[q] + i), xv));
    }
  }
  for (int q = 0; q < R; ++q) {
    float tail = 0.0f;
    for (int k = i; k < cols; ++k) tail += w[q][k] * x[k];
    out[q] = finish(acc[q], tail);
  }
}

#include "kernels/x86/gemv_body_rows.h"

void columns(const float* W, int64_t ldw, const float* x, int rows, float* y, int c0,
             int c1) {
  for (int c = c0; c < c1; ++c) y[c] = 0.0f;
  for (int r = 0; r < rows; ++r) {
    const float* w = W + r * ldw;
    const __m512 xr = _mm512_set1_ps(x[r]);
    int c = c0;
    for (; c + 16 <= c1; c += 16) {
      _mm512_storeu_ps(y + c, _mm512_add_ps(_mm512_loadu_ps(y + c), _mm512_mul_ps(_mm512_loadu_ps(w + c), xr)));
    }
    for (; c < c1; ++c) y[c] += w[c] * x[r];
  }
}

}  // namespace

const GemvBody kGemvBodyAvx512 = {"avx512", &rows, &columns};

}  // namespace gemv_detail
}  // namespace lwit
