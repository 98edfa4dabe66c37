// torchvision's RoIHeads.postprocess_detections (0.14) for one image: softmax over the
// 119 classes, decode every class's box (BoxCoder weights 10, 10, 5, 5), clip to the image
// (before padding), drop the background, keep scores > box_score_thresh, drop boxes with
// a side < 1e-2, NMS per class (batched_nms, IoU box_nms_thresh), keep the first
// kN by score. Each detection also gets the TwoMLPHead feature of its proposal.
#pragma once

#include <cstddef>

#include "core/arena.h"
#include "core/stage_plan.h"
#include "detector/roi_heads.h"
#include "kernels/nms.h"
#include "lwit/detections.h"
#include "lwit/status.h"

namespace lwit {

struct BoxConfig {
  float score_thresh = 0.05f;
  double nms_thresh = 0.5;
  float min_size = 1e-2f;
  float image_h = 300.0f, image_w = 300.0f;
};

// Scores above 0.05 that sum to 1 (up to rounding): at most 20 classes per proposal.
constexpr int kMaxCandidatesPerProposal = 20;

// Temporaries from `arena`, released before returning.
Status postprocess_detections(const BoxHeadOutputs& head, const Proposals& proposals,
                              const BoxConfig& config, Arena& arena, ViewDetections* out);

// Its memory (core/stage_plan.h): the candidates (step 0), then NMS over them (step 1)
// in an arena carved for its worst case, so the use does not depend on the view.
namespace postprocess_plan {
using stage_plan::Row;
constexpr std::size_t kCandidates = std::size_t(kMaxProposals) * kMaxCandidatesPerProposal;
enum : int { kProbabilities, kBoxes, kScores, kLabels, kSource, kKeep, kNms, kRows };
constexpr Row kRow[kRows] = {
    {sizeof(float) * kC, 0, 1},
    {sizeof(float) * 4 * kCandidates, 0, 1},
    {sizeof(float) * kCandidates, 0, 1},
    {sizeof(int32_t) * kCandidates, 0, 1},
    {sizeof(int32_t) * kCandidates, 0, 1},
    {sizeof(int64_t) * kCandidates, 0, 1},
    {batched_nms_scratch_bytes(kCandidates, kC), 1, 1},
};
static_assert(stage_plan::stacked(kRow), "postprocess_plan: rows not a stack");
}  // namespace postprocess_plan

constexpr std::size_t kPostprocessArenaBytes = stage_plan::peak(postprocess_plan::kRow);

}  // namespace lwit
