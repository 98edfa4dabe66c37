// torchvision's RoIHeads box branch (0.14, eval) for one image, and the MultiScaleRoIAlign
// both branches use:
//   box_roi_pool: each box goes to one of the pyramid levels '0'..'3' (LevelMapper: k0 4,
//     canonical size 224, eps 1e-6, clamped to levels 2..5) and is RoI-aligned there with
//     spatial scale 1/4..1/32 (the scales torchvision infers from the 300x300 image size),
//     sampling ratio 2, aligned = false;
//   box_head (TwoMLPHead): flatten [256, 7, 7] -> fc6 + ReLU -> fc7 + ReLU  (the feature f);
//   box_predictor (FastRCNNPredictor): cls_score (119) and bbox_pred (119 x 4).
// Proposals are processed in chunks of kRoiChunk so the workspace stays bounded; the FC
// weights are multiplied in place from their layout 1 panels (gemm_prepacked_b).
#pragma once

#include <cstddef>

#include "core/arena.h"
#include "core/stage_plan.h"
#include "detector/fpn.h"
#include "detector/rpn.h"
#include "detector/trunk_plan.h"
#include "kernels/gemm.h"
#include "kernels/roi_align.h"
#include "lwit/executor.h"
#include "lwit/model_file.h"
#include "lwit/sizes.h"
#include "lwit/status.h"

