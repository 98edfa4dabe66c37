// The vector int8 micro-tile, written once for every SIMD body (x86/int8_body_x86.h,
// arm/int8_body_arm.h). Internal linkage throughout.
//
// A body file defines LWIT_INT8_MR (rows of the micro-tile), LWIT_INT8_NV (vectors per
// column chunk), LWIT_INT8_BODY_NAME (its Int8GemmBody) and LWIT_INT8_BODY_LABEL (its
// name), then includes its ISA's header, which includes this one and then defines, in
// lwit::int8_detail::{anonymous}, `kFlip` (see int8_microkernel.h) and the dot-product
// policy `Dp`:
//   Acc, kLanes        an accumulator vector of int32 lanes, and its lane count (one lane
//                      holds one column's four K bytes)
//   zero(), store()    a zero accumulator; store kLanes int32 to memory
//   B, load_b(p)       kLanes columns x 4 packed activation bytes, as the body uses them
//   A, bcast_a(p)      one row's four weights in every lane
//   dp(acc, a, b)      acc + the four u8 x s8 products of each lane, exact
// and finally includes int8_microkernel.h, which defines the body.
#pragma once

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

struct Dp;  // the ISA header's

inline int32_t load_w4(const int8_t* p) {
  int32_t v;
  std::memcpy(&v, p, 4);
  return v;
}

// MR rows x kNv vectors (kNv * kLanes columns) of the panel, starting at column chunk c0.
template <int MR, typename D = Dp>
inline void chunk_tile(int kq, const int8_t* w, long ldw, const uint8_t* panel, int c0, int32_t* tile) {
  typename D::Acc acc[MR][kNv];
#pragma GCC unroll 16
  for (int r = 0; r < MR; ++r)
#pragma GCC unroll 4
    for (int v = 0; v < kNv; ++v) acc[r][v] = D::zero();
  const uint8_t* x = panel + c0 * 4;
  for (int g = 0; g < kq; ++g, x += kNr * 4) {
    typename D::B b[kNv];
#pragma GCC unroll 4
    for (int v = 0; v < kNv; ++v) b[v] = D::load_b(x + v * D::kLanes * 4);
#pragma GCC unroll 16
    for (int r = 0; r < MR; ++r) {
      const typename D::A a = D::bcast_a(w + r * ldw + g * 4);
#pragma GCC unroll 4
      for (int v = 0; v < kNv; ++v) acc[r][v] = D::dp(acc[r][v], a, b[v]);
    }
  }
#pragma GCC unroll 16
  for (int r = 0; r < MR; ++r)
#pragma GCC unroll 4
    for (int v = 0; v < kNv; ++v) D::store(tile + r * kNr + c0 + v * D::kLanes, acc[r][v]);
}

// int8_microkernel.h's micro_tile.
template <int MR, typename D = Dp>
void micro_tile(int kq, const int8_t* w, long ldw, const uint8_t* panel, int32_t* tile) {
  static_assert(kNr % (kNv * D::kLanes) == 0, "a panel is whole chunks");
  for (int c0 = 0; c0 < kNr; c0 += kNv * D::kLanes) chunk_tile<MR, D>(kq, w, ldw, panel, c0, tile);
}

}  // namespace
}  // namespace int8_detail
}  // namespace lwit
