// The agent: one robot step = the detector over the K views, then the policy loop, then
// the selected center detection's mask. All memory is the caller's workspace:
//
//   [AgentState, policy tables (kept)] [scratch: side views' detection | center context +
//                                       policy / mask]
//
// With kAgentConcurrentWorkspaceBytes and an executor of >= 2 threads, the scratch is the
// center's pyramid region and two detector arenas, one per concurrent lane (agent_plan.h:
// two lanes of 2.5 views each). agent_plan.h's tables place every call's arena.
#include "lwit/agent.h"

#include <chrono>
#include <cstdio>
#include <cstring>
#include <new>

#include "agent/agent_plan.h"
#include "core/arena.h"
#include "kernels/dispatch.h"
#include "kernels/int8/int8_dispatch.h"

namespace lwit {

// The public sizes are the plan's, rounded up to a multiple of kAlignment (aligned_alloc's
// rule), exactly on LP64 targets (x86-64, AArch64), where they are written out (a public
// header cannot include the detector's headers): when the plan changes, set them to the
// values test_agent_frames prints. Elsewhere (smaller pointers, smaller records) the plan
// is smaller and the public sizes are an upper bound.
constexpr bool kLp64 = sizeof(void*) == 8 && sizeof(long) == 8;
constexpr std::size_t kPublicMinimum = agent_plan::align_up(agent_plan::kRequired);
constexpr std::size_t kPublicConcurrent = agent_plan::align_up(agent_plan::kRequiredConcurrent);
static_assert(kAgentWorkspaceBytes % kAlignment == 0 && kAgentConcurrentWorkspaceBytes % kAlignment == 0,
              "lwit/agent.h: the workspace sizes are multiples of kAlignment");
static_assert(kLp64 ? kAgentWorkspaceBytes == kPublicMinimum : kAgentWorkspaceBytes >= kPublicMinimum,
              "lwit/agent.h: kAgentWorkspaceBytes must be agent_plan::kRequired rounded up to kAlignment");
static_assert(kLp64 ? kAgentConcurrentWorkspaceBytes == kPublicConcurrent
                    : kAgentConcurrentWorkspaceBytes >= kPublicConcurrent,
              "lwit/agent.h: kAgentConcurrentWorkspaceBytes must be agent_plan::kRequiredConcurrent rounded up");

// All the memory is the workspace: the Agent object is the policy's episode state and a
// few pointers (the tables live in the workspace's kept part).
static_assert(sizeof(Agent) <= 256 * 1024, "lwit::Agent grew past 256 KB: keep big things in the workspace");

namespace {

constexpr uint32_t kDetectorBit = 1, kPolicyBit = 2;

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

uint8_t* align_ptr(void* p) {
  const std::uintptr_t a = reinterpret_cast<std::uintptr_t>(p);
  return reinterpret_cast<uint8_t*>((a + kAlignment - 1) / kAlignment * kAlignment);
}

constexpr const char* kViewNames[kK] = {"center", "left", "right", "up", "down"};

// Side views in SPEC order (the serial layout detects them in this order).
constexpr int kSideViews[] = {kLeft, kRight, kUp, kDown};

namespace concurrent = agent_plan::concurrent;

// The layouts' uses for the detector's precision (agent_plan.h).
const agent_plan::Use* serial_uses(const DetectorWeights& w) {
  return w.precision == DetectorPrecision::kInt8 ? agent_plan::serial::kInt8Use : agent_plan::serial::kUse;
}
const agent_plan::Use* concurrent_uses(const DetectorWeights& w) {
  return w.precision == DetectorPrecision::kInt8 ? concurrent::kInt8Use : concurrent::kUse;
}

// An arena over exactly the bytes of a plan's use, and the furthest scratch byte it touched.
Arena use_arena(uint8_t* scratch, const agent_plan::Use& use) { return Arena(scratch + use.at, use.bytes); }
void track(const agent_plan::Use& use, const Arena& arena, std::size_t* high_water) {
  if (use.at + arena.high_water() > *high_water) *high_water = use.at + arena.high_water();
}

// What detect_proposals() keeps must fit the plan's kept use: the uses after it overwrite
// what lies beyond.
Status check_kept(const Arena& arena, const agent_plan::Use& kept, const char* view) {
  if (arena.used() > kept.bytes) {
    return Status::Error(StatusCode::kWorkspaceTooSmall,
                         "agent: the %s view's proposals (%zu bytes) outgrew their plan (%zu)", view,
                         arena.used(), kept.bytes);
  }
  return Status::Ok();
}

// The concurrent layout's lanes (agent_plan.h): the views' detections and statuses, what
// phase 2 continues from (the center's and down's proposals), each lane's memory use.
struct Lanes {
  const DetectorWeights* weights;
  const agent_plan::Use* uses;  // concurrent_uses(*weights)
  const Frame* frames;
  ViewDetections* views;
  DetectorContext* center;
  uint8_t* scratch;
  int phase;
  ViewProposals center_proposals, down_proposals;
  Status status[concurrent::kLanes];
  std::size_t high_water[concurrent::kLanes];  // the furthest scratch byte each lane touched
  double view_ms[kK];  // each view's detection time (the center's and down's over both phases)
};

// Adds the time since *start to view k's and restarts the clock.
void lap(Lanes& l, int k, Clock::time_point* start) {
  l.view_ms[k] += ms_since(*start);
  *start = Clock::now();
}

Status lane_phase1(Lanes& l, int lane, std::size_t* high_water) {
  const DetectorWeights& w = *l.weights;
  const agent_plan::Use* use = l.uses;
  DetectorContext side;
  Clock::time_point start = Clock::now();
  if (lane == 0) {
    Arena arena = use_arena(l.scratch, use[concurrent::kLeftRight]);
    for (int k : {kLeft, kRight}) {
      LWIT_RETURN_IF_ERROR(detect(w, l.frames[k], arena, serial_executor(), &l.views[k], &side));
      arena.release(0);
      lap(l, k, &start);
    }
    track(use[concurrent::kLeftRight], arena, high_water);
    return Status::Ok();
  }
  Arena center = use_arena(l.scratch, use[concurrent::kCenterProposals]);
  LWIT_RETURN_IF_ERROR(detect_proposals(w, l.frames[kCenter], center, serial_executor(), &l.center_proposals));
  lap(l, kCenter, &start);
  track(use[concurrent::kCenterProposals], center, high_water);
  LWIT_RETURN_IF_ERROR(check_kept(center, use[concurrent::kCenterKept], "center"));
  Arena up = use_arena(l.scratch, use[concurrent::kUp]);
  LWIT_RETURN_IF_ERROR(detect(w, l.frames[kUp], up, serial_executor(), &l.views[kUp], &side));
  lap(l, kUp, &start);
  track(use[concurrent::kUp], up, high_water);
  Arena down = use_arena(l.scratch, use[concurrent::kDownProposals]);
  LWIT_RETURN_IF_ERROR(detect_proposals(w, l.frames[kDown], down, serial_executor(), &l.down_proposals));
  lap(l, kDown, &start);
  track(use[concurrent::kDownProposals], down, high_water);
  return check_kept(down, use[concurrent::kDownKept], "down");
}

Status lane_phase2(Lanes& l, int lane, std::size_t* high_water) {
  const agent_plan::Use& use = l.uses[lane == 0 ? concurrent::kCenterBoxes : concurrent::kDownBoxes];
  Arena arena = use_arena(l.scratch, use);
  DetectorContext side;
  Clock::time_point start = Clock::now();
  const Status s =
      lane == 0 ? detect_boxes(*l.weights, l.center_proposals, arena, serial_executor(), &l.views[kCenter], l.center)
                : detect_boxes(*l.weights, l.down_proposals, arena, serial_executor(), &l.views[kDown], &side);
  lap(l, lane == 0 ? kCenter : kDown, &start);
  track(use, arena, high_water);
  return s;
}

// Copies the model's action and class names, each NUL-terminated, into `names`.
Status bind_names(const ModelFile& model, AgentNames* names) {
  std::size_t at = 0;
  const auto copy = [&](const StringList& list, uint32_t count, uint32_t* offsets, const char* what) {
    for (uint32_t i = 0; i < count; ++i) {
      const uint32_t len = i < list.count ? list.len(i) : 0;
      if (at + len + 1 > AgentNames::kBytes) {
        return Status::Error(StatusCode::kBadModel, "agent: the model's %s take more than %zu bytes", what,
                             AgentNames::kBytes);
      }
      if (len) std::memcpy(names->bytes + at, list.str(i), len);
      names->bytes[at + len] = '\0';
      offsets[i] = static_cast<uint32_t>(at);
      at += len + 1;
    }
    return Status::Ok();
  };
  LWIT_RETURN_IF_ERROR(copy(model.action_names(), kActions, names->action_at, "action names"));
  return copy(model.class_names(), kC, names->object_at, "action and class names");
}

void run_lanes(void* ctx, int64_t begin, int64_t end) {
  Lanes& l = *static_cast<Lanes*>(ctx);
  for (int64_t lane = begin; lane < end; ++lane) {
    // Each lane writes its own slots; the agent combines them after the phase.
    l.status[lane] = l.phase == 1 ? lane_phase1(l, int(lane), &l.high_water[lane])
                                  : lane_phase2(l, int(lane), &l.high_water[lane]);
  }
}

}  // namespace

Status Agent::init(const void* model, std::size_t model_bytes, void* workspace,
                   std::size_t workspace_bytes, const OpenOptions& options) {
  // Workspace errors come first and change nothing. The public constants decide (not the
  // derivations under them), so a size that works keeps working when the detector changes.
  if (!workspace) return Status::Error(StatusCode::kInvalidArgument, "agent: workspace is null");
  if (workspace_bytes < kAgentWorkspaceBytes) {
    return Status::Error(StatusCode::kWorkspaceTooSmall,
                         "agent: workspace of %zu bytes is too small (kAgentWorkspaceBytes = %zu)",
                         workspace_bytes, kAgentWorkspaceBytes);
  }
  state_ = nullptr;
  has_detector_ = false;
  concurrent_views_ = false;
  LWIT_RETURN_IF_ERROR(model_.open(model, model_bytes, options));
  const uint32_t contents = model_.meta().contents;
  if (!(contents & kPolicyBit)) {
    return Status::Error(StatusCode::kBadModel, "agent: the weight file has no policy (meta.contents = %u)",
                         contents);
  }
  uint8_t* base = align_ptr(workspace);
  const bool concurrent = workspace_bytes >= kAgentConcurrentWorkspaceBytes;
  // An int8 detector's bindings: at the end of the layout's scratch (agent_plan.h).
  const std::size_t int8_at = agent_plan::kInt8WeightsAt[concurrent ? 1 : 0];
  // Construct in place (no heap), so that every member's default value holds.
  AgentState* state = ::new (static_cast<void*>(base)) AgentState();
  const bool int8 = (contents & kDetectorBit) && model_.meta().quantization == 1;
  if (contents & kDetectorBit) {
    Int8DetectorWeights* int8_weights =
        int8 ? ::new (static_cast<void*>(base + agent_plan::kKept + int8_at)) Int8DetectorWeights() : nullptr;
    LWIT_RETURN_IF_ERROR(bind_detector(model_, &state->detector, int8_weights));
  }
  LWIT_RETURN_IF_ERROR(policy_.bind(model_, base + agent_plan::kState, agent_plan::kTables));
  LWIT_RETURN_IF_ERROR(bind_names(model_, &state->names));
  has_detector_ = (contents & kDetectorBit) != 0;
  concurrent_views_ = concurrent;
  state_ = state;
  scratch_ = base + agent_plan::kKept;
  high_water_ = static_cast<std::size_t>(scratch_ - static_cast<uint8_t*>(workspace));
  if (int8) note_use(int8_at + sizeof(Int8DetectorWeights));
  return Status::Ok();
}

Status Agent::check_ready(const char* what) const {
  if (!state_) return Status::Error(StatusCode::kInvalidArgument, "agent: %s before init", what);
  return Status::Ok();
}

Status Agent::begin_episode(const char* goal, const char* const* instructions, int count,
                            Executor& executor, int* unknown_words) {
  UnknownWords words;
  LWIT_RETURN_IF_ERROR(begin_episode(goal, instructions, count, executor, &words));
  if (unknown_words) *unknown_words = words.count;
  return Status::Ok();
}

Status Agent::begin_episode(const char* goal, const char* const* instructions, int count,
                            Executor& executor, UnknownWords* unknown_words) {
  LWIT_RETURN_IF_ERROR(check_ready("begin_episode"));
  const agent_plan::Use& use = agent_plan::kPolicyAlone;
  const Status s = policy_.begin_episode(goal, instructions, count, scratch_ + use.at, use.bytes, executor,
                                         unknown_words);
  note_use(agent_plan::end(use));
  return s;
}

Status Agent::run_policy(uint8_t* scratch, std::size_t scratch_bytes, Executor& executor) {
  return policy_.step(state_->views, scratch, scratch_bytes, executor, &state_->policy);
}

void Agent::finish(AgentStepResult* out) const {
  const PolicyStepResult& p = state_->policy;
  *out = AgentStepResult();
  out->done = p.done;
  out->action = p.action;
  out->object = p.object;
  out->views = state_->views;
  out->policy = &state_->policy;
  if (p.has_mask_det && p.mask_det >= 0 && p.mask_det < state_->views[kCenter].count) {
    const ViewDetections& c = state_->views[kCenter];
    out->has_object = true;
    out->object_det = p.mask_det;
    out->object_label = c.labels[p.mask_det];
    out->object_score = c.scores[p.mask_det];
    std::memcpy(out->object_box, c.boxes[p.mask_det], sizeof(out->object_box));
  }
}

Status Agent::step(const uint8_t* const* frames, Executor& executor, AgentStepResult* out) {
  if (!frames) return step(static_cast<const Frame*>(nullptr), executor, out);
  Frame views[kK];
  for (int k = 0; k < kK; ++k) views[k] = model_frame(frames[k]);
  return step(views, executor, out);
}

Status Agent::check_frames(const Frame* frames, const char* what) const {
  if (!frames) return Status::Error(StatusCode::kInvalidArgument, "agent: %s: frames is null", what);
  for (int k = 0; k < kK; ++k) {
    char name[48];
    std::snprintf(name, sizeof(name), "agent: %s: frame %d (%s)", what, k, kViewNames[k]);
    if (!frames[k].data) return Status::Error(StatusCode::kInvalidArgument, "%s is null", name);
    LWIT_RETURN_IF_ERROR(check_frame(frames[k], name));
    if (frames[k].width != kW || frames[k].height != kH) {
      return Status::Error(StatusCode::kInvalidArgument,
                           "%s is %dx%d: the model takes %dx%d (lwit::convert_frame resizes)", name,
                           frames[k].width, frames[k].height, kW, kH);
    }
  }
  return Status::Ok();
}

Status Agent::detect_views(const Frame* frames, Executor& executor, bool* concurrent, std::size_t* used,
                           AgentTimings* timings) {
  const Clock::time_point start = Clock::now();
  *concurrent = concurrent_views_ && executor.threads() >= 2;
  LWIT_RETURN_IF_ERROR(*concurrent ? detect_concurrent(frames, executor, used, timings)
                                   : detect_serial(frames, executor, used, timings));
  timings->detection_ms = ms_since(start);
  return Status::Ok();
}

Status Agent::step(const Frame* frames, Executor& executor, AgentStepResult* out) {
  const Clock::time_point start = Clock::now();
  LWIT_RETURN_IF_ERROR(check_ready("step"));
  if (!has_detector_) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "agent: the weight file has no detector: use step_detections()");
  }
  if (!out) return Status::Error(StatusCode::kInvalidArgument, "agent: step: null argument");
  LWIT_RETURN_IF_ERROR(check_frames(frames, "step"));
  // Policy errors (no episode, episode done) must leave everything untouched: check first.
  const PolicyEpisodeState& ps = policy_.state();
  if (!ps.active) return Status::Error(StatusCode::kInvalidArgument, "agent: step before begin_episode");
  if (ps.done) return Status::Error(StatusCode::kEpisodeDone, "agent: the episode is done");

  // The views; then the policy and the mask at the layout's uses (agent_plan.h).
  AgentTimings timings;
  bool concurrent = false;
  std::size_t used = 0;  // the furthest scratch byte touched
  LWIT_RETURN_IF_ERROR(detect_views(frames, executor, &concurrent, &used, &timings));
  const DetectorWeights& w = state_->detector;
  const agent_plan::Use& policy_use =
      concurrent ? concurrent_uses(w)[concurrent::kPolicy] : serial_uses(w)[agent_plan::serial::kPolicy];
  const agent_plan::Use& mask_use =
      concurrent ? concurrent_uses(w)[concurrent::kMask] : serial_uses(w)[agent_plan::serial::kMask];
  const Clock::time_point policy_start = Clock::now();
  LWIT_RETURN_IF_ERROR(run_policy(scratch_ + policy_use.at, policy_use.bytes, executor));
  used = agent_plan::max2(used, agent_plan::end(policy_use));  // the policy reports no high water
  timings.policy_ms = ms_since(policy_start);
  finish(out);
  if (out->has_object) {
    const Clock::time_point mask_start = Clock::now();
    Arena arena = use_arena(scratch_, mask_use);
    LWIT_RETURN_IF_ERROR(mask_for(state_->detector, state_->center, out->object_det, arena, executor,
                                  nullptr, state_->mask));
    track(mask_use, arena, &used);
    out->has_mask = true;
    out->mask = state_->mask;
    timings.mask_ms = ms_since(mask_start);
  }
  note_use(used);
  timings.total_ms = ms_since(start);
  out->timings = timings;
  return Status::Ok();
}

