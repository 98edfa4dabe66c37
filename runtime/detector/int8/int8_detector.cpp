#include "detector/int8/int8_detector.h"

#include <cmath>
#include <new>

#include "detector/int8/int8_ops.h"

namespace lwit {

Status bind_int8_detector(const ModelFile& model, DetectorWeights* out, Int8DetectorWeights* int8) {
  // The fp32 stages an int8 file does not run stay empty (*out may be raw memory).
  out->trunk = TrunkWeights();
  out->rpn = RpnWeights();
  out->box_head = BoxHeadWeights();
  out->mask_head = MaskHeadWeights();
  LWIT_RETURN_IF_ERROR(bind_int8_trunk(model, &int8->trunk));
  LWIT_RETURN_IF_ERROR(bind_int8_rpn(model, int8->trunk, &int8->rpn));
  LWIT_RETURN_IF_ERROR(bind_int8_box_head(model, &int8->box_head));
  LWIT_RETURN_IF_ERROR(bind_int8_mask_head(model, &int8->mask_head));
  LWIT_RETURN_IF_ERROR(
      bind_linear(model, "detector.roi_heads.box_predictor.cls_score", kC, kF, &out->box_head.cls_score));
  LWIT_RETURN_IF_ERROR(
      bind_linear(model, "detector.roi_heads.box_predictor.bbox_pred", 4 * kC, kF, &out->box_head.bbox_pred));
  LWIT_RETURN_IF_ERROR(bind_conv(model, "detector.roi_heads.mask_predictor.mask_fcn_logits", kC, kFpnChannels, 1,
                                 &out->mask_head.logits));
  out->int8 = int8;
  return Status::Ok();
}

namespace {

Status too_small(const char* what, std::size_t needs) {
  return Status::Error(StatusCode::kWorkspaceTooSmall, "%s: workspace too small (needs %zu bytes)", what, needs);
}

// The RPN on the u8 pyramid into *out: the int8 head, then the fp32 filter.
Status int8_run_rpn(const DetectorWeights& w, const Int8Pyramid& pyramid, Arena& arena, Executor& ex,
                    Proposals* out) {
  const ArenaScope scope(arena);
  float* objectness = arena.alloc<float>(kTotalAnchors);
  float(*deltas)[4] = reinterpret_cast<float(*)[4]>(arena.alloc<float>(4 * std::size_t(kTotalAnchors)));
  if (arena.failed()) return too_small("int8 rpn", int8_detector_plan::kRpnBytes);
  LWIT_RETURN_IF_ERROR(int8_rpn_head(w.int8->rpn, pyramid, arena, ex, objectness, deltas));
  return rpn_filter_proposals(objectness, deltas, w.rpn_config, arena, out);
}

}  // namespace

Status int8_propose(const DetectorWeights& w, const float* image, Arena& arena, Executor& ex, FpnFeatures* pyramid,
                    Proposals** proposals, std::size_t* proposals_mark) {
  for (int l = 0; l < kFpnLevels; ++l) {
    pyramid->height[l] = pyramid->width[l] = fpn_level_size(l);
    pyramid->level[l] = arena.alloc<float>(std::size_t(kFpnChannels) * pyramid->height[l] * pyramid->width[l]);
  }
  *proposals_mark = arena.mark();
  void* memory = arena.alloc_bytes(sizeof(Proposals));
  if (arena.failed()) return too_small("int8 detect", kInt8DetectorProposalsArenaBytes);
  *proposals = new (memory) Proposals;
  // The u8 pyramid, above the kept buffers, until the RPN has run.
  const ArenaScope scope(arena);
  Int8Pyramid codes;
  LWIT_RETURN_IF_ERROR(run_int8_trunk(w.int8->trunk, image, arena, ex, &codes));
  for (int l = 0; l < kFpnLevels; ++l) {
    const long count = long(kFpnChannels) * codes.height[l] * codes.width[l];
    int8_dequantize(codes.level[l], count, codes.quantization, pyramid->level[l], ex);
  }
  return int8_run_rpn(w, codes, arena, ex, *proposals);
}

Status int8_run_box_head(const DetectorWeights& w, const FpnFeatures& pyramid, const Proposals& proposals,
                         Arena& arena, Executor& ex, BoxHeadOutputs* out) {
  const int n = proposals.count;
  allocate_box_head_outputs(n, arena, out);
  const ArenaScope temporaries(arena);  // the outputs above stay allocated
  ChannelsLastPyramid hwc;
  if (arena.failed()) return too_small("int8 box head", kInt8DetectorBoxesArenaBytes);
  LWIT_RETURN_IF_ERROR(make_channels_last_pyramid(pyramid, arena, ex, &hwc));
  constexpr int kChunk = int8_detector_plan::kInt8RoiChunk;
  float* pooled = arena.alloc<float>(std::size_t(kChunk) * kBoxHeadInputs);
  uint8_t* fc7 = arena.alloc<uint8_t>(std::size_t(kChunk) * kF);
  if (arena.failed()) return too_small("int8 box head", kInt8DetectorBoxesArenaBytes);
  for (int first = 0; first < n; first += kChunk) {
    const int rows = n - first < kChunk ? n - first : kChunk;
    // RoIAlign rows in torch's flatten order (channel, y, x), fc6's input.
    LWIT_RETURN_IF_ERROR(
        multiscale_roi_align_hwc(pyramid, hwc, proposals.boxes + first, rows, kBoxPool, pooled, arena, ex));
    float* f = out->features + std::size_t(first) * kF;
    LWIT_RETURN_IF_ERROR(run_int8_box_head(w.int8->box_head, pooled, rows, arena, ex, fc7, f));
    LWIT_RETURN_IF_ERROR(run_box_predictor(w.box_head, rows, f, out->class_logits + std::size_t(first) * kC,
                                           out->box_regression + std::size_t(first) * kC * 4, ex));
  }
  return Status::Ok();
}

namespace {

constexpr int kPooledPixels = kMaskPool * kMaskPool;

// The label's 1x1 logits conv on conv5_mask's dequantised output, from its GEMM's taps
// (rows (o, dy, dx) x pixels (y, x): int8_mask_head_taps), then torch.sigmoid's formula.
void label_probabilities(const uint8_t* taps, const Int8Activation& q, const ConvWeights& logits, int label,
                         float* probabilities) {
  float value[256];  // each code's dequantised value, as int8_dequantize computes it
  for (int c = 0; c < 256; ++c) value[c] = (float(c) - float(q.zero_point)) * q.scale;
  const float* row = logits.weight + std::size_t(label) * kFpnChannels;
  float acc[kMaskSide * kMaskSide] = {};
  for (int o = 0; o < kFpnChannels; ++o) {
    for (int t = 0; t < 4; ++t) {
      const uint8_t* src = taps + (o * 4 + t) * kPooledPixels;
      float* dst = acc + (t >> 1) * kMaskSide + (t & 1);
      for (int y = 0; y < kMaskPool; ++y) {
        for (int x = 0; x < kMaskPool; ++x) dst[2 * y * kMaskSide + 2 * x] += row[o] * value[src[y * kMaskPool + x]];
      }
    }
  }
  const float bias = logits.bias[label];
  for (int i = 0; i < kMaskSide * kMaskSide; ++i) probabilities[i] = 1.0f / (1.0f + std::exp(-(acc[i] + bias)));
}

// One detection's 28x28 probabilities (int8_detector_plan::kMaskRow); temporaries released.
Status int8_mask_probabilities(const DetectorWeights& w, const FpnFeatures& pyramid, const float box[4], int label,
                               Arena& arena, Executor& ex, float* probabilities) {
  if (label < 0 || label >= kC) {
    return Status::Error(StatusCode::kInvalidArgument, "mask: label %d outside 0..%d", label, kC - 1);
  }
  const Int8MaskHeadWeights& head = w.int8->mask_head;
  const ArenaScope scope(arena);
  constexpr std::size_t kCodes = int8_detector_plan::kRoiCodes;
  uint8_t* a = arena.alloc<uint8_t>(kCodes);
  const std::size_t pooled_mark = arena.mark();
  float* pooled = arena.alloc<float>(kCodes);
  if (arena.failed()) return too_small("int8 mask", kInt8MaskArenaBytes);
  const float(*one_box)[4] = reinterpret_cast<const float(*)[4]>(box);
  LWIT_RETURN_IF_ERROR(multiscale_roi_align(pyramid, one_box, 1, kMaskPool, pooled, arena, ex));
  int8_quantize(pooled, long(kCodes), head.fcn[0].input, a, ex);
  arena.release(pooled_mark);
  uint8_t* b = arena.alloc<uint8_t>(kCodes);
  uint8_t* taps = arena.alloc<uint8_t>(4 * kCodes);
  if (arena.failed()) return too_small("int8 mask", kInt8MaskArenaBytes);
  LWIT_RETURN_IF_ERROR(int8_mask_head_taps(head, a, b, taps, arena, ex));
  label_probabilities(taps, head.deconv.output, w.mask_head.logits, label, probabilities);
  return Status::Ok();
}

}  // namespace

Status int8_mask_for(const DetectorWeights& w, const DetectorContext& context, int index, Arena& arena, Executor& ex,
                     float* probabilities, uint8_t* binary) {
  const ArenaScope scope(arena);
  float* small = arena.alloc<float>(kMaskSide * kMaskSide);
  if (small == nullptr) return too_small("mask", kInt8MaskForArenaBytes);
  LWIT_RETURN_IF_ERROR(
      int8_mask_probabilities(w, context.pyramid, context.boxes[index], context.labels[index], arena, ex, small));
  float* image = arena.alloc<float>(std::size_t(kH) * kW);  // taken either way: the plan's use
  if (image == nullptr) return too_small("mask", kInt8MaskForArenaBytes);
  float* full = probabilities != nullptr ? probabilities : image;
  paste_mask(small, context.boxes[index], kH, kW, full);
  if (binary != nullptr) {
    for (int i = 0; i < kH * kW; ++i) binary[i] = full[i] > w.mask_thresh ? 1 : 0;
  }
  return Status::Ok();
}

Status int8_all_mask_probabilities(const DetectorWeights& w, const DetectorContext& context, Arena& arena,
                                   Executor& ex, float* probabilities) {
  for (int i = 0; i < context.count; ++i) {
    LWIT_RETURN_IF_ERROR(int8_mask_probabilities(w, context.pyramid, context.boxes[i], context.labels[i], arena, ex,
                                                 probabilities + std::size_t(i) * kMaskSide * kMaskSide));
  }
  return Status::Ok();
}

}  // namespace lwit
