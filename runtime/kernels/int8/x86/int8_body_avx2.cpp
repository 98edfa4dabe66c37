// The AVX2 (no VNNI) int8 body: 4 x 32 micro-tile (2 vectors of 8 columns per chunk),
// even/odd bytes in int16, two vpmaddwd ymm.
// Built with -mavx2 (int8_bodies.cmake); run only when the CPU reports AVX2
// (int8_dispatch.cpp).

namespace lwit {
namespace int8_detail {
namespace {
constexpr int kMr = 4;
constexpr int kNv = 2;
}  // namespace
}  // namespace int8_detail
}  // namespace lwit

#include "kernels/int8/x86/int8_body_x86.h"

namespace lwit {
namespace int8_detail {

const Int8GemmBody kInt8BodyAvx2 = {"avx2", kMr, &run_panels};

}  // namespace int8_detail
}  // namespace lwit