Status Agent::detect(const Frame* frames, Executor& executor, ViewDetections* views, float* center_masks,
                     AgentTimings* timings) {
  const Clock::time_point start = Clock::now();
  LWIT_RETURN_IF_ERROR(check_ready("detect"));
  if (!has_detector_) return Status::Error(StatusCode::kInvalidArgument, "agent: the weight file has no detector");
  if (!views) return Status::Error(StatusCode::kInvalidArgument, "agent: detect: views is null");
  LWIT_RETURN_IF_ERROR(check_frames(frames, "detect"));
  AgentTimings t;
  bool concurrent = false;
  std::size_t used = 0;
  LWIT_RETURN_IF_ERROR(detect_views(frames, executor, &concurrent, &used, &t));
  if (views != state_->views) std::memcpy(views, state_->views, sizeof(state_->views));
  if (center_masks && state_->views[kCenter].count > 0) {
    const agent_plan::Use& use = concurrent ? concurrent_uses(state_->detector)[concurrent::kAllMasks]
                                            : serial_uses(state_->detector)[agent_plan::serial::kAllMasks];
    const Clock::time_point mask_start = Clock::now();
    Arena arena = use_arena(scratch_, use);
    LWIT_RETURN_IF_ERROR(all_masks(state_->detector, state_->center, arena, executor, center_masks, nullptr));
    track(use, arena, &used);
    t.mask_ms = ms_since(mask_start);
  }
  note_use(used);
  t.total_ms = ms_since(start);
  if (timings) *timings = t;
  return Status::Ok();
}

