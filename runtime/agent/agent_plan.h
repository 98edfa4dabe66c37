// How the agent lays out its one workspace, derived from the detector's and the policy's
// constants. Checked against the public kAgentWorkspaceBytes (lwit/agent.h) in agent.cpp.
#pragma once

#include <cstddef>

#include "detector/detector.h"
#include "lwit/agent.h"
#include "lwit/policy.h"

namespace lwit {

// Kept in the workspace for the agent's lifetime (carved at init), followed by the
// policy's tables (kTables).
struct AgentState {
  DetectorWeights detector;          // pointers into the weight file
  DetectorContext center;            // the center view's detections, for its mask
  ViewDetections views[kK];          // the detections of the current step
  uint8_t mask[kH * kW];             // the selected detection's binary mask
  PolicyStepResult policy;           // the policy timesteps of the current step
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
constexpr std::size_t kStepScratch =
    max2(kDetectorArenaBytes,
         kDetectorContextBytes + kAlignment + max2(kPolicyWorkspaceBytes, kMaskForArenaBytes));
// + kAlignment: the workspace may start anywhere.
constexpr std::size_t kRequired = kAlignment + kKept + kStepScratch;

// Concurrent views (an executor of >= 2 threads): the four side views are detected in
// kLanes lanes at once, lane i in its own arena of kLaneBytes at scratch + i * kLaneBytes
// with the serial executor inside; then the center view as above over the whole scratch.
constexpr int kLanes = 2;
constexpr std::size_t kLaneBytes = align_up(kDetectorArenaBytes);
constexpr std::size_t kConcurrentStepScratch = max2(kLanes * kLaneBytes, kStepScratch);
constexpr std::size_t kRequiredConcurrent = kAlignment + kKept + kConcurrentStepScratch;
}  // namespace agent_plan

}  // namespace lwit
