// The AVX2 and AVX-512 bodies of roi_align_hwc(), of the channels-last copy and (AVX-512)
// of the CHW roi_align(), included by kernels/roi_align.cpp only (x86-64 GCC; each body
// compiled for its ISA with a target pragma, run only when kernels::active_isa() says the
// CPU has it). Built with -ffp-contract=off: every multiply and add below rounds on its
// own, in the plain body's order, so all bodies give the same bits.
//
// A channels-last body takes whole vectors of channels and returns how many it did; the
// plain code does the remainder. Per region and per block of kVectors vectors of
// channels, the bins go in groups of one vector's width: each bin's channel vectors
// accumulate in registers (acc = 0; per sample acc += ((w0 v0 + w1 v1) + w2 v2) + w3 v3;
// then acc / count), land in a small bins x channels tile, and the tile is transposed in
// registers into the [channels, bins] output, masked for the last, partial group.
#pragma once

#include <immintrin.h>

#include "kernels/roi_align.h"

namespace lwit {
namespace roi_align_x86 {

// GCC 12's shuffle intrinsics start from _mm512_undefined_ps(), which -W(maybe-)uninitialized
// reports as used uninitialized (GCC bug 105593, fixed in 13): a false positive.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wuninitialized"
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC push_options
#pragma GCC target("avx512f")

namespace avx512 {

constexpr int kLanes = 16;

// r[i][j] -> r[j][i] for a 16 x 16 block.
inline void transpose(__m512 r[16]) {
  __m512 t[16];
  for (int i = 0; i < 8; ++i) {
    t[2 * i] = _mm512_unpacklo_ps(r[2 * i], r[2 * i + 1]);
    t[2 * i + 1] = _mm512_unpackhi_ps(r[2 * i], r[2 * i + 1]);
  }
  // u[4g + k], 128-bit lane l: rows 4g..4g+3 of column 4l + k.
  __m512 u[16];
  for (int g = 0; g < 4; ++g) {
    const __m512d a = _mm512_castps_pd(t[4 * g]), b = _mm512_castps_pd(t[4 * g + 1]);
    const __m512d c = _mm512_castps_pd(t[4 * g + 2]), d = _mm512_castps_pd(t[4 * g + 3]);
    u[4 * g] = _mm512_castpd_ps(_mm512_unpacklo_pd(a, c));
    u[4 * g + 1] = _mm512_castpd_ps(_mm512_unpackhi_pd(a, c));
    u[4 * g + 2] = _mm512_castpd_ps(_mm512_unpacklo_pd(b, d));
    u[4 * g + 3] = _mm512_castpd_ps(_mm512_unpackhi_pd(b, d));
  }
  // Column 4l + k gathers lane l of u[k], u[4 + k], u[8 + k], u[12 + k].
  for (int k = 0; k < 4; ++k) {
    const __m512 v0 = _mm512_shuffle_f32x4(u[k], u[4 + k], 0x44);
    const __m512 v1 = _mm512_shuffle_f32x4(u[k], u[4 + k], 0xEE);
    const __m512 v2 = _mm512_shuffle_f32x4(u[8 + k], u[12 + k], 0x44);
    const __m512 v3 = _mm512_shuffle_f32x4(u[8 + k], u[12 + k], 0xEE);
    r[k] = _mm512_shuffle_f32x4(v0, v2, 0x88);
    r[4 + k] = _mm512_shuffle_f32x4(v0, v2, 0xDD);
    r[8 + k] = _mm512_shuffle_f32x4(v1, v3, 0x88);
    r[12 + k] = _mm512_shuffle_f32x4(v1, v3, 0xDD);
  }
}

// dst[0..n) = src[0..n), written a few lines at a time between other work (so the
// memory writes overlap the next block's arithmetic): the 64-byte lines wholly inside dst
// with streaming stores (no read for ownership, no cache pollution: the box head's pooled
// rows are tens of MB), the partial lines at both ends with ordinary masked stores.
struct Stream {
  const float* src = nullptr;
  float* dst = nullptr;
  long next = 0, body_end = 0, n = 0;

