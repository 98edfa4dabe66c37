// The x86 dot-product policies of the int8 micro-tile (int8_vector_tile.h), compiled per
// variant (x86/int8_body_*.cpp, each with its own flags). Internal linkage throughout.
//   native: vpdpbusd (AVX-512 VNNI, AVX-VNNI): the four products summed into int32 lanes,
//           exact (the non-saturating form).
//   pairs:  no VNNI: the even and odd bytes widened to int16 lanes (x: zero-extended,
//           w: sign-extended), then two vpmaddwd, whose int16 x int16 products and pair
//           sums are exact in int32. Never vpmaddubsw, whose int16 sum saturates.
// The body files' macros and the policy's members: int8_vector_tile.h.
#pragma once

#include <immintrin.h>

#include "kernels/int8/int8_vector_tile.h"

namespace lwit {
namespace int8_detail {
namespace {

#if defined(LWIT_INT8_X86_512)
typedef __m512i V;
constexpr int kVecLanes = 16;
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
constexpr int kVecLanes = 8;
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

// The accumulator: kLanes int32 lanes.
struct VecAcc {
  typedef V Acc;
  static constexpr int kLanes = kVecLanes;
  static Acc zero() { return vzero(); }
  static void store(int32_t* p, Acc v) { vstore(p, v); }
};

#if defined(LWIT_INT8_NATIVE_DP)
struct Dp : VecAcc {
  typedef V B;
  typedef V A;
  static B load_b(const uint8_t* p) { return vload(p); }
  static A bcast_a(const int8_t* p) { return vset1(load_w4(p)); }
  static V dp(V acc, const A& a, const B& b) { return vdp(acc, b, a); }
};
#else
struct Dp : VecAcc {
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

constexpr int32_t kFlip = 0;

}  // namespace
}  // namespace int8_detail
}  // namespace lwit

#include "kernels/int8/int8_microkernel.h"
