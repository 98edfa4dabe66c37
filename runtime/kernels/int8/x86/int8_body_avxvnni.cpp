// The AVX-VNNI int8 body: 6 x 32 micro-tile (2 vectors of 8 columns per chunk), vpdpbusd
// ymm (VEX).
// Built with -mavx2 -mavxvnni (int8_bodies.cmake); run only when the CPU reports AVX2 and AVX-VNNI
// (int8_dispatch.cpp).
#define LWIT_INT8_NATIVE_DP 1
namespace lwit {
namespace int8_detail {
namespace {
constexpr int kMr = 6;
constexpr int kNv = 2;
}  // namespace
}  // namespace int8_detail
}  // namespace lwit

#include "kernels/int8/x86/int8_body_x86.h"

namespace lwit {
namespace int8_detail {

// LWIT_INT8_BODY_NAME: the tests compile this file once more, with vpdpbusd emulated, as a
// body of another name (tests/kernels/int8_bodies_emulated.cpp).
#if !defined(LWIT_INT8_BODY_NAME)
#define LWIT_INT8_BODY_NAME kInt8BodyAvxVnni
#endif
const Int8GemmBody LWIT_INT8_BODY_NAME = {"avxvnni", kMr, &run_panels};

}  // namespace int8_detail
}  // namespace lwit
