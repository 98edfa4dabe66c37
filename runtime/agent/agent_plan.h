// How the agent lays out its one workspace, derived from the detector's and the policy's
// constants. Checked against the public kAgentWorkspaceBytes (lwit/agent.h) in agent.cpp.
#pragma once

#include <cstddef>

#include "detector/detector.h"
#include "lwit/agent.h"
#include "lwit/policy.h"

namespace lwit {

// The model's action and class names, NUL-terminated (Agent::action_name / object_name):
// each name's first byte at action_at / object_at in bytes.
struct AgentNames {
  static constexpr std::size_t kBytes = 16384;
  char bytes[kBytes];
  uint32_t action_at[kActions];
  uint32_t object_at[kC];
};

// Kept in the workspace for the agent's lifetime (carved at init), followed by the
// policy's tables (kTables).
struct AgentState {
  DetectorWeights detector;          // pointers into the weight file
  DetectorContext center;            // the center view's detections, for its mask
  ViewDetections views[kK];          // the detections of the current step
  uint8_t mask[kH * kW];             // the selected detection's binary mask
  PolicyStepResult policy;           // the policy timesteps of the current step
  AgentNames names;
};

namespace agent_plan {
constexpr std::size_t align_up(std::size_t n) { return (n + kAlignment - 1) / kAlignment * kAlignment; }
constexpr std::size_t max2(std::size_t a, std::size_t b) { return a > b ? a : b; }

constexpr std::size_t kState = align_up(sizeof(AgentState));
// The policy's bind-time tables, kept after the state (Policy::bind aligns them inside).
constexpr std::size_t kTables = align_up(kPolicyTablesBytes);
constexpr std::size_t kKept = kState + kTables;
// One step with frames: the four side views are detected and released one at a time; the
// center view is detected last and its context (image + pyramid) kept while the policy
// runs and then while its selected detection's mask is made.
// Agent::detect() makes all the center's masks there instead (kAllMasksArenaBytes).
constexpr std::size_t kAfterCenter = max2(max2(kPolicyWorkspaceBytes, kMaskForArenaBytes), kAllMasksArenaBytes);
constexpr std::size_t kStepScratch =
    max2(kDetectorArenaBytes, kDetectorContextBytes + kAlignment + kAfterCenter);
// + kAlignment: the workspace may start anywhere.
constexpr std::size_t kRequired = kAlignment + kKept + kStepScratch;

// Concurrent views (an executor of >= 2 threads): kLanes = 2 lanes, each one thread with
// the serial executor inside, in two phases with no waiting between the lanes, so that
// each lane does the work of 2.5 views at one thread (whole views scale better over
// threads than a view's stages do):
//   phase 1: lane 0 detects left and right; lane 1 the center's proposals (detect_proposals,
//            kept in region C), up, then down's proposals (kept at the start of lane 1);
//   phase 2: lane 0 the center's box branch (detect_boxes), lane 1 down's, above its
//            proposals;
// then the policy and the center's mask on the whole executor, after C (which holds the
// center's pyramid). Scratch: [C | lane 1 | lane 0]; the center's proposals run from C on
// into lane 1 (its temporaries: lane 1 is free at that time).
constexpr int kLanes = 2;
constexpr std::size_t kViewRegion = align_up(kViewProposalsBytes);
constexpr std::size_t kLaneBytes =
    align_up(max2(max2(kDetectorArenaBytes, kDetectorProposalsArenaBytes), kViewProposalsBytes + kDetectorBoxesArenaBytes));
constexpr std::size_t kCenterAt = 0;
constexpr std::size_t kLaneAt[kLanes] = {kViewRegion + kLaneBytes, kViewRegion};
constexpr std::size_t kConcurrentScratch = kViewRegion + kLanes * kLaneBytes;
static_assert(kConcurrentScratch - kViewRegion >= kAfterCenter + kAlignment,
              "the policy and the masks run after the center's region");
constexpr std::size_t kConcurrentStepScratch = max2(kConcurrentScratch, kStepScratch);
constexpr std::size_t kRequiredConcurrent = kAlignment + kKept + kConcurrentStepScratch;
}  // namespace agent_plan

}  // namespace lwit
