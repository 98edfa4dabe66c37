// The vector bodies of roi_align_hwc() and roi_align_channels_last() (kernels/
// roi_align_body.h): one source over the vector layer, compiled once per vector ISA with
// -ffp-contract=off, so every multiply and add rounds on its own, in the plain body's
// order, and all bodies give the same bits. The AVX-512 unit adds the CHW row body
// (kernels/x86/roi_align_chw_avx512.h: it needs a two-register permute).
//
// Per region and per block of kVectors vectors of channels, the bins go in groups of
// kWidth: each bin's channel vectors accumulate in registers (acc = 0; per sample
// acc += ((w0 v0 + w1 v1) + w2 v2) + w3 v3; then acc / count, written acc * (1 / count)
// only when count is a power of two, where the two are the same number), land in a small
// bins x channels tile, and the tile is transposed in registers into the [channels, bins]
// output, masked for the last, partial group. Up to kStagedBins bins a block's rows are
// put together in one of two buffers and streamed out (non-temporal stores) while the next
// block computes: the box head pools tens of MB that the next GEMM reads from memory anyway.
#include "kernels/simd/vec.h"

#include <cstdint>

#include "kernels/isa_bodies.h"

#if defined(LWIT_SIMD_AVX512)
#include "kernels/x86/roi_align_chw_avx512.h"
#endif

namespace lwit {
namespace kernels {
namespace LWIT_SIMD_NS {
namespace {

using namespace simd;

// 64 channels of a bin in registers: 4 zmm, 8 ymm, 16 NEON q accumulators.
constexpr int kBlockChannels = 64;
constexpr int kLine = 16;  // floats per 64-byte cache line

// dst[0..n) = src[0..n), written a few lines at a time between other work (so the memory
// writes overlap the next block's arithmetic): the vectors wholly inside dst with
// streaming stores, the partial ones at both ends with ordinary masked stores.
struct Stream {
  const float* src = nullptr;
  float* dst = nullptr;
  long next = 0, body_end = 0, n = 0;