  void start(const float* from, float* to, long count) {
    src = from;
    dst = to;
    n = count;
    long head = long((64 - (reinterpret_cast<unsigned long>(to) & 63)) & 63) / 4;
    if (head > n) head = n;
    if (head > 0) {
      const __mmask16 mask = __mmask16((1u << head) - 1u);
      _mm512_mask_storeu_ps(dst, mask, _mm512_maskz_loadu_ps(mask, src));
    }
    next = head;
    body_end = head + (n - head) / kLanes * kLanes;
  }
  // Up to `lines` more whole lines.
  void step(long lines) {
    const long end = next + lines * kLanes < body_end ? next + lines * kLanes : body_end;
    for (; next < end; next += kLanes) _mm512_stream_ps(dst + next, _mm512_loadu_ps(src + next));
  }
  void finish() {
    step(n);
    if (body_end < n) {
      const __mmask16 mask = __mmask16((1u << (n - body_end)) - 1u);
      _mm512_mask_storeu_ps(dst + body_end, mask, _mm512_maskz_loadu_ps(mask, src + body_end));
    }
    n = body_end = next = 0;
  }
};

// Channels c0 .. c0 + 16 kVectors of one region, into `slab` ([16 kVectors, bins]: the
// output's rows of these channels, contiguous).
// `pending` (the previous block's rows) advances by `lines_per_bin` after each bin.
template <int kVectors>
inline void region_block(const RoiAlignSample* samples, int per_bin, int bins, float count,
                         const float* feature, long channels, int c0, float* slab,
                         Stream* pending, long lines_per_bin) {
  constexpr int kWidth = kVectors * kLanes;
  alignas(64) float tile[kLanes * kWidth];
  // x / count == x * (1 / count) exactly when count is a power of two.
  const bool exact_reciprocal = (per_bin & (per_bin - 1)) == 0;
  const __m512 divisor = _mm512_set1_ps(count), reciprocal = _mm512_set1_ps(1.0f / count);
  const RoiAlignSample* sample = samples;
  const float* base = feature + c0;
  for (int b0 = 0; b0 < bins; b0 += kLanes) {
    const int group = bins - b0 < kLanes ? bins - b0 : kLanes;
    for (int b = 0; b < group; ++b) {
      __m512 acc[kVectors];
      for (int v = 0; v < kVectors; ++v) acc[v] = _mm512_setzero_ps();
      for (int k = 0; k < per_bin; ++k, ++sample) {
        const float* p0 = base + sample->pos[0] * channels;
        const float* p1 = base + sample->pos[1] * channels;
        const float* p2 = base + sample->pos[2] * channels;
        const float* p3 = base + sample->pos[3] * channels;
        const __m512 w0 = _mm512_set1_ps(sample->w[0]), w1 = _mm512_set1_ps(sample->w[1]);
        const __m512 w2 = _mm512_set1_ps(sample->w[2]), w3 = _mm512_set1_ps(sample->w[3]);
        for (int v = 0; v < kVectors; ++v) {
          __m512 s = _mm512_mul_ps(w0, _mm512_loadu_ps(p0 + v * kLanes));
          s = _mm512_add_ps(s, _mm512_mul_ps(w1, _mm512_loadu_ps(p1 + v * kLanes)));
          s = _mm512_add_ps(s, _mm512_mul_ps(w2, _mm512_loadu_ps(p2 + v * kLanes)));
          s = _mm512_add_ps(s, _mm512_mul_ps(w3, _mm512_loadu_ps(p3 + v * kLanes)));
          acc[v] = _mm512_add_ps(acc[v], s);
        }
      }
      for (int v = 0; v < kVectors; ++v) {
        const __m512 mean = exact_reciprocal ? _mm512_mul_ps(acc[v], reciprocal)
                                             : _mm512_div_ps(acc[v], divisor);
        _mm512_store_ps(tile + b * kWidth + v * kLanes, mean);
      }
      pending->step(lines_per_bin);
    }
    const __mmask16 mask = __mmask16((1u << group) - 1u);
    for (int v = 0; v < kVectors; ++v) {
      __m512 r[kLanes];
      for (int b = 0; b < kLanes; ++b) {
        r[b] = b < group ? _mm512_load_ps(tile + b * kWidth + v * kLanes) : _mm512_setzero_ps();
      }
      transpose(r);
      float* o = slab + static_cast<long>(v * kLanes) * bins + b0;
      for (int c = 0; c < kLanes; ++c) _mm512_mask_storeu_ps(o + static_cast<long>(c) * bins, mask, r[c]);
    }
  }
}

// Blocks of kVectors vectors of channels from c0 on; returns the first channel not done.
// Up to kStagedBins bins, a block's rows are put together in one of two buffers and
// streamed out while the next block is computed.
template <int kVectors>
inline int region_blocks(const RoiAlignSample* samples, int per_bin, int bins, float count,
                         const float* feature, int channels, int c0, float* out) {
  constexpr int kWidth = kVectors * kLanes, kStagedBins = 64;
  Stream pending;
  if (bins > kStagedBins) {
    for (; c0 + kWidth <= channels; c0 += kWidth) {
      region_block<kVectors>(samples, per_bin, bins, count, feature, channels, c0,
                             out + static_cast<long>(c0) * bins, &pending, 0);
    }
    return c0;
  }
  alignas(64) float staged[2][kWidth * kStagedBins];
  const long floats = long(kWidth) * bins, lines_per_bin = (floats / kLanes + bins - 1) / bins;
  for (int k = 0; c0 + kWidth <= channels; c0 += kWidth, ++k) {
    region_block<kVectors>(samples, per_bin, bins, count, feature, channels, c0, staged[k & 1],
                           &pending, lines_per_bin);
    pending.finish();
    pending.start(staged[k & 1], out + static_cast<long>(c0) * bins, floats);
  }
  pending.finish();
  return c0;
}

// roi_align() on the CHW map, one output row (the pooled_w bins of a ph, one per lane) at
// a time: every sample of the row reads grid rows of the plane (y_low, y_high of each iy),
// and when the region's x coordinates span at most 32 pixels, a lane's four values come
// from two 16-float loads of each row by permutes (instead of scalar loads through the
// table). The values are in[pos] exactly (the positions are decoded from the table and
// checked), summed in roi_align()'s order. Returns false, doing nothing, when the region
// does not qualify (an outside sample, a wide region, pooled_w > 16, grid > 4, more than
// 56 rows of weights).
inline bool chw_rows(const RoiAlignShape& s, const RoiAlignSample* samples, const float* feature,
                     float* out) {
  // kMaxRows: pooled_h * grid^2 weight rows kept (14 KB), e.g. 14 x 14 bins at ratio 2.
  constexpr int kMaxGrid = 4, kWindow = 2 * kLanes, kMaxRows = 56;
  const int grid = s.sampling_ratio, pooled_w = s.pooled_w, width = s.width;
  if (grid < 1 || grid > kMaxGrid || pooled_w > kLanes || width < 1) return false;
  const int per_bin = grid * grid, bins = s.pooled_h * pooled_w;
  if (s.pooled_h * per_bin > kMaxRows || s.pooled_h * grid > kMaxRows) return false;
  // Per (pw, ix): x_low, x_high; per (ph, iy): y_low, y_high. Every sample must agree.
  alignas(64) int x_low[kMaxGrid][kLanes] = {}, x_high[kMaxGrid][kLanes] = {};
  int x_min = width, x_max = 0;
  for (int i = 0; i < bins * per_bin; ++i) {
    const RoiAlignSample& t = samples[i];
    if (t.w[0] == 0.0f && t.w[1] == 0.0f && t.w[2] == 0.0f && t.w[3] == 0.0f) return false;
    const int ix = i % grid, pw = i / per_bin % pooled_w;
    const int y_low = t.pos[0] / width, y_high = t.pos[2] / width;
    const int xl = t.pos[0] - y_low * width, xh = t.pos[1] - y_low * width;
    if (t.pos[2] != y_high * width + xl || t.pos[3] != y_high * width + xh) return false;
    if (i < pooled_w * per_bin && i / grid % grid == 0) {  // ph 0, iy 0: record x
      x_low[ix][pw] = xl;
      x_high[ix][pw] = xh;
    } else if (x_low[ix][pw] != xl || x_high[ix][pw] != xh) {
      return false;
    }
    x_min = xl < x_min ? xl : x_min;
    x_max = xh > x_max ? xh : x_max;
  }
  if (x_max - x_min >= kWindow) return false;
  __m512i index_low[kMaxGrid], index_high[kMaxGrid];
  const __m512i shift = _mm512_set1_epi32(x_min);
  for (int ix = 0; ix < grid; ++ix) {
    // Unused lanes (pw >= pooled_w) read element x_min - x_min... of no consequence: not stored.
    index_low[ix] = _mm512_max_epi32(_mm512_sub_epi32(_mm512_load_si512(x_low[ix]), shift), _mm512_setzero_si512());
    index_high[ix] = _mm512_max_epi32(_mm512_sub_epi32(_mm512_load_si512(x_high[ix]), shift), _mm512_setzero_si512());
  }
  const int span = width - x_min;  // floats of a row from x_min on
  const __mmask16 first = span >= kLanes ? __mmask16(0xffff) : __mmask16((1u << span) - 1u);
  const __mmask16 second = span >= kWindow ? __mmask16(0xffff)
                           : span > kLanes ? __mmask16((1u << (span - kLanes)) - 1u) : __mmask16(0);
  const __mmask16 lanes = __mmask16((1u << pooled_w) - 1u);
  const bool exact_reciprocal = (per_bin & (per_bin - 1)) == 0;
  const float count = float(per_bin);
  const __m512 divisor = _mm512_set1_ps(count), reciprocal = _mm512_set1_ps(1.0f / count);
  const long plane = long(s.height) * width;
  // Lane pw of w[ph * per_bin + k][j]: weight j of sample (ph, pw, k = iy * grid + ix).
  alignas(64) float w[kMaxRows][4][kLanes] = {};
  long row_low[kMaxRows], row_high[kMaxRows];  // [ph * grid + iy]: offsets of rows y_low, y_high
  for (int ph = 0; ph < s.pooled_h; ++ph) {
    const RoiAlignSample* row = samples + static_cast<long>(ph) * pooled_w * per_bin;
    for (int pw = 0; pw < pooled_w; ++pw) {
      for (int k = 0; k < per_bin; ++k) {
        for (int j = 0; j < 4; ++j) w[ph * per_bin + k][j][pw] = row[pw * per_bin + k].w[j];
      }
    }
    for (int iy = 0; iy < grid; ++iy) {
      row_low[ph * grid + iy] = long(row[iy * grid].pos[0] / width) * width + x_min;
      row_high[ph * grid + iy] = long(row[iy * grid].pos[2] / width) * width + x_min;
    }
  }
  // Channel by channel (its rows of the region stay in L1 across the output rows).
  for (int c = 0; c < s.channels; ++c) {
    const float* in = feature + c * plane;
    for (int ph = 0; ph < s.pooled_h; ++ph) {
      __m512 acc = _mm512_setzero_ps();
      for (int iy = 0; iy < grid; ++iy) {
        const float* low = in + row_low[ph * grid + iy];
        const float* high = in + row_high[ph * grid + iy];
        const __m512 low0 = _mm512_maskz_loadu_ps(first, low), low1 = _mm512_maskz_loadu_ps(second, low + kLanes);
        const __m512 high0 = _mm512_maskz_loadu_ps(first, high), high1 = _mm512_maskz_loadu_ps(second, high + kLanes);
        for (int ix = 0; ix < grid; ++ix) {
          const float (*wk)[kLanes] = w[ph * per_bin + iy * grid + ix];
          const __m512 v0 = _mm512_permutex2var_ps(low0, index_low[ix], low1);
          const __m512 v1 = _mm512_permutex2var_ps(low0, index_high[ix], low1);
          const __m512 v2 = _mm512_permutex2var_ps(high0, index_low[ix], high1);
          const __m512 v3 = _mm512_permutex2var_ps(high0, index_high[ix], high1);
          __m512 sum = _mm512_mul_ps(_mm512_load_ps(wk[0]), v0);
          sum = _mm512_add_ps(sum, _mm512_mul_ps(_mm512_load_ps(wk[1]), v1));
          sum = _mm512_add_ps(sum, _mm512_mul_ps(_mm512_load_ps(wk[2]), v2));
          sum = _mm512_add_ps(sum, _mm512_mul_ps(_mm512_load_ps(wk[3]), v3));
          acc = _mm512_add_ps(acc, sum);
        }
      }
      const __m512 mean = exact_reciprocal ? _mm512_mul_ps(acc, reciprocal) : _mm512_div_ps(acc, divisor);
      _mm512_mask_storeu_ps(out + static_cast<long>(c) * bins + static_cast<long>(ph) * pooled_w, lanes, mean);
    }
  }
  return true;
}

// hwc[p][c] = chw[c][p] for pixels [p0, p1) and whole 16-channel blocks, 16 x 16 at a
// time (masked for a last, partial pixel block); returns the channels done.
inline int channels_last(const float* chw, int channels, long plane, long p0, long p1, float* hwc) {
  const int blocks = channels / kLanes * kLanes;
  for (long p = p0; p < p1; p += kLanes) {
    const int n = p1 - p < kLanes ? int(p1 - p) : kLanes;
    const __mmask16 mask = __mmask16((1u << n) - 1u);
    for (int c = 0; c < blocks; c += kLanes) {
      __m512 r[kLanes];
      for (int i = 0; i < kLanes; ++i) r[i] = _mm512_maskz_loadu_ps(mask, chw + (c + i) * plane + p);
      transpose(r);
      for (int j = 0; j < n; ++j) _mm512_storeu_ps(hwc + (p + j) * channels + c, r[j]);
    }
  }
  return blocks;
}

inline int region(const RoiAlignSample* samples, int per_bin, int bins, float count,
                  const float* feature, int channels, float* out) {
  int c0 = region_blocks<4>(samples, per_bin, bins, count, feature, channels, 0, out);
  c0 = region_blocks<1>(samples, per_bin, bins, count, feature, channels, c0, out);
  _mm_sfence();  // the streaming stores are visible before the caller reports done
  return c0;
}

}  // namespace avx512

#pragma GCC pop_options

#pragma GCC push_options
#pragma GCC target("avx2")

namespace avx2 {

constexpr int kLanes = 8;

// r[i][j] -> r[j][i] for an 8 x 8 block.
inline void transpose(__m256 r[8]) {
  __m256 t[8], u[8];
  for (int i = 0; i < 4; ++i) {
    t[2 * i] = _mm256_unpacklo_ps(r[2 * i], r[2 * i + 1]);
    t[2 * i + 1] = _mm256_unpackhi_ps(r[2 * i], r[2 * i + 1]);
  }
  // u[4g + k], 128-bit lane l: rows 4g..4g+3 of column 4l + k.
  for (int g = 0; g < 2; ++g) {
    u[4 * g] = _mm256_shuffle_ps(t[4 * g], t[4 * g + 2], 0x44);
    u[4 * g + 1] = _mm256_shuffle_ps(t[4 * g], t[4 * g + 2], 0xEE);
    u[4 * g + 2] = _mm256_shuffle_ps(t[4 * g + 1], t[4 * g + 3], 0x44);
    u[4 * g + 3] = _mm256_shuffle_ps(t[4 * g + 1], t[4 * g + 3], 0xEE);
  }
  for (int k = 0; k < 4; ++k) {
    r[k] = _mm256_permute2f128_ps(u[k], u[4 + k], 0x20);
    r[4 + k] = _mm256_permute2f128_ps(u[k], u[4 + k], 0x31);
  }
}

// As avx512::Stream, with 32-byte streaming stores (two per line).
struct Stream {
  const float* src = nullptr;
  float* dst = nullptr;
  long next = 0, body_end = 0, n = 0;

