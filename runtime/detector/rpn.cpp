#include "detector/rpn.h"

#include <cmath>

#include "detector/box_coder.h"
#include "kernels/winograd_conv3x3.h"

namespace lwit {
namespace {

// torch.sigmoid's formula.
float sigmoid_like_torch(float x) { return 1.0f / (1.0f + std::exp(-x)); }

int level_offset(int level) {
  int offset = 0;
  for (int l = 0; l < level; ++l) offset += anchors_in_level(l);
  return offset;
}

}  // namespace

Status bind_rpn(const ModelFile& model, RpnWeights* out) {
  LWIT_RETURN_IF_ERROR(bind_conv(model, "detector.rpn.head.conv.0.0", kFpnChannels, kFpnChannels, 3,
                                 &out->conv));
  LWIT_RETURN_IF_ERROR(bind_conv(model, "detector.rpn.head.cls_logits", kAnchorsPerLocation,
                                 kFpnChannels, 1, &out->cls_logits));
  return bind_conv(model, "detector.rpn.head.bbox_pred", 4 * kAnchorsPerLocation, kFpnChannels, 1,
                   &out->bbox_pred);
}

Status rpn_predict_level(const ConvWeights& cls_logits, const ConvWeights& bbox_pred, int level, int h, int wd,
                         const float* t, float* cls, float* box, Arena& scratch, Executor& executor,
                         float* objectness, float (*deltas)[4]) {
  Conv2dEpilogue cls_epilogue;
  cls_epilogue.bias = cls_logits.bias;
  LWIT_RETURN_IF_ERROR(conv2d(conv_shape(kFpnChannels, h, wd, kAnchorsPerLocation, 1, 1, 0), t,
                              cls_logits.weight, cls_epilogue, cls, scratch, executor));
  Conv2dEpilogue box_epilogue;
  box_epilogue.bias = bbox_pred.bias;
  LWIT_RETURN_IF_ERROR(conv2d(conv_shape(kFpnChannels, h, wd, 4 * kAnchorsPerLocation, 1, 1, 0), t,
                              bbox_pred.weight, box_epilogue, box, scratch, executor));
  // permute_and_flatten: [A, H, W] -> (y, x, a); [A * 4, H, W] -> (y, x, a) x 4.
  const int cells = h * wd;
  const int offset = level_offset(level);
  for (int cell = 0; cell < cells; ++cell) {
    for (int a = 0; a < kAnchorsPerLocation; ++a) {
      const int anchor = offset + cell * kAnchorsPerLocation + a;
      objectness[anchor] = cls[a * cells + cell];
      for (int c = 0; c < 4; ++c) deltas[anchor][c] = box[(a * 4 + c) * cells + cell];
    }
  }
  return Status::Ok();
}

namespace {

// One level of the head; `transformed`: the 3x3 conv weights for Winograd.
Status rpn_head_level(const RpnWeights& w, const FpnFeatures& features, int level,
                      const float* transformed, Arena& arena, Executor& executor,
                      float* objectness, float (*deltas)[4]) {
  const int h = features.height[level], wd = features.width[level];
  if (h != fpn_level_size(level) || wd != fpn_level_size(level) || features.level[level] == nullptr) {
    return Status::Error(StatusCode::kInvalidArgument, "rpn: pyramid level %d is %dx%d, expected %dx%d",
                         level, h, wd, fpn_level_size(level), fpn_level_size(level));
  }
  const std::size_t mark = arena.mark();
  const int cells = h * wd;
  float* t = arena.alloc<float>(std::size_t(kFpnChannels) * cells);
  float* cls = arena.alloc<float>(std::size_t(kAnchorsPerLocation) * cells);
  float* box = arena.alloc<float>(std::size_t(4 * kAnchorsPerLocation) * cells);
  Arena scratch = arena.carve(rpn_plan::kHeadRow[rpn_plan::kLevelScratch].bytes);
  if (arena.failed()) {
    arena.release(mark);
    return Status::Error(StatusCode::kWorkspaceTooSmall, "rpn: workspace too small for level %d", level);
  }
  Conv2dEpilogue conv_epilogue;
  conv_epilogue.bias = w.conv.bias;
  conv_epilogue.relu = true;
  const Conv2dShape conv = conv_shape(kFpnChannels, h, wd, kFpnChannels, 3, 1, 1);
  LWIT_RETURN_IF_ERROR(level < rpn_plan::kWinogradLevels
                           ? winograd_conv3x3_transformed(rpn_plan::kWinogradTile, conv, 1,
                                                          features.level[level], transformed,
                                                          conv_epilogue, t, scratch, executor)
                           : conv2d(conv, features.level[level], w.conv.weight, conv_epilogue, t,
                                    scratch, executor));
  LWIT_RETURN_IF_ERROR(rpn_predict_level(w.cls_logits, w.bbox_pred, level, h, wd, t, cls, box, scratch, executor,
                                         objectness, deltas));
  arena.release(mark);
  return Status::Ok();
}

}  // namespace

Status rpn_head(const RpnWeights& w, const FpnFeatures& features, Arena& arena, Executor& executor,
                float* objectness, float (*deltas)[4]) {
  // The 3x3 conv of the rpn_plan::kWinogradLevels finest levels runs Winograd
  // (rpn_plan::kWinogradTile) on weights transformed once for all of them; the coarser
  // levels stay on conv2d.
  const ArenaScope scope(arena);
  float* transformed = arena.alloc<float>(rpn_plan::kWinogradWeightFloats);
  if (!transformed) {
    return Status::Error(StatusCode::kWorkspaceTooSmall, "rpn: workspace too small for the conv weights");
  }
  Status st = winograd_transform_weights(rpn_plan::kWinogradTile, kFpnChannels, kFpnChannels, w.conv.weight,
                                         transformed, executor);
  for (int level = 0; level < kFpnLevels && st.ok(); ++level) {
    st = rpn_head_level(w, features, level, transformed, arena, executor, objectness, deltas);
  }
  return st;
}

Status rpn_filter_proposals(const float* objectness, const float (*deltas)[4],
                            const RpnConfig& config, Arena& arena, Proposals* out) {
  if (config.pre_nms_top_n < 1 || config.pre_nms_top_n > kMaxPreNmsTopN ||
      config.post_nms_top_n < 1 || config.post_nms_top_n > kMaxProposals) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "rpn: pre/post NMS top-n %d/%d outside 1..%d/1..%d", config.pre_nms_top_n,
                         config.post_nms_top_n, kMaxPreNmsTopN, kMaxProposals);
  }
  const ArenaScope scope(arena);
  const int most = int(rpn_plan::kCandidates);
  ScoredIndex* items = arena.alloc<ScoredIndex>(anchors_in_level(0));
  float(*boxes)[4] = reinterpret_cast<float(*)[4]>(arena.alloc<float>(4 * std::size_t(most)));
  float* scores = arena.alloc<float>(most);
  int32_t* levels = arena.alloc<int32_t>(most);
  int64_t* keep = arena.alloc<int64_t>(most);
  Arena nms_scratch = arena.carve(rpn_plan::kFilterRow[rpn_plan::kNms].bytes);
  if (arena.failed()) {
    return Status::Error(StatusCode::kWorkspaceTooSmall, "rpn: workspace too small for proposals");
  }
  AnchorGrid grid;
  make_anchor_grid(&grid);

  // Per level: top-n logits (torch.topk order), decoded, sigmoid, clipped, filtered.
  int count = 0;
  for (int level = 0; level < kFpnLevels; ++level) {
    const int n = anchors_in_level(level);
    const int offset = level_offset(level);
    const int k = config.pre_nms_top_n < n ? config.pre_nms_top_n : n;
    make_scored_indices(objectness + offset, n, items);
    top_k_by_score(items, n, k);
    for (int i = 0; i < k; ++i) {
      const int anchor_index = int(items[i].index);
      float anchor[4], box[4];
      anchor_box(grid, level, anchor_index, anchor);
      decode_box(anchor, deltas[offset + anchor_index], kRpnBoxCoder, box);
      clip_box(box, config.image_h, config.image_w);
      const float score = sigmoid_like_torch(items[i].score);
      if (!box_has_min_size(box, config.min_size)) continue;
      if (!(score >= config.score_thresh)) continue;
      for (int c = 0; c < 4; ++c) boxes[count][c] = box[c];
      scores[count] = score;
      levels[count] = level;
      ++count;
    }
  }
  const int64_t kept = batched_nms(boxes, scores, levels, count, config.nms_thresh, nms_scratch, keep);
  if (kept < 0) {
    return Status::Error(StatusCode::kWorkspaceTooSmall, "rpn: workspace too small for NMS");
  }
  out->count = int(kept < config.post_nms_top_n ? kept : config.post_nms_top_n);
  for (int i = 0; i < out->count; ++i) {
    for (int c = 0; c < 4; ++c) out->boxes[i][c] = boxes[keep[i]][c];
    out->scores[i] = scores[keep[i]];
  }
  return Status::Ok();
}

Status run_rpn(const RpnWeights& weights, const RpnConfig& config, const FpnFeatures& features,
               Arena& arena, Executor& executor, Proposals* out) {
  const ArenaScope scope(arena);
  float* objectness = arena.alloc<float>(kTotalAnchors);
  float(*deltas)[4] = reinterpret_cast<float(*)[4]>(arena.alloc<float>(4 * std::size_t(kTotalAnchors)));
  if (arena.failed()) {
    return Status::Error(StatusCode::kWorkspaceTooSmall, "rpn: workspace too small for the head outputs");
  }
  Status status = rpn_head(weights, features, arena, executor, objectness, deltas);
  if (status.ok()) status = rpn_filter_proposals(objectness, deltas, config, arena, out);
  return status;
}

}  // namespace lwit
