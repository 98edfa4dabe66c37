// The AVX-512 row body of the CHW roi_align() (kernels/roi_align_body.h chw_rows), included
// only by the AVX-512 compilation of kernels/simd/roi_align_body.cpp (built with -mavx512f
// -ffp-contract=off: every multiply and add rounds on its own, in the plain loop's order).
// AVX-512 only: it needs a two-register permute (AVX2 has none). Internal linkage.
#pragma once

#include <immintrin.h>

#include "kernels/roi_align.h"

namespace lwit {
namespace kernels {
namespace roi_align_chw_avx512 {
namespace {

// GCC 12's _mm512_max_epi32 starts from _mm512_undefined_epi32(), which
// -W(maybe-)uninitialized reports as used uninitialized (GCC bug 105593): a false positive.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wuninitialized"
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif

constexpr int kLanes = 16;

// roi_align() on the CHW map, one output row (the pooled_w bins of a ph, one per lane) at
// a time: every sample of the row reads grid rows of the plane (y_low, y_high of each iy),
// and when the region's x coordinates span at most 32 pixels, a lane's four values come
// from two 16-float loads of each row by permutes (instead of scalar loads through the
// table). The values are in[pos] exactly (the positions are decoded from the table and
// checked), summed in roi_align()'s order. Returns false, doing nothing, when the region
// does not qualify (an outside sample, a wide region, pooled_w > 16, grid > 4, more than
// 56 rows of weights).
bool chw_rows(const RoiAlignShape& s, const RoiAlignSample* samples, const float* feature,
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

#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif

}  // namespace
}  // namespace roi_align_chw_avx512
}  // namespace kernels
}  // namespace lwit
