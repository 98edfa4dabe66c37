// How the agent lays out its one workspace: a table of the uses of the step's scratch, each
// a byte range live over a span of the step's ticks, derived from the detector's and the
// policy's constants. The compiler checks that no two uses live at the same time share a
// byte, and the workspace sizes come out of the tables; agent.cpp gives every call an arena
// over exactly its use's range. The public kAgentWorkspaceBytes and
// kAgentConcurrentWorkspaceBytes (lwit/agent.h) are static_asserted equal to kRequired and
// kRequiredConcurrent in agent.cpp.
#pragma once

#include <cstddef>
#include <cstdint>

#include "detector/detector.h"
#include "detector/int8/int8_detector.h"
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

// One use of the scratch (offsets from its start, which is kAlignment-aligned): bytes
// [at, at + bytes) hold live data from tick `from` to tick `to`, inclusive. Within one
// layout, ticks order the step; uses of concurrent lanes share ticks.
struct Use {
  std::size_t at, bytes;
  int from, to;
};
constexpr std::size_t end(const Use& u) { return u.at + u.bytes; }
constexpr bool collide(const Use& a, const Use& b) {
  return a.from <= b.to && b.from <= a.to && a.at < end(b) && b.at < end(a);
}
template <std::size_t N>
constexpr bool disjoint(const Use (&uses)[N]) {
  for (std::size_t i = 0; i < N; ++i) {
    for (std::size_t j = i + 1; j < N; ++j) {
      if (collide(uses[i], uses[j])) return false;
    }
  }
  return true;
}
template <std::size_t N>
constexpr std::size_t extent(const Use (&uses)[N]) {
  std::size_t e = 0;
  for (const Use& u : uses) e = max2(e, end(u));
  return e;
}

// The minimum layout: the views one after another, each detected with the whole executor.
// The four side views are detected and released one at a time; the center view last, its
// context (image + pyramid) kept while the policy runs and then while its selected
// detection's mask is made (Agent::detect: all the center's masks instead).
namespace serial {
enum Tick { kViews, kCenterView, kPolicyTick, kMaskTick, kAllMasksTick };
enum : int { kSideView, kCenterDetect, kCenterContext, kPolicy, kMask, kAllMasks, kUses };
constexpr std::size_t kAfterContext = align_up(kDetectorContextBytes);
constexpr Use kUse[kUses] = {
    {0, kDetectorArenaBytes, kViews, kViews},                         // detect(), released
    {0, kDetectorArenaBytes, kCenterView, kCenterView},               // detect() of the center
    {0, kDetectorContextBytes, kPolicyTick, kAllMasksTick},           // what that call keeps
    {kAfterContext, kPolicyWorkspaceBytes, kPolicyTick, kPolicyTick}, // Policy::step
    {kAfterContext, kMaskForArenaBytes, kMaskTick, kMaskTick},        // mask_for()
    {kAfterContext, kAllMasksArenaBytes, kAllMasksTick, kAllMasksTick},  // all_masks()
};
static_assert(disjoint(kUse), "agent_plan::serial: two uses live at once share bytes");
constexpr std::size_t kScratch = extent(kUse);
// An int8 detector's uses: the same places, each its int8 call's bytes (int8_detector.h).
constexpr Use kInt8Use[kUses] = {
    {0, kInt8DetectorArenaBytes, kViews, kViews},
    {0, kInt8DetectorArenaBytes, kCenterView, kCenterView},
    {0, kInt8DetectorContextBytes, kPolicyTick, kAllMasksTick},
    {kAfterContext, kPolicyWorkspaceBytes, kPolicyTick, kPolicyTick},
    {kAfterContext, kInt8MaskForArenaBytes, kMaskTick, kMaskTick},
    {kAfterContext, kInt8AllMasksArenaBytes, kAllMasksTick, kAllMasksTick},
};
}  // namespace serial

