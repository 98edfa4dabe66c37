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
// Memory: everything comes from the caller's arena; nothing touches the heap. detect()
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

struct DetectorWeights {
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
// The error names the missing or mis-shaped tensor, or the unsupported setting.
Status bind_detector(const ModelFile& model, DetectorWeights* out);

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

namespace detector_plan {
using trunk_plan::buffer;
using trunk_plan::max2;
constexpr std::size_t kImage = buffer(kPreprocessedFloats);
constexpr std::size_t kProposals = buffer(sizeof(Proposals) / sizeof(float) + 1);
// Heads over a kept pyramid: proposals, then RPN; then the box head's outputs and temporaries,
// then postprocessing over the box head's outputs.
constexpr std::size_t kHeads =
    kProposals + max2(kRpnArenaBytes, kBoxHeadOutputBytes + max2(kBoxHeadArenaBytes - kBoxHeadOutputBytes,
                                                                 kPostprocessArenaBytes)) +
    kAlignment;
}  // namespace detector_plan

constexpr std::size_t kHeadsArenaBytes = detector_plan::kHeads;
// Left allocated by detect_proposals(): the image, the pyramid and the proposals.
constexpr std::size_t kViewProposalsBytes =
    detector_plan::kImage + kFpnOutputBytes + detector_plan::kProposals + 2 * kAlignment;
// Free arena bytes detect_proposals() needs: the above, then the trunk's or the RPN's
// temporaries.
constexpr std::size_t kDetectorProposalsArenaBytes =
    detector_plan::kImage +
    detector_plan::max2(kTrunkArenaBytes, kFpnOutputBytes + detector_plan::kProposals + kRpnArenaBytes) +
    2 * kAlignment;
// Free arena bytes detect_boxes() needs: the box head's outputs and temporaries, then
// postprocessing's.
constexpr std::size_t kDetectorBoxesArenaBytes =
    kBoxHeadOutputBytes + detector_plan::max2(kBoxHeadArenaBytes - kBoxHeadOutputBytes, kPostprocessArenaBytes) +
    kAlignment;
// Left allocated by detect() while its context lives: the preprocessed image and the pyramid.
constexpr std::size_t kDetectorContextBytes = detector_plan::kImage + kFpnOutputBytes + kAlignment;
// Free arena bytes detect() needs.
constexpr std::size_t kDetectorArenaBytes =
    detector_plan::kImage + detector_plan::max2(kTrunkArenaBytes, kFpnOutputBytes + kHeadsArenaBytes) +
    kAlignment;
// Free arena bytes mask_for() needs.
constexpr std::size_t kMaskForArenaBytes = kMaskArenaBytes + detector_plan::buffer(kMaskSide * kMaskSide) +
                                           detector_plan::buffer(std::size_t(kH) * kW) + kAlignment;
// Free arena bytes all_masks() needs: every detection's 28x28 map, then the batched head's
// temporaries or (no probabilities output) one pasted mask.
constexpr std::size_t kAllMasksArenaBytes =
    detector_plan::buffer(std::size_t(kN) * kMaskSide * kMaskSide) +
    detector_plan::max2(kMaskBatchArenaBytes, detector_plan::buffer(std::size_t(kH) * kW)) + kAlignment;

}  // namespace lwit
