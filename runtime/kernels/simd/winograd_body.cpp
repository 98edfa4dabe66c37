// The vector bodies of the Winograd transforms: kernels/winograd_transforms.h compiled once
// per vector ISA (with -ffp-contract=off: every copy rounds as the plain one).
#include "kernels/simd/vec.h"

#include <cstdint>

#include "kernels/gemm.h"
#include "kernels/isa_bodies.h"
#include "kernels/winograd_conv3x3.h"

namespace lwit {
namespace kernels {
namespace LWIT_SIMD_NS {
namespace {
#include "kernels/winograd_transforms.h"
}  // namespace

const WinogradBody kWinogradBody = winograd_body(LWIT_SIMD_NAME);

}  // namespace LWIT_SIMD_NS
}  // namespace kernels
}  // namespace lwit
