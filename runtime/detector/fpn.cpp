#include "detector/fpn.h"

#include <cstdio>

#include "detector/trunk_plan.h"

#include "kernels/conv2d.h"
#include "kernels/pool.h"
#include "kernels/upsample.h"
#include "kernels/winograd_conv3x3.h"

namespace lwit {

// The layer blocks' 3x3 convs: Winograd F(4,3) where it is faster than im2col at one view
// (bench_kernels BM_Winograd vs BM_Conv3x3Im2col, weights transformed per call): 80, 40 and
// 20 pixels; the 10x10 level stays on conv2d. With the file's transformed weights when
// bound (the converter's detector.WINOGRAD_F4_CONVS), else transformed per call.
// (trunk_plan.h plans the scratch of both, the per-call transform's included.)
static bool fpn_layer_winograd(int level) { return level < trunk_plan::kFpnWinogradLevels; }

Status bind_fpn(const ModelFile& model, FpnWeights* out) {
  char name[96];
  for (int i = 0; i < 4; ++i) {
    std::snprintf(name, sizeof(name), "detector.backbone.fpn.inner_blocks.%d.0", i);
    LWIT_RETURN_IF_ERROR(bind_conv(model, name, kFpnChannels, kBackboneLayerChannels[i], 1, &out->inner[i]));
    std::snprintf(name, sizeof(name), "detector.backbone.fpn.layer_blocks.%d.0", i);
    LWIT_RETURN_IF_ERROR(bind_conv(model, name, kFpnChannels, kFpnChannels, 3, &out->layer[i]));
    if (fpn_layer_winograd(i)) LWIT_RETURN_IF_ERROR(bind_conv_winograd_f4(model, name, &out->layer[i]));
  }
  return Status::Ok();
}

Status run_fpn(const FpnWeights& w, const BackboneOutputs& c, Arena& arena, Executor& ex,
               const FpnFeatures& out) {
  for (int l = 0; l < kFpnLevels; ++l) {
    if (!out.level[l]) return Status::Error(StatusCode::kInvalidArgument, "fpn: level %d has no buffer", l);
  }
  const std::size_t mark = arena.mark();
  // last_inner of each level (the lateral 1x1 conv, then + the upsampled coarser level).
  float* inner[4];
  for (int l = 0; l < 4; ++l) {
    inner[l] = arena.alloc<float>(std::size_t(kFpnChannels) * c.height[l] * c.width[l]);
  }
  if (arena.failed()) {
    arena.release(mark);
    return Status::Error(StatusCode::kWorkspaceTooSmall, "fpn: arena too small for the laterals");
  }
  Status st;
  for (int l = 3; l >= 0 && st.ok(); --l) {
    const int h = c.height[l], wd = c.width[l];
    Conv2dEpilogue bias;
    bias.bias = w.inner[l].bias;
    st = conv2d(conv_shape(c.channels[l], h, wd, kFpnChannels, 1, 1, 0), c.c[l], w.inner[l].weight,
                bias, inner[l], arena, ex);
    if (!st.ok()) break;
    if (l < 3) {
      upsample_nearest_add(kFpnChannels, c.height[l + 1], c.width[l + 1], inner[l + 1], h, wd,
                           inner[l], inner[l], ex);
    }
    bias.bias = w.layer[l].bias;
    const Conv2dShape layer = conv_shape(kFpnChannels, h, wd, kFpnChannels, 3, 1, 1);
    st = fpn_layer_winograd(l)
             ? conv3x3_winograd_f4(w.layer[l], layer, inner[l], bias, out.level[l], arena, ex)
             : conv2d(layer, inner[l], w.layer[l].weight, bias, out.level[l], arena, ex);
  }
  if (st.ok()) {
    // LastLevelMaxPool: F.max_pool2d(P5, kernel 1, stride 2, padding 0).
    max_pool2d(kFpnChannels, c.height[3], c.width[3], 1, 2, 0, out.level[3], out.level[4], ex);
  }
  arena.release(mark);
  return st;
}

}  // namespace lwit
