// What roi_align() / roi_align_hwc() / roi_align_channels_last() (kernels/roi_align.h) hand
// to a compiled body: the plain bodies are in roi_align.cpp; the vector ones come from one
// source (kernels/simd/roi_align_body.cpp over the vector layer kernels/simd/vec.h)
// compiled once per vector ISA; kernel_table() says which runs. Every body does torchvision's
// arithmetic in its order (-ffp-contract=off), so all are bit-identical to the plain one.
// A vector body does whole vectors of channels and returns how far it got; the caller does
// the rest plainly. Plain data only (no inline code shared with an ISA-flagged file).
#pragma once

#include "kernels/roi_align.h"

namespace lwit {
namespace kernels {

struct RoiAlignBody {
  const char* name;
  // roi_align_hwc()'s channels [0, returned) of one region (samples computed), output
  // [channels, bins]; count = samples per bin.
  int (*hwc_region)(const RoiAlignSample* samples, int per_bin, int bins, float count,
                    const float* feature_hwc, int channels, float* out);
  // roi_align() on the CHW map, whole region; false (nothing written) when the region does
  // not qualify for this body. nullptr: no such body (the plain loop runs).
  bool (*chw_rows)(const RoiAlignShape& shape, const RoiAlignSample* samples,
                   const float* feature, float* out);
  // roi_align_channels_last()'s channels [0, returned) of pixels [p0, p1).
  int (*channels_last)(const float* chw, int channels, long plane, long p0, long p1, float* hwc);
};

// The plain body: hwc_region and channels_last do every channel; no chw_rows.
extern const RoiAlignBody kRoiAlignBodyPlain;

}  // namespace kernels
}  // namespace lwit
