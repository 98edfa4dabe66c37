// The NEON dotprod int8 body: 6 x 32 micro-tile (4 vectors of 4 columns per chunk), sdot.
// Built with -march=armv8.2-a+dotprod (int8_bodies.cmake); run only when the CPU reports
// FEAT_DotProd (HWCAP_ASIMDDP, int8_dispatch.cpp).
#define LWIT_INT8_SDOT 1

namespace lwit {
namespace int8_detail {
namespace {
constexpr int kMr = 6;
constexpr int kNv = 4;
}  // namespace
}  // namespace int8_detail
}  // namespace lwit

#include "kernels/int8/arm/int8_body_arm.h"

namespace lwit {
namespace int8_detail {

const Int8GemmBody kInt8BodyNeonDot = {"neondot", kMr, &run_panels};

}  // namespace int8_detail
}  // namespace lwit
