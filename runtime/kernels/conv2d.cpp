// conv2d() and conv2d_batched(): one GEMM (gemm_packed.h) whose B panels are packed straight
// from the input by an implicit im2col. A single image is the batch of one, so both share
// the packers below.
#include "kernels/conv2d.h"

#include "kernels/conv_batched.h"
#include "kernels/gemm_body.h"
#include "kernels/gemm_packed.h"

namespace lwit {
namespace {

using gemm_detail::kNr;

// Element (c, r, y, x) of the input is at input[c * channel_stride + r * image_stride +
// y * in_w + x]; GEMM column n = r * out_hw + oy * out_w + ox.
struct Im2col {
  const float* input;
  long channel_stride, image_stride;
  Conv2dShape s;
  int out_w, out_hw;
};

// Implicit im2col: B[k, n] with k = (c * kh + ky) * kw + kx is the input pixel under tap k
// of output pixel n (0 in the padding). A panel's pixels are a few runs along output rows
// of one image; within a run the source is a strided row segment, so for each tap a run is
// a zero prefix, a (strided) copy and a zero suffix.
struct Run {
  int j, length, oy, ox;
  const float* image;
};

// Valid taps [*t0, *t1) of a run of `length` pixels whose first source column is `base`.
inline void clip_run(int base, int length, int stride, int in_w, int* t0, int* t1) {
  int first = 0, end = length;
  if (stride == 1) {
    if (base < 0) first = -base;
    if (in_w - base < end) end = in_w - base;
  } else {
    if (base < 0) first = (-base + stride - 1) / stride;
    const int last = base + (length - 1) * stride;  // source column of the last pixel
    if (last > in_w - 1) end = base > in_w - 1 ? 0 : (in_w - 1 - base) / stride + 1;
  }
  if (first > end) first = end;
  *t0 = first;
  *t1 = end;
}

void pack_im2col(const void* ctx, int k0, int kc, int n0, int cols, float* dst) {
  const Im2col& g = *static_cast<const Im2col*>(ctx);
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
        // Offsets from the row start: base may be negative (left padding), t0 skips it.
        const float* row = run.image + long(c) * g.channel_stride + long(iy) * s.in_w;
        if (s.stride_w == 1) {
          for (int t = t0; t < t1; ++t) out[t] = row[base + t];
        } else {
          for (int t = t0; t < t1; ++t) out[t] = row[base + long(t) * s.stride_w];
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

// 1x1, stride 1, no padding: B is the input itself, an image's pixels contiguous per
// channel, so a panel is at most a few runs split at image boundaries.
void pack_pointwise(const void* ctx, int k0, int kc, int n0, int cols, float* dst) {
  const Im2col& g = *static_cast<const Im2col*>(ctx);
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
         // the dilated kernel fits in the padded input (out_h() alone would round a
         // negative extent up to 1)
         s.in_h + 2 * s.pad_h >= s.dilation_h * (s.kernel_h - 1) + 1 &&
         s.in_w + 2 * s.pad_w >= s.dilation_w * (s.kernel_w - 1) + 1 &&
         // the GEMM's column count is an int
         long(s.out_h()) * s.out_w() * images <= 0x7fffffffL;
}

// The GEMM of `images` images; the arguments are checked by the callers.
Status conv_gemm(const Conv2dShape& s, int images, const float* input, long channel_stride,
                 long image_stride, const float* weight, const Conv2dEpilogue& epilogue,
                 float* output, Arena& scratch, Executor& executor) {
  const int out_hw = s.out_h() * s.out_w();
  const int n = out_hw * images;
  GemmEpilogue ep;
  ep.bias = epilogue.bias;
  ep.bias_axis = epilogue.bias ? BiasAxis::kPerRow : BiasAxis::kNone;
  ep.residual = epilogue.residual;
  ep.ldr = n;
  ep.relu = epilogue.relu;
  const Im2col im{input, channel_stride, image_stride, s, s.out_w(), out_hw};
  const bool pointwise = s.kernel_h == 1 && s.kernel_w == 1 && s.stride_h == 1 &&
                         s.stride_w == 1 && s.pad_h == 0 && s.pad_w == 0;
  gemm_detail::PackB pack;
  pack.pack_panel = pointwise ? &pack_pointwise : &pack_im2col;
  pack.ctx = &im;
  return gemm_detail::gemm_packed(s.out_c, n, s.k_size(), weight, s.k_size(), pack, output, n,
                                  ep, scratch, executor);
}

}  // namespace

Status conv2d(const Conv2dShape& s, const float* input, const float* weight,
              const Conv2dEpilogue& epilogue, float* output, Arena& scratch, Executor& executor) {
  if (!valid(s, 1) || !input || !weight || !output) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "conv2d: bad shape or null pointer (in %dx%dx%d, out_c %d, kernel %dx%d)",
                         s.in_c, s.in_h, s.in_w, s.out_c, s.kernel_h, s.kernel_w);
  }
  const long plane = long(s.in_h) * s.in_w;
  return conv_gemm(s, 1, input, plane, plane * s.in_c, weight, epilogue, output, scratch, executor);
}

Status conv2d_batched(const Conv2dShape& s, int images, const float* input, long channel_stride,
                      long image_stride, const float* weight, const Conv2dEpilogue& epilogue,
                      float* output, Arena& scratch, Executor& executor) {
  if (!valid(s, images) || !input || !weight || !output || channel_stride < 0 || image_stride < 0) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "conv2d_batched: bad shape, stride or null pointer (%d images of %dx%dx%d, "
                         "out_c %d, kernel %dx%d)",
                         images, s.in_c, s.in_h, s.in_w, s.out_c, s.kernel_h, s.kernel_w);
  }
  return conv_gemm(s, images, input, channel_stride, image_stride, weight, epilogue, output,
                   scratch, executor);
}

}  // namespace lwit
