#include "kernels/roi_align.h"

#include <algorithm>

#include "kernels/dispatch.h"

// GCC's -O3 unroll-and-jam fuses two samples of the channels-last body's sample loop and
// leaves the channel loop scalar; without it the channel loop vectorises (4-8x faster).
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC optimize("no-loop-unroll-and-jam")
#endif

// torchvision's kernels are built without FMA contraction; so is this, to round alike.
// (Built with -ffp-contract=off: runtime/CMakeLists.txt.)

namespace lwit {
namespace {

// pre_calc_for_bilinear_interpolate of torchvision's roi_align_common.h.
void compute_samples(const RoiAlignShape& s, float start_h, float start_w, float bin_h,
                     float bin_w, RoiAlignSample* samples) {
  const int grid = s.sampling_ratio;
  int index = 0;
  for (int ph = 0; ph < s.pooled_h; ++ph) {
    for (int pw = 0; pw < s.pooled_w; ++pw) {
      for (int iy = 0; iy < grid; ++iy) {
        const float yy = start_h + ph * bin_h + float(iy + .5f) * bin_h / float(grid);
        for (int ix = 0; ix < grid; ++ix) {
          const float xx = start_w + pw * bin_w + float(ix + .5f) * bin_w / float(grid);
          RoiAlignSample& out = samples[index++];
          float y = yy, x = xx;
          if (!(y >= -1.0f && y <= s.height && x >= -1.0f && x <= s.width)) {
            out = RoiAlignSample{{0, 0, 0, 0}, {0.0f, 0.0f, 0.0f, 0.0f}};
            continue;
          }
          if (y <= 0) y = 0;
          if (x <= 0) x = 0;
          int y_low = int(y), x_low = int(x), y_high, x_high;
          if (y_low >= s.height - 1) {
            y_high = y_low = s.height - 1;
            y = float(y_low);
          } else {
            y_high = y_low + 1;
          }
          if (x_low >= s.width - 1) {
            x_high = x_low = s.width - 1;
            x = float(x_low);
          } else {
            x_high = x_low + 1;
          }
          const float ly = y - y_low, lx = x - x_low;
          const float hy = 1.0f - ly, hx = 1.0f - lx;
          out.pos[0] = y_low * s.width + x_low;
          out.pos[1] = y_low * s.width + x_high;
          out.pos[2] = y_high * s.width + x_low;
          out.pos[3] = y_high * s.width + x_high;
          out.w[0] = hy * hx;
          out.w[1] = hy * lx;
          out.w[2] = ly * hx;
          out.w[3] = ly * lx;
        }
      }
    }
  }
}

}  // namespace

namespace {

// The region's sample table (the part of roi_align shared by both layouts).
void region_samples(const RoiAlignShape& s, const float box[4], RoiAlignSample* samples) {
  const float offset = s.aligned ? 0.5f : 0.0f;
  const float start_w = box[0] * s.spatial_scale - offset;
  const float start_h = box[1] * s.spatial_scale - offset;
  const float end_w = box[2] * s.spatial_scale - offset;
  const float end_h = box[3] * s.spatial_scale - offset;
  float roi_w = end_w - start_w, roi_h = end_h - start_h;
  if (!s.aligned) {
    roi_w = std::max(roi_w, 1.0f);
    roi_h = std::max(roi_h, 1.0f);
  }
  const float bin_h = roi_h / float(s.pooled_h);
  const float bin_w = roi_w / float(s.pooled_w);
  compute_samples(s, start_h, start_w, bin_h, bin_w, samples);
}

}  // namespace

void roi_align(const RoiAlignShape& s, const float* feature, const float box[4],
               RoiAlignSample* samples, float* out) {
  region_samples(s, box, samples);
  const int per_bin = s.sampling_ratio * s.sampling_ratio;
  const float count = float(std::max(per_bin, 1));
  const int plane = s.height * s.width;
  const int bins = s.pooled_h * s.pooled_w;
  for (int c = 0; c < s.channels; ++c) {
    const float* in = feature + static_cast<long>(c) * plane;
    float* o = out + static_cast<long>(c) * bins;
    const RoiAlignSample* sample = samples;
    for (int b = 0; b < bins; ++b) {
      float acc = 0.0f;
      for (int k = 0; k < per_bin; ++k, ++sample) {
        acc += sample->w[0] * in[sample->pos[0]] + sample->w[1] * in[sample->pos[1]] +
               sample->w[2] * in[sample->pos[2]] + sample->w[3] * in[sample->pos[3]];
      }
      o[b] = acc / count;
    }
  }
}

namespace {

// Channels per pass of the channels-last body: 64 accumulators stay in registers (4 zmm,
// 8 ymm, 16 xmm) while a bin's samples stream past. A pass covers up to kPassBins bins,
// then stores each channel's outputs contiguously in the CHW result.
constexpr int kHwcBlock = 64;
constexpr int kPassBins = 49;

// Per (channel, bin): acc = 0, then per sample acc += w0 v0 + w1 v1 + w2 v2 + w3 v3, in
// sample order, then acc / count: the CHW kernel's arithmetic exactly (no contraction:
// -ffp-contract=off), only the loop order differs, so every copy rounds alike.
// acc[0..kWidth) += w0 v0 + w1 v1 + w2 v2 + w3 v3 over one sample's four channel vectors.
// (A function of its own so the compiler vectorises it over channels whatever the sample
// count; inlined, GCC unrolled the sample loop instead and left the channels scalar.)
template <int kWidth>
inline void accumulate_sample(const RoiAlignSample& sample, const float* feature, int channels,
                              float* __restrict acc) {
  const float* __restrict v0 = feature + static_cast<long>(sample.pos[0]) * channels;
  const float* __restrict v1 = feature + static_cast<long>(sample.pos[1]) * channels;
  const float* __restrict v2 = feature + static_cast<long>(sample.pos[2]) * channels;
  const float* __restrict v3 = feature + static_cast<long>(sample.pos[3]) * channels;
  const float w0 = sample.w[0], w1 = sample.w[1], w2 = sample.w[2], w3 = sample.w[3];
  for (int c = 0; c < kWidth; ++c) acc[c] += w0 * v0[c] + w1 * v1[c] + w2 * v2[c] + w3 * v3[c];
}

template <int kWidth>
inline void hwc_block(const RoiAlignSample* samples, int per_bin, int bins, float count,
                      const float* feature, int channels, int c0, float* out) {
  alignas(64) float pass[kPassBins * kWidth];
  for (int b0 = 0; b0 < bins; b0 += kPassBins) {
    const int b1 = bins - b0 < kPassBins ? bins : b0 + kPassBins;
    const RoiAlignSample* sample = samples + static_cast<long>(b0) * per_bin;
    for (int b = b0; b < b1; ++b) {
      float* acc = pass + (b - b0) * kWidth;
      for (int c = 0; c < kWidth; ++c) acc[c] = 0.0f;
      for (int k = 0; k < per_bin; ++k, ++sample) {
        accumulate_sample<kWidth>(*sample, feature + c0, channels, acc);
      }
      for (int c = 0; c < kWidth; ++c) acc[c] = acc[c] / count;
    }
    for (int c = 0; c < kWidth; ++c) {
      float* o = out + static_cast<long>(c0 + c) * bins;
      for (int b = b0; b < b1; ++b) o[b] = pass[(b - b0) * kWidth + c];
    }
  }
}

// One region: full 64-channel passes, then the remainder one channel at a time.
inline void hwc_region(const RoiAlignSample* samples, int per_bin, int bins, float count,
                       const float* feature, int channels, float* out) {
  int c0 = 0;
  for (; c0 + kHwcBlock <= channels; c0 += kHwcBlock) {
    hwc_block<kHwcBlock>(samples, per_bin, bins, count, feature, channels, c0, out);
  }
  for (; c0 < channels; ++c0) hwc_block<1>(samples, per_bin, bins, count, feature, channels, c0, out);
}

using HwcRegionFn = void (*)(const RoiAlignSample*, int, int, float, const float*, int, float*);

void hwc_region_plain(const RoiAlignSample* samples, int per_bin, int bins, float count,
                      const float* feature, int channels, float* out) {
  hwc_region(samples, per_bin, bins, count, feature, channels, out);
}

// Copies of the same C++ for the AVX2 and AVX-512 vector widths (flatten: the block is
// inlined into each); chosen with the dense kernels' body (kernels::active_isa()).
#if defined(__x86_64__) && defined(__GNUC__)
__attribute__((target("avx2"), flatten)) void hwc_region_avx2(
    const RoiAlignSample* samples, int per_bin, int bins, float count, const float* feature,
    int channels, float* out) {
  hwc_region(samples, per_bin, bins, count, feature, channels, out);
}
__attribute__((target("avx512f"), flatten)) void hwc_region_avx512(
    const RoiAlignSample* samples, int per_bin, int bins, float count, const float* feature,
    int channels, float* out) {
  hwc_region(samples, per_bin, bins, count, feature, channels, out);
}
#endif

HwcRegionFn hwc_region_body() {
  switch (kernels::active_isa()) {
#if defined(__x86_64__) && defined(__GNUC__)
    case kernels::Isa::kAvx512:
      return &hwc_region_avx512;
    case kernels::Isa::kAvx2:
      return &hwc_region_avx2;
#endif
    default:
      return &hwc_region_plain;
  }
}

}  // namespace

void roi_align_hwc(const RoiAlignShape& s, const float* feature_hwc, const float box[4],
                   RoiAlignSample* samples, float* out) {
  region_samples(s, box, samples);
  const int per_bin = s.sampling_ratio * s.sampling_ratio;
  const float count = float(std::max(per_bin, 1));
  hwc_region_body()(samples, per_bin, s.pooled_h * s.pooled_w, count, feature_hwc, s.channels, out);
}

}  // namespace lwit
