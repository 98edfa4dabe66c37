// torchvision's RegionProposalNetwork in eval mode (0.14), for one image:
//   head: per pyramid level, 3x3 conv 256 + ReLU, then 1x1 convs to 3 objectness logits
//         and 3 x 4 box deltas (anchor order (y, x, ratio), see anchors.h);
//   filter_proposals: per level the pre_nms_top_n best logits (torch.topk), decode
//         (BoxCoder weights 1, 1, 1, 1), sigmoid, clip to the image (the size BEFORE
//         padding), drop boxes with a side < 1e-3 and scores < score_thresh, NMS per level
//         (batched_nms, IoU 0.7), keep the first post_nms_top_n by score.
#pragma once

#include <cstddef>

#include "core/arena.h"
#include "core/stage_plan.h"
#include "detector/anchors.h"
#include "detector/conv_weights.h"
#include "detector/fpn.h"
#include "detector/trunk_plan.h"
#include "kernels/conv2d.h"
#include "kernels/nms.h"
#include "kernels/winograd_conv3x3.h"
#include "lwit/executor.h"
#include "lwit/model_file.h"
#include "lwit/status.h"

namespace lwit {

constexpr int kMaxProposals = 1000;  // the largest rpn_post_nms_top_n a build accepts
constexpr int kMaxPreNmsTopN = 1000;  // the largest rpn_pre_nms_top_n

struct RpnWeights {
  ConvWeights conv;        // detector.rpn.head.conv.0.0 [256, 256, 3, 3]
  ConvWeights cls_logits;  // detector.rpn.head.cls_logits [3, 256, 1, 1]
  ConvWeights bbox_pred;   // detector.rpn.head.bbox_pred [12, 256, 1, 1]
};

Status bind_rpn(const ModelFile& model, RpnWeights* out);

struct RpnConfig {
  int pre_nms_top_n = 1000;
  int post_nms_top_n = 1000;
  double nms_thresh = 0.7;
  float score_thresh = 0.0f;
  float min_size = 1e-3f;
  float image_h = 300.0f, image_w = 300.0f;  // before padding
};

struct Proposals {
  int count = 0;
  float boxes[kMaxProposals][4];
  float scores[kMaxProposals];  // sigmoid(objectness), decreasing
};

// The head over all levels: objectness[kTotalAnchors] (logits) and deltas[kTotalAnchors][4],
// both in anchor order. Temporaries from `arena`, released before returning.
Status rpn_head(const RpnWeights& weights, const FpnFeatures& features, Arena& arena,
                Executor& executor, float* objectness, float (*deltas)[4]);

// The head's 1x1 objectness and box convs on level `level`'s conv output t [kFpnChannels,
// h, wd] (after its ReLU) into cls [kAnchorsPerLocation, h, wd] and box [4 *
// kAnchorsPerLocation, h, wd], then scattered in anchor order into objectness and deltas
// (permute_and_flatten). Scratch: conv2d_scratch_bytes() from `scratch`.
Status rpn_predict_level(const ConvWeights& cls_logits, const ConvWeights& bbox_pred, int level, int h, int wd,
                         const float* t, float* cls, float* box, Arena& scratch, Executor& executor,
                         float* objectness, float (*deltas)[4]);

// filter_proposals over the head's outputs. Temporaries from `arena`, released.
Status rpn_filter_proposals(const float* objectness, const float (*deltas)[4],
                            const RpnConfig& config, Arena& arena, Proposals* out);

// Head + filter.
Status run_rpn(const RpnWeights& weights, const RpnConfig& config, const FpnFeatures& features,
               Arena& arena, Executor& executor, Proposals* out);

namespace rpn_plan {
using stage_plan::max2;
constexpr std::size_t kLevel0 = std::size_t(fpn_level_size(0)) * fpn_level_size(0);
// The head's 3x3 conv: Winograd F(2,3) on the kWinogradLevels finest levels (80, 40, 20 at
// kPad = 320; faster there than im2col, bench_kernels), its weights transformed once per
// call of rpn_head and kept over the levels; conv2d on the coarser ones. Not F(4,3): its
// rounding reorders the near-tied proposals of a uniform view (test_heads_stages,
// mean_colour: 264 of 1000 rows differ from torchvision's, 10 allowed; F(2,3) and im2col: 0).
constexpr int kWinogradLevels = 3;
constexpr int kWinogradTile = kWinogradTileF2;
constexpr std::size_t kWinogradWeightFloats =
    winograd_weight_floats(kWinogradTile, kFpnChannels, kFpnChannels);
constexpr std::size_t kHeadConvScratch = max2(
    conv2d_scratch_bytes(),
    winograd_conv3x3_transformed_scratch_bytes(kWinogradTile, kFpnChannels, kFpnChannels,
                                               fpn_level_size(0), fpn_level_size(0)));
constexpr std::size_t min_size(std::size_t a, std::size_t b) { return a < b ? a : b; }
// The most candidates the per-level top-n can give (3375 at kPad = 320).
constexpr std::size_t kCandidates =
    min_size(kMaxPreNmsTopN, anchors_in_level(0)) + min_size(kMaxPreNmsTopN, anchors_in_level(1)) +
    min_size(kMaxPreNmsTopN, anchors_in_level(2)) + min_size(kMaxPreNmsTopN, anchors_in_level(3)) +
    min_size(kMaxPreNmsTopN, anchors_in_level(4));

// The memory of each step (core/stage_plan.h). rpn_head: the transformed conv weights,
// kept over the levels, then one level at a time (the finest is the largest) its conv
// output, logits and deltas and its convs' scratch, carved.
using stage_plan::Row;
enum : int { kTransformed, kLevelConv, kLevelLogits, kLevelDeltas, kLevelScratch, kHeadRows };
constexpr Row kHeadRow[kHeadRows] = {
    {sizeof(float) * kWinogradWeightFloats, 0, 1},
    {sizeof(float) * kFpnChannels * kLevel0, 1, 1},
    {sizeof(float) * kAnchorsPerLocation * kLevel0, 1, 1},
    {sizeof(float) * 4 * kAnchorsPerLocation * kLevel0, 1, 1},
    {kHeadConvScratch, 1, 1},
};
// rpn_filter_proposals: the finest level's top-k items, the candidates of every level,
// then batched NMS over them in an arena carved for its worst case.
enum : int { kItems, kBoxes, kScores, kLevels, kKeep, kNms, kFilterRows };
constexpr Row kFilterRow[kFilterRows] = {
    {sizeof(ScoredIndex) * kLevel0 * kAnchorsPerLocation, 0, 1},
    {sizeof(float) * 4 * kCandidates, 0, 1},
    {sizeof(float) * kCandidates, 0, 1},
    {sizeof(int32_t) * kCandidates, 0, 1},
    {sizeof(int64_t) * kCandidates, 0, 1},
    {batched_nms_scratch_bytes(kCandidates, kFpnLevels), 1, 1},
};
// run_rpn: the head's outputs, then the head (step 0) and the filter (step 1).
enum : int { kObjectness, kDeltas, kHead, kFilter, kRows };
constexpr Row kRow[kRows] = {
    {sizeof(float) * kTotalAnchors, 0, 1},
    {sizeof(float) * 4 * kTotalAnchors, 0, 1},
    {stage_plan::peak(kHeadRow), 0, 0},
    {stage_plan::peak(kFilterRow), 1, 1},
};
static_assert(stage_plan::stacked(kHeadRow) && stage_plan::stacked(kFilterRow) && stage_plan::stacked(kRow),
              "rpn_plan: rows not a stack");
}  // namespace rpn_plan

// Arena bytes run_rpn() needs free (all released before it returns).
constexpr std::size_t kRpnArenaBytes = stage_plan::peak(rpn_plan::kRow);

}  // namespace lwit
