#include "detector/int8/int8_rpn.h"

#include <cstring>

#include "detector/int8/int8_ops.h"

namespace lwit {
namespace {

Status head_level(const Int8RpnWeights& w, const Int8Pyramid& p, int level, Arena& arena, Executor& ex,
                  float* objectness, float (*deltas)[4], uint8_t* tap) {
  const int h = p.height[level], wd = p.width[level];
  if (h != fpn_level_size(level) || wd != fpn_level_size(level) || p.level[level] == nullptr) {
    return Status::Error(StatusCode::kInvalidArgument, "int8 rpn: pyramid level %d is %dx%d, expected %dx%d", level,
                         h, wd, fpn_level_size(level), fpn_level_size(level));
  }
  const ArenaScope scope(arena);
  const std::size_t cells = std::size_t(h) * wd;
  uint8_t* codes = arena.alloc<uint8_t>(kFpnChannels * cells);
  float* t = arena.alloc<float>(kFpnChannels * cells);
  float* cls = arena.alloc<float>(kAnchorsPerLocation * cells);
  float* box = arena.alloc<float>(4 * kAnchorsPerLocation * cells);
  Arena scratch = arena.carve(int8_rpn_plan::kScratch);
  if (arena.failed()) {
    return Status::Error(StatusCode::kWorkspaceTooSmall, "int8 rpn: workspace too small for level %d (needs %zu bytes)",
                         level, kInt8RpnHeadArenaBytes);
  }
  LWIT_RETURN_IF_ERROR(int8_conv_layer(w.conv, conv_shape(kFpnChannels, h, wd, kFpnChannels, 3, 1, 1), p.level[level],
                                       true, nullptr, nullptr, codes, scratch, ex));
  if (tap) std::memcpy(tap, codes, kFpnChannels * cells);
  int8_dequantize(codes, long(kFpnChannels * cells), w.conv.output, t, ex);
  return rpn_predict_level(w.cls_logits, w.bbox_pred, level, h, wd, t, cls, box, scratch, ex, objectness, deltas);
}

}  // namespace

Status bind_int8_rpn(const ModelFile& model, const Int8TrunkWeights& trunk, Int8RpnWeights* out) {
  LWIT_RETURN_IF_ERROR(
      bind_int8_layer(model, "detector.rpn.head.conv.0.0", kFpnChannels, kFpnChannels, 3, false, &out->conv));
  LWIT_RETURN_IF_ERROR(check_int8_link(trunk.layer[3], out->conv, Int8Link::kInput));
  LWIT_RETURN_IF_ERROR(bind_conv(model, "detector.rpn.head.cls_logits", kAnchorsPerLocation, kFpnChannels, 1,
                                 &out->cls_logits));
  return bind_conv(model, "detector.rpn.head.bbox_pred", 4 * kAnchorsPerLocation, kFpnChannels, 1, &out->bbox_pred);
}

Status int8_rpn_head(const Int8RpnWeights& w, const Int8Pyramid& p, Arena& arena, Executor& ex, float* objectness,
                     float (*deltas)[4], uint8_t* const* conv_codes) {
  if (!objectness || !deltas) return Status::Error(StatusCode::kInvalidArgument, "int8 rpn: null output");
  if (std::memcmp(&p.quantization.scale, &w.conv.input.scale, sizeof(float)) != 0 ||
      p.quantization.zero_point != w.conv.input.zero_point) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "int8 rpn: the pyramid's quantisation (scale %.9g zero point %d) is not the conv's input's",
                         double(p.quantization.scale), p.quantization.zero_point);
  }
  for (int level = 0; level < kFpnLevels; ++level) {
    uint8_t* tap = conv_codes ? conv_codes[level] : nullptr;
    LWIT_RETURN_IF_ERROR(head_level(w, p, level, arena, ex, objectness, deltas, tap));
  }
  return Status::Ok();
}

}  // namespace lwit
