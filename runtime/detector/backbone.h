// The ResNet-50 body of torchvision's resnet_fpn_backbone (torchvision 0.14, ResNet v1.5:
// stride in the 3x3 conv; FrozenBatchNorm folded into each conv's bias by the converter):
// conv1 7x7/2 + ReLU, maxpool 3x3/2 pad 1, layer1..layer4 = 3, 4, 6, 3 bottlenecks.
// Returns C2..C5 (the outputs of layer1..layer4) for the FPN.
#pragma once

#include "core/arena.h"
#include "detector/conv_weights.h"
#include "lwit/executor.h"
#include "lwit/model_file.h"
#include "lwit/status.h"

namespace lwit {

struct BottleneckWeights {
  ConvWeights conv1, conv2, conv3;
  ConvWeights downsample;  // weight == nullptr when the block has none
  int stride = 1;          // of conv2
};

struct BackboneWeights {
  ConvWeights conv1;
  BottleneckWeights blocks[16];  // layer1 (3), layer2 (4), layer3 (6), layer4 (3), in order
};

constexpr int kBackboneBlocksPerLayer[4] = {3, 4, 6, 3};
constexpr int kBackboneLayerChannels[4] = {256, 512, 1024, 2048};  // C2..C5

// Width of layer `layer`'s bottlenecks (their conv1/conv2 channels), and the channels that
// block `block` of it reads.
constexpr int backbone_block_width(int layer) { return 64 << layer; }
constexpr int backbone_block_in_channels(int layer, int block) {
  return block > 0 ? kBackboneLayerChannels[layer] : layer == 0 ? 64 : kBackboneLayerChannels[layer - 1];
}

// Binds `detector.backbone.body.*`; the error names any missing/mis-shaped tensor.
Status bind_backbone(const ModelFile& model, BackboneWeights* out);

// C2..C5 of one preprocessed image [3, kPad, kPad]: channels 256/512/1024/2048 at strides
// 4/8/16/32 (80/40/20/10 pixels square for kPad = 320).
struct BackboneOutputs {
  float* c[4] = {nullptr, nullptr, nullptr, nullptr};
  int channels[4] = {0, 0, 0, 0};
  int height[4] = {0, 0, 0, 0};
  int width[4] = {0, 0, 0, 0};
};

// The C2..C5 buffers are allocated from `arena` first (in that order, and they stay
// allocated); the temporaries after them are released before returning.
// Needs trunk_plan.h's kBackboneArenaBytes.
Status run_backbone(const BackboneWeights& weights, const float* image, Arena& arena,
                    Executor& executor, BackboneOutputs* out);

}  // namespace lwit
