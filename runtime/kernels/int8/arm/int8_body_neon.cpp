// The plain NEON int8 body: 4 x 32 micro-tile (4 vectors of 4 columns per chunk), int16
// products of the even and odd bytes, pairwise-added into int32 (sadalp). Every AArch64 CPU.
namespace lwit {
namespace int8_detail {
namespace {
constexpr int kMr = 4;
constexpr int kNv = 4;
}  // namespace
}  // namespace int8_detail
}  // namespace lwit

#include "kernels/int8/arm/int8_body_arm.h"

namespace lwit {
namespace int8_detail {

const Int8GemmBody kInt8BodyNeon = {"neon", kMr, &run_panels};

}  // namespace int8_detail
}  // namespace lwit
