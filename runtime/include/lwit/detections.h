// Detections of one view: what the detector produces and what the policy consumes.
// Also the "bring your own perception" type (SPEC section 6): fill it from any detector.
#pragma once

#include <cstdint>

#include "lwit/sizes.h"

namespace lwit {

// What Policy::step (and so Agent::step_detections) accepts in the valid rows; anything else
// is refused with kBadInput: labels 1..kC-1, scores in [0, 1], box coordinates and features
// finite and within these magnitudes (the detector's are far inside them).
constexpr float kMaxDetectionBoxCoordinate = 1e5f;
constexpr float kMaxDetectionFeature = 1e4f;

struct ViewDetections {
  int32_t count = 0;               // 0..kN valid rows; rows >= count are padding
  float boxes[kN][4];              // x1, y1, x2, y2 in frame pixels
  int32_t labels[kN];              // 1..kC-1
  float scores[kN];                // rho, descending
  float features[kN][kF];          // TwoMLPHead output of the source proposal
  int32_t proposal[kN];            // index of the source proposal (-1 when supplied by the caller)
};

}  // namespace lwit
