// The LWIT agent: the whole data path of one robot step in one call.
//
//   K frames (300x300; RGB8, BGR8, RGBA8 or BGRA8, any row stride: lwit/frame.h)
//   -> detector per view -> object features -> policy
//   (COMPLETE loop included) -> one robot action, and for a manipulation the selected
//   center-view object: its class, score, box and binary mask.
//
//   static uint8_t workspace[lwit::kAgentWorkspaceBytes];   // or any caller memory
//   lwit::MappedModel model;                                // lwit/mapped_model.h
//   model.open("model.lwt");
//   lwit::Agent agent;
//   agent.init(model.data(), model.size(), workspace, sizeof(workspace));   // used in place
//   agent.begin_episode(goal, instructions, count, executor);
//   lwit::AgentStepResult r;
//   lwit::Frame frames[lwit::kK];   // lwit::convert_frame() makes them from other cameras
//   while (agent.step(frames, executor, &r).ok() && !r.done) {
//     printf("%s\n", agent.action_name(r.action));   // r.timings: per-stage milliseconds
//   }
//
// Never allocates, never throws, never creates threads (they come from the caller's
// Executor; results are bit-identical for any thread count). The model buffer and the
// workspace belong to the caller and must stay alive and unchanged while the agent is used;
// the agent keeps pointers into both. The workspace holds the step's outputs (detections,
// mask, policy records: AgentStepResult points at them, valid until the next step,
// detect, begin_episode or init) and all scratch memory of the detector and the policy.
#pragma once

#include <cstddef>
#include <cstdint>

#include "lwit/detections.h"
#include "lwit/executor.h"
#include "lwit/frame.h"
#include "lwit/mapped_model.h"
#include "lwit/export.h"
#include "lwit/model_file.h"
#include "lwit/policy.h"
#include "lwit/sizes.h"
#include "lwit/status.h"

namespace lwit {

// Bytes of the one workspace the agent needs (any alignment), in two sizes; Agent::init
// chooses the layout by the size it is given. Each is the memory plan's high-water mark
// (runtime/agent/agent_plan.h over the detector's and the policy's plans) + kAlignment for
// an unaligned start, rounded up to a multiple of kAlignment (so that
// aligned_alloc(kAlignment, size) is a valid call), static_asserted equal to it (a public
// header cannot include the runtime's private detector headers, so the values are written
// out here).
//
// kAgentWorkspaceBytes, the minimum: the agent's kept state (detector bindings, the step's
// detections, mask and policy records, the center view's detection context, and the
// policy's bind-time tables, kPolicyTablesBytes) and the largest scratch of one step with
// the views detected one after another: the detector over one view, or the center view's
// kept pyramid + the policy or the mask head.
constexpr std::size_t kAgentWorkspaceBytes = 57680256;  // 55.0 MiB
// kAgentConcurrentWorkspaceBytes: a region for the center view's pyramid and two detector
// arenas, so that with an executor of 2 or more threads the views are detected in two
// lanes at once, each on one thread: lane 0 left, right and the center's box branch, lane 1
// the center's trunk and RPN, up, and down (agent_plan.h). Detection is intra-op parallel
// too, but whole views scale better over threads than a view's stages do. Results are
// bit-identical to the minimum layout and to any thread count. With less, views run one
// at a time. Two lanes whatever the thread count (a third thread helps the policy only).
constexpr std::size_t kAgentConcurrentWorkspaceBytes = 121369344;  // 115.7 MiB

// Wall-clock time of the stages of one call, in milliseconds (steady clock; no allocation).
// With concurrent views (concurrent_views(), 2+ threads) the views run in two lanes at once,
// so the per-view times overlap and add up to more than detection_ms.
struct AgentTimings {
  double detector_ms[kK] = {0, 0, 0, 0, 0};  // each view's detector (SPEC view order); 0 when not run
  double detection_ms = 0;  // all views, start to end
  double policy_ms = 0;     // the policy timesteps of the step (COMPLETE loop included)
  double mask_ms = 0;       // the selected detection's mask, or detect()'s center masks; 0 when not run
  double total_ms = 0;      // the whole call
};

struct AgentStepResult {
  bool done = false;          // the episode finished in this step: no robot action
  int32_t action = -1;        // robot action 0..kNA-1 (model's meta.action_names), -1 if done
  int32_t object = 0;         // argmax of the instruction decoder's object distribution
  // A manipulation with a valid center detection selected by the mask decoder:
  bool has_object = false;
  int32_t object_det = -1;    // index into views[kCenter]
  int32_t object_label = 0;   // its detector class (meta.class_names)
  float object_score = 0;
  float object_box[4] = {0, 0, 0, 0};  // x1, y1, x2, y2 in frame pixels
  // Its binary mask (kH x kW, row-major, 1 = object): present when the detector ran or the
  // caller supplied center-view mask probabilities.
  bool has_mask = false;
  const uint8_t* mask = nullptr;
  const ViewDetections* views = nullptr;     // kK views (SPEC order) the policy saw
  const PolicyStepResult* policy = nullptr;  // every policy timestep of this step
  AgentTimings timings;
};

// Bytes of detect()'s center_masks: kN masks of kH x kW floats.
constexpr std::size_t kDetectMasksBytes = std::size_t(kN) * kH * kW * sizeof(float);

struct AgentState;  // the agent's kept state, inside the workspace (runtime/agent/)

// An Agent object holds the policy's episode state (about 100 KB, sizeof(lwit::Agent):
// better static or on the application's heap than on a small stack) and pointers into the
// model and the workspace (which holds everything else, the policy's tables included).
//
// Threads: distinct Agents may be used at the same time from different threads, on one
// model buffer (it is only read) and each with its own workspace; they give the results
// they give one after the other (tests/agent/test_agent_faults.cpp). One Agent is not
// thread-safe: calls to it (and reads of its AgentStepResult) must not overlap. An Executor
// may be shared by agents in several threads if its parallel_for may be called from
// several threads (ThreadPool's may; serial_executor() is stateless).
class LWIT_API Agent {
 public:
  Agent() = default;
  Agent(const Agent&) = delete;  // the bindings point into this object
  Agent& operator=(const Agent&) = delete;

