// The x86 int8 micro-tile, written once over a dot-product policy `Dp` and compiled per
// variant (x86/int8_body_*.cpp, each with its own flags). Internal linkage throughout.
//
// Dp gives: V (a vector of int32 lanes), kLanes (columns per vector: one int32 lane holds a
// column's four K bytes), B / load_b (a vector of packed activations, as the variant uses
// them), A / bcast_a (one row's four weights in every lane), dp(acc, A, B) (acc + the four
// u8 x s8 products of each lane, exact), zero(), store().
//   native: vpdpbusd (AVX-512 VNNI, AVX-VNNI): the four products summed into int32 lanes,
//           exact (the non-saturating form).
//   pairs:  no VNNI: the even and odd bytes widened to int16 lanes (x: zero-extended,
//           w: sign-extended), then two vpmaddwd, whose int16 x int16 products and pair
//           sums are exact in int32. Never vpmaddubsw, whose int16 sum saturates.
// A body file defines LWIT_INT8_MR (rows of the micro-tile), LWIT_INT8_NV (vectors per
// column chunk), LWIT_INT8_BODY_NAME (its Int8GemmBody) and LWIT_INT8_BODY_LABEL (its
// name), then includes this file, which defines the body.
#pragma once

#include <immintrin.h>

#include <cstring>

#include "kernels/int8/int8_body.h"

#if !defined(LWIT_INT8_MR) || !defined(LWIT_INT8_NV) || !defined(LWIT_INT8_BODY_NAME) || \
    !defined(LWIT_INT8_BODY_LABEL)
#error "a body defines LWIT_INT8_MR, LWIT_INT8_NV, LWIT_INT8_BODY_NAME and LWIT_INT8_BODY_LABEL first"
#endif

