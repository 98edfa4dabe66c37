#include "detector/backbone.h"

#include <cstdio>

#include "detector/trunk_plan.h"
#include "kernels/conv2d.h"
#include "kernels/pool.h"
#include "kernels/winograd_conv3x3.h"
#include "lwit/sizes.h"

namespace lwit {
namespace {

constexpr const char* kBody = "detector.backbone.body";

// One bottleneck of torchvision's ResNet (v1.5):
// y = relu(conv3(relu(conv2(relu(conv1(x))))) + (downsample ? downsample(x) : x)).
struct BlockBuffers {
  float* t1;  // conv1 out
  float* t2;  // conv2 out
  float* ds;  // downsample out
};

// conv2 runs Winograd F(4,3) where it is stride 1 and at most 256 wide (layer1..3; faster
// there than im2col, bench_kernels; layer4's 512-wide 10x10 stays on conv2d). trunk_plan.h
// plans its scratch (the per-call weight transform's included, so a file without the
// transformed weights runs in the same workspace). The converter derives the list of these
// convs from trunk_plan.h's constants (converters/lwit/detector.py).
bool conv2_winograd(const BottleneckWeights& w, const Conv2dShape& s2) {
  return winograd_conv3x3_applies(s2) && w.conv2.in_c <= trunk_plan::kBackboneWinogradMaxWidth;
}

Status run_bottleneck(const BottleneckWeights& w, const float* x, int in_h, int in_w,
                      const BlockBuffers& buf, float* y, Arena& arena, Executor& ex) {
  Conv2dEpilogue relu;
  relu.relu = true;
  relu.bias = w.conv1.bias;
  LWIT_RETURN_IF_ERROR(conv2d(conv_shape(w.conv1.in_c, in_h, in_w, w.conv1.out_c, 1, 1, 0), x,
                              w.conv1.weight, relu, buf.t1, arena, ex));
  const Conv2dShape s2 = conv_shape(w.conv2.in_c, in_h, in_w, w.conv2.out_c, 3, w.stride, 1);
  relu.bias = w.conv2.bias;
  LWIT_RETURN_IF_ERROR(
      conv2_winograd(w, s2)
          ? conv3x3_winograd_f4(w.conv2, s2, buf.t1, relu, buf.t2, arena, ex)
          : conv2d(s2, buf.t1, w.conv2.weight, relu, buf.t2, arena, ex));
  const int oh = s2.out_h(), ow = s2.out_w();
  const float* identity = x;
  if (w.downsample.weight) {
    Conv2dEpilogue plain;
    plain.bias = w.downsample.bias;
    LWIT_RETURN_IF_ERROR(conv2d(conv_shape(w.downsample.in_c, in_h, in_w, w.downsample.out_c, 1,
                                           w.stride, 0),
                                x, w.downsample.weight, plain, buf.ds, arena, ex));
    identity = buf.ds;
  }
  Conv2dEpilogue last;
  last.bias = w.conv3.bias;
  last.residual = identity;
  last.relu = true;
  return conv2d(conv_shape(w.conv3.in_c, oh, ow, w.conv3.out_c, 1, 1, 0), buf.t2, w.conv3.weight,
                last, y, arena, ex);
}

Status too_small(const char* what) {
  return Status::Error(StatusCode::kWorkspaceTooSmall,
                       "backbone: arena too small for %s (needs %zu bytes)", what,
                       kBackboneArenaBytes);
}

}  // namespace

Status bind_backbone(const ModelFile& model, BackboneWeights* out) {
  char name[96];
  std::snprintf(name, sizeof(name), "%s.conv1", kBody);
  LWIT_RETURN_IF_ERROR(bind_conv(model, name, 64, 3, 7, &out->conv1));
  int index = 0;
  for (int layer = 0; layer < 4; ++layer) {
    const int width = backbone_block_width(layer), channels = kBackboneLayerChannels[layer];
    for (int b = 0; b < kBackboneBlocksPerLayer[layer]; ++b, ++index) {
      BottleneckWeights& w = out->blocks[index];
      const int in_c = backbone_block_in_channels(layer, b);
      std::snprintf(name, sizeof(name), "%s.layer%d.%d.conv1", kBody, layer + 1, b);
      LWIT_RETURN_IF_ERROR(bind_conv(model, name, width, in_c, 1, &w.conv1));
      w.stride = (b == 0 && layer > 0) ? 2 : 1;
      std::snprintf(name, sizeof(name), "%s.layer%d.%d.conv2", kBody, layer + 1, b);
      LWIT_RETURN_IF_ERROR(bind_conv(model, name, width, width, 3, &w.conv2));
      if (conv2_winograd(w, conv_shape(width, 1, 1, width, 3, w.stride, 1))) {
        LWIT_RETURN_IF_ERROR(bind_conv_winograd_f4(model, name, &w.conv2));
      }
      std::snprintf(name, sizeof(name), "%s.layer%d.%d.conv3", kBody, layer + 1, b);
      LWIT_RETURN_IF_ERROR(bind_conv(model, name, channels, width, 1, &w.conv3));
      w.downsample = ConvWeights();
      if (b == 0) {
        std::snprintf(name, sizeof(name), "%s.layer%d.0.downsample.0", kBody, layer + 1);
        LWIT_RETURN_IF_ERROR(bind_conv(model, name, channels, in_c, 1, &w.downsample));
      }
    }
  }
  return Status::Ok();
}

Status run_backbone(const BackboneWeights& w, const float* image, Arena& arena, Executor& ex,
                    BackboneOutputs* out) {
  if (!image || !out) return Status::Error(StatusCode::kInvalidArgument, "backbone: null argument");
  // C2..C5 first: they outlive everything below.
  int side = kPad / 4;
  for (int l = 0; l < 4; ++l, side /= 2) {
    out->channels[l] = kBackboneLayerChannels[l];
    out->height[l] = out->width[l] = side;
    out->c[l] = arena.alloc<float>(std::size_t(out->channels[l]) * side * side);
  }
  if (arena.failed()) return too_small("C2..C5");
  const std::size_t temps = arena.mark();

  // Stem: conv1 7x7/2 (+ folded bn1) + ReLU, then maxpool 3x3/2 pad 1.
  const Conv2dShape stem_shape = conv_shape(3, kPad, kPad, 64, 7, 2, 3);
  const int stem_side = stem_shape.out_h();
  const int pooled_side = pool_out_size(stem_side, 3, 2, 1);
  float* pooled = arena.alloc<float>(std::size_t(64) * pooled_side * pooled_side);
  const std::size_t after_pooled = arena.mark();
  float* stem = arena.alloc<float>(std::size_t(64) * stem_side * stem_side);
  if (arena.failed()) return too_small("the stem");
  Conv2dEpilogue relu;
  relu.bias = w.conv1.bias;
  relu.relu = true;
  Status st = conv2d(stem_shape, image, w.conv1.weight, relu, stem, arena, ex);
  if (!st.ok()) return st;
  max_pool2d(64, stem_side, stem_side, 3, 2, 1, stem, pooled, ex);
  arena.release(after_pooled);

  // Bottleneck buffers, sized by the largest block (see trunk_plan.h).
  const std::size_t s4 = std::size_t(kPad / 4) * (kPad / 4);
  // The downsample output shares io[1]: only block 0 of a layer has a downsample, and it
  // writes its output to io[0] (or C2..C5), never io[1].
  float* io[2] = {arena.alloc<float>(256 * s4), arena.alloc<float>(256 * s4)};
  BlockBuffers buf{arena.alloc<float>(128 * s4), arena.alloc<float>(64 * s4), io[1]};
  if (arena.failed()) return too_small("the bottleneck buffers");

  const float* x = pooled;
  int in_side = pooled_side;
  int index = 0;
  for (int layer = 0; layer < 4 && st.ok(); ++layer) {
    const int blocks = kBackboneBlocksPerLayer[layer];
    for (int b = 0; b < blocks && st.ok(); ++b, ++index) {
      const BottleneckWeights& bw = w.blocks[index];
      float* y = b == blocks - 1 ? out->c[layer] : io[b % 2];
      st = run_bottleneck(bw, x, in_side, in_side, buf, y, arena, ex);
      x = y;
      in_side = (in_side - 1) / bw.stride + 1;  // 3x3 pad 1 with the block's stride
    }
  }
  arena.release(temps);
  return st;
}

}  // namespace lwit