// Concurrent views (an executor of >= 2 threads): kLanes = 2 lanes, each one thread with
// the serial executor inside, in two phases with no waiting between the lanes, so that
// each lane does the work of 2.5 views at one thread (whole views scale better over
// threads than a view's stages do):
//   phase 1: lane 0 detects left and right; lane 1 the center's proposals (detect_proposals,
//            kept in region C), up, then down's proposals (kept at the start of lane 1);
//   phase 2: lane 0 the center's box branch (detect_boxes), lane 1 down's, above its
//            proposals;
// then the policy and the center's mask (or all its masks) on the whole executor, after C (which holds the
// center's pyramid). Scratch: [C | lane 1 | lane 0]; the center's proposals call runs from
// C on into lane 1, which is free at that time. Ticks 0..2 are lane 1's steps of phase 1,
// concurrent with all of lane 0's.
namespace concurrent {
constexpr int kLanes = 2;
enum Tick { kLane1Center, kLane1Up, kLane1Down, kBoxes, kPolicyTick, kMaskTick, kAllMasksTick };
constexpr std::size_t kViewRegion = align_up(kViewProposalsBytes);  // C
constexpr std::size_t kLaneBytes = align_up(max2(max2(kDetectorArenaBytes, kDetectorProposalsArenaBytes),
                                                 kViewRegion + kDetectorBoxesArenaBytes));
constexpr std::size_t kLaneAt[kLanes] = {kViewRegion + kLaneBytes, kViewRegion};
enum : int {
  kCenterProposals, kCenterKept, kLeftRight, kUp, kDownProposals, kDownKept, kDownBoxes,
  kCenterBoxes, kPolicy, kMask, kAllMasks, kUses
};
constexpr Use kUse[kUses] = {
    {0, kDetectorProposalsArenaBytes, kLane1Center, kLane1Center},      // lane 1: detect_proposals()
    {0, kViewProposalsBytes, kLane1Up, kAllMasksTick},                   // what it keeps (C)
    {kLaneAt[0], kDetectorArenaBytes, kLane1Center, kLane1Down},         // lane 0: detect() x2
    {kLaneAt[1], kDetectorArenaBytes, kLane1Up, kLane1Up},               // lane 1: detect()
    {kLaneAt[1], kDetectorProposalsArenaBytes, kLane1Down, kLane1Down},  // lane 1: detect_proposals()
    {kLaneAt[1], kViewProposalsBytes, kBoxes, kBoxes},                   // what it keeps
    {kLaneAt[1] + kViewRegion, kDetectorBoxesArenaBytes, kBoxes, kBoxes},  // lane 1: detect_boxes()
    {kLaneAt[0], kDetectorBoxesArenaBytes, kBoxes, kBoxes},              // lane 0: detect_boxes()
    {kViewRegion, kPolicyWorkspaceBytes, kPolicyTick, kPolicyTick},      // Policy::step
    {kViewRegion, kMaskForArenaBytes, kMaskTick, kMaskTick},             // mask_for()
    {kViewRegion, kAllMasksArenaBytes, kAllMasksTick, kAllMasksTick},    // all_masks()
};
static_assert(disjoint(kUse), "agent_plan::concurrent: two uses live at once share bytes");
constexpr std::size_t kScratch = extent(kUse);
constexpr Use kInt8Use[kUses] = {
    {0, kInt8DetectorProposalsArenaBytes, kLane1Center, kLane1Center},
    {0, kInt8ViewProposalsBytes, kLane1Up, kAllMasksTick},
    {kLaneAt[0], kInt8DetectorArenaBytes, kLane1Center, kLane1Down},
    {kLaneAt[1], kInt8DetectorArenaBytes, kLane1Up, kLane1Up},
    {kLaneAt[1], kInt8DetectorProposalsArenaBytes, kLane1Down, kLane1Down},
    {kLaneAt[1], kInt8ViewProposalsBytes, kBoxes, kBoxes},
    {kLaneAt[1] + kViewRegion, kInt8DetectorBoxesArenaBytes, kBoxes, kBoxes},
    {kLaneAt[0], kInt8DetectorBoxesArenaBytes, kBoxes, kBoxes},
    {kViewRegion, kPolicyWorkspaceBytes, kPolicyTick, kPolicyTick},
    {kViewRegion, kInt8MaskForArenaBytes, kMaskTick, kMaskTick},
    {kViewRegion, kInt8AllMasksArenaBytes, kAllMasksTick, kAllMasksTick},
};
}  // namespace concurrent

// An int8 detector file: the int8 stages' bindings (Int8DetectorWeights, which the kept
// DetectorWeights points at) sit in the last kInt8Weights bytes of the layout's scratch
// (the concurrent one's when the workspace holds it), where no int8 use reaches: each int8
// call needs less than its fp32 counterpart, whose bytes the layouts are made of.
constexpr std::size_t kInt8Weights = align_up(sizeof(Int8DetectorWeights));
constexpr std::size_t align_down(std::size_t n) { return n / kAlignment * kAlignment; }
constexpr std::size_t kInt8WeightsAt[2] = {align_down(serial::kScratch - kInt8Weights),
                                           align_down(max2(concurrent::kScratch, serial::kScratch) - kInt8Weights)};
static_assert(extent(serial::kInt8Use) <= kInt8WeightsAt[0] && extent(concurrent::kInt8Use) <= kInt8WeightsAt[1],
              "agent_plan: an int8 use reaches the int8 weights");
static_assert(kInt8WeightsAt[0] <= kInt8WeightsAt[1], "agent_plan: the serial layout runs in a concurrent workspace");
static_assert(kPolicyWorkspaceBytes <= kInt8WeightsAt[0], "agent_plan: the policy alone reaches the int8 weights");
static_assert(disjoint(serial::kInt8Use) && disjoint(concurrent::kInt8Use), "agent_plan: int8 uses share bytes");

// Begin_episode and step_detections run the policy alone, at the scratch's start.
constexpr Use kPolicyAlone = {0, kPolicyWorkspaceBytes, 0, 0};

// The workspace sizes: the scratch's extent after the kept part, + kAlignment as the
// workspace may start anywhere. Exact, as the stages' constants are (detector/
// test_detector_plan): a step's Agent::workspace_high_water() reaches them (test_agent_frames).
constexpr std::size_t kRequired = kAlignment + kKept + serial::kScratch;
constexpr std::size_t kRequiredConcurrent = kAlignment + kKept + max2(concurrent::kScratch, serial::kScratch);
}  // namespace agent_plan

}  // namespace lwit
