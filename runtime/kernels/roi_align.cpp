#include "kernels/roi_align.h"

#include <algorithm>

#include "kernels/kernel_table.h"
#include "kernels/roi_align_body.h"

// GCC's -O3 unroll-and-jam fuses two samples of the channels-last body's sample loop and
// leaves the channel loop scalar; without it the channel loop vectorises (4-8x faster).
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC optimize("no-loop-unroll-and-jam")
#endif

// torchvision's kernels are built without FMA contraction; so is this, to round alike.
// (Built with -ffp-contract=off: runtime/CMakeLists.txt.)

namespace lwit {
namespace {

// One coordinate of the sampling grid along one axis, as torchvision's
// pre_calc_for_bilinear_interpolate (roi_align_common.h) treats it: inside [-1, size] or
// not, then clamped, its two neighbours and their weights (w_low = 1 - frac, w_high = frac).
struct AxisSample {
  bool inside;
  int low, high;
  float w_low, w_high;
};

AxisSample axis_sample(float start, float bin, int p, int i, int grid, int size) {
  float v = start + p * bin + float(i + .5f) * bin / float(grid);
  AxisSample a{v >= -1.0f && v <= size, 0, 0, 0.0f, 0.0f};
  if (!a.inside) return a;
  if (v <= 0) v = 0;
  a.low = int(v);
  if (a.low >= size - 1) {
    a.high = a.low = size - 1;
    v = float(a.low);
  } else {
    a.high = a.low + 1;
  }
  a.w_high = v - a.low;
  a.w_low = 1.0f - a.w_high;
  return a;
}

// The region's samples in torchvision's order (ph, pw, iy, ix). A sample's y and x parts
// are separable: each x coordinate is computed once per chunk of kAxisChunk (not once per
// sample), each y coordinate once per grid row; a sample combines them with torchvision's
// products (w = hy hx, hy lx, ly hx, ly lx), so the table is the same bit for bit.
void compute_samples(const RoiAlignShape& s, float start_h, float start_w, float bin_h,
                     float bin_w, RoiAlignSample* samples) {
  constexpr int kAxisChunk = 64;
  const int grid = s.sampling_ratio, columns = s.pooled_w * grid;
  AxisSample xs[kAxisChunk];
  for (int j0 = 0; j0 < columns; j0 += kAxisChunk) {
    const int j1 = columns - j0 < kAxisChunk ? columns : j0 + kAxisChunk;
    for (int j = j0; j < j1; ++j) {
      xs[j - j0] = axis_sample(start_w, bin_w, j / grid, j % grid, grid, s.width);
    }
    for (int ph = 0; ph < s.pooled_h; ++ph) {
      for (int iy = 0; iy < grid; ++iy) {
        const AxisSample y = axis_sample(start_h, bin_h, ph, iy, grid, s.height);
        const long row = static_cast<long>(ph) * s.pooled_w;
        for (int j = j0; j < j1; ++j) {
          const int pw = j / grid, ix = j % grid;
          RoiAlignSample& out = samples[((row + pw) * grid + iy) * grid + ix];
          const AxisSample& x = xs[j - j0];
          if (!(y.inside && x.inside)) {
            out = RoiAlignSample{{0, 0, 0, 0}, {0.0f, 0.0f, 0.0f, 0.0f}};
            continue;
          }
          out.pos[0] = y.low * s.width + x.low;
          out.pos[1] = y.low * s.width + x.high;
          out.pos[2] = y.high * s.width + x.low;
          out.pos[3] = y.high * s.width + x.high;
          out.w[0] = y.w_low * x.w_low;
          out.w[1] = y.w_low * x.w_high;
          out.w[2] = y.w_high * x.w_low;
          out.w[3] = y.w_high * x.w_high;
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

namespace {

// Channels c0.. of roi_align(), plainly: torchvision's loop.
void chw_channels(const RoiAlignSample* samples, int per_bin, int bins, float count,
                  const float* feature, int channels, long plane, int c0, float* out) {
  for (int c = c0; c < channels; ++c) {
    const float* in = feature + c * plane;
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

}  // namespace

void roi_align(const RoiAlignShape& s, const float* feature, const float box[4],
               RoiAlignSample* samples, float* out) {
  region_samples(s, box, samples);
  const int per_bin = s.sampling_ratio * s.sampling_ratio;
  const float count = float(std::max(per_bin, 1));
  const long plane = long(s.height) * s.width;
  const int bins = s.pooled_h * s.pooled_w;
  const auto chw_rows = kernels::kernel_table().roi_align->chw_rows;
  if (chw_rows && chw_rows(s, samples, feature, out)) return;
  chw_channels(samples, per_bin, bins, count, feature, s.channels, plane, 0, out);
}

namespace {

// Channels per pass of the plain channels-last body: 64 accumulators (16 xmm, NEON q
// registers) while a bin's samples stream past. A pass covers up to kPassBins bins,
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

// Plain channels c0.. of a region (a vector body's remainder), one at a time.
void hwc_region_tail(const RoiAlignSample* samples, int per_bin, int bins, float count,
                     const float* feature, int channels, int c0, float* out) {
  for (; c0 < channels; ++c0) hwc_block<1>(samples, per_bin, bins, count, feature, channels, c0, out);
}

int hwc_region_plain(const RoiAlignSample* samples, int per_bin, int bins, float count,
                     const float* feature, int channels, float* out) {
  hwc_region(samples, per_bin, bins, count, feature, channels, out);
  return channels;
}

}  // namespace

namespace {

// The plain copy: runs of kRun pixels, each channel's run one cache line read whole, the
// run's channel vectors written whole before the next run.
void channels_last_plain(const float* chw, int channels, long plane, long p0, long p1, int c0,
                         float* hwc) {
  constexpr long kRun = 16;
  for (long x0 = p0; x0 < p1; x0 += kRun) {
    const long run = p1 - x0 < kRun ? p1 - x0 : kRun;
    float* o = hwc + x0 * channels;
    for (int c = c0; c < channels; ++c) {
      const float* row = chw + c * plane + x0;
      for (long x = 0; x < run; ++x) o[x * channels + c] = row[x];
    }
  }
}

int channels_last_all(const float* chw, int channels, long plane, long p0, long p1, float* hwc) {
  channels_last_plain(chw, channels, plane, p0, p1, 0, hwc);
  return channels;
}

}  // namespace

namespace kernels {
const RoiAlignBody kRoiAlignBodyPlain = {"plain", &hwc_region_plain, nullptr, &channels_last_all};
}  // namespace kernels

void roi_align_channels_last(const float* chw, int channels, long plane, long p0, long p1,
                             float* hwc) {
  const int done = kernels::kernel_table().roi_align->channels_last(chw, channels, plane, p0, p1, hwc);
  if (done < channels) channels_last_plain(chw, channels, plane, p0, p1, done, hwc);
}

void roi_align_hwc(const RoiAlignShape& s, const float* feature_hwc, const float box[4],
                   RoiAlignSample* samples, float* out) {
  region_samples(s, box, samples);
  const int per_bin = s.sampling_ratio * s.sampling_ratio;
  const float count = float(std::max(per_bin, 1));
  const int bins = s.pooled_h * s.pooled_w;
  const int done = kernels::kernel_table().roi_align->hwc_region(samples, per_bin, bins, count,
                                                                 feature_hwc, s.channels, out);
  if (done < s.channels) hwc_region_tail(samples, per_bin, bins, count, feature_hwc, s.channels, done, out);
}

}  // namespace lwit
