// The vector layer of the per-ISA kernel bodies: one float vector type V of kWidth lanes
// and thin wrappers over the target's intrinsics, so that one source (kernels/simd/
// *_body.cpp) compiles into the AVX-512, AVX2 and NEON bodies. Included only by those
// translation units, each compiled with its ISA's flags and with LWIT_SIMD_<ISA> defined
// by runtime/CMakeLists.txt (not inferred from the compiler's macros: with -march=native
// the AVX2 unit also sees __AVX512F__). LWIT_SIMD_NS names the ISA's namespace, where the
// unit's exported body goes (kernels/isa_bodies.h), LWIT_SIMD_NAME its isa_name(),
// LWIT_SIMD_WIDTH = kWidth.
//
// Everything here has internal linkage (anonymous namespace), so no function compiled with
// one ISA's flags can be the copy the linker keeps for another unit.
//
// Numerics: add/sub/mul/div are single IEEE operations per lane (the units are built with
// -ffp-contract=off, except the GEMM's, which needs fused multiply-adds), so a body that
// does a plain body's operations in its order gives its bits.
#pragma once

#include <cstdint>

#if defined(LWIT_SIMD_AVX512)
#if !defined(__AVX512F__)
#error "LWIT_SIMD_AVX512 needs -mavx512f"
#endif
#include <immintrin.h>
#define LWIT_SIMD_NS avx512
#define LWIT_SIMD_NAME "avx512"
#define LWIT_SIMD_WIDTH 16
#elif defined(LWIT_SIMD_AVX2)
#if !defined(__AVX2__) || !defined(__FMA__)
#error "LWIT_SIMD_AVX2 needs -mavx2 -mfma"
#endif
#include <immintrin.h>
#define LWIT_SIMD_NS avx2
#define LWIT_SIMD_NAME "avx2"
#define LWIT_SIMD_WIDTH 8
#elif defined(LWIT_SIMD_NEON)
#if !defined(__ARM_NEON) || !defined(__aarch64__)
#error "LWIT_SIMD_NEON needs AArch64"
#endif
#include <arm_neon.h>
#define LWIT_SIMD_NS neon
#define LWIT_SIMD_NAME "neon"
#define LWIT_SIMD_WIDTH 4
#else
#error "compile kernels/simd/ units with one of LWIT_SIMD_AVX512, LWIT_SIMD_AVX2, LWIT_SIMD_NEON"
#endif

