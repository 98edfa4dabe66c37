// The vector bodies of nms()'s suppression loop: kernels/nms_suppress.h compiled once per
// vector ISA (with -ffp-contract=off: every copy rounds as the plain one).
#include "kernels/simd/vec.h"

#include <algorithm>
#include <cstdint>

#include "kernels/isa_bodies.h"

namespace lwit {
namespace kernels {
namespace LWIT_SIMD_NS {
namespace {
#include "kernels/nms_suppress.h"
}  // namespace

const NmsBody kNmsBody = {LWIT_SIMD_NAME, &suppress_after};

}  // namespace LWIT_SIMD_NS
}  // namespace kernels
}  // namespace lwit
