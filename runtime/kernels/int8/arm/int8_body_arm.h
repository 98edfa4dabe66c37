// The AArch64 dot-product policies of the int8 micro-tile (int8_vector_tile.h), compiled per
// variant (arm/int8_body_neon*.cpp, each with its own flags). Internal linkage throughout.
//   dotprod (LWIT_INT8_SDOT): sdot sums four s8 x s8 products per int32 lane; the u8
//     activations are first shifted to s8 (x ^ 0x80 = x - 128), so the tile holds
//     sum W * (x - 128) and the epilogue adds 128 * row_sum back (kFlip).
//   plain NEON: the even and odd bytes widened to int16 lanes (x: zero-extended,
//     w: sign-extended); u8 x s8 fits in int16 exactly (|x w| <= 32640), and sadalp adds
//     each pair of products into the int32 lane of its column.
// The body files' macros and the policy's members: int8_vector_tile.h.
#pragma once

#include <arm_neon.h>

#include "kernels/int8/int8_vector_tile.h"

namespace lwit {
namespace int8_detail {
namespace {

// The accumulator: 4 int32 lanes.
struct NeonAcc {
  typedef int32x4_t Acc;
  static constexpr int kLanes = 4;
  static Acc zero() { return vdupq_n_s32(0); }
  static void store(int32_t* p, Acc v) { vst1q_s32(p, v); }
};

#if defined(LWIT_INT8_SDOT)
constexpr int32_t kFlip = 128;
struct Dp : NeonAcc {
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
struct Dp : NeonAcc {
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

}  // namespace
}  // namespace int8_detail
}  // namespace lwit

#include "kernels/int8/int8_microkernel.h"
