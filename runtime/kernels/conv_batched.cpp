#include "kernels/conv_batched.h"

#include "kernels/gemm_body.h"
#include "kernels/gemm_packed.h"

namespace lwit {
namespace {

using gemm_detail::kNr;

struct BatchedIm2col {
  const float* input;
  long channel_stride, image_stride;
  Conv2dShape s;
  int out_w, out_hw;
};

// A panel's columns split into runs along one output row of one image.
struct Run {
  int j, length, oy, ox;
  const float* image;
};

// Valid taps [*t0, *t1) of a run of `length` pixels whose first source column is `base`
// (as conv2d.cpp's implicit im2col).
inline void clip_run(int base, int length, int stride, int in_w, int* t0, int* t1) {
  int first = 0, end = length;
  if (stride == 1) {
    if (base < 0) first = -base;
    if (in_w - base < end) end = in_w - base;
  } else {
    if (base < 0) first = (-base + stride - 1) / stride;
    const int last = base + (length - 1) * stride;
    if (last > in_w - 1) end = base > in_w - 1 ? 0 : (in_w - 1 - base) / stride + 1;
  }
  if (first > end) first = end;
  *t0 = first;
  *t1 = end;
}

void pack_batched_im2col(const void* ctx, int k0, int kc, int n0, int cols, float* dst) {
  const BatchedIm2col& g = *static_cast<const BatchedIm2col*>(ctx);
  const Conv2dShape& s = g.s;
  Run runs[kNr];
  int run_count = 0;
  for (int j = 0; j < cols;) {
    const int n = n0 + j, r = n / g.out_hw, p = n % g.out_hw;
    const int oy = p / g.out_w, ox = p % g.out_w;
    const int length = cols - j < g.out_w - ox ? cols - j : g.out_w - ox;
    runs[run_count++] = Run{j, length, oy, ox, g.input + long(r) * g.image_stride};
    j += length;
  }
  const int taps = s.kernel_h * s.kernel_w;
  int c = k0 / taps, ky = (k0 % taps) / s.kernel_w, kx = (k0 % taps) % s.kernel_w;
  for (int k = 0; k < kc; ++k) {
    float* d = dst + long(k) * kNr;
    for (int q = 0; q < run_count; ++q) {
      const Run& run = runs[q];
      float* out = d + run.j;
      const int iy = run.oy * s.stride_h - s.pad_h + ky * s.dilation_h;
      int t0 = 0, t1 = 0;
      if (unsigned(iy) < unsigned(s.in_h)) {
        const int base = run.ox * s.stride_w - s.pad_w + kx * s.dilation_w;
        clip_run(base, run.length, s.stride_w, s.in_w, &t0, &t1);
        const float* src = run.image + long(c) * g.channel_stride + long(iy) * s.in_w + base;
        if (s.stride_w == 1) {
          for (int t = t0; t < t1; ++t) out[t] = src[t];
        } else {
          for (int t = t0; t < t1; ++t) out[t] = src[long(t) * s.stride_w];
        }
      }
      for (int t = 0; t < t0; ++t) out[t] = 0.0f;
      for (int t = t1; t < run.length; ++t) out[t] = 0.0f;
    }
    for (int j = cols; j < kNr; ++j) d[j] = 0.0f;
    if (++kx == s.kernel_w) {
      kx = 0;
      if (++ky == s.kernel_h) {
        ky = 0;
        ++c;
      }
    }
  }
}

// 1x1, stride 1, no padding: an image's pixels are contiguous per channel, so a panel is at
// most a few runs split at image boundaries.
void pack_batched_pointwise(const void* ctx, int k0, int kc, int n0, int cols, float* dst) {
  const BatchedIm2col& g = *static_cast<const BatchedIm2col*>(ctx);
  for (int j = 0; j < cols;) {
    const int n = n0 + j, r = n / g.out_hw, p = n % g.out_hw;
    const int length = cols - j < g.out_hw - p ? cols - j : g.out_hw - p;
    const float* src = g.input + long(r) * g.image_stride + p + long(k0) * g.channel_stride;
    for (int k = 0; k < kc; ++k, src += g.channel_stride) {
      float* d = dst + long(k) * kNr + j;
      for (int t = 0; t < length; ++t) d[t] = src[t];
    }
    j += length;
  }
  for (int k = 0; k < kc; ++k)
    for (int j = cols; j < kNr; ++j) dst[long(k) * kNr + j] = 0.0f;
}

bool valid(const Conv2dShape& s, int images) {
  return images >= 1 && s.in_c >= 1 && s.in_h >= 1 && s.in_w >= 1 && s.out_c >= 1 && s.kernel_h >= 1 &&
         s.kernel_w >= 1 && s.stride_h >= 1 && s.stride_w >= 1 && s.pad_h >= 0 && s.pad_w >= 0 &&
         s.dilation_h >= 1 && s.dilation_w >= 1 &&
         s.in_h + 2 * s.pad_h >= s.dilation_h * (s.kernel_h - 1) + 1 &&
         s.in_w + 2 * s.pad_w >= s.dilation_w * (s.kernel_w - 1) + 1 &&
         // the GEMM's column count is an int
         long(s.out_h()) * s.out_w() * images <= 0x7fffffffL;
}

}  // namespace

Status conv2d_batched(const Conv2dShape& s, int images, const float* input, long channel_stride,
                      long image_stride, const float* weight, const Conv2dEpilogue& epilogue,
                      float* output, Arena& scratch, Executor& executor) {
  if (!valid(s, images) || !input || !weight || !output || channel_stride < 0 || image_stride < 0) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "conv2d_batched: bad shape, stride or null pointer (%d images of %dx%dx%d, "
                         "out_c %d, kernel %dx%d)",
                         images, s.in_c, s.in_h, s.in_w, s.out_c, s.kernel_h, s.kernel_w);
  }
  const int out_hw = s.out_h() * s.out_w();
  const int n = out_hw * images;
  GemmEpilogue ep;
  ep.bias = epilogue.bias;
  ep.bias_axis = epilogue.bias ? BiasAxis::kPerRow : BiasAxis::kNone;
  ep.residual = epilogue.residual;
  ep.ldr = n;
  ep.relu = epilogue.relu;
  const BatchedIm2col im{input, channel_stride, image_stride, s, s.out_w(), out_hw};
  gemm_detail::PackB pack;
  const bool pointwise = s.kernel_h == 1 && s.kernel_w == 1 && s.stride_h == 1 && s.stride_w == 1 &&
                         s.pad_h == 0 && s.pad_w == 0;
  pack.pack_panel = pointwise ? &pack_batched_pointwise : &pack_batched_im2col;
  pack.ctx = &im;
  return gemm_detail::gemm_packed(s.out_c, n, s.k_size(), weight, s.k_size(), pack, output, n, ep,
                                  scratch, executor);
}

}  // namespace lwit