namespace lwit {

constexpr int kRoiLevels = 4;            // '0'..'3' ('pool' is not pooled from)
constexpr int kBoxPool = 7;              // box branch RoIAlign output side
constexpr int kMaskPool = 14;            // mask branch RoIAlign output side
constexpr int kRoiSamplingRatio = 2;
constexpr int kBoxHeadInputs = kFpnChannels * kBoxPool * kBoxPool;  // 12544
// Proposals per box-head pass. Each pass streams the whole 51 MB fc6 weight once (read in
// place from the file, layout 1): fewer passes, less traffic. 504 is a multiple of every
// GEMM body's micro-tile height (avx512 14, avx2 6, plain/neon 8), so only the last pass
// has a short row block, and its pooled features (504 x 12544 floats, 25 MB) keep the heads
// within the trunk's workspace: kDetectorArenaBytes = max(trunk, pyramid + heads) does not
// grow (1000 proposals = 2 passes).
constexpr int kRoiChunk = 504;

struct LinearWeights {
  // [out, in] in the file's layout 1 (FC panels of 32 rows, weights/FORMAT.md), in the
  // mapped file: the B operand of gemm_prepacked_b as it is, nothing packed at run time.
  const float* weight = nullptr;
  const float* bias = nullptr;    // [out]
  int out = 0, in = 0;
};

// Binds `<prefix>.weight` [out, in] (f32, layout 1) and `<prefix>.bias` [out] (f32,
// row-major); the error names the tensor (a row-major weight: "layout 1 (fc-panels-32)
// expected, file has 0 (row-major)").
Status bind_linear(const ModelFile& model, const char* prefix, int out, int in, LinearWeights* w);

struct BoxHeadWeights {
  LinearWeights fc6, fc7;           // detector.roi_heads.box_head.fc6 / fc7
  LinearWeights cls_score, bbox_pred;  // detector.roi_heads.box_predictor.*
};

Status bind_box_head(const ModelFile& model, BoxHeadWeights* out);

// LevelMapper: index 0..3 of the pyramid level a box (image coordinates) is pooled from.
int roi_pyramid_level(const float box[4]);

// MultiScaleRoIAlign of n boxes: out[i] = [256, pooled, pooled] of box i, rows of
// kFpnChannels * pooled^2 floats. Sample tables from `arena` (released).
Status multiscale_roi_align(const FpnFeatures& features, const float (*boxes)[4], int n, int pooled,
                            float* out, Arena& arena, Executor& executor);

// Levels '0'..'3' channels-last ([h, w, 256]), for the many-box RoIAlign of the box branch.
struct ChannelsLastPyramid {
  float* level[kRoiLevels] = {};
};
constexpr std::size_t channels_last_pyramid_floats() {
  return std::size_t(kFpnChannels) * (std::size_t(fpn_level_size(0)) * fpn_level_size(0) +
                                      std::size_t(fpn_level_size(1)) * fpn_level_size(1) +
                                      std::size_t(fpn_level_size(2)) * fpn_level_size(2) +
                                      std::size_t(fpn_level_size(3)) * fpn_level_size(3));
}
// Allocates the copy from `arena` (it stays allocated) and fills it.
Status make_channels_last_pyramid(const FpnFeatures& features, Arena& arena, Executor& executor,
                                  ChannelsLastPyramid* out);
// As multiscale_roi_align (bit-identical), reading the channels-last copy.
Status multiscale_roi_align_hwc(const FpnFeatures& features, const ChannelsLastPyramid& hwc,
                                const float (*boxes)[4], int n, int pooled, float* out, Arena& arena,
                                Executor& executor);

// What the box branch leaves for postprocessing, one row per proposal.
struct BoxHeadOutputs {
  int count = 0;
  float* features = nullptr;        // [count][kF]: TwoMLPHead output (the feature f)
  float* class_logits = nullptr;    // [count][kC]
  float* box_regression = nullptr;  // [count][kC * 4]
};

// The three output arrays for kMaxProposals rows from `arena` (roi_heads_plan's kept rows),
// out->count = count; the arena's failed() says whether they fit.
void allocate_box_head_outputs(int count, Arena& arena, BoxHeadOutputs* out);

// Allocates the three output arrays from `arena` (they stay allocated), then runs the
// box branch over the proposals; temporaries are released before returning.
Status run_box_head(const BoxHeadWeights& weights, const FpnFeatures& features,
                    const Proposals& proposals, Arena& arena, Executor& executor,
                    BoxHeadOutputs* out);

// The box predictor (cls_score, bbox_pred) on rows of TwoMLPHead features [rows][kF] into
// class_logits [rows][kC] and box_regression [rows][kC * 4]; run_box_head's last step.
Status run_box_predictor(const BoxHeadWeights& weights, int rows, const float* features, float* class_logits,
                         float* box_regression, Executor& executor);

// The memory (core/stage_plan.h) of the RoIAlign of many boxes: kSampleTables sample
// tables (taken whatever the thread count); of run_box_head: its outputs (kept), then the
// channels-last pyramid, one chunk's pooled features and fc6 output, and the RoIAlign.
namespace roi_heads_plan {
using stage_plan::Row;
constexpr std::size_t kSampleTables = 16;  // most concurrent RoIAlign sample tables
constexpr std::size_t roi_align_tables(int pooled) {
  return (kSampleTables - 1) * stage_plan::round_up(sizeof(RoiAlignSample) * pooled * pooled * kRoiSamplingRatio *
                                                    kRoiSamplingRatio) +
         sizeof(RoiAlignSample) * pooled * pooled * kRoiSamplingRatio * kRoiSamplingRatio;
}
enum : int { kFeatures, kClassLogits, kBoxRegression, kChannelsLast, kPooled, kHidden, kRoiAlign, kRows };
constexpr Row kRow[kRows] = {
    {sizeof(float) * kMaxProposals * kF, 0, stage_plan::kKept},
    {sizeof(float) * kMaxProposals * kC, 0, stage_plan::kKept},
    {sizeof(float) * kMaxProposals * kC * 4, 0, stage_plan::kKept},
    {sizeof(float) * channels_last_pyramid_floats(), 0, 0},
    {sizeof(float) * kRoiChunk * kBoxHeadInputs, 0, 0},
    {sizeof(float) * kRoiChunk * kF, 0, 0},
    {roi_align_tables(kBoxPool), 0, 0},
};
static_assert(stage_plan::stacked(kRow), "roi_heads_plan: rows not a stack");
}  // namespace roi_heads_plan

// Arena bytes run_box_head() needs: kBoxHeadOutputBytes stay allocated, the rest is released.
constexpr std::size_t kBoxHeadOutputBytes = stage_plan::kept(roi_heads_plan::kRow);
constexpr std::size_t kBoxHeadArenaBytes = stage_plan::peak(roi_heads_plan::kRow);

}  // namespace lwit
