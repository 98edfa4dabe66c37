#include "kernels/upsample.h"

namespace lwit {

void upsample_nearest_add(int channels, int in_h, int in_w, const float* top, int out_h,
                          int out_w, const float* lateral, float* out, Executor& executor) {
  parallel_for(executor, int64_t(channels) * out_h, 8, [&](int64_t begin, int64_t end) {
    for (int64_t row = begin; row < end; ++row) {
      const int64_t c = row / out_h;
      const int y = int(row % out_h);
      const float* src = top + (c * in_h + upsample_nearest_source(y, in_h, out_h)) * in_w;
      const float* lat = lateral + row * out_w;
      float* dst = out + row * out_w;
      if (out_w == 2 * in_w) {
        for (int x = 0; x < out_w; ++x) dst[x] = lat[x] + src[x >> 1];
      } else {
        for (int x = 0; x < out_w; ++x) dst[x] = lat[x] + src[upsample_nearest_source(x, in_w, out_w)];
      }
    }
  });
}

}  // namespace lwit
