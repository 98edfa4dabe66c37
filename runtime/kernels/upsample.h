// Nearest-neighbour upsampling fused with an add: the FPN top-down step of torchvision's
// FeaturePyramidNetwork:
//   inner_top_down = F.interpolate(last_inner, size=lateral.shape[-2:], mode="nearest")
//   last_inner     = inner_lateral + inner_top_down
// Source index as PyTorch's "nearest" with an explicit size (scale = in / out in float,
// src = min(floor(dst * scale), in - 1)). Exact up to the one float add.
#pragma once

#include <cmath>

#include "lwit/executor.h"

namespace lwit {

// PyTorch's nearest_idx for an explicit output size (upsample_nearest2d, no scale given):
// the source index of output index `dst` along an axis of `in` -> `out` pixels.
inline int upsample_nearest_source(int dst, int in, int out) {
  const float scale = float(in) / float(out);
  const int src = int(std::floor(float(dst) * scale));
  return src < in - 1 ? src : in - 1;
}

// out[c, y, x] = lateral[c, y, x] + top[c, src(y), src(x)].
// top [channels, in_h, in_w]; lateral and out [channels, out_h, out_w]; out may be lateral.
void upsample_nearest_add(int channels, int in_h, int in_w, const float* top, int out_h,
                          int out_w, const float* lateral, float* out, Executor& executor);

}  // namespace lwit
