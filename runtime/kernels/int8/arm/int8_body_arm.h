// The AArch64 int8 micro-tile, written once over a dot-product policy and compiled per
// variant (arm/int8_body_neon*.cpp, each with its own flags). Internal linkage throughout.
//   dotprod (LWIT_INT8_SDOT): sdot sums four s8 x s8 products per int32 lane; the u8
//     activations are first shifted to s8 (x ^ 0x80 = x - 128), so the tile holds
//     sum W * (x - 128) and the epilogue adds 128 * row_sum back (kFlip).
//   plain NEON: the even and odd bytes widened to int16 lanes (x: zero-extended,
//     w: sign-extended); u8 x s8 fits in int16 exactly (|x w| <= 32640), and sadalp adds
//     each pair of products into the int32 lane of its column.
// A body file defines LWIT_INT8_MR (rows of the micro-tile), LWIT_INT8_NV (vectors per
// column chunk), LWIT_INT8_BODY_NAME (its Int8GemmBody) and LWIT_INT8_BODY_LABEL (its
// name), then includes this file, which defines the body.
#pragma once

#include <arm_neon.h>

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
constexpr int kLanes = 4;

inline int32_t load_w4(const int8_t* p) {
  int32_t v;
  std::memcpy(&v, p, 4);
  return v;
}

#if defined(LWIT_INT8_SDOT)
constexpr int32_t kFlip = 128;
struct Dp {
  typedef int8x16_t B;
  typedef int8x16_t A;
  static B load_b(const uint8_t* p) {
    return vreinterpretq_s8_u8(veorq_u8(vld1q_u8(p), vdupq_n_u8(0x80)));
  }
  static A bcast_a(const int8_t* p) { return vreinterpretq_s8_s32(vdupq_n_s32(load_w4(p))); }
  static int32x4_t dp(int32x4_t acc, const A& a, const B& b) { return vdotq_s32(acc, b, a); }
};
#else
constexpr int32_t kFlip = 0;
struct Dp {
  struct B { int16x8_t even, odd; };
  struct A { int16x8_t even, odd; };
  static B load_b(const uint8_t* p) {
    const uint16x8_t x = vreinterpretq_u16_u8(vld1q_u8(p));
    return B{vreinterpretq_s16_u16(vandq_u16(x, vdupq_n_u16(0x00ff))),
             vreinterpretq_s16_u16(vshrq_n_u16(x, 8))};
  }
  static A bcast_a(const int8_t* p) {
    const int16x8_t w = vreinterpretq_s16_s32(vdupq_n_s32(load_w4(p)));
    return A{vshrq_n_s16(vshlq_n_s16(w, 8), 8), vshrq_n_s16(w, 8)};
  }
  static int32x4_t dp(int32x4_t acc, const A& a, const B& b) {
    acc = vpadalq_s16(acc, vmulq_s16(b.even, a.even));
    return vpadalq_s16(acc, vmulq_s16(b.odd, a.odd));
  }
};
#endif

// MR rows x kNv vectors (kNv * kLanes columns) of the panel, starting at column chunk c0.
template <int MR>
inline void chunk_tile(int kq, const int8_t* w, long ldw, const uint8_t* panel, int c0,
                       int32_t* tile) {
  int32x4_t acc[MR][kNv];
  for (int r = 0; r < MR; ++r)
    for (int v = 0; v < kNv; ++v) acc[r][v] = vdupq_n_s32(0);
  const uint8_t* x = panel + c0 * 4;
  for (int g = 0; g < kq; ++g, x += kNr * 4) {
    Dp::B b[kNv];
    for (int v = 0; v < kNv; ++v) b[v] = Dp::load_b(x + v * kLanes * 4);
    for (int r = 0; r < MR; ++r) {
      const Dp::A a = Dp::bcast_a(w + r * ldw + g * 4);
      for (int v = 0; v < kNv; ++v) acc[r][v] = Dp::dp(acc[r][v], a, b[v]);
    }
  }
  for (int r = 0; r < MR; ++r)
    for (int v = 0; v < kNv; ++v) vst1q_s32(tile + r * kNr + c0 + v * kLanes, acc[r][v]);
}

template <int MR>
void micro_tile(int kq, const int8_t* w, long ldw, const uint8_t* panel, int32_t* tile) {
  static_assert(kNr % (kNv * kLanes) == 0, "a panel is whole chunks");
  for (int c0 = 0; c0 < kNr; c0 += kNv * kLanes) chunk_tile<MR>(kq, w, ldw, panel, c0, tile);
}

}  // namespace
}  // namespace int8_detail
}  // namespace lwit

#include "kernels/int8/int8_microkernel.h"

namespace lwit {
namespace int8_detail {

const Int8GemmBody LWIT_INT8_BODY_NAME = {LWIT_INT8_BODY_LABEL, kMr, &run_panels};

}  // namespace int8_detail
}  // namespace lwit
