// What nms() (kernels/nms.h) hands to a compiled body of its suppression loop: one body per
// ISA, all from one source (kernels/nms_suppress.h), the plain one in nms.cpp, the vector
// ones in kernels/simd/nms_body.cpp compiled once per vector ISA; kernel_table() says which
// runs. Every copy rounds alike (-ffp-contract=off, the same float operations in the same
// order), so all keep the same boxes. Plain data only (no inline code shared with an
// ISA-flagged file).
#pragma once

#include <cstdint>

namespace lwit {
namespace kernels {

// The boxes in visiting order, one array per coordinate, and their suppressed flags.
struct NmsBoxes {
  float *x1, *y1, *x2, *y2, *area;
  uint8_t* suppressed;
};

struct NmsBody {
  const char* name;
  // Sets suppressed[j] for every j in (i, n) whose IoU with box i is > threshold.
  void (*suppress_after)(const NmsBoxes& boxes, int64_t i, int64_t n, float threshold);
};

extern const NmsBody kNmsBodyPlain;

}  // namespace kernels
}  // namespace lwit
