#include "kernels/pool.h"

namespace lwit {
namespace {

// PyTorch's max: a NaN wins and stays. Written without && / || so that it compiles to a
// select (the compares are unpredictable on real data).
inline float max_keep_nan(float best, float v) {
  const bool take = (v > best) | (v != v);
  return take ? v : best;
}

// Output columns done together: the per-row maxima live on the stack.
constexpr int kPoolColumns = 256;

// One output column's window of one input row, left to right (PyTorch's order in a row).
inline float window_max(const float* row, int in_w, int kernel, int x0) {
  const int kx0 = x0 < 0 ? -x0 : 0;
  const int kx1 = x0 + kernel > in_w ? in_w - x0 : kernel;
  float best = row[x0 + kx0];
  for (int kx = kx0 + 1; kx < kx1; ++kx) best = max_keep_nan(best, row[x0 + kx]);
  return best;
}

// hmax[x - x_begin] = window_max of output columns [x_begin, x_end). The stem's interior
// 3-wide windows run as a branch-free loop (vectorised across columns).
void row_max(const float* row, int in_w, int kernel, int stride, int pad, int x_begin,
             int x_end, float* hmax) {
  int x = x_begin;
  if (kernel == 3) {
    for (; x < x_end && x * stride - pad < 0; ++x) hmax[x - x_begin] = window_max(row, in_w, 3, x * stride - pad);
    int interior_end = x;
    while (interior_end < x_end && interior_end * stride - pad + 3 <= in_w) ++interior_end;
    const float* r = row + (x * stride - pad);
    float* h = hmax + (x - x_begin);
    const int n = interior_end - x;
    if (stride == 2) {  // the stem's: a constant stride lets the loop vectorise
      for (int i = 0; i < n; ++i) h[i] = max_keep_nan(max_keep_nan(r[2 * i], r[2 * i + 1]), r[2 * i + 2]);
    } else {
      for (int i = 0; i < n; ++i) {
        const float* ri = r + long(i) * stride;
        h[i] = max_keep_nan(max_keep_nan(ri[0], ri[1]), ri[2]);
      }
    }
    x = interior_end;
  }
  for (; x < x_end; ++x) hmax[x - x_begin] = window_max(row, in_w, kernel, x * stride - pad);
}

}  // namespace

// Separable: each window row's max (left to right), then those maxima top to bottom. That
// is the first maximum in row-major order (ties, e.g. -0 and +0, keep the earlier one) and
// the last NaN, exactly what the window scanned in row-major order gives: bit-identical to
// reference::max_pool2d. Each row's maxima are vectors over the output columns.
void max_pool2d(int channels, int in_h, int in_w, int kernel, int stride, int pad,
                const float* input, float* output, Executor& executor) {
  const int oh = pool_out_size(in_h, kernel, stride, pad);
  const int ow = pool_out_size(in_w, kernel, stride, pad);
  parallel_for(executor, channels, 1, [&](int64_t begin, int64_t end) {
    float hmax[kPoolColumns];
    for (int64_t c = begin; c < end; ++c) {
      const float* plane = input + c * in_h * in_w;
      float* out = output + c * oh * ow;
      for (int y = 0; y < oh; ++y) {
        const int y0 = y * stride - pad;
        const int ky0 = y0 < 0 ? -y0 : 0;
        const int ky1 = y0 + kernel > in_h ? in_h - y0 : kernel;
        float* orow = out + long(y) * ow;
        for (int x_begin = 0; x_begin < ow; x_begin += kPoolColumns) {
          const int x_end = ow - x_begin < kPoolColumns ? ow : x_begin + kPoolColumns;
          const int n = x_end - x_begin;
          row_max(plane + long(y0 + ky0) * in_w, in_w, kernel, stride, pad, x_begin, x_end, orow + x_begin);
          for (int ky = ky0 + 1; ky < ky1; ++ky) {
            row_max(plane + long(y0 + ky) * in_w, in_w, kernel, stride, pad, x_begin, x_end, hmax);
            float* o = orow + x_begin;
            for (int i = 0; i < n; ++i) o[i] = max_keep_nan(o[i], hmax[i]);
          }
        }
      }
    }
  });
}

}  // namespace lwit