Status Agent::detect_concurrent(const Frame* frames, Executor& executor, std::size_t* used,
                                AgentTimings* timings) {
  // The two lanes' phases (agent_plan.h). A lane's detections are the same bits as on any
  // executor (detect_proposals + detect_boxes is detect(), deterministic), so this is the
  // serial result.
  Lanes lanes{&state_->detector, concurrent_uses(state_->detector), frames, state_->views, &state_->center,
              scratch_, 1, {}, {}, {}, {}, {}};
  for (int phase = 1; phase <= 2; ++phase) {
    lanes.phase = phase;
    executor.parallel_for(concurrent::kLanes, 1, run_lanes, &lanes);
    for (const Status& s : lanes.status) LWIT_RETURN_IF_ERROR(s);
  }
  for (std::size_t h : lanes.high_water) *used = h > *used ? h : *used;
  for (int k = 0; k < kK; ++k) timings->detector_ms[k] = lanes.view_ms[k];
  return Status::Ok();
}

Status Agent::detect_serial(const Frame* frames, Executor& executor, std::size_t* used, AgentTimings* timings) {
  namespace serial = agent_plan::serial;
  const agent_plan::Use* uses = serial_uses(state_->detector);
  // Side views first, each released after use; the center view last, its context kept.
  for (int k : kSideViews) {
    const Clock::time_point view_start = Clock::now();
    Arena arena = use_arena(scratch_, uses[serial::kSideView]);
    DetectorContext side;
    LWIT_RETURN_IF_ERROR(lwit::detect(state_->detector, frames[k], arena, executor, &state_->views[k], &side));
    track(uses[serial::kSideView], arena, used);
    timings->detector_ms[k] = ms_since(view_start);
  }
  const Clock::time_point view_start = Clock::now();
  Arena center = use_arena(scratch_, uses[serial::kCenterDetect]);
  LWIT_RETURN_IF_ERROR(lwit::detect(state_->detector, frames[kCenter], center, executor, &state_->views[kCenter],
                                    &state_->center));
  track(uses[serial::kCenterDetect], center, used);
  timings->detector_ms[kCenter] = ms_since(view_start);
  if (center.used() > uses[serial::kCenterContext].bytes) {
    return Status::Error(StatusCode::kWorkspaceTooSmall,
                         "agent: the center view's context (%zu bytes) outgrew its plan (%zu)", center.used(),
                         uses[serial::kCenterContext].bytes);
  }
  return Status::Ok();
}

