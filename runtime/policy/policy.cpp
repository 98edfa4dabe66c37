// Episode control (SPEC section 4): begin_episode encodes the language once; step runs
// policy timesteps on one set of detections until a robot action or the end of the
// episode (COMPLETE advances m and reruns on the same detections).
#include "lwit/policy.h"

#include <cmath>
#include <cstdio>
#include <cstring>
#include <new>

#include "core/arena.h"
#include "kernels/gemm.h"
#include "kernels/gemv.h"
#include "kernels/softmax.h"
#include "policy/action_decoder.h"
#include "policy/hier_attention.h"
#include "policy/instruction_decoder.h"
#include "policy/int8_policy.h"
#include "policy/language_encoder.h"
#include "policy/mask_decoder.h"
#include "policy/policy_plan.h"
#include "policy/tokenizer.h"

namespace lwit {
namespace {

using policy_plan::kIdsPerText;

// The caller's detections (step_detections) may hold anything: refuses what would give
// non-finite or meaningless probabilities (detector outputs are always within these).
Status check_views(const ViewDetections* views) {
  for (int k = 0; k < kK; ++k) {
    const ViewDetections& v = views[k];
    if (v.count < 0 || v.count > kN) {
      return Status::Error(StatusCode::kBadInput, "view %d: %d detections, expected 0..%d", k,
                           v.count, kN);
    }
    for (int n = 0; n < v.count; ++n) {
      if (v.labels[n] < 1 || v.labels[n] >= kC) {
        return Status::Error(StatusCode::kBadInput, "view %d detection %d: label %d, expected 1..%d",
                             k, n, static_cast<int>(v.labels[n]), kC - 1);
      }
      if (!(v.scores[n] >= 0.0f && v.scores[n] <= 1.0f)) {
        return Status::Error(StatusCode::kBadInput, "view %d detection %d: score %g, expected 0..1",
                             k, n, static_cast<double>(v.scores[n]));
      }
      for (int c = 0; c < 4; ++c) {
        if (!(std::fabs(v.boxes[n][c]) <= kMaxDetectionBoxCoordinate)) {
          return Status::Error(StatusCode::kBadInput, "view %d detection %d: box coordinate %g, "
                               "expected finite, |x| <= %g", k, n, static_cast<double>(v.boxes[n][c]),
                               static_cast<double>(kMaxDetectionBoxCoordinate));
        }
      }
      for (int f = 0; f < kF; ++f) {
        if (!(std::fabs(v.features[n][f]) <= kMaxDetectionFeature)) {
          return Status::Error(StatusCode::kBadInput, "view %d detection %d: feature %d is %g, "
                               "expected finite, |x| <= %g", k, n, f,
                               static_cast<double>(v.features[n][f]),
                               static_cast<double>(kMaxDetectionFeature));
        }
      }
    }
  }
  return Status::Ok();
}

static_assert(kPolicyWorkspaceBytes == policy_plan::kRequired,
              "lwit/policy.h: kPolicyWorkspaceBytes must be policy_plan::kRequired");

// The next row of a plan's table, from the call's arena (nullptr, and the arena failed(),
// when the workspace is too small).
template <typename T, std::size_t N>
T* take(Arena& arena, const stage_plan::Row (&rows)[N], int row) {
  return static_cast<T*>(arena.alloc_bytes(rows[row].bytes));
}

// An arena over one stage's row of the step's stages (it cannot exceed its plan).
Arena stage_arena(uint8_t* stages, int row) {
  using policy_plan::stages::kRow;
  return Arena(stages + stage_plan::offset(kRow, row), kRow[row].bytes);
}

// Where a typed stage's scratch lives in the step's stages row.
template <typename T>
T* stage_scratch(uint8_t* stages, int row) {
  return ::new (stages + stage_plan::offset(policy_plan::stages::kRow, row)) T;
}

// v^k_n = ReLU(vis_proj(f^k_n)) of the valid detections of all views, back to back so that
// one product projects them all, as W . F^T (feature-major: the weight matrix streams
// through the GEMM while the detections are the packed operand).
Status project_views(const PolicyWeights& w, const ViewDetections* views, float* features,
                     float* projected_t, Arena& scratch, Executor& executor, ProjectedViews* out) {
  int total = 0;
  for (int k = 0; k < kK; ++k) {
    out->first[k] = total;
    out->count[k] = views[k].count;
    out->scores[k] = views[k].scores;
    std::memcpy(features + static_cast<std::size_t>(total) * kF, &views[k].features[0][0],
                sizeof(float) * kF * views[k].count);
    total += views[k].count;
  }
  out->features_t = projected_t;
  out->columns = total;
  if (total == 0) return Status::Ok();
  GemmEpilogue relu_bias;
  relu_bias.bias = w.vis_proj.bias;
  relu_bias.bias_axis = BiasAxis::kPerRow;
  relu_bias.relu = true;
  return gemm(kD, total, kF, w.vis_proj.weight, kF, features, kF, true, projected_t, total,
              relu_bias, scratch, executor);
}

Status workspace_too_small(const char* what, std::size_t bytes) {
  return Status::Error(StatusCode::kWorkspaceTooSmall,
                       "policy %s: workspace of %zu bytes is too small (kPolicyWorkspaceBytes = %zu)",
                       what, bytes, kPolicyWorkspaceBytes);
}

}  // namespace

Status Policy::begin_episode(const char* goal, const char* const* instructions, int count,
                             void* workspace, std::size_t workspace_bytes, Executor& executor,
                             int* unknown_words) {
  UnknownWords words;
  LWIT_RETURN_IF_ERROR(begin_episode(goal, instructions, count, workspace, workspace_bytes, executor, &words));
  if (unknown_words != nullptr) *unknown_words = words.count;
  return Status::Ok();
}

Status Policy::begin_episode(const char* goal, const char* const* instructions, int count,
                             void* workspace, std::size_t workspace_bytes, Executor& executor,
                             UnknownWords* unknown_words) {
  if (!bound()) return Status::Error(StatusCode::kInvalidArgument, "policy: no weights bound");
  if (workspace == nullptr) return Status::Error(StatusCode::kInvalidArgument, "policy: workspace is null");
  if (count < 1) return Status::Error(StatusCode::kBadInput, "episode has no instructions");
  if (count > kLMax) {
    return Status::Error(StatusCode::kBadInput, "episode has %d instructions, at most %d", count, kLMax);
  }
  if (instructions == nullptr) {
    return Status::Error(StatusCode::kInvalidArgument, "instructions is a null pointer");
  }

  // Everything below works in scratch; state_ is written only once all of it succeeded.
  namespace plan = policy_plan::begin;
  Arena arena(workspace, workspace_bytes);
  char* lower = take<char>(arena, plan::kRow, plan::kLower);
  int32_t* ids = take<int32_t>(arena, plan::kRow, plan::kIds);        // goal first
  int id_count[kLMax + 1];
  float* encoded = take<float>(arena, plan::kRow, plan::kEncoded);    // h_G, s_0..s_{L-1}
  void* encoder_at = take<void>(arena, plan::kRow, plan::kEncoder);
  if (arena.failed()) return workspace_too_small("begin_episode", workspace_bytes);

  const VocabSpecials specials = find_vocab_specials(*model_);
  UnknownWords unknown;
  LWIT_RETURN_IF_ERROR(encode_text(*model_, specials, goal, true, "goal", lower, longest_word_, ids,
                                   &id_count[0], -1, &unknown));
  for (int i = 0; i < count; ++i) {
    char what[32];
    std::snprintf(what, sizeof(what), "instruction %d", i);
    LWIT_RETURN_IF_ERROR(encode_text(*model_, specials, instructions[i], false, what, lower,
                                     longest_word_, ids + (i + 1) * kIdsPerText, &id_count[i + 1],
                                     i, &unknown));
  }
  const int32_t* sequences[kLMax + 1];
  for (int i = 0; i <= count; ++i) sequences[i] = ids + i * kIdsPerText;
  const bool int8 = weights_.precision == PolicyPrecision::kInt8;
  if (int8) {
    const std::size_t bytes = plan::kRow[plan::kEncoder].bytes;
    LWIT_RETURN_IF_ERROR(encode_sequences_int8(weights_, weights_.int8.enc_goal, sequences, id_count, 1, encoded,
                                               encoder_at, bytes, executor));
    LWIT_RETURN_IF_ERROR(encode_sequences_int8(weights_, weights_.int8.enc_instr, sequences + 1, id_count + 1,
                                               count, encoded + kD, encoder_at, bytes, executor));
  } else {
    LanguageEncoderScratch* encoder = ::new (encoder_at) LanguageEncoderScratch;
    encode_sequences(weights_, weights_.enc_goal, sequences, id_count, 1, encoded, encoder, executor);
    encode_sequences(weights_, weights_.enc_instr, sequences + 1, id_count + 1, count, encoded + kD,
                     encoder, executor);
  }

  // Commit.
  std::memset(&state_, 0, sizeof(state_));
  state_.active = 1;
  state_.instruction_count = count;
  state_.reset_pending = 1;
  std::memcpy(state_.adec_h, encoded, kD * sizeof(float));  // (h_G, 0)
  if (int8) int8_action_decoder_begin(weights_, encoded, state_);
  std::memcpy(state_.instructions, encoded + kD, static_cast<std::size_t>(count) * kD * sizeof(float));
  if (unknown_words != nullptr) *unknown_words = unknown;
  return Status::Ok();
}

Status Policy::step(const ViewDetections* views, void* workspace, std::size_t workspace_bytes,
                    Executor& executor, PolicyStepResult* result) {
  if (!bound()) return Status::Error(StatusCode::kInvalidArgument, "policy: no weights bound");
  if (views == nullptr || result == nullptr || workspace == nullptr) {
    return Status::Error(StatusCode::kInvalidArgument, "policy step: views, workspace and result must be non-null");
  }
  if (!state_.active) return Status::Error(StatusCode::kInvalidArgument, "policy step: no episode begun");
  if (state_.done) return Status::Error(StatusCode::kEpisodeDone, "policy step: the episode is done");
  LWIT_RETURN_IF_ERROR(check_views(views));

  namespace plan = policy_plan::step;
  namespace stages = policy_plan::stages;
  Arena arena(workspace, workspace_bytes);
  float* gates = take<float>(arena, plan::kRow, plan::kGates);
  float* q_a = take<float>(arena, plan::kRow, plan::kQa);
  float* q_o = take<float>(arena, plan::kRow, plan::kQo);
  float* v_t = take<float>(arena, plan::kRow, plan::kVt);
  float* features = take<float>(arena, plan::kRow, plan::kFeatures);
  float* projected_t = take<float>(arena, plan::kRow, plan::kProjected);
  uint8_t* stage_bytes = take<uint8_t>(arena, plan::kRow, plan::kStages);
  if (arena.failed()) return workspace_too_small("step", workspace_bytes);
  ProjectedViews projected;
  // An int8 file's projection and timesteps work in the features row (int8_policy.h).
  const bool int8 = weights_.precision == PolicyPrecision::kInt8;
  const std::size_t features_bytes = plan::kRow[plan::kFeatures].bytes;
  if (int8) {
    LWIT_RETURN_IF_ERROR(project_views_int8(weights_, views, features, features_bytes, projected_t, executor,
                                            &projected));
  } else {
    Arena projection = stage_arena(stage_bytes, stages::kProjection);
    LWIT_RETURN_IF_ERROR(project_views(weights_, views, features, projected_t, projection, executor,
                                       &projected));
  }
  Arena int8_scratch(features, features_bytes);

  result->done = false;
  result->action = -1;
  result->object = 0;
  result->has_mask_det = false;
  result->mask_det = -1;
  result->timestep_count = 0;
  while (true) {
    PolicyTimestep& rec = result->timesteps[result->timestep_count++];
    const float* s = state_.instructions[state_.instr];
    rec.t = state_.t;
    rec.instr = state_.instr;
    if (state_.reset_pending) {  // instruction m starts: its products of s_m, once
      hier_attention_keys(weights_, s, state_, executor);
      if (!int8) action_decoder_instruction(weights_, s, state_, executor);
    }
    if (int8) {
      LWIT_RETURN_IF_ERROR(instruction_decoder_step_int8(weights_, *tables_, s, state_, rec.p_instr_action,
                                                         rec.p_instr_object, int8_scratch, executor));
    } else {
      instruction_decoder_step(weights_, *tables_, s, state_, rec.p_instr_action,
                               rec.p_instr_object, gates, executor);
    }
    substitute_nav(weights_, rec.p_instr_action, rec.p_instr_object, state_.prev_instr_action, q_a, q_o);
    // The stages' scratch was taken above, each stage's in its row of the plan, so the mask
    // decoder's workspace check never fires after the episode state has started to change.
    hier_attention(projected, state_, v_t, rec.view_gate,
                   stage_scratch<HierAttentionScratch>(stage_bytes, stages::kHierAttention));
    if (int8) {
      LWIT_RETURN_IF_ERROR(action_decoder_step_int8(weights_, v_t, s, q_a, q_o, state_, rec.p_action,
                                                    int8_scratch, executor));
    } else {
      action_decoder_step(weights_, v_t, q_a, q_o, state_, rec.p_action,
                          stage_scratch<ActionDecoderScratch>(stage_bytes, stages::kActionDecoder),
                          executor);
    }
    rec.action = argmax(rec.p_action, kActions);
    rec.object = state_.prev_instr_object;
    rec.mask_det = -1;
    rec.p_mask_count = 0;
    if (weights_.action_kinds[rec.action] == ActionKind::kManip && views[kCenter].count > 0) {
      Arena mask_arena = stage_arena(stage_bytes, stages::kMaskDecoder);
      LWIT_RETURN_IF_ERROR(mask_decoder(weights_, *tables_,
                                        projected.features_t + projected.first[kCenter],
                                        projected.columns, views[kCenter].count, s, q_a, q_o,
                                        rec.p_mask, mask_arena, executor));
      rec.p_mask_count = views[kCenter].count;
      rec.mask_det = argmax(rec.p_mask, rec.p_mask_count);
    }
    ++state_.t;
    if (rec.action != kComplete) {
      result->action = rec.action;
      result->object = rec.object;
      result->mask_det = rec.mask_det;
      result->has_mask_det = rec.mask_det >= 0;
      break;
    }
    ++state_.instr;
    state_.reset_pending = 1;
    if (state_.instr == state_.instruction_count) {
      state_.done = 1;
      result->done = true;
      result->object = rec.object;
      break;
    }
  }
  return Status::Ok();
}

}  // namespace lwit
