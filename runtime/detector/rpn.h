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

// filter_proposals over the head's outputs. Temporaries from `arena`, released.
Status rpn_filter_proposals(const float* objectness, const float (*deltas)[4],
                            const RpnConfig& config, Arena& arena, Proposals* out);

// Head + filter.
Status run_rpn(const RpnWeights& weights, const RpnConfig& config, const FpnFeatures& features,
               Arena& arena, Executor& executor, Proposals* out);

namespace rpn_plan {
using trunk_plan::buffer;
using trunk_plan::max2;
constexpr std::size_t kLevel0 = std::size_t(fpn_level_size(0)) * fpn_level_size(0);
constexpr std::size_t kHeadOutputs = buffer(kTotalAnchors) + buffer(4 * std::size_t(kTotalAnchors));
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
constexpr std::size_t kHeadTemps = buffer(kWinogradWeightFloats) + buffer(256 * kLevel0) +
                                   buffer(3 * kLevel0) + buffer(12 * kLevel0) + kHeadConvScratch;
constexpr std::size_t min_size(std::size_t a, std::size_t b) { return a < b ? a : b; }
// The most candidates the per-level top-n can give (3375 at kPad = 320).
constexpr std::size_t kCandidates =
    min_size(kMaxPreNmsTopN, anchors_in_level(0)) + min_size(kMaxPreNmsTopN, anchors_in_level(1)) +
    min_size(kMaxPreNmsTopN, anchors_in_level(2)) + min_size(kMaxPreNmsTopN, anchors_in_level(3)) +
    min_size(kMaxPreNmsTopN, anchors_in_level(4));
constexpr std::size_t kFilterTemps =
    buffer(sizeof(ScoredIndex) / sizeof(float) * kLevel0 * kAnchorsPerLocation) +
    buffer(4 * kCandidates) + buffer(kCandidates) + buffer(kCandidates) +
    buffer(2 * kCandidates) + batched_nms_scratch_bytes(kCandidates, kFpnLevels);
}  // namespace rpn_plan

// Arena bytes run_rpn() needs free (all released before it returns).
constexpr std::size_t kRpnArenaBytes =
    rpn_plan::kHeadOutputs + rpn_plan::max2(rpn_plan::kHeadTemps, rpn_plan::kFilterTemps) + kAlignment;

}  // namespace lwit
