#include "detector/int8/int8_trunk.h"

#include <cstdio>
#include <cstring>

#include "detector/backbone.h"
#include "detector/int8/int8_ops.h"
#include "detector/int8/int8_trunk_plan.h"
#include "kernels/pool.h"

namespace lwit {
namespace {

constexpr const char* kBody = "detector.backbone.body";

// Block `b` of `layer` (index in blocks[]), reading what `prev` writes; checks its links.
Status bind_block(const ModelFile& model, int layer, int b, const Int8Layer& prev, Int8BottleneckWeights* w) {
  char name[96];
  const int width = backbone_block_width(layer), channels = kBackboneLayerChannels[layer];
  const int in_c = backbone_block_in_channels(layer, b);
  std::snprintf(name, sizeof(name), "%s.layer%d.%d.conv1", kBody, layer + 1, b);
  LWIT_RETURN_IF_ERROR(bind_int8_layer(model, name, width, in_c, 1, false, &w->conv1));
  std::snprintf(name, sizeof(name), "%s.layer%d.%d.conv2", kBody, layer + 1, b);
  LWIT_RETURN_IF_ERROR(bind_int8_layer(model, name, width, width, 3, false, &w->conv2));
  std::snprintf(name, sizeof(name), "%s.layer%d.%d.conv3", kBody, layer + 1, b);
  LWIT_RETURN_IF_ERROR(bind_int8_layer(model, name, channels, width, 1, true, &w->conv3));
  w->stride = (b == 0 && layer > 0) ? 2 : 1;
  w->has_downsample = b == 0;
  w->downsample = Int8Layer();
  LWIT_RETURN_IF_ERROR(check_int8_link(prev, w->conv1, Int8Link::kInput));
  LWIT_RETURN_IF_ERROR(check_int8_link(w->conv1, w->conv2, Int8Link::kInput));
  LWIT_RETURN_IF_ERROR(check_int8_link(w->conv2, w->conv3, Int8Link::kInput));
  if (!w->has_downsample) return check_int8_link(prev, w->conv3, Int8Link::kResidual);
  std::snprintf(name, sizeof(name), "%s.layer%d.0.downsample.0", kBody, layer + 1);
  LWIT_RETURN_IF_ERROR(bind_int8_layer(model, name, channels, in_c, 1, false, &w->downsample));
  LWIT_RETURN_IF_ERROR(check_int8_link(prev, w->downsample, Int8Link::kInput));
  return check_int8_link(w->downsample, w->conv3, Int8Link::kResidual);
}

// The FPN; c_writer[l]: the layer whose output is C(l+2).
Status bind_fpn_int8(const ModelFile& model, const Int8Layer* const c_writer[4], Int8TrunkWeights* w) {
  char name[96];
  for (int i = 3; i >= 0; --i) {
    std::snprintf(name, sizeof(name), "detector.backbone.fpn.inner_blocks.%d.0", i);
    LWIT_RETURN_IF_ERROR(bind_int8_layer(model, name, kFpnChannels, kBackboneLayerChannels[i], 1, i < 3, &w->inner[i]));
    std::snprintf(name, sizeof(name), "detector.backbone.fpn.layer_blocks.%d.0", i);
    LWIT_RETURN_IF_ERROR(bind_int8_layer(model, name, kFpnChannels, kFpnChannels, 3, false, &w->layer[i]));
    LWIT_RETURN_IF_ERROR(check_int8_link(*c_writer[i], w->inner[i], Int8Link::kInput));
    LWIT_RETURN_IF_ERROR(check_int8_link(w->inner[i], w->layer[i], Int8Link::kInput));
    if (i < 3) {
      LWIT_RETURN_IF_ERROR(check_int8_link(w->inner[i + 1], w->inner[i], Int8Link::kResidual));
      LWIT_RETURN_IF_ERROR(check_int8_link(w->layer[3], w->layer[i], Int8Link::kOutput));
    }
  }
  return Status::Ok();
}

// The buffers of the bottlenecks (int8_trunk_plan.h step 2).
struct BlockBuffers {
  uint8_t* t1;  // conv1 out
  uint8_t* t2;  // conv2 out
  uint8_t* ds;  // downsample out
  int32_t* acc;
};

Status run_block(const Int8BottleneckWeights& w, const uint8_t* x, int in_side, const BlockBuffers& buf,
                 uint8_t* y, Arena& arena, Executor& ex) {
  LWIT_RETURN_IF_ERROR(int8_conv_layer(w.conv1, conv_shape(w.conv1.in_c, in_side, in_side, w.conv1.out_c, 1, 1, 0),
                                       x, true, nullptr, nullptr, buf.t1, arena, ex));
  const Conv2dShape s2 = conv_shape(w.conv2.in_c, in_side, in_side, w.conv2.out_c, 3, w.stride, 1);
  LWIT_RETURN_IF_ERROR(int8_conv_layer(w.conv2, s2, buf.t1, true, nullptr, nullptr, buf.t2, arena, ex));
  const int side = s2.out_h();
  Int8ResidualCodes identity{x, side, side};
  if (w.has_downsample) {
    const Conv2dShape sd = conv_shape(w.downsample.in_c, in_side, in_side, w.downsample.out_c, 1, w.stride, 0);
    LWIT_RETURN_IF_ERROR(int8_conv_layer(w.downsample, sd, x, false, nullptr, nullptr, buf.ds, arena, ex));
    identity.codes = buf.ds;
  }
  return int8_conv_layer(w.conv3, conv_shape(w.conv3.in_c, side, side, w.conv3.out_c, 1, 1, 0), buf.t2, true,
                         &identity, buf.acc, y, arena, ex);
}

Status too_small(const char* what) {
  return Status::Error(StatusCode::kWorkspaceTooSmall, "int8 trunk: arena too small for %s (needs %zu bytes)",
                       what, kInt8TrunkArenaBytes);
}

// Step 1: the image's codes -> conv1 + ReLU -> maxpool into `pooled` (allocated here, kept).
Status run_stem(const Int8Layer& conv1, const float* image, Arena& arena, Executor& ex, uint8_t** pooled,
                const Int8TrunkTaps* taps) {
  const Conv2dShape s = conv_shape(3, kPad, kPad, 64, 7, 2, 3);
  const int side = s.out_h(), pooled_side = pool_out_size(side, 3, 2, 1);
  *pooled = arena.alloc<uint8_t>(std::size_t(64) * pooled_side * pooled_side);
  const ArenaScope scope(arena);
  uint8_t* stem = arena.alloc<uint8_t>(std::size_t(64) * side * side);
  uint8_t* codes = arena.alloc<uint8_t>(std::size_t(3) * kPad * kPad);
  if (arena.failed()) return too_small("the stem");
  int8_quantize(image, long(3) * kPad * kPad, conv1.input, codes, ex);
  LWIT_RETURN_IF_ERROR(int8_conv_layer(conv1, s, codes, true, nullptr, nullptr, stem, arena, ex));
  if (taps && taps->stem) std::memcpy(taps->stem, stem, std::size_t(64) * side * side);
  int8_max_pool(64, side, side, 3, 2, 1, stem, *pooled, ex);
  return Status::Ok();
}

// Step 2: the 16 bottlenecks from the pooled stem into C2..C5.
Status run_blocks(const Int8TrunkWeights& w, const uint8_t* pooled, uint8_t* const c[4], Arena& arena,
                  Executor& ex) {
  const ArenaScope scope(arena);
  const std::size_t s4 = std::size_t(kPad / 4) * (kPad / 4);
  // The downsample output shares io[1]: only block 0 of a layer has one, and it writes
  // its output to io[0] (or C2..C5), never io[1].
  uint8_t* io[2] = {arena.alloc<uint8_t>(256 * s4), arena.alloc<uint8_t>(256 * s4)};
  uint8_t* t1 = arena.alloc<uint8_t>(128 * s4);
  uint8_t* t2 = arena.alloc<uint8_t>(64 * s4);
  const BlockBuffers buf{t1, t2, io[1], arena.alloc<int32_t>(256 * s4)};
  if (arena.failed()) return too_small("the bottleneck buffers");
  const uint8_t* x = pooled;
  int side = kPad / 4, index = 0;
  for (int layer = 0; layer < 4; ++layer) {
    const int blocks = kBackboneBlocksPerLayer[layer];
    for (int b = 0; b < blocks; ++b, ++index) {
      const Int8BottleneckWeights& bw = w.blocks[index];
      uint8_t* y = b == blocks - 1 ? c[layer] : io[b % 2];
      LWIT_RETURN_IF_ERROR(run_block(bw, x, side, buf, y, arena, ex));
      x = y;
      side = (side - 1) / bw.stride + 1;
    }
  }
  return Status::Ok();
}

// Step 3: the FPN from C2..C5 into the pyramid.
Status run_fpn_int8(const Int8TrunkWeights& w, uint8_t* const c[4], Arena& arena, Executor& ex,
                    const Int8Pyramid& out) {
  const ArenaScope scope(arena);
  uint8_t* merged[4];
  for (int l = 0; l < 4; ++l) {
    merged[l] = arena.alloc<uint8_t>(std::size_t(kFpnChannels) * out.height[l] * out.width[l]);
  }
  int32_t* acc = arena.alloc<int32_t>(std::size_t(kFpnChannels) * out.height[0] * out.width[0]);
  if (arena.failed()) return too_small("the FPN's merged maps");
  for (int l = 3; l >= 0; --l) {
    const int h = out.height[l], wd = out.width[l];
    const Int8ResidualCodes top{l < 3 ? merged[l + 1] : nullptr, l < 3 ? out.height[l + 1] : 0,
                                l < 3 ? out.width[l + 1] : 0};
    const Conv2dShape inner = conv_shape(kBackboneLayerChannels[l], h, wd, kFpnChannels, 1, 1, 0);
    LWIT_RETURN_IF_ERROR(
        int8_conv_layer(w.inner[l], inner, c[l], false, l < 3 ? &top : nullptr, acc, merged[l], arena, ex));
    LWIT_RETURN_IF_ERROR(int8_conv_layer(w.layer[l], conv_shape(kFpnChannels, h, wd, kFpnChannels, 3, 1, 1),
                                         merged[l], false, nullptr, nullptr, out.level[l], arena, ex));
  }
  // LastLevelMaxPool: F.max_pool2d(P5, kernel 1, stride 2, padding 0).
  int8_max_pool(kFpnChannels, out.height[3], out.width[3], 1, 2, 0, out.level[3], out.level[4], ex);
  return Status::Ok();
}

}  // namespace

Status bind_int8_trunk(const ModelFile& model, Int8TrunkWeights* out) {
  if (model.meta().quantization != 1) {
    return Status::Error(StatusCode::kBadModel, "int8 trunk: the file's quantization is %u, not 1 (int8)",
                         model.meta().quantization);
  }
  char name[96];
  std::snprintf(name, sizeof(name), "%s.conv1", kBody);
  LWIT_RETURN_IF_ERROR(bind_int8_layer(model, name, 64, 3, 7, false, &out->conv1));
  const Int8Layer* prev = &out->conv1;
  const Int8Layer* c_writer[4] = {};
  int index = 0;
  for (int layer = 0; layer < 4; ++layer) {
    for (int b = 0; b < kBackboneBlocksPerLayer[layer]; ++b, ++index) {
      LWIT_RETURN_IF_ERROR(bind_block(model, layer, b, *prev, &out->blocks[index]));
      prev = &out->blocks[index].conv3;
    }
    c_writer[layer] = prev;
  }
  return bind_fpn_int8(model, c_writer, out);
}

Status run_int8_trunk(const Int8TrunkWeights& w, const float* image, Arena& arena, Executor& ex, Int8Pyramid* out,
                      const Int8TrunkTaps* taps) {
  if (!image || !out) return Status::Error(StatusCode::kInvalidArgument, "int8 trunk: null argument");
  const std::size_t start = arena.mark();
  for (int l = 0; l < kFpnLevels; ++l) {
    out->height[l] = out->width[l] = fpn_level_size(l);
    out->level[l] = arena.alloc<uint8_t>(std::size_t(kFpnChannels) * out->height[l] * out->width[l]);
  }
  out->quantization = w.layer[3].output;
  const std::size_t pyramid_end = arena.mark();
  uint8_t* c[4];
  for (int l = 0; l < 4; ++l) {
    const int side = (kPad / 4) >> l;
    c[l] = arena.alloc<uint8_t>(std::size_t(kBackboneLayerChannels[l]) * side * side);
  }
  Status st = arena.failed() ? too_small("the pyramid and C2..C5") : Status::Ok();
  const std::size_t c_end = arena.mark();
  uint8_t* pooled = nullptr;
  if (st.ok()) st = run_stem(w.conv1, image, arena, ex, &pooled, taps);
  if (st.ok()) st = run_blocks(w, pooled, c, arena, ex);
  arena.release(c_end);
  if (st.ok()) st = run_fpn_int8(w, c, arena, ex, *out);
  if (st.ok() && taps) {
    for (int l = 0; l < 4; ++l) {
      const int side = (kPad / 4) >> l;
      if (taps->c[l]) std::memcpy(taps->c[l], c[l], std::size_t(kBackboneLayerChannels[l]) * side * side);
    }
  }
  arena.release(st.ok() ? pyramid_end : start);
  return st;
}

}  // namespace lwit
