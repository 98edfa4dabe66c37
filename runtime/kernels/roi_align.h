// RoIAlign of one region on one CHW feature map, torchvision.ops.roi_align semantics
// (0.14 CPU kernel): box in image coordinates scaled by spatial_scale; aligned = false
// forces the region to at least 1x1 (aligned = true shifts it by -0.5 instead); each of
// the pooled_h x pooled_w bins averages sampling_ratio^2 bilinear samples; a sample
// outside [-1, size] contributes 0, one in [-1, 0] is clamped to 0, one beyond size - 1
// reads the last row/column.
//
// The bilinear weights and offsets of every sample are computed once per region and
// shared by all channels (as torchvision does); the arithmetic is torchvision's, in its
// order, so the result is bit-identical to reference::roi_align and to torchvision's
// CPU kernel. Never allocates: the caller provides the per-region sample table.
#pragma once

namespace lwit {

struct RoiAlignShape {
  int channels = 0, height = 0, width = 0;  // the feature map
  int pooled_h = 0, pooled_w = 0;
  int sampling_ratio = 2;  // >= 1 (torchvision's adaptive ratio, <= 0, is not supported)
  float spatial_scale = 1.0f;
  bool aligned = false;

  int samples() const { return pooled_h * pooled_w * sampling_ratio * sampling_ratio; }
};

// One bilinear sample: four offsets into a channel plane and their weights.
struct RoiAlignSample {
  int pos[4];
  float w[4];
};

// feature [channels, height, width]; box (x1, y1, x2, y2) in image coordinates;
// out [channels, pooled_h, pooled_w]; samples: shape.samples() entries of scratch.
void roi_align(const RoiAlignShape& shape, const float* feature, const float box[4],
               RoiAlignSample* samples, float* out);

// The same (bit-identical output, same [channels, pooled_h, pooled_w] layout) from a
// channels-last copy of the map, feature_hwc [height, width, channels]: each sample then
// reads four contiguous channel vectors. The x86 bodies (AVX2, AVX-512; chosen by
// kernels::active_isa(), all bit-identical to the plain one) keep 64 channels of a bin in
// registers, transpose bins x channels tiles in registers into the output, and write the
// output with streaming (non-temporal) stores when pooled_h * pooled_w <= 64: the box head
// pools tens of MB that the next GEMM reads from memory anyway.
void roi_align_hwc(const RoiAlignShape& shape, const float* feature_hwc, const float box[4],
                   RoiAlignSample* samples, float* out);

// The channels-last copy roi_align_hwc() reads: hwc[p * channels + c] = chw[c * plane + p]
// for the pixels p in [p0, p1) of each channel plane (plane = height * width); a copy, no
// arithmetic (16 x 16 register transposes with AVX-512, 8 x 8 with AVX2).
void roi_align_channels_last(const float* chw, int channels, long plane, long p0, long p1,
                             float* hwc);

}  // namespace lwit
