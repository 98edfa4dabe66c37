#include "kernels/reference/int8_gemm.h"

namespace lwit {
namespace reference {
namespace {

// floor(a / 2^s) by integer division (C++ division truncates toward zero).
int64_t floor_div_pow2(int64_t a, int32_t s) {
  const int64_t d = int64_t(1) << s;
  int64_t q = a / d;
  if (a % d != 0 && a < 0) --q;
  return q;
}

// The exact sum, wrapped to int32 as the bodies' two's-complement sums are.
int32_t wrap32(int64_t v) { return int32_t(uint32_t(uint64_t(v))); }

void store(const Int8Requant& rq, const Int8Output& out, int i, int j, int64_t sum) {
  const int32_t acc = wrap32(sum + (rq.bias ? rq.bias[i] : 0));
  const long at = out.transposed ? long(j) * out.ld + i : long(i) * out.ld + j;
  if (out.u8) {
    out.u8[at] = int8_requantize(acc, rq.multiplier[i], rq.shift[i], rq.output_zero_point,
                                 rq.out_min, rq.out_max);
  } else {
    out.i32[at] = acc;
  }
}

}  // namespace

uint8_t int8_requantize(int32_t acc, int32_t mult, int32_t shift, int32_t zo, int32_t lo,
                        int32_t hi) {
  int64_t v = floor_div_pow2(int64_t(acc) * mult + (int64_t(1) << (shift - 1)), shift) + zo;
  if (v < lo) v = lo;
  if (v > hi) v = hi;
  return uint8_t(v);
}

void int8_gemm(int M, int N, int K, const int8_t* W, int ldw, const uint8_t* X, long k_stride,
               long j_stride, const Int8Requant& rq, const Int8Output& out) {
  for (int i = 0; i < M; ++i)
    for (int j = 0; j < N; ++j) {
      int64_t sum = 0;
      for (int k = 0; k < K; ++k)
        sum += int64_t(W[long(i) * ldw + k]) *
               (int64_t(X[k * k_stride + j * j_stride]) - rq.input_zero_point);
      store(rq, out, i, j, sum);
    }
}

void int8_conv2d(const Conv2dShape& s, const uint8_t* input, const int8_t* W, int ldw,
                 const Int8Requant& rq, const Int8Output& out) {
  const int oh = s.out_h(), ow = s.out_w();
  Int8Output o = out;
  o.ld = long(oh) * ow;
  for (int oc = 0; oc < s.out_c; ++oc)
    for (int y = 0; y < oh; ++y)
      for (int x = 0; x < ow; ++x) {
        int64_t sum = 0;
        for (int c = 0; c < s.in_c; ++c)
          for (int ky = 0; ky < s.kernel_h; ++ky)
            for (int kx = 0; kx < s.kernel_w; ++kx) {
              const int iy = y * s.stride_h - s.pad_h + ky * s.dilation_h;
              const int ix = x * s.stride_w - s.pad_w + kx * s.dilation_w;
              if (iy < 0 || iy >= s.in_h || ix < 0 || ix >= s.in_w) continue;
              const int k = (c * s.kernel_h + ky) * s.kernel_w + kx;
              sum += int64_t(W[long(oc) * ldw + k]) *
                     (int64_t(input[(long(c) * s.in_h + iy) * s.in_w + ix]) - rq.input_zero_point);
            }
        store(rq, o, oc, y * ow + x, sum);
      }
}

}  // namespace reference
}  // namespace lwit
