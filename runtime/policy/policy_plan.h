// The policy's memory (core/stage_plan.h): what begin_episode() and step() take from the
// workspace, each as one table in the order they take it, all of it before the first
// compute (so a too small workspace is refused with nothing changed). Sizes are the worst
// case whatever the texts, the model's vocabulary or the detections, so the use is the
// same on every call. The stages that cannot fail receive their scratch typed, placed in
// the rows reserved for them (the language encoder; in the step's kStages row, the
// per-timestep stages one after another). The public kPolicyWorkspaceBytes (lwit/policy.h)
// is static_asserted equal to kRequired in policy.cpp; test_policy_plan checks that the
// smallest workspace either call accepts is exactly its plan.
#pragma once

#include <cstddef>
#include <cstdint>

#include "core/stage_plan.h"
#include "kernels/gemm.h"
#include "lwit/policy.h"
#include "policy/action_decoder.h"
#include "policy/hier_attention.h"
#include "policy/language_encoder.h"
#include "policy/mask_decoder.h"
#include "policy/tokenizer.h"

namespace lwit {
namespace policy_plan {
using stage_plan::Row;

constexpr int kIdsPerText = kTMax + 1;  // tokens + <<goal>>

// begin_episode: a lower-cased word, the token ids and the encodings of the goal and the
// instructions (goal first), and the encoder's scratch (goal, then all instructions).
namespace begin {
enum : int { kLower, kIds, kEncoded, kEncoder, kRows };
constexpr Row kRow[kRows] = {
    {kMaxWordBytes, 0, 0},
    {sizeof(int32_t) * (kLMax + 1) * kIdsPerText, 0, 0},
    {sizeof(float) * (kLMax + 1) * kD, 0, 0},
    {sizeof(LanguageEncoderScratch), 0, 0},
};
static_assert(stage_plan::stacked(kRow), "policy_plan::begin: rows not a stack");
}  // namespace begin

// The stages of step(), one after another at the start of its kStages row: the projection
// of the detections (a gemm), then per timestep the hierarchical attention, the action
// decoder and the mask decoder.
namespace stages {
enum : int { kProjection, kHierAttention, kActionDecoder, kMaskDecoder, kRows };
constexpr Row kRow[kRows] = {
    {gemm_scratch_bytes(), 0, 0},
    {sizeof(HierAttentionScratch), 1, 1},
    {sizeof(ActionDecoderScratch), 2, 2},
    {kMaskDecoderArenaBytes, 3, 3},
};
static_assert(stage_plan::stacked(kRow), "policy_plan::stages: rows not a stack");
}  // namespace stages

// step: the instruction decoder's gates, q^a, q^o, v_t, the detections' features and their
// projections (all kK x kN of them), then the stages' scratch.
namespace step {
enum : int { kGates, kQa, kQo, kVt, kFeatures, kProjected, kStages, kRows };
constexpr Row kRow[kRows] = {
    {sizeof(float) * 4 * kD, 0, 0},
    {sizeof(float) * kNA, 0, 0},
    {sizeof(float) * kNO, 0, 0},
    {sizeof(float) * kD, 0, 0},
    {sizeof(float) * kK * kN * kF, 0, 0},
    {sizeof(float) * kK * kN * kD, 0, 0},
    {stage_plan::peak(stages::kRow), 0, 0},
};
static_assert(stage_plan::stacked(kRow), "policy_plan::step: rows not a stack");
}  // namespace step

constexpr std::size_t kBeginBytes = stage_plan::peak(begin::kRow);
constexpr std::size_t kStepBytes = stage_plan::peak(step::kRow);
// The workspace: the larger call + kAlignment (it may start anywhere), rounded up to a
// multiple of kAlignment (so that aligned_alloc(kAlignment, size) is a valid call).
constexpr std::size_t kRequired =
    stage_plan::round_up(kAlignment + stage_plan::max2(kBeginBytes, kStepBytes));

}  // namespace policy_plan
}  // namespace lwit