  // Validates the weight file (ModelFile::open) and binds the detector (when the file has
  // one) and the policy. workspace: at least kAgentWorkspaceBytes; with at least
  // kAgentConcurrentWorkspaceBytes, steps detect views concurrently on an executor of 2 or
  // more threads. A null or too small workspace is refused before anything changes (an
  // initialised agent stays as it was); any other error ends the agent's episode.
  Status init(const void* model, std::size_t model_bytes, void* workspace,
              std::size_t workspace_bytes, const OpenOptions& options = OpenOptions());

  // Starts an episode (SPEC section 5 language rules). On error the previous episode
  // state is untouched. unknown_words (optional): how many tokens are not in the
  // vocabulary; the UnknownWords overload also says which (spans into goal and
  // instructions, lwit/policy.h).
  Status begin_episode(const char* goal, const char* const* instructions, int count,
                       Executor& executor, int* unknown_words = nullptr);
  Status begin_episode(const char* goal, const char* const* instructions, int count,
                       Executor& executor, UnknownWords* unknown_words);

  // One robot step from kK frames (frames[0..kK), SPEC view order: center, left, right, up,
  // down), each kW x kH (300x300) in any PixelFormat and row stride (lwit/frame.h;
  // convert_frame() makes them from other camera frames). Another size, a bad stride or
  // format, or a null pointer is refused (kInvalidArgument) before anything changes. The
  // four formats give bit-identical results for the same pixels. Needs a weight file with
  // a detector.
  Status step(const Frame* frames, Executor& executor, AgentStepResult* out);
  // The same for kK bare pointers, each to kH x kW x 3 bytes of packed RGB8 (row-major, no
  // row padding): the pointer says nothing about the layout, so BGR or another size cannot
  // be detected here. Prefer the Frame overload.
  Status step(const uint8_t* const* frames, Executor& executor, AgentStepResult* out);