void Agent::note_use(std::size_t scratch_used) {
  const std::size_t used = static_cast<std::size_t>(scratch_ - reinterpret_cast<uint8_t*>(state_)) +
                           scratch_used + kAlignment;
  if (used > high_water_) high_water_ = used;
}

Status Agent::step_detections(const ViewDetections* views, const float* center_masks,
                              Executor& executor, AgentStepResult* out) {
  LWIT_RETURN_IF_ERROR(check_ready("step_detections"));
  if (!views || !out) {
    return Status::Error(StatusCode::kInvalidArgument, "agent: step_detections: null argument");
  }
  for (int k = 0; k < kK; ++k) {
    if (views[k].count < 0 || views[k].count > kN) {
      return Status::Error(StatusCode::kBadInput, "agent: view %d has %d detections (0..%d)", k,
                           views[k].count, kN);
    }
  }
  // Run the policy on a copy in the kept state (the caller's views may be anywhere).
  const Clock::time_point start = Clock::now();
  if (views != state_->views) std::memcpy(state_->views, views, sizeof(state_->views));
  const agent_plan::Use& use = agent_plan::kPolicyAlone;
  const Status s = run_policy(scratch_ + use.at, use.bytes, executor);
  const double policy_ms = ms_since(start);
  note_use(agent_plan::end(use));
  if (!s.ok()) return s;
  finish(out);
  if (out->has_object && center_masks) {
    const float* probabilities = center_masks + static_cast<std::size_t>(out->object_det) * kH * kW;
    const float thresh = model_.meta().mask_thresh;  // "probability > 0.5" (SPEC section 2)
    for (int i = 0; i < kH * kW; ++i) state_->mask[i] = probabilities[i] > thresh ? 1 : 0;
    out->has_mask = true;
    out->mask = state_->mask;
  }
  out->timings.policy_ms = policy_ms;
  out->timings.total_ms = ms_since(start);
  return Status::Ok();
}

const char* Agent::action_name(int action) const {
  if (!state_ || action < 0 || action >= kActions) return "";
  return state_->names.bytes + state_->names.action_at[action];
}

const char* Agent::object_name(int object) const {
  if (!state_ || object < 0 || object >= kC) return "";
  return state_->names.bytes + state_->names.object_at[object];
}

const char* Agent::detector_precision() const {
  if (!state_ || !has_detector_) return "";
  return state_->detector.precision == DetectorPrecision::kInt8 ? "int8" : "fp32";
}

const char* Agent::policy_precision() const {
  if (!state_) return "";
  return policy_.weights().precision == PolicyPrecision::kInt8 ? "int8" : "fp32";
}

const char* Agent::detector_kernel_body() const {
  if (!state_ || !has_detector_) return "";
  return state_->detector.precision == DetectorPrecision::kInt8 ? kernels::int8_isa_name(kernels::active_int8_isa())
                                                                : kernels::isa_name(kernels::active_isa());
}

ActionKind Agent::action_kind(int action) const {
  if (!state_ || action < 0 || action >= kActions) return ActionKind::kVirtual;
  return policy_.weights().action_kinds[action];
}

}  // namespace lwit
