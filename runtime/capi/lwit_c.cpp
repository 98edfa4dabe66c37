// The C API (lwit/lwit.h) over lwit::Agent: the C structs are the C++ ones' layouts
// (checked below), so results are handed out as pointers into the workspace, not copied.
#include "lwit/lwit.h"

#include <cstddef>
#include <cstdio>
#include <cstring>
#include <new>

#include "lwit/agent.h"
#include "lwit/frame.h"
#include "lwit/mapped_model.h"

namespace {

// The layouts the C API shares with the C++ one.
#define LWIT_SAME_FIELD(c, cpp, field) \
  static_assert(offsetof(c, field) == offsetof(cpp, field), #c "." #field " is not at " #cpp "'s offset")
static_assert(sizeof(lwit_detections) == sizeof(lwit::ViewDetections), "lwit_detections != ViewDetections");
LWIT_SAME_FIELD(lwit_detections, lwit::ViewDetections, boxes);
LWIT_SAME_FIELD(lwit_detections, lwit::ViewDetections, labels);
LWIT_SAME_FIELD(lwit_detections, lwit::ViewDetections, scores);
LWIT_SAME_FIELD(lwit_detections, lwit::ViewDetections, features);
LWIT_SAME_FIELD(lwit_detections, lwit::ViewDetections, proposal);
static_assert(sizeof(lwit_timestep) == sizeof(lwit::PolicyTimestep), "lwit_timestep != PolicyTimestep");
LWIT_SAME_FIELD(lwit_timestep, lwit::PolicyTimestep, mask_det);
LWIT_SAME_FIELD(lwit_timestep, lwit::PolicyTimestep, p_mask_count);
LWIT_SAME_FIELD(lwit_timestep, lwit::PolicyTimestep, p_action);
LWIT_SAME_FIELD(lwit_timestep, lwit::PolicyTimestep, p_instr_action);
LWIT_SAME_FIELD(lwit_timestep, lwit::PolicyTimestep, p_instr_object);
LWIT_SAME_FIELD(lwit_timestep, lwit::PolicyTimestep, view_gate);
LWIT_SAME_FIELD(lwit_timestep, lwit::PolicyTimestep, p_mask);
static_assert(sizeof(lwit_timings) == sizeof(lwit::AgentTimings), "lwit_timings != AgentTimings");
LWIT_SAME_FIELD(lwit_timings, lwit::AgentTimings, total_ms);
static_assert(sizeof(lwit_unknown_words) == sizeof(lwit::UnknownWords), "lwit_unknown_words != UnknownWords");
LWIT_SAME_FIELD(lwit_unknown_words, lwit::UnknownWords, words);
static_assert(sizeof(lwit_unknown_word) == sizeof(lwit::UnknownWord), "lwit_unknown_word != UnknownWord");
#undef LWIT_SAME_FIELD
static_assert(LWIT_K == lwit::kK && LWIT_N == lwit::kN && LWIT_F == lwit::kF && LWIT_H == lwit::kH &&
                  LWIT_W == lwit::kW && LWIT_C == lwit::kC && LWIT_NA == lwit::kNA &&
                  LWIT_ACTIONS == lwit::kActions && LWIT_NO == lwit::kNO && LWIT_LMAX == lwit::kLMax &&
                  LWIT_ALIGNMENT == lwit::kAlignment && LWIT_MAX_UNKNOWN_WORDS == lwit::kMaxUnknownWords,
              "lwit.h's sizes differ from lwit/sizes.h");
static_assert(LWIT_MESSAGE_BYTES == sizeof(lwit::Status::message), "LWIT_MESSAGE_BYTES != Status::message");
static_assert(LWIT_BAD_INPUT == static_cast<int>(lwit::StatusCode::kBadInput) &&
                  LWIT_INTERNAL == static_cast<int>(lwit::StatusCode::kInternal),
              "lwit_status differs from lwit::StatusCode");
static_assert(LWIT_BGRA8 == static_cast<int>(lwit::PixelFormat::kBGRA8), "lwit_pixel_format != PixelFormat");
static_assert(sizeof(lwit_frame) == sizeof(lwit::Frame) && offsetof(lwit_frame, stride) == offsetof(lwit::Frame, stride) &&
                  offsetof(lwit_frame, format) == offsetof(lwit::Frame, format),
              "lwit_frame != Frame");

// The caller's lwit_executor as an lwit::Executor (serial when it has no parallel_for).
class CExecutor final : public lwit::Executor {
 public:
  explicit CExecutor(const lwit_executor* e) {
    if (e && e->parallel_for && e->threads >= 1) c_ = *e;
  }
  int threads() const override { return c_.parallel_for ? c_.threads : 1; }
  void parallel_for(int64_t n, int64_t grain, lwit::RangeFn fn, void* ctx) override {
    if (c_.parallel_for) {
      c_.parallel_for(c_.user, n, grain, fn, ctx);
    } else if (n > 0) {
      fn(ctx, 0, n);
    }
  }

 private:
  lwit_executor c_{1, nullptr, nullptr};
};

const char kMemoryMessage[] =
    "lwit_agent_init: agent memory is null or smaller than lwit_agent_size()";

int fail(char* message, const lwit::Status& s) {
  if (message) std::snprintf(message, LWIT_MESSAGE_BYTES, "%s", s.message);
  return static_cast<int>(s.code);
}

const lwit::Frame* as_frames(const lwit_frame* frames) { return reinterpret_cast<const lwit::Frame*>(frames); }

}  // namespace

struct lwit_agent {
  explicit lwit_agent(const lwit_executor* e) : executor(e) {}
  lwit::Agent agent;
  CExecutor executor;
  char message[LWIT_MESSAGE_BYTES] = {};