  void start(const float* from, float* to, long count) {
    src = from;
    dst = to;
    n = count;
    long head = long((32 - (reinterpret_cast<unsigned long>(to) & 31)) & 31) / 4;
    if (head > n) head = n;
    for (long i = 0; i < head; ++i) dst[i] = src[i];
    next = head;
    body_end = head + (n - head) / kLanes * kLanes;
  }
  void step(long lines) {
    const long end = next + lines * 2 * kLanes < body_end ? next + lines * 2 * kLanes : body_end;
    for (; next < end; next += kLanes) _mm256_stream_ps(dst + next, _mm256_loadu_ps(src + next));
  }
  void finish() {
    step(n);
    for (long i = body_end; i < n; ++i) dst[i] = src[i];
    n = body_end = next = 0;
  }
};

// As avx512::region_block, 8 lanes.
template <int kVectors>
inline void region_block(const RoiAlignSample* samples, int per_bin, int bins, float count,
                         const float* feature, long channels, int c0, float* slab,
                         Stream* pending, long lines_per_bin) {
  constexpr int kWidth = kVectors * kLanes;
  alignas(32) float tile[kLanes * kWidth];
  const bool exact_reciprocal = (per_bin & (per_bin - 1)) == 0;
  const __m256 divisor = _mm256_set1_ps(count), reciprocal = _mm256_set1_ps(1.0f / count);
  const RoiAlignSample* sample = samples;
  const float* base = feature + c0;
  for (int b0 = 0; b0 < bins; b0 += kLanes) {
    const int group = bins - b0 < kLanes ? bins - b0 : kLanes;
    for (int b = 0; b < group; ++b) {
      __m256 acc[kVectors];
      for (int v = 0; v < kVectors; ++v) acc[v] = _mm256_setzero_ps();
      for (int k = 0; k < per_bin; ++k, ++sample) {
        const float* p0 = base + sample->pos[0] * channels;
        const float* p1 = base + sample->pos[1] * channels;
        const float* p2 = base + sample->pos[2] * channels;
        const float* p3 = base + sample->pos[3] * channels;
        const __m256 w0 = _mm256_set1_ps(sample->w[0]), w1 = _mm256_set1_ps(sample->w[1]);
        const __m256 w2 = _mm256_set1_ps(sample->w[2]), w3 = _mm256_set1_ps(sample->w[3]);
        for (int v = 0; v < kVectors; ++v) {
          __m256 s = _mm256_mul_ps(w0, _mm256_loadu_ps(p0 + v * kLanes));
          s = _mm256_add_ps(s, _mm256_mul_ps(w1, _mm256_loadu_ps(p1 + v * kLanes)));
          s = _mm256_add_ps(s, _mm256_mul_ps(w2, _mm256_loadu_ps(p2 + v * kLanes)));
          s = _mm256_add_ps(s, _mm256_mul_ps(w3, _mm256_loadu_ps(p3 + v * kLanes)));
          acc[v] = _mm256_add_ps(acc[v], s);
        }
      }
      for (int v = 0; v < kVectors; ++v) {
        const __m256 mean = exact_reciprocal ? _mm256_mul_ps(acc[v], reciprocal)
                                             : _mm256_div_ps(acc[v], divisor);
        _mm256_store_ps(tile + b * kWidth + v * kLanes, mean);
      }
      pending->step(lines_per_bin);
    }
    const __m256i mask = _mm256_cmpgt_epi32(_mm256_set1_epi32(group), _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7));
    for (int v = 0; v < kVectors; ++v) {
      __m256 r[kLanes];
      for (int b = 0; b < kLanes; ++b) {
        r[b] = b < group ? _mm256_load_ps(tile + b * kWidth + v * kLanes) : _mm256_setzero_ps();
      }
      transpose(r);
      float* o = slab + static_cast<long>(v * kLanes) * bins + b0;
      for (int c = 0; c < kLanes; ++c) _mm256_maskstore_ps(o + static_cast<long>(c) * bins, mask, r[c]);
    }
  }
}

template <int kVectors>
inline int region_blocks(const RoiAlignSample* samples, int per_bin, int bins, float count,
                         const float* feature, int channels, int c0, float* out) {
  constexpr int kWidth = kVectors * kLanes, kStagedBins = 64;
  Stream pending;
  if (bins > kStagedBins) {
    for (; c0 + kWidth <= channels; c0 += kWidth) {
      region_block<kVectors>(samples, per_bin, bins, count, feature, channels, c0,
                             out + static_cast<long>(c0) * bins, &pending, 0);
    }
    return c0;
  }
  alignas(32) float staged[2][kWidth * kStagedBins];
  const long floats = long(kWidth) * bins, lines_per_bin = (floats / 16 + bins - 1) / bins;
  for (int k = 0; c0 + kWidth <= channels; c0 += kWidth, ++k) {
    region_block<kVectors>(samples, per_bin, bins, count, feature, channels, c0, staged[k & 1],
                           &pending, lines_per_bin);
    pending.finish();
    pending.start(staged[k & 1], out + static_cast<long>(c0) * bins, floats);
  }
  pending.finish();
  return c0;
}

// As avx512::channels_last, 8 x 8 blocks of 8 channels (a last, partial pixel block
// is left to the plain copy: returns the pixel where it starts).
inline long channels_last(const float* chw, int channels, long plane, long p0, long p1, float* hwc) {
  const long whole = p0 + (p1 - p0) / kLanes * kLanes;
  for (long p = p0; p < whole; p += kLanes) {
    for (int c = 0; c + kLanes <= channels; c += kLanes) {
      __m256 r[kLanes];
      for (int i = 0; i < kLanes; ++i) r[i] = _mm256_loadu_ps(chw + (c + i) * plane + p);
      transpose(r);
      for (int j = 0; j < kLanes; ++j) _mm256_storeu_ps(hwc + (p + j) * channels + c, r[j]);
    }
  }
  return whole;
}

// As avx512::region: 64-channel blocks (8 accumulators of the 16 ymm), then 8-channel ones.
inline int region(const RoiAlignSample* samples, int per_bin, int bins, float count,
                  const float* feature, int channels, float* out) {
  int c0 = region_blocks<8>(samples, per_bin, bins, count, feature, channels, 0, out);
  c0 = region_blocks<1>(samples, per_bin, bins, count, feature, channels, c0, out);
  _mm_sfence();
  return c0;
}

}  // namespace avx2

#pragma GCC pop_options
#pragma GCC diagnostic pop

}  // namespace roi_align_x86
}  // namespace lwit
