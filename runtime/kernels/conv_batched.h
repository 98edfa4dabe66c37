// 2-D convolution (conv2d.h semantics) of a batch of equally shaped images as ONE GEMM:
// the columns are every image's output pixels, n = r * out_h * out_w + oy * out_w + ox, so
// small images (the mask head's 14x14 RoIs) still give the micro-kernel long rows of B.
//
//   input:  element (c, r, y, x) at input[c * channel_stride + r * image_stride + y * in_w + x]
//           (both [images][in_c][h][w] and the output layout below can be read back in)
//   output: [out_c][images * out_h * out_w], channel-major: image r's plane of channel o at
//           output + o * images * out_hw + r * out_hw (residual, if any, in the same layout)
//
// Numerics: each output element is exactly conv2d()'s (and reference::conv2d's) for that
// image: the same GEMM (gemm.h contract) with k = (c * kh + ky) * kw + kx and the same B
// values; bit-identical for any thread count and any batch split. Defined in conv2d.cpp,
// which packs a single image as the batch of one.
#pragma once

#include <cstddef>

#include "core/arena.h"
#include "kernels/conv2d.h"
#include "lwit/executor.h"
#include "lwit/status.h"

namespace lwit {

// Scratch bytes conv2d_batched() takes from the arena (released before it returns).
constexpr std::size_t conv2d_batched_scratch_bytes() { return conv2d_scratch_bytes(); }

// output must not alias input, weight, bias or residual. Errors: kInvalidArgument (bad
// shape, strides or null pointer), kWorkspaceTooSmall.
Status conv2d_batched(const Conv2dShape& shape, int images, const float* input, long channel_stride,
                      long image_stride, const float* weight, const Conv2dEpilogue& epilogue,
                      float* output, Arena& scratch, Executor& executor);

}  // namespace lwit
