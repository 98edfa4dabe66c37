// The whole detector of SPEC section 2 (torchvision maskrcnn_resnet50_fpn, 0.14, eval, with
// num_classes 119, min/max size 300, 32 detections per image) for one 300x300 RGB8 view:
//
//   detect():   preprocess -> ResNet-50 + FPN (trunk.h) -> RPN (rpn.h) -> box branch
//               (roi_heads.h) -> postprocess_detections (postprocess.h) -> ViewDetections.
//               The view's pyramid stays allocated in the arena, with the detections'
//               boxes and labels in a DetectorContext, so that ...
//   mask_for(): ... the mask of any one detection can be computed later (the agent needs
//               only the selected centre-view detection's mask; SPEC section 2);
//   all_masks(): every detection's mask, the mask head batched (mask_batch.h).
//
// Memory: everything comes from the caller's arena; nothing touches the heap. The byte
// counts below are exact (detector_plan, test_detector_plan) from a kAlignment-aligned
// arena position (add kAlignment for any other). detect()
// needs kDetectorArenaBytes free and leaves kDetectorContextBytes of them allocated (the
// preprocessed image and the pyramid, in that order, from the arena's position at the
// call); release them with arena.release(context.arena_mark) when the context is done.
// mask_for() needs kMaskForArenaBytes free and releases them before returning; all_masks()
// kAllMasksArenaBytes.
//
// Numerics (how close to torchvision, and why): RoIAlign, the LevelMapper, the anchors, NMS
// and the box arithmetic round exactly as torchvision's float32 CPU code (these files are
// compiled without FMA contraction, as torch is). Orders follow torch 1.13: top-k and the
// final sort of batched_nms use std::nth_element / std::sort over (score, index) pairs as
// torch does (the same ties as torch with libstdc++), nms() visits ties by index (its
// stable sort). exp / log2 / softmax may differ from torch's vectorised versions in the
// last bit, the dense layers by summation order (~1e-6 relative), the pasted mask's
// bilinear weights by < 2e-6. NMS thresholds come from the file as f32: for a float IoU,
// "> double(float(t))" decides as torchvision's "> t" because float(0.7) < 0.7 and 0.5 is
// exact (a threshold that rounds up would differ only at IoU == float(t)).
#pragma once

#include <cstddef>
#include <cstdint>

#include "core/arena.h"
#include "core/stage_plan.h"
#include "detector/fpn.h"
#include "detector/mask_batch.h"
#include "detector/masks.h"
#include "detector/postprocess.h"
#include "detector/preprocess.h"
#include "detector/roi_heads.h"
#include "detector/rpn.h"
#include "detector/trunk.h"
#include "detector/trunk_plan.h"
#include "lwit/detections.h"
#include "lwit/executor.h"
#include "lwit/frame.h"
#include "lwit/model_file.h"
#include "lwit/sizes.h"
#include "lwit/status.h"

