#include "detector/int8/int8_ops.h"

#include <cmath>

#include "kernels/int8/int8_requant.h"
#include "kernels/pool.h"
#include "kernels/upsample.h"

namespace lwit {
namespace {

// The per-channel constants of the residual epilogue, in locals: the u8 stores may alias
// anything, so fields read through pointers would be reloaded at every element.
struct ChannelEpilogue {
  int32_t zr, mr, sr, mult, shift, zo, lo, hi;
  int64_t half;
  uint8_t apply(int32_t acc, uint8_t x) const {
    const int64_t r = ((int64_t(x) - zr) * mr + half) >> sr;
    return int8_detail::requantize(int8_detail::wrap_add(acc, uint32_t(uint64_t(r))), mult, shift, zo, lo, hi);
  }
};

// acc[o, p] + r(R at p's nearest source), requantised; one output channel.
void residual_epilogue(const Int8Layer& l, const Int8Requant& rq, const Int8ResidualCodes& res, int o, int oh,
                       int ow, const int32_t* acc, uint8_t* out) {
  const int32_t sr = l.res_shift[o];
  const ChannelEpilogue e{l.res_input.zero_point, l.res_multiplier[o], sr, l.multiplier[o], l.shift[o],
                          rq.output_zero_point, rq.out_min, rq.out_max, int64_t(1) << (sr - 1)};
  const uint8_t* plane = res.codes + long(o) * res.h * res.w;
  if (res.h == oh && res.w == ow) {  // a bottleneck's identity: element for element
    const long n = long(oh) * ow;
    for (long i = 0; i < n; ++i) out[i] = e.apply(acc[i], plane[i]);
    return;
  }
  const int rw = res.w;
  for (int y = 0; y < oh; ++y) {
    const uint8_t* src = plane + long(upsample_nearest_source(y, res.h, oh)) * rw;
    const int32_t* a = acc + long(y) * ow;
    uint8_t* d = out + long(y) * ow;
    if (ow == 2 * rw) {  // the FPN's top-down step
      for (int x = 0; x < ow; ++x) d[x] = e.apply(a[x], src[x >> 1]);
    } else {
      for (int x = 0; x < ow; ++x) d[x] = e.apply(a[x], src[upsample_nearest_source(x, rw, ow)]);
    }
  }
}

}  // namespace

Status int8_conv_layer(const Int8Layer& l, const Conv2dShape& s, const uint8_t* input, bool relu,
                       const Int8ResidualCodes* residual, int32_t* acc, uint8_t* output, Arena& arena,
                       Executor& ex) {
  if (s.in_c != l.in_c || s.out_c != l.out_c || s.kernel_h != l.kernel_h || s.kernel_w != l.kernel_w ||
      (residual != nullptr) != l.has_residual || (residual && !acc)) {
    return Status::Error(StatusCode::kInvalidArgument, "int8 conv %s: shape or residual does not match the layer",
                         l.name);
  }
  const Int8Requant rq = l.requant(relu);
  Int8Output out;
  if (!residual) {
    out.u8 = output;
    return int8_conv2d(s, input, l.weights, rq, out, arena, ex);
  }
  out.i32 = acc;
  LWIT_RETURN_IF_ERROR(int8_conv2d(s, input, l.weights, rq, out, arena, ex));
  const int oh = s.out_h(), ow = s.out_w();
  const Int8ResidualCodes res = *residual;
  parallel_for(ex, l.out_c, 1, [&](int64_t begin, int64_t end) {
    for (int64_t o = begin; o < end; ++o) {
      const long at = long(o) * oh * ow;
      residual_epilogue(l, rq, res, int(o), oh, ow, acc + at, output + at);
    }
  });
  return Status::Ok();
}

void int8_quantize(const float* x, long count, const Int8Activation& a, uint8_t* codes, Executor& ex) {
  constexpr long kChunk = 4096;
  const double scale = double(a.scale), zp = double(a.zero_point);
  parallel_for(ex, (count + kChunk - 1) / kChunk, 1, [&](int64_t begin, int64_t end) {
    const long stop = end * kChunk < count ? long(end) * kChunk : count;
    for (long i = long(begin) * kChunk; i < stop; ++i) {
      double v = std::nearbyint(double(x[i]) / scale) + zp;
      v = v >= 0.0 ? v : 0.0;  // NaN too
      v = v <= 255.0 ? v : 255.0;
      codes[i] = uint8_t(v);
    }
  });
}

void int8_dequantize(const uint8_t* codes, long count, const Int8Activation& a, float* out, Executor& ex) {
  constexpr long kChunk = 4096;
  const float zp = float(a.zero_point), scale = a.scale;
  parallel_for(ex, (count + kChunk - 1) / kChunk, 1, [&](int64_t begin, int64_t end) {
    const long stop = end * kChunk < count ? long(end) * kChunk : count;
    for (long i = long(begin) * kChunk; i < stop; ++i) out[i] = (float(codes[i]) - zp) * scale;
  });
}

void int8_max_pool(int channels, int in_h, int in_w, int kernel, int stride, int pad, const uint8_t* input,
                   uint8_t* output, Executor& ex) {
  const int oh = pool_out_size(in_h, kernel, stride, pad), ow = pool_out_size(in_w, kernel, stride, pad);
  parallel_for(ex, int64_t(channels) * oh, 8, [&](int64_t begin, int64_t end) {
    for (int64_t row = begin; row < end; ++row) {
      const long c = long(row / oh);
      const int oy = int(row % oh);
      const uint8_t* plane = input + c * in_h * in_w;
      uint8_t* d = output + long(row) * ow;
      for (int ox = 0; ox < ow; ++ox) {
        int best = 0;
        for (int ky = 0; ky < kernel; ++ky) {
          const int iy = oy * stride - pad + ky;
          if (iy < 0 || iy >= in_h) continue;
          for (int kx = 0; kx < kernel; ++kx) {
            const int ix = ox * stride - pad + kx;
            if (ix >= 0 && ix < in_w && plane[long(iy) * in_w + ix] > best) best = plane[long(iy) * in_w + ix];
          }
        }
        d[ox] = uint8_t(best);
      }
    }
  });
}

}  // namespace lwit