namespace lwit {
namespace simd {
namespace {

#if defined(LWIT_SIMD_AVX512)

constexpr int kWidth = LWIT_SIMD_WIDTH;
using V = __m512;

inline V zero() { return _mm512_setzero_ps(); }
inline V set1(float x) { return _mm512_set1_ps(x); }
inline V loadu(const float* p) { return _mm512_loadu_ps(p); }
inline V load(const float* p) { return _mm512_load_ps(p); }  // p aligned to the vector
inline void storeu(float* p, V v) { _mm512_storeu_ps(p, v); }
inline void store(float* p, V v) { _mm512_store_ps(p, v); }
inline V add(V a, V b) { return _mm512_add_ps(a, b); }
inline V mul(V a, V b) { return _mm512_mul_ps(a, b); }
inline V div(V a, V b) { return _mm512_div_ps(a, b); }
inline __mmask16 first_lanes(int n) { return __mmask16((1u << n) - 1u); }  // 0 <= n <= 16
// Lanes [0, n) of p (the rest zero, not read).
inline V load_first(const float* p, int n) { return _mm512_maskz_loadu_ps(first_lanes(n), p); }
// Lanes [0, n) to p (nothing else written).
inline void store_first(float* p, V v, int n) { _mm512_mask_storeu_ps(p, first_lanes(n), v); }
// A non-temporal store (p aligned to the vector): no read for ownership, no cache pollution.
inline void stream(float* p, V v) { _mm512_stream_ps(p, v); }
// Orders the streaming stores before what follows.
inline void stream_fence() { _mm_sfence(); }

// GCC 12's shuffle intrinsics start from _mm512_undefined_ps(), which -W(maybe-)uninitialized
// reports as used uninitialized (GCC bug 105593, fixed in 13): a false positive.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wuninitialized"
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
// r[i][j] -> r[j][i] for the kWidth x kWidth block.
inline void transpose(V r[kWidth]) {
  __m512 t[16];
  for (int i = 0; i < 8; ++i) {
    t[2 * i] = _mm512_unpacklo_ps(r[2 * i], r[2 * i + 1]);
    t[2 * i + 1] = _mm512_unpackhi_ps(r[2 * i], r[2 * i + 1]);
  }
  // u[4g + k], 128-bit lane l: rows 4g..4g+3 of column 4l + k.
  __m512 u[16];
  for (int g = 0; g < 4; ++g) {
    const __m512d a = _mm512_castps_pd(t[4 * g]), b = _mm512_castps_pd(t[4 * g + 1]);
    const __m512d c = _mm512_castps_pd(t[4 * g + 2]), d = _mm512_castps_pd(t[4 * g + 3]);
    u[4 * g] = _mm512_castpd_ps(_mm512_unpacklo_pd(a, c));
    u[4 * g + 1] = _mm512_castpd_ps(_mm512_unpackhi_pd(a, c));
    u[4 * g + 2] = _mm512_castpd_ps(_mm512_unpacklo_pd(b, d));
    u[4 * g + 3] = _mm512_castpd_ps(_mm512_unpackhi_pd(b, d));
  }
  // Column 4l + k gathers lane l of u[k], u[4 + k], u[8 + k], u[12 + k].
  for (int k = 0; k < 4; ++k) {
    const __m512 v0 = _mm512_shuffle_f32x4(u[k], u[4 + k], 0x44);
    const __m512 v1 = _mm512_shuffle_f32x4(u[k], u[4 + k], 0xEE);
    const __m512 v2 = _mm512_shuffle_f32x4(u[8 + k], u[12 + k], 0x44);
    const __m512 v3 = _mm512_shuffle_f32x4(u[8 + k], u[12 + k], 0xEE);
    r[k] = _mm512_shuffle_f32x4(v0, v2, 0x88);
    r[4 + k] = _mm512_shuffle_f32x4(v0, v2, 0xDD);
    r[8 + k] = _mm512_shuffle_f32x4(v1, v3, 0x88);
    r[12 + k] = _mm512_shuffle_f32x4(v1, v3, 0xDD);
  }
}
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif

#elif defined(LWIT_SIMD_AVX2)

constexpr int kWidth = LWIT_SIMD_WIDTH;
using V = __m256;

inline V zero() { return _mm256_setzero_ps(); }
inline V set1(float x) { return _mm256_set1_ps(x); }
inline V loadu(const float* p) { return _mm256_loadu_ps(p); }
inline V load(const float* p) { return _mm256_load_ps(p); }
inline void storeu(float* p, V v) { _mm256_storeu_ps(p, v); }
inline void store(float* p, V v) { _mm256_store_ps(p, v); }
inline V add(V a, V b) { return _mm256_add_ps(a, b); }
inline V mul(V a, V b) { return _mm256_mul_ps(a, b); }
inline V div(V a, V b) { return _mm256_div_ps(a, b); }
inline __m256i first_lanes(int n) {
  return _mm256_cmpgt_epi32(_mm256_set1_epi32(n), _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7));
}
inline V load_first(const float* p, int n) { return _mm256_maskload_ps(p, first_lanes(n)); }
inline void store_first(float* p, V v, int n) { _mm256_maskstore_ps(p, first_lanes(n), v); }
inline void stream(float* p, V v) { _mm256_stream_ps(p, v); }
inline void stream_fence() { _mm_sfence(); }

inline void transpose(V r[kWidth]) {
  __m256 t[8], u[8];
  for (int i = 0; i < 4; ++i) {
    t[2 * i] = _mm256_unpacklo_ps(r[2 * i], r[2 * i + 1]);
    t[2 * i + 1] = _mm256_unpackhi_ps(r[2 * i], r[2 * i + 1]);
  }
  // u[4g + k], 128-bit lane l: rows 4g..4g+3 of column 4l + k.
  for (int g = 0; g < 2; ++g) {
    u[4 * g] = _mm256_shuffle_ps(t[4 * g], t[4 * g + 2], 0x44);
    u[4 * g + 1] = _mm256_shuffle_ps(t[4 * g], t[4 * g + 2], 0xEE);
    u[4 * g + 2] = _mm256_shuffle_ps(t[4 * g + 1], t[4 * g + 3], 0x44);
    u[4 * g + 3] = _mm256_shuffle_ps(t[4 * g + 1], t[4 * g + 3], 0xEE);
  }
  for (int k = 0; k < 4; ++k) {
    r[k] = _mm256_permute2f128_ps(u[k], u[4 + k], 0x20);
    r[4 + k] = _mm256_permute2f128_ps(u[k], u[4 + k], 0x31);
  }
}

#elif defined(LWIT_SIMD_NEON)

constexpr int kWidth = LWIT_SIMD_WIDTH;
using V = float32x4_t;

inline V zero() { return vdupq_n_f32(0.0f); }
inline V set1(float x) { return vdupq_n_f32(x); }
inline V loadu(const float* p) { return vld1q_f32(p); }
inline V load(const float* p) { return vld1q_f32(p); }
inline void storeu(float* p, V v) { vst1q_f32(p, v); }
inline void store(float* p, V v) { vst1q_f32(p, v); }
inline V add(V a, V b) { return vaddq_f32(a, b); }
inline V mul(V a, V b) { return vmulq_f32(a, b); }  // FMUL: never fused with the add
inline V div(V a, V b) { return vdivq_f32(a, b); }
inline V load_first(const float* p, int n) {
  float lanes[kWidth] = {0.0f, 0.0f, 0.0f, 0.0f};
  for (int i = 0; i < n; ++i) lanes[i] = p[i];
  return vld1q_f32(lanes);
}
inline void store_first(float* p, V v, int n) {
  float lanes[kWidth];
  vst1q_f32(lanes, v);
  for (int i = 0; i < n; ++i) p[i] = lanes[i];
}
// No non-temporal vector store intrinsic: an ordinary store.
inline void stream(float* p, V v) { vst1q_f32(p, v); }
inline void stream_fence() {}

inline void transpose(V r[kWidth]) {
  const float32x4x2_t a = vtrnq_f32(r[0], r[1]);  // a0 = r00 r10 r02 r12, a1 = r01 r11 r03 r13
  const float32x4x2_t b = vtrnq_f32(r[2], r[3]);  // b0 = r20 r30 r22 r32, b1 = r21 r31 r23 r33
  r[0] = vcombine_f32(vget_low_f32(a.val[0]), vget_low_f32(b.val[0]));
  r[1] = vcombine_f32(vget_low_f32(a.val[1]), vget_low_f32(b.val[1]));
  r[2] = vcombine_f32(vget_high_f32(a.val[0]), vget_high_f32(b.val[0]));
  r[3] = vcombine_f32(vget_high_f32(a.val[1]), vget_high_f32(b.val[1]));
}

#endif

}  // namespace
}  // namespace simd
}  // namespace lwit
