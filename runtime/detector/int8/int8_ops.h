// The int8 trunk's operations on u8 codes: a quantised layer's convolution (with the
// residual term added into its accumulators), the quantisation of an fp32 image, and the
// max pools (max commutes with the monotonic dequantisation, so they run on the codes).
#pragma once

#include <cstdint>

#include "core/arena.h"
#include "detector/int8/int8_layer.h"
#include "kernels/conv2d.h"
#include "lwit/executor.h"
#include "lwit/status.h"

namespace lwit {

// The residual tensor R of a layer: u8 codes [out_c, h, w] in the layer's res_input
// quantisation; output pixel (y, x) adds R at PyTorch's nearest source (F.interpolate,
// mode "nearest", to the output's size): the pixel itself when the sizes are equal.
struct Int8ResidualCodes {
  const uint8_t* codes = nullptr;
  int h = 0, w = 0;
};

// Layer `l` as the convolution `shape` of the u8 image `input` (l's input quantisation)
// into u8 `output` [out_c, out_h, out_w] (l's output quantisation); relu clamps at real 0.
// With a residual (l.has_residual, `residual` non-null) the int32 accumulators go to `acc`
// (out_c * out_h * out_w) and one pass adds the residual term and requantises; else `acc`
// is unused. Scratch: kInt8GemmBlockBytes from `arena`, released.
Status int8_conv_layer(const Int8Layer& l, const Conv2dShape& shape, const uint8_t* input, bool relu,
                       const Int8ResidualCodes* residual, int32_t* acc, uint8_t* output, Arena& arena,
                       Executor& executor);

// codes = clamp(round_half_even(double(x) / double(a.scale)) + a.zero_point, 0, 255): what
// int8_layers.Activation.quantize computes (NaN gives 0).
void int8_quantize(const float* x, long count, const Int8Activation& a, uint8_t* codes, Executor& executor);

// out = (float(code) - float(a.zero_point)) * a.scale in float32: what
// int8_layers.Activation.dequantize computes.
void int8_dequantize(const uint8_t* codes, long count, const Int8Activation& a, float* out, Executor& executor);

// F.max_pool2d(kernel, stride, pad) of u8 codes [channels, in_h, in_w] (padding never wins).
void int8_max_pool(int channels, int in_h, int in_w, int kernel, int stride, int pad, const uint8_t* input,
                   uint8_t* output, Executor& executor);

}  // namespace lwit