  int done(const lwit::Status& s) {
    std::snprintf(message, sizeof(message), "%s", s.message);
    return static_cast<int>(s.code);
  }
  void fill(const lwit::AgentStepResult& r, lwit_step_result* out) const {
    *out = lwit_step_result();
    out->done = r.done ? 1 : 0;
    out->action = r.action;
    out->action_name = r.action >= 0 ? agent.action_name(r.action) : "";
    out->object = r.object;
    out->has_object = r.has_object ? 1 : 0;
    out->object_det = r.object_det;
    out->object_label = r.object_label;
    out->object_name = r.has_object ? agent.object_name(r.object_label) : "";
    out->object_score = r.object_score;
    std::memcpy(out->object_box, r.object_box, sizeof(out->object_box));
    out->has_mask = r.has_mask ? 1 : 0;
    out->mask = r.mask;
    out->views = reinterpret_cast<const lwit_detections*>(r.views);
    out->timestep_count = r.policy ? r.policy->timestep_count : 0;
    out->timesteps = r.policy ? reinterpret_cast<const lwit_timestep*>(r.policy->timesteps) : nullptr;
    std::memcpy(&out->timings, &r.timings, sizeof(out->timings));
  }
};

namespace {

lwit_agent* placed(void* memory) {
  const std::uintptr_t a = reinterpret_cast<std::uintptr_t>(memory);
  const std::uintptr_t al = alignof(lwit_agent);
  return reinterpret_cast<lwit_agent*>((a + al - 1) / al * al);
}

}  // namespace

static_assert(sizeof(lwit_agent) + alignof(lwit_agent) <= LWIT_AGENT_MEMORY_BYTES,
              "raise LWIT_AGENT_MEMORY_BYTES (lwit/lwit.h)");

extern "C" {

const char* lwit_status_name(int status) {
  if (status < 0 || status > LWIT_INTERNAL) return "unknown";
  return lwit::status_code_name(static_cast<lwit::StatusCode>(status));
}

int lwit_convert_frame(const lwit_frame* source, const lwit_rect* crop, uint8_t* rgb, int32_t out_width,
                       int32_t out_height, char* message) {
  if (!source) return fail(message, lwit::Status::Error(lwit::StatusCode::kInvalidArgument, "convert_frame: source is null"));
  lwit::FrameRect r;
  if (crop) r = lwit::FrameRect{crop->x, crop->y, crop->width, crop->height};
  return fail(message, lwit::convert_frame(*as_frames(source), crop ? &r : nullptr, rgb, out_width, out_height));
}

int lwit_model_map(const char* path, lwit_mapped_model* model, char* message) {
  if (!model) return fail(message, lwit::Status::Error(lwit::StatusCode::kInvalidArgument, "lwit_model_map: model is null"));
  model->data = nullptr;
  model->size = 0;
  lwit::MappedModel m;
  const lwit::Status s = m.open(path);
  if (s.ok()) {
    model->data = m.data();
    model->size = m.size();
    m.release();
  }
  return fail(message, s);
}

void lwit_model_unmap(lwit_mapped_model* model) {
  if (!model) return;
  lwit::MappedModel::unmap(model->data, model->size);
  model->data = nullptr;
  model->size = 0;
}

size_t lwit_agent_size(void) { return sizeof(lwit_agent) + alignof(lwit_agent); }

size_t lwit_workspace_size(int concurrent) {
  return concurrent ? lwit::kAgentConcurrentWorkspaceBytes : lwit::kAgentWorkspaceBytes;
}

int lwit_agent_init(void* memory, size_t memory_bytes, const void* model, size_t model_bytes, void* workspace,
                    size_t workspace_bytes, const lwit_executor* executor, lwit_agent** agent) {
  if (agent) *agent = nullptr;
  if (!memory || memory_bytes < lwit_agent_size() || !agent) return LWIT_INVALID_ARGUMENT;
  lwit_agent* a = ::new (static_cast<void*>(placed(memory))) lwit_agent(executor);
  *agent = a;
  return a->done(a->agent.init(model, model_bytes, workspace, workspace_bytes));
}

const char* lwit_agent_message(const lwit_agent* agent) { return agent ? agent->message : kMemoryMessage; }

int lwit_agent_has_detector(const lwit_agent* agent) { return agent && agent->agent.has_detector() ? 1 : 0; }

const char* lwit_agent_action_name(const lwit_agent* agent, int action) {
  return agent ? agent->agent.action_name(action) : "";
}

const char* lwit_agent_object_name(const lwit_agent* agent, int object) {
  return agent ? agent->agent.object_name(object) : "";
}

int lwit_agent_action_kind(const lwit_agent* agent, int action) {
  return agent ? static_cast<int>(agent->agent.action_kind(action)) : LWIT_ACTION_VIRTUAL;
}

int lwit_agent_begin_episode(lwit_agent* agent, const char* goal, const char* const* instructions, int count,
                             lwit_unknown_words* unknown) {
  if (!agent) return LWIT_INVALID_ARGUMENT;
  lwit::UnknownWords words;
  const lwit::Status s = agent->agent.begin_episode(goal, instructions, count, agent->executor, &words);
  if (s.ok() && unknown) std::memcpy(unknown, &words, sizeof(words));
  return agent->done(s);
}

int lwit_agent_step(lwit_agent* agent, const lwit_frame* frames, lwit_step_result* out) {
  if (!agent) return LWIT_INVALID_ARGUMENT;
  lwit::AgentStepResult r;
  const lwit::Status s = agent->agent.step(as_frames(frames), agent->executor, out ? &r : nullptr);
  if (s.ok()) agent->fill(r, out);
  return agent->done(s);
}

int lwit_agent_step_detections(lwit_agent* agent, const lwit_detections* views, const float* center_masks,
                               lwit_step_result* out) {
  if (!agent) return LWIT_INVALID_ARGUMENT;
  lwit::AgentStepResult r;
  const lwit::Status s = agent->agent.step_detections(reinterpret_cast<const lwit::ViewDetections*>(views),
                                                      center_masks, agent->executor, out ? &r : nullptr);
  if (s.ok()) agent->fill(r, out);
  return agent->done(s);
}

int lwit_agent_detect(lwit_agent* agent, const lwit_frame* frames, lwit_detections* views, float* center_masks,
                      lwit_timings* timings) {
  if (!agent) return LWIT_INVALID_ARGUMENT;
  lwit::AgentTimings t;
  const lwit::Status s = agent->agent.detect(as_frames(frames), agent->executor,
                                             reinterpret_cast<lwit::ViewDetections*>(views), center_masks, &t);
  if (s.ok() && timings) std::memcpy(timings, &t, sizeof(t));
  return agent->done(s);
}

}  // extern "C"
