// The int8 detector trunk (issue 14, SPEC section 8): the fp32 preprocessed image,
// quantised with conv1's input quantisation, through the ResNet-50 body and the FPN on u8
// codes, every conv an int8_conv2d: conv1 7x7/2 + ReLU, maxpool 3x3/2 (on the codes), the
// 16 bottlenecks (conv3 adds the block's identity, or its downsample's output, as the
// residual term), the FPN's lateral 1x1 convs (adding the nearest-upsampled coarser merged
// map) and 3x3 layer convs, P6 = max_pool 1x1/2 of P5. The same structure as trunk.h's
// fp32 trunk; the results equal lwit.int8_reference's simulation code for code.
#pragma once

#include <cstdint>

#include "core/arena.h"
#include "detector/fpn.h"
#include "detector/int8/int8_layer.h"
#include "lwit/executor.h"
#include "lwit/model_file.h"
#include "lwit/status.h"

namespace lwit {

struct Int8BottleneckWeights {
  Int8Layer conv1, conv2, conv3;  // conv3 has the residual
  Int8Layer downsample;           // bound only when has_downsample
  bool has_downsample = false;
  int stride = 1;  // of conv2 and the downsample
};

struct Int8TrunkWeights {
  Int8Layer conv1;  // detector.backbone.body.conv1
  Int8BottleneckWeights blocks[16];
  Int8Layer inner[4];  // detector.backbone.fpn.inner_blocks.<i>.0 (0..2 with the residual)
  Int8Layer layer[4];  // detector.backbone.fpn.layer_blocks.<i>.0
};

// Binds the 57 quantised trunk layers of an int8 file (quantization = 1), and checks that
// each activation tensor has one quantisation (check_int8_link); errors name the tensor.
Status bind_int8_trunk(const ModelFile& model, Int8TrunkWeights* out);

// The pyramid as u8 codes, all five levels in one quantisation (the FPN layer convs'
// shared output, which P6 inherits): level l is [kFpnChannels, height[l], width[l]].
struct Int8Pyramid {
  uint8_t* level[kFpnLevels] = {};
  int height[kFpnLevels] = {};
  int width[kFpnLevels] = {};
  Int8Activation quantization;
};

// The u8 codes of the body's stages, for tests: when given, run_int8_trunk copies conv1's
// output (64 x kPad/2 squared) and C2..C5 here.
struct Int8TrunkTaps {
  uint8_t* stem = nullptr;
  uint8_t* c[4] = {};
};

// image: [3, kPad, kPad] from preprocess_frame(). The five levels are allocated from
// `arena` first and STAY allocated (kInt8PyramidBytes, int8_trunk_plan.h); everything else
// is released before returning. The arena needs kInt8TrunkArenaBytes free.
Status run_int8_trunk(const Int8TrunkWeights& weights, const float* image, Arena& arena, Executor& executor,
                      Int8Pyramid* out, const Int8TrunkTaps* taps = nullptr);

}  // namespace lwit
