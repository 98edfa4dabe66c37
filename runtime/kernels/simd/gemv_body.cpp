// The vector gemv bodies (kernels/gemv_body.h), one source over the vector layer, compiled
// once per vector ISA with -ffp-contract=off. gemv.h's dot product has 16 lanes: here
// 16 / kWidth vectors per weight row (one zmm, two ymm, four NEON q registers), four weight
// rows at a time, so that 4 x 16 independent sums share each load of x. Lane j sums
// w[i + j] * x[i + j] over the 16-aligned columns (a separate multiply and add, as the plain
// body), then the fixed reduction tree and the sequential tail: the plain body's bits.
#include "kernels/simd/vec.h"

#include "kernels/isa_bodies.h"

namespace lwit {
namespace kernels {
namespace LWIT_SIMD_NS {
namespace {

using namespace simd;

constexpr int kLanes = 16;
constexpr int kVecs = kLanes / kWidth;
static_assert(kLanes % kWidth == 0, "dot()'s lanes are whole vectors");

// gemv.h's reduction tree over the 16 lanes, then the tail.
float finish(const V* acc, float tail) {
  alignas(64) float a[kLanes];
  for (int v = 0; v < kVecs; ++v) store(a + v * kWidth, acc[v]);
  float s8[8];
  for (int j = 0; j < 8; ++j) s8[j] = a[j] + a[j + 8];
  float s4[4];
  for (int j = 0; j < 4; ++j) s4[j] = s8[j] + s8[j + 4];
  return ((s4[0] + s4[2]) + (s4[1] + s4[3])) + tail;
}

// Rows w[0..R) of one group: out[q] = dot(w[q], x).
template <int R>
void dots(const float* const* w, const float* x, int cols, float* out) {
  V acc[R][kVecs];
  for (int q = 0; q < R; ++q)
    for (int v = 0; v < kVecs; ++v) acc[q][v] = zero();
  int i = 0;
  for (; i + kLanes <= cols; i += kLanes) {
    V xv[kVecs];
    for (int v = 0; v < kVecs; ++v) xv[v] = loadu(x + i + v * kWidth);
    for (int q = 0; q < R; ++q)
      for (int v = 0; v < kVecs; ++v) acc[q][v] = add(acc[q][v], mul(loadu(w[q] + i + v * kWidth), xv[v]));
  }
  for (int q = 0; q < R; ++q) {
    float tail = 0.0f;
    for (int k = i; k < cols; ++k) tail += w[q][k] * x[k];
    out[q] = finish(acc[q], tail);
  }
}

void rows(const float* W, int64_t ldw, const float* x, int cols, const float* bias, float* y,
          bool accumulate, int64_t r0, int64_t r1) {
  int64_t r = r0;
  auto put = [&](int64_t row, float v) {
    if (bias) v += bias[row];
    y[row] = accumulate ? y[row] + v : v;
  };
  for (; r + 4 <= r1; r += 4) {
    const float* w[4] = {W + r * ldw, W + (r + 1) * ldw, W + (r + 2) * ldw, W + (r + 3) * ldw};
    float out[4];
    dots<4>(w, x, cols, out);
    for (int q = 0; q < 4; ++q) put(r + q, out[q]);
  }
  for (; r < r1; ++r) {
    const float* w[1] = {W + r * ldw};
    float out[1];
    dots<1>(w, x, cols, out);
    put(r, out[0]);
  }
}

// One running sum per column, rows in order: the same bits at any vector width.
void columns(const float* W, int64_t ldw, const float* x, int rows, float* y, int c0, int c1) {
  for (int c = c0; c < c1; ++c) y[c] = 0.0f;
  for (int r = 0; r < rows; ++r) {
    const float* w = W + r * ldw;
    const V xr = set1(x[r]);
    int c = c0;
    for (; c + kWidth <= c1; c += kWidth) storeu(y + c, add(loadu(y + c), mul(loadu(w + c), xr)));
    for (; c < c1; ++c) y[c] += w[c] * x[r];
  }
}

}  // namespace

const gemv_detail::GemvBody kGemvBody = {LWIT_SIMD_NAME, &rows, &columns};

}  // namespace LWIT_SIMD_NS
}  // namespace kernels
}  // namespace lwit
