// The one requantisation rule of int8_gemm.h, written once and compiled into every int8
// body and the reference (internal linkage: each translation unit, with its own ISA
// flags, has its own copy, and no copy can be picked by the linker for another).
#pragma once

#include <cstdint>

namespace lwit {
namespace int8_detail {
namespace {

// acc in two's-complement: sum (as uint32, wrapping) + offset.
inline int32_t wrap_add(int32_t a, uint32_t b) { return int32_t(uint32_t(a) + b); }

// bias - zx * row_sum (+ flip * row_sum for a body that summed W * (x - flip)), wrapping.
inline uint32_t row_offset(const int32_t* bias, int i, int32_t zx, int32_t flip,
                           const int32_t* row_sums) {
  const uint32_t b = bias ? uint32_t(bias[i]) : 0u;
  return b + uint32_t(flip - zx) * uint32_t(row_sums[i]);
}

// clamp(zo + round_half_up(acc * mult / 2^shift), lo, hi); >> on int64 is arithmetic
// (floor) on GCC and Clang.
inline uint8_t requantize(int32_t acc, int32_t mult, int32_t shift, int32_t zo, int32_t lo,
                          int32_t hi) {
  int64_t v = (int64_t(acc) * mult + (int64_t(1) << (shift - 1))) >> shift;
  v += zo;
  v = v < lo ? lo : v;
  v = v > hi ? hi : v;
  return uint8_t(v);
}

}  // namespace
}  // namespace int8_detail
}  // namespace lwit