namespace lwit {
namespace int8_detail {
namespace {

constexpr int kMr = LWIT_INT8_MR;
constexpr int kNv = LWIT_INT8_NV;
inline int32_t load_w4(const int8_t* p) {
  int32_t v;
  std::memcpy(&v, p, 4);
  return v;
}

#if defined(LWIT_INT8_X86_512)
typedef __m512i V;
constexpr int kLanes = 16;
inline V vzero() { return _mm512_setzero_si512(); }
inline V vload(const uint8_t* p) { return _mm512_loadu_si512(p); }
inline V vset1(int32_t v) { return _mm512_set1_epi32(v); }
inline void vstore(int32_t* p, V v) { _mm512_storeu_si512(p, v); }
#if defined(LWIT_INT8_NATIVE_DP) && !defined(LWIT_INT8_EMULATE_DP)
inline V vdp(V acc, V u8, V s8) { return _mm512_dpbusd_epi32(acc, u8, s8); }
#endif
inline V vmadd16(V a, V b) { return _mm512_madd_epi16(a, b); }
inline V vadd(V a, V b) { return _mm512_add_epi32(a, b); }
inline V vand_lo(V v) { return _mm512_and_si512(v, _mm512_set1_epi16(0x00ff)); }
inline V vsrl16(V v) { return _mm512_srli_epi16(v, 8); }
inline V vsra16(V v) { return _mm512_srai_epi16(v, 8); }
inline V vsll16(V v) { return _mm512_slli_epi16(v, 8); }
#else
typedef __m256i V;
constexpr int kLanes = 8;
inline V vzero() { return _mm256_setzero_si256(); }
inline V vload(const uint8_t* p) { return _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p)); }
inline V vset1(int32_t v) { return _mm256_set1_epi32(v); }
inline void vstore(int32_t* p, V v) { _mm256_storeu_si256(reinterpret_cast<__m256i*>(p), v); }
#if defined(LWIT_INT8_NATIVE_DP) && !defined(LWIT_INT8_EMULATE_DP)
inline V vdp(V acc, V u8, V s8) { return _mm256_dpbusd_avx_epi32(acc, u8, s8); }
#endif
inline V vmadd16(V a, V b) { return _mm256_madd_epi16(a, b); }
inline V vadd(V a, V b) { return _mm256_add_epi32(a, b); }
inline V vand_lo(V v) { return _mm256_and_si256(v, _mm256_set1_epi16(0x00ff)); }
inline V vsrl16(V v) { return _mm256_srli_epi16(v, 8); }
inline V vsra16(V v) { return _mm256_srai_epi16(v, 8); }
inline V vsll16(V v) { return _mm256_slli_epi16(v, 8); }
#endif

#if defined(LWIT_INT8_NATIVE_DP) && defined(LWIT_INT8_EMULATE_DP)
// Tests only (tests/kernels): vpdpbusd's arithmetic from AVX2 / AVX-512BW instructions, so
// that a VNNI body's loop runs on a CPU without VNNI.
inline V vdp(V acc, V u8, V s8) {
  const V even = vmadd16(vand_lo(u8), vsra16(vsll16(s8)));
  const V odd = vmadd16(vsrl16(u8), vsra16(s8));
  return vadd(acc, vadd(even, odd));
}
#endif

#if defined(LWIT_INT8_NATIVE_DP)
struct Dp {
  typedef V B;
  typedef V A;
  static B load_b(const uint8_t* p) { return vload(p); }
  static A bcast_a(const int8_t* p) { return vset1(load_w4(p)); }
  static V dp(V acc, const A& a, const B& b) { return vdp(acc, b, a); }
};
#else
struct Dp {
  struct B { V even, odd; };  // x bytes 0, 2 / 1, 3 of each lane as int16 (0..255)
  struct A { V even, odd; };  // w bytes 0, 2 / 1, 3 as int16 (-128..127)
  static B load_b(const uint8_t* p) {
    const V x = vload(p);
    return B{vand_lo(x), vsrl16(x)};
  }
  static A bcast_a(const int8_t* p) {
    const V w = vset1(load_w4(p));
    return A{vsra16(vsll16(w)), vsra16(w)};
  }
  static V dp(V acc, const A& a, const B& b) {
    return vadd(acc, vadd(vmadd16(b.even, a.even), vmadd16(b.odd, a.odd)));
  }
};
#endif

// MR rows x kNv vectors (kNv * kLanes columns) of the panel, starting at column chunk c0.
template <int MR>
inline void chunk_tile(int kq, const int8_t* w, long ldw, const uint8_t* panel, int c0,
                       int32_t* tile) {
  V acc[MR][kNv];
#pragma GCC unroll 16
  for (int r = 0; r < MR; ++r)
#pragma GCC unroll 4
    for (int v = 0; v < kNv; ++v) acc[r][v] = vzero();
  const uint8_t* x = panel + c0 * 4;
  for (int g = 0; g < kq; ++g, x += kNr * 4) {
    Dp::B b[kNv];
#pragma GCC unroll 4
    for (int v = 0; v < kNv; ++v) b[v] = Dp::load_b(x + v * kLanes * 4);
#pragma GCC unroll 16
    for (int r = 0; r < MR; ++r) {
      const Dp::A a = Dp::bcast_a(w + r * ldw + g * 4);
#pragma GCC unroll 4
      for (int v = 0; v < kNv; ++v) acc[r][v] = Dp::dp(acc[r][v], a, b[v]);
    }
  }
#pragma GCC unroll 16
  for (int r = 0; r < MR; ++r)
#pragma GCC unroll 4
    for (int v = 0; v < kNv; ++v) vstore(tile + r * kNr + c0 + v * kLanes, acc[r][v]);
}

template <int MR>
void micro_tile(int kq, const int8_t* w, long ldw, const uint8_t* panel, int32_t* tile) {
  static_assert(kNr % (kNv * kLanes) == 0, "a panel is whole chunks");
  for (int c0 = 0; c0 < kNr; c0 += kNv * kLanes) chunk_tile<MR>(kq, w, ldw, panel, c0, tile);
}

constexpr int32_t kFlip = 0;

}  // namespace
}  // namespace int8_detail
}  // namespace lwit

#include "kernels/int8/int8_microkernel.h"

namespace lwit {
namespace int8_detail {

const Int8GemmBody LWIT_INT8_BODY_NAME = {LWIT_INT8_BODY_LABEL, kMr, &run_panels};

}  // namespace int8_detail
}  // namespace lwit
