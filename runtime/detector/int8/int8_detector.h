// The int8 detector's flow (SPEC section 8) behind detector.h's calls, for a file with meta
// quantization = 1. Each stage is lwit.int8_reference's simulated_detector:
//
//   detect_proposals(): preprocess (fp32) -> int8 trunk (u8 pyramid, one quantisation) ->
//       the pyramid dequantised, (code - z) * scale in float32, into the fp32 pyramid the
//       box and mask branches read (RoIAlign stays fp32, on those floats) -> the int8 RPN
//       head on the codes (fp32 1x1 convs) -> the fp32 proposal filter;
//   detect_boxes(): fp32 RoIAlign rows ((channel, y, x) order) -> int8 fc6/fc7 -> their
//       codes dequantised (the feature f) -> fp32 box predictor -> the fp32 postprocessing;
//   mask_for() / all_masks(): fp32 mask RoIAlign -> int8 mask head and conv5_mask -> the
//       label's fp32 logits on the dequantised codes -> sigmoid -> the fp32 paste.
//
// Memory: the same contracts as the fp32 calls (detector.h): detect_proposals() keeps the
// image, the fp32 pyramid and the proposals, in that order; detect() keeps the image and
// the pyramid. The u8 pyramid lives only above the kept proposals, until the RPN has run.
// Each call's table below is static_asserted to need no more than the fp32 call's
// constant, so the agent's workspace constants hold for both precisions.
#pragma once

#include <cstddef>
#include <cstdint>

#include "core/stage_plan.h"
#include "detector/detector.h"
#include "detector/int8/int8_box_head.h"
#include "detector/int8/int8_mask_head.h"
#include "detector/int8/int8_rpn.h"
#include "detector/int8/int8_trunk.h"
#include "detector/int8/int8_trunk_plan.h"