  void start(const float* from, float* to, long count) {
    src = from;
    dst = to;
    n = count;
    constexpr unsigned long kBytes = kWidth * sizeof(float);
    long head = long((kBytes - (reinterpret_cast<uintptr_t>(to) & (kBytes - 1))) & (kBytes - 1)) / 4;
    if (head > n) head = n;
    if (head > 0) store_first(dst, load_first(src, int(head)), int(head));
    next = head;
    body_end = head + (n - head) / kWidth * kWidth;
  }
  // Up to `lines` more whole cache lines.
  void step(long lines) {
    const long end = next + lines * kLine < body_end ? next + lines * kLine : body_end;
    for (; next < end; next += kWidth) stream(dst + next, loadu(src + next));
  }
  void finish() {
    step(n);
    if (body_end < n) store_first(dst + body_end, load_first(src + body_end, int(n - body_end)), int(n - body_end));
    n = body_end = next = 0;
  }
};

// Channels c0 .. c0 + kWidth kVectors of one region, into `slab` ([kWidth kVectors, bins]:
// the output's rows of these channels, contiguous). `pending` (the previous block's rows)
// advances by `lines_per_bin` after each bin.
template <int kVectors>
inline void region_block(const RoiAlignSample* samples, int per_bin, int bins, float count,
                         const float* feature, long channels, int c0, float* slab,
                         Stream* pending, long lines_per_bin) {
  constexpr int kBlock = kVectors * kWidth;
  alignas(64) float tile[kWidth * kBlock];
  const bool exact_reciprocal = (per_bin & (per_bin - 1)) == 0;
  const V divisor = set1(count), reciprocal = set1(1.0f / count);
  const RoiAlignSample* sample = samples;
  const float* base = feature + c0;
  for (int b0 = 0; b0 < bins; b0 += kWidth) {
    const int group = bins - b0 < kWidth ? bins - b0 : kWidth;
    for (int b = 0; b < group; ++b) {
      V acc[kVectors];
      for (int v = 0; v < kVectors; ++v) acc[v] = zero();
      for (int k = 0; k < per_bin; ++k, ++sample) {
        const float* p0 = base + sample->pos[0] * channels;
        const float* p1 = base + sample->pos[1] * channels;
        const float* p2 = base + sample->pos[2] * channels;
        const float* p3 = base + sample->pos[3] * channels;
        const V w0 = set1(sample->w[0]), w1 = set1(sample->w[1]);
        const V w2 = set1(sample->w[2]), w3 = set1(sample->w[3]);
        for (int v = 0; v < kVectors; ++v) {
          V s = mul(w0, loadu(p0 + v * kWidth));
          s = add(s, mul(w1, loadu(p1 + v * kWidth)));
          s = add(s, mul(w2, loadu(p2 + v * kWidth)));
          s = add(s, mul(w3, loadu(p3 + v * kWidth)));
          acc[v] = add(acc[v], s);
        }
      }
      for (int v = 0; v < kVectors; ++v) {
        const V mean = exact_reciprocal ? mul(acc[v], reciprocal) : div(acc[v], divisor);
        store(tile + b * kBlock + v * kWidth, mean);
      }
      pending->step(lines_per_bin);
    }
    for (int v = 0; v < kVectors; ++v) {
      V r[kWidth];
      for (int b = 0; b < kWidth; ++b) r[b] = b < group ? load(tile + b * kBlock + v * kWidth) : zero();
      transpose(r);
      float* o = slab + static_cast<long>(v * kWidth) * bins + b0;
      for (int c = 0; c < kWidth; ++c) store_first(o + static_cast<long>(c) * bins, r[c], group);
    }
  }
}

// Blocks of kVectors vectors of channels from c0 on; returns the first channel not done.
template <int kVectors>
inline int region_blocks(const RoiAlignSample* samples, int per_bin, int bins, float count,
                         const float* feature, int channels, int c0, float* out) {
  constexpr int kBlock = kVectors * kWidth, kStagedBins = 64;
  Stream pending;
  if (bins > kStagedBins) {
    for (; c0 + kBlock <= channels; c0 += kBlock) {
      region_block<kVectors>(samples, per_bin, bins, count, feature, channels, c0,
                             out + static_cast<long>(c0) * bins, &pending, 0);
    }
    return c0;
  }
  alignas(64) float staged[2][kBlock * kStagedBins];
  const long floats = long(kBlock) * bins, lines_per_bin = (floats / kLine + bins - 1) / bins;
  for (int k = 0; c0 + kBlock <= channels; c0 += kBlock, ++k) {
    region_block<kVectors>(samples, per_bin, bins, count, feature, channels, c0, staged[k & 1],
                           &pending, lines_per_bin);
    pending.finish();
    pending.start(staged[k & 1], out + static_cast<long>(c0) * bins, floats);
  }
  pending.finish();
  return c0;
}

// 64-channel blocks, then single vectors of channels; the caller does the rest.
int hwc_region(const RoiAlignSample* samples, int per_bin, int bins, float count,
               const float* feature, int channels, float* out) {
  int c0 = region_blocks<kBlockChannels / kWidth>(samples, per_bin, bins, count, feature, channels, 0, out);
  c0 = region_blocks<1>(samples, per_bin, bins, count, feature, channels, c0, out);
  stream_fence();  // the streaming stores are visible before the caller reports done
  return c0;
}

// hwc[p][c] = chw[c][p] for pixels [p0, p1) and whole kWidth-channel blocks, kWidth x kWidth
// at a time (masked for a last, partial pixel block); returns the channels done.
int channels_last(const float* chw, int channels, long plane, long p0, long p1, float* hwc) {
  const int blocks = channels / kWidth * kWidth;
  for (long p = p0; p < p1; p += kWidth) {
    const int n = p1 - p < kWidth ? int(p1 - p) : kWidth;
    for (int c = 0; c < blocks; c += kWidth) {
      V r[kWidth];
      if (n == kWidth) {
        for (int i = 0; i < kWidth; ++i) r[i] = loadu(chw + (c + i) * plane + p);
      } else {
        for (int i = 0; i < kWidth; ++i) r[i] = load_first(chw + (c + i) * plane + p, n);
      }
      transpose(r);
      for (int j = 0; j < n; ++j) storeu(hwc + (p + j) * channels + c, r[j]);
    }
  }
  return blocks;
}

}  // namespace

#if defined(LWIT_SIMD_AVX512)
const RoiAlignBody kRoiAlignBody = {LWIT_SIMD_NAME, &hwc_region, &roi_align_chw_avx512::chw_rows, &channels_last};
#else
const RoiAlignBody kRoiAlignBody = {LWIT_SIMD_NAME, &hwc_region, nullptr, &channels_last};
#endif

}  // namespace LWIT_SIMD_NS
}  // namespace kernels
}  // namespace lwit