  // One robot step from the caller's detections (views[0..kK), SPEC view order; the
  // detector is skipped). center_masks (optional): views[kCenter].count x kH x kW mask
  // probabilities; without them a manipulation returns the detection and no mask.
  Status step_detections(const ViewDetections* views, const float* center_masks,
                         Executor& executor, AgentStepResult* out);

  // Detection only (no policy, no episode needed): the kK frames' detections into
  // views[0..kK) (caller memory, SPEC view order), the same bits as step() would give, and,
  // when center_masks is not null, every center detection's mask probabilities into
  // center_masks[views[kCenter].count][kH * kW] (caller memory of kDetectMasksBytes; the
  // batched mask head: within torchvision's agreement of step()'s mask, not always its last
  // bit). step_detections(views, center_masks, ...) then runs the policy on them, so a
  // controller can detect at a lower rate than it steps. timings (optional): detector_ms,
  // detection_ms, mask_ms, total_ms. Frames are checked as in step(). It reuses the
  // workspace, so the previous step's AgentStepResult is no longer valid.
  Status detect(const Frame* frames, Executor& executor, ViewDetections* views,
                float* center_masks = nullptr, AgentTimings* timings = nullptr);

  // Names from the weight file's metadata, NUL-terminated (copied into the workspace at
  // init): action_name(a) for a in [0, kActions) (kComplete is the virtual COMPLETE), and
  // object_name(o) for o in [0, kC) (the detector classes, which are also the instruction
  // decoder's objects: 0 is background / None). "" for an index out of range or before init.
  const char* action_name(int action) const;
  const char* object_name(int object) const;
  // The kind of action 0..kActions (meta.action_kinds): kManip actions select an object.
  ActionKind action_kind(int action) const;

  bool initialised() const { return state_ != nullptr; }
  bool has_detector() const { return has_detector_; }
  // The detector's precision, read from the weight file: "fp32" or "int8" ("" without a
  // detector or before init); and the kernel body its layers run on this CPU for that
  // precision ("avx512", "avx2", "plain", "neon" for fp32; kernels/int8's body names, e.g.
  // "avx512bw", "avx512vnni", for int8).
  const char* detector_precision() const;
  const char* detector_kernel_body() const;
  // The policy's precision, read from the weight file: "fp32" or "int8" (its vis_proj and
  // LSTM cells in int8 on the int8 body; "" before init).
  const char* policy_precision() const;
  // The workspace holds two detector arenas (kAgentConcurrentWorkspaceBytes).
  bool concurrent_views() const { return concurrent_views_; }
  const ModelFile& model() const { return model_; }
  const Policy& policy() const { return policy_; }
  // Bytes of the workspace used so far at most, counting the kAlignment bytes a workspace
  // at any alignment may lose (so a step reaches kAgentWorkspaceBytes, or
  // kAgentConcurrentWorkspaceBytes in that layout; for tests and sizing).
  std::size_t workspace_high_water() const { return high_water_; }

 private:
  Status check_ready(const char* what) const;
  Status check_frames(const Frame* frames, const char* what) const;
  Status run_policy(uint8_t* scratch, std::size_t scratch_bytes, Executor& executor);
  void finish(AgentStepResult* out) const;
  // Detects the kK views into state_->views, the center's context kept, in the concurrent
  // or the serial layout (agent_plan.h); *concurrent says which. *used grows to the furthest
  // scratch byte touched.
  Status detect_views(const Frame* frames, Executor& executor, bool* concurrent, std::size_t* used,
                      AgentTimings* timings);
  Status detect_concurrent(const Frame* frames, Executor& executor, std::size_t* used, AgentTimings* timings);
  Status detect_serial(const Frame* frames, Executor& executor, std::size_t* used, AgentTimings* timings);
  void note_use(std::size_t scratch_used);

  ModelFile model_;
  Policy policy_;
  bool has_detector_ = false;
  bool concurrent_views_ = false;
  AgentState* state_ = nullptr;   // in the workspace
  uint8_t* scratch_ = nullptr;    // the rest of the workspace
  std::size_t high_water_ = 0;
};

}  // namespace lwit