namespace lwit {

// The int8 stages' bindings (pointers into the mapped file, and the mask deconvolution's
// per-tap tables): ~27 KB, held apart from DetectorWeights (which points at it).
struct Int8DetectorWeights {
  Int8TrunkWeights trunk;
  Int8RpnWeights rpn;  // its 1x1 convs are fp32
  Int8BoxHeadWeights box_head;
  Int8MaskHeadWeights mask_head;
};

// bind_detector's int8 half: the int8 stages into *int8, the fp32 parts the int8 file keeps
// (box predictor, mask logits) into out->box_head / out->mask_head; out->int8 = int8.
Status bind_int8_detector(const ModelFile& model, DetectorWeights* out, Int8DetectorWeights* int8);

// detect_proposals()'s int8 part, after the image: allocates the fp32 pyramid and the
// proposals (they stay allocated; *proposals_mark is the arena position before the
// proposals), runs the trunk and the RPN; temporaries released. On error the caller
// releases the arena.
Status int8_propose(const DetectorWeights& weights, const float* image, Arena& arena, Executor& executor,
                    FpnFeatures* pyramid, Proposals** proposals, std::size_t* proposals_mark);

// run_box_head()'s int8 counterpart (the same outputs, kept; temporaries released).
Status int8_run_box_head(const DetectorWeights& weights, const FpnFeatures& pyramid, const Proposals& proposals,
                         Arena& arena, Executor& executor, BoxHeadOutputs* out);

// mask_for() and all_masks()'s probabilities for an int8 detector (detector.h's contracts).
Status int8_mask_for(const DetectorWeights& weights, const DetectorContext& context, int index, Arena& arena,
                     Executor& executor, float* probabilities, uint8_t* binary);
// The 28x28 probabilities of the context's context.count detections, one after another,
// into probabilities [count][kMaskSide * kMaskSide]; temporaries (kInt8MaskArenaBytes)
// released.
Status int8_all_mask_probabilities(const DetectorWeights& weights, const DetectorContext& context, Arena& arena,
                                   Executor& executor, float* probabilities);

namespace int8_detector_plan {
using stage_plan::kKept;
using stage_plan::Row;
using stage_plan::peak;
using stage_plan::round_up;
constexpr std::size_t kImage = detector_plan::kImage;
constexpr std::size_t kTrunkTemps = kInt8TrunkArenaBytes - round_up(kInt8PyramidBytes);

// The RPN on the u8 pyramid: the head's outputs, the int8 head (step 0), the filter (1).
constexpr Row kRpnRow[] = {
    {sizeof(float) * kTotalAnchors, 0, 1}, {sizeof(float) * 4 * kTotalAnchors, 0, 1},
    {kInt8RpnHeadArenaBytes, 0, 0}, {peak(rpn_plan::kFilterRow), 1, 1},
};
constexpr std::size_t kRpnBytes = peak(kRpnRow);

// The box head: proposals per pass through fc6 (a multiple of every GEMM body's tile
// height, as roi_heads.h's kRoiChunk = 504 is), fewer than that so that the pooled rows,
// their codes and the int8 GEMM's block stay within the fp32 box head's workspace (1000
// proposals: 3 passes).
constexpr int kInt8RoiChunk = 336;
// Its outputs (kept, run_box_head's), the channels-last pyramid, one pass's pooled rows and
// fc7 codes, RoIAlign (step 0), run_int8_box_head (step 1).
constexpr Row kBoxHeadRow[] = {
    roi_heads_plan::kRow[roi_heads_plan::kFeatures], roi_heads_plan::kRow[roi_heads_plan::kClassLogits],
    roi_heads_plan::kRow[roi_heads_plan::kBoxRegression],
    {sizeof(float) * channels_last_pyramid_floats(), 0, 1},
    {sizeof(float) * kInt8RoiChunk * kBoxHeadInputs, 0, 1},
    {std::size_t(kInt8RoiChunk) * kF, 0, 1},
    {roi_heads_plan::roi_align_tables(kBoxPool), 0, 0},
    {int8_box_head_arena_bytes(kInt8RoiChunk), 1, 1},
};
constexpr std::size_t kBoxHeadTemps = peak(kBoxHeadRow) - round_up(kBoxHeadOutputBytes);

// One detection's mask probabilities: the RoI's codes, its fp32 RoIAlign (step 0); the
// head's second buffer, conv5_mask's taps and the int8 GEMM's block (step 1).
constexpr std::size_t kRoiCodes = std::size_t(kFpnChannels) * kMaskPool * kMaskPool;
constexpr Row kMaskRow[] = {
    {kRoiCodes, 0, 1}, {sizeof(float) * kRoiCodes, 0, 0}, {roi_heads_plan::roi_align_tables(kMaskPool), 0, 0},
    {kRoiCodes, 1, 1}, {4 * kRoiCodes, 1, 1}, {kInt8GemmBlockBytes, 1, 1},
};

// The calls, as detector_plan's tables.
constexpr Row kProposalsRow[] = {
    {kImage, 0, kKept}, {kFpnOutputBytes, 0, kKept}, {sizeof(Proposals), 0, kKept},
    {kInt8PyramidBytes, 0, 1}, {kTrunkTemps, 0, 0}, {kRpnBytes, 1, 1},
};
constexpr Row kBoxesRow[] = {
    {kBoxHeadOutputBytes, 0, 1}, {kBoxHeadTemps, 0, 0}, {kPostprocessArenaBytes, 1, 1},
};
constexpr Row kDetectRow[] = {
    {kImage, 0, kKept}, {kFpnOutputBytes, 0, kKept}, {sizeof(Proposals), 0, 3},
    {kInt8PyramidBytes, 0, 1}, {kTrunkTemps, 0, 0}, {kRpnBytes, 1, 1},
    {kBoxHeadOutputBytes, 2, 3}, {kBoxHeadTemps, 2, 2}, {kPostprocessArenaBytes, 3, 3},
};
// mask_for(): the 28x28 probabilities, the head (step 0), the pasted image (step 1).
constexpr Row kMaskForRow[] = {
    {sizeof(float) * kMaskSide * kMaskSide, 0, 1}, {peak(kMaskRow), 0, 0}, {sizeof(float) * kH * kW, 1, 1},
};
constexpr Row kAllMasksRow[] = {
    {sizeof(float) * kN * kMaskSide * kMaskSide, 0, 1}, {peak(kMaskRow), 0, 0}, {sizeof(float) * kH * kW, 1, 1},
};
static_assert(stage_plan::stacked(kRpnRow) && stage_plan::stacked(kBoxHeadRow) && stage_plan::stacked(kMaskRow) &&
                  stage_plan::stacked(kProposalsRow) && stage_plan::stacked(kBoxesRow) &&
                  stage_plan::stacked(kDetectRow) && stage_plan::stacked(kMaskForRow) &&
                  stage_plan::stacked(kAllMasksRow),
              "int8_detector_plan: rows not a stack");
static_assert(stage_plan::kept(kBoxHeadRow) == kBoxHeadOutputBytes, "the int8 box head keeps run_box_head's outputs");
}  // namespace int8_detector_plan

// The int8 calls' bytes (as detector.h's fp32 constants).
constexpr std::size_t kInt8ViewProposalsBytes = stage_plan::kept(int8_detector_plan::kProposalsRow);
constexpr std::size_t kInt8DetectorProposalsArenaBytes = stage_plan::peak(int8_detector_plan::kProposalsRow);
constexpr std::size_t kInt8DetectorBoxesArenaBytes = stage_plan::peak(int8_detector_plan::kBoxesRow);
constexpr std::size_t kInt8DetectorContextBytes = stage_plan::kept(int8_detector_plan::kDetectRow);
constexpr std::size_t kInt8DetectorArenaBytes = stage_plan::peak(int8_detector_plan::kDetectRow);
constexpr std::size_t kInt8MaskArenaBytes = stage_plan::peak(int8_detector_plan::kMaskRow);
constexpr std::size_t kInt8MaskForArenaBytes = stage_plan::peak(int8_detector_plan::kMaskForRow);
constexpr std::size_t kInt8AllMasksArenaBytes = stage_plan::peak(int8_detector_plan::kAllMasksRow);

// Every int8 call within the fp32 call's constant, and the same bytes kept: the public
// constants (detector.h, lwit/agent.h) cover both precisions.
static_assert(kInt8ViewProposalsBytes == kViewProposalsBytes, "int8 detect_proposals keeps what fp32 keeps");
static_assert(kInt8DetectorContextBytes == kDetectorContextBytes, "int8 detect keeps what fp32 keeps");
static_assert(kInt8DetectorProposalsArenaBytes <= kDetectorProposalsArenaBytes, "int8 detect_proposals fits");
static_assert(kInt8DetectorBoxesArenaBytes <= kDetectorBoxesArenaBytes, "int8 detect_boxes fits");
static_assert(kInt8DetectorArenaBytes <= kDetectorArenaBytes, "int8 detect fits");
static_assert(kInt8MaskForArenaBytes <= kMaskForArenaBytes, "int8 mask_for fits");
static_assert(kInt8AllMasksArenaBytes <= kAllMasksArenaBytes, "int8 all_masks fits");

}  // namespace lwit