namespace lwit {

// The precision of a detector file (its meta quantization); kUnbound until bind_detector
// succeeds (every call then refuses the weights).
enum class DetectorPrecision : uint32_t { kFp32 = 0, kInt8 = 1, kUnbound = 2 };

struct Int8DetectorWeights;  // detector/int8/int8_detector.h

// An fp32 file binds every field but `int8`; an int8 file binds `int8` (the int8 stages)
// and the fp32 parts it keeps: box_head.cls_score / bbox_pred and mask_head.logits (the
// other fp32 stage fields stay empty).
struct DetectorWeights {
  DetectorPrecision precision = DetectorPrecision::kUnbound;
  const Int8DetectorWeights* int8 = nullptr;
  TrunkWeights trunk;
  RpnWeights rpn;
  BoxHeadWeights box_head;
  MaskHeadWeights mask_head;
  RpnConfig rpn_config;
  BoxConfig box_config;
  float image_mean[3], image_std[3];
  float mask_thresh = 0.5f;
};

// Binds every `detector.*` tensor in place and reads the thresholds from the file's meta.
// Sets every field of *out, those the file does not hold (min_size) to torchvision's
// values: *out may be raw or zeroed memory (the agent binds into its workspace).
// An int8 file (meta quantization 1) binds its int8 stages into *int8 (which must then be
// given, and outlive *out); an fp32 file leaves *int8 untouched. Every call below runs
// the file's precision.
// The error names the missing or mis-shaped tensor, or the unsupported setting.
Status bind_detector(const ModelFile& model, DetectorWeights* out, Int8DetectorWeights* int8 = nullptr);

// What mask_for() needs after detect(): the view's pyramid (inside the arena) and its
// detections' boxes and labels.
struct DetectorContext {
  FpnFeatures pyramid;
  int count = 0;
  float boxes[kN][4];
  int32_t labels[kN];
  std::size_t arena_mark = 0;  // the arena position before detect(): release to here
};

// frame: kW x kH in any format and stride (lwit/frame.h; others are refused). See the
// memory note above.
Status detect(const DetectorWeights& weights, const Frame& frame, Arena& arena, Executor& executor,
              ViewDetections* out, DetectorContext* context);
// rgb: kH x kW x 3 bytes, packed RGB8, row-major.
inline Status detect(const DetectorWeights& weights, const uint8_t* rgb, Arena& arena, Executor& executor,
                     ViewDetections* out, DetectorContext* context) {
  return detect(weights, model_frame(rgb), arena, executor, out, context);
}

// detect() in two halves, for a caller that runs them apart (the agent's concurrent
// lanes: one lane's trunk while another runs a box branch). Together they compute exactly
// what detect() does (detect() is the two in a row).
//
// detect_proposals(): preprocess, trunk (ResNet-50 + FPN), RPN. Needs
// kDetectorProposalsArenaBytes free and leaves kViewProposalsBytes allocated from the
// arena's position at the call: the image, the pyramid and the proposals, in that order
// (release to view.arena_mark when done). On error nothing stays allocated.
struct ViewProposals {
  FpnFeatures pyramid;
  const Proposals* proposals = nullptr;
  std::size_t arena_mark = 0;      // the arena position before detect_proposals()
  std::size_t proposals_mark = 0;  // ... before the proposals (after the pyramid)
};
Status detect_proposals(const DetectorWeights& weights, const Frame& frame, Arena& arena,
                        Executor& executor, ViewProposals* out);
inline Status detect_proposals(const DetectorWeights& weights, const uint8_t* rgb, Arena& arena,
                               Executor& executor, ViewProposals* out) {
  return detect_proposals(weights, model_frame(rgb), arena, executor, out);
}
// detect_boxes(): the box branch over view's pyramid and proposals (which must stay
// allocated while the context is used). Needs kDetectorBoxesArenaBytes free in `arena`
// (any arena: not necessarily the one that holds the view) and releases them all. The
// context's arena_mark is view.arena_mark.
Status detect_boxes(const DetectorWeights& weights, const ViewProposals& view, Arena& arena,
                    Executor& executor, ViewDetections* out, DetectorContext* context);

// Mask of detection `index` (0 <= index < context.count) as in torchvision's output:
// probabilities [kH * kW] (row-major) and/or binary = probability > mask_thresh, 0/1 bytes
// [kH * kW]; either pointer may be null.
Status mask_for(const DetectorWeights& weights, const DetectorContext& context, int index, Arena& arena,
                Executor& executor, float* probabilities, uint8_t* binary);

// The masks of all context.count detections (torchvision's full output), the mask head run
// over kMaskBatch detections at a time (mask_batch.h: its Winograd convs sum in another
// order than mask_for()'s, with the same agreement with torchvision; deterministic for any
// thread count): probabilities [count][kH * kW] and/or binary [count][kH * kW]; either may
// be null.
Status all_masks(const DetectorWeights& weights, const DetectorContext& context, Arena& arena,
                 Executor& executor, float* probabilities, uint8_t* binary);

// The memory of the detector's calls (core/stage_plan.h), each a table over its nested
// stages' constants, in the order the calls take them.
namespace detector_plan {
using stage_plan::kKept;
using stage_plan::Row;
using stage_plan::round_up;
constexpr std::size_t kImage = sizeof(float) * kPreprocessedFloats;
// The trunk's temporaries, above the pyramid it leaves; the box head's, above its outputs.
constexpr std::size_t kTrunkTemps = kTrunkArenaBytes - round_up(kFpnOutputBytes);
constexpr std::size_t kBoxHeadTemps = kBoxHeadArenaBytes - round_up(kBoxHeadOutputBytes);

// detect_proposals(): the image and the pyramid (kept), the trunk (step 0); the proposals
// (kept) and the RPN (step 1).
enum : int { kPImage, kPPyramid, kPTrunk, kPProposals, kPRpn, kProposalsRows };
constexpr Row kProposalsRow[kProposalsRows] = {
    {kImage, 0, kKept}, {kFpnOutputBytes, 0, kKept}, {kTrunkTemps, 0, 0},
    {sizeof(Proposals), 1, kKept}, {kRpnArenaBytes, 1, 1},
};
// detect_boxes(): the box head's outputs and temporaries (step 0), postprocessing (step 1).
enum : int { kBOutputs, kBBoxHead, kBPostprocess, kBoxesRows };
constexpr Row kBoxesRow[kBoxesRows] = {
    {kBoxHeadOutputBytes, 0, 1}, {kBoxHeadTemps, 0, 0}, {kPostprocessArenaBytes, 1, 1},
};
// detect(): the two in a row, the proposals released after the box branch.
constexpr Row kDetectRow[] = {
    {kImage, 0, kKept}, {kFpnOutputBytes, 0, kKept}, {kTrunkTemps, 0, 0},
    {sizeof(Proposals), 1, 3}, {kRpnArenaBytes, 1, 1},
    {kBoxHeadOutputBytes, 2, 3}, {kBoxHeadTemps, 2, 2}, {kPostprocessArenaBytes, 3, 3},
};
// mask_for(): the 28x28 probabilities, the pasted image (taken even when the caller gives
// one), the mask head.
enum : int { kMSmall, kMFull, kMHead, kMaskForRows };
constexpr Row kMaskForRow[kMaskForRows] = {
    {sizeof(float) * kMaskSide * kMaskSide, 0, 0}, {sizeof(float) * kH * kW, 0, 0}, {kMaskArenaBytes, 0, 0},
};
// all_masks(): kN 28x28 maps, the batched head (step 0), then one pasted image (step 1).
constexpr Row kAllMasksRow[] = {
    {sizeof(float) * kN * kMaskSide * kMaskSide, 0, 1}, {kMaskBatchArenaBytes, 0, 0},
    {sizeof(float) * kH * kW, 1, 1},
};
static_assert(stage_plan::stacked(kProposalsRow) && stage_plan::stacked(kBoxesRow) &&
                  stage_plan::stacked(kDetectRow) && stage_plan::stacked(kMaskForRow) &&
                  stage_plan::stacked(kAllMasksRow),
              "detector_plan: rows not a stack");
}  // namespace detector_plan

// Left allocated by detect_proposals(): the image, the pyramid and the proposals.
constexpr std::size_t kViewProposalsBytes = stage_plan::kept(detector_plan::kProposalsRow);
// Free arena bytes detect_proposals() needs.
constexpr std::size_t kDetectorProposalsArenaBytes = stage_plan::peak(detector_plan::kProposalsRow);
// Free arena bytes detect_boxes() needs (all released).
constexpr std::size_t kDetectorBoxesArenaBytes = stage_plan::peak(detector_plan::kBoxesRow);
// Left allocated by detect() while its context lives: the preprocessed image and the pyramid.
constexpr std::size_t kDetectorContextBytes = stage_plan::kept(detector_plan::kDetectRow);
// Free arena bytes detect() needs.
constexpr std::size_t kDetectorArenaBytes = stage_plan::peak(detector_plan::kDetectRow);
// Free arena bytes mask_for() needs.
constexpr std::size_t kMaskForArenaBytes = stage_plan::peak(detector_plan::kMaskForRow);
// Free arena bytes all_masks() needs.
constexpr std::size_t kAllMasksArenaBytes = stage_plan::peak(detector_plan::kAllMasksRow);

}  // namespace lwit
