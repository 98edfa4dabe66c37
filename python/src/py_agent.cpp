#include "py_agent.h"

#include <pybind11/stl.h>

#include <cstdlib>
#include <cstring>
#include <new>

#include "arrays.h"
#include "errors.h"

namespace lwit_py {
namespace {

constexpr const char* kViewNames[lwit::kK] = {"center", "left", "right", "up", "down"};

std::string view_label(const char* what, int k) {
  return std::string(what) + "[" + std::to_string(k) + "] (" + kViewNames[k] + ")";
}

std::vector<std::string> names(const lwit::StringList& list) {
  std::vector<std::string> out;
  for (uint32_t i = 0; i < list.count; ++i) out.emplace_back(list.str(i), list.len(i));
  return out;
}

void check_view_count(const py::sequence& items, const char* what) {
  const std::size_t n = py::len(items);
  if (n != lwit::kK) {
    raise_value_error(std::string(what) + ": " + std::to_string(lwit::kK) +
                      " views expected (center, left, right, up, down), got " + std::to_string(n));
  }
}

}  // namespace

void PyAgent::FreeDeleter::operator()(void* p) const { std::free(p); }

PyAgent::PyAgent(const std::string& model_path, int threads) : model_path_(model_path) {
  if (threads < 0 || threads > lwit::kMaxPoolThreads) {
    raise_value_error("lwit.Agent: threads must be 0.." + std::to_string(lwit::kMaxPoolThreads) +
                      " (0 = all cores), got " + std::to_string(threads));
  }
  std::string error;
  if (!model_.open(model_path, &error)) raise_os_error(error);
  workspace_.reset(std::aligned_alloc(lwit::kAlignment, kWorkspaceBytes));
  if (!workspace_) throw std::bad_alloc();
  agent_.reset(new lwit::Agent());
  lwit::Status s;
  {
    py::gil_scoped_release released;  // init reads the whole file once (its checksums)
    s = agent_->init(model_.data(), model_.size(), workspace_.get(), kWorkspaceBytes);
  }
  if (!s.ok()) {
    lwit::Status named = s;
    std::snprintf(named.message, sizeof(named.message), "%s: %s", model_path.c_str(), s.message);
    raise_status(named);
  }
  has_detector_ = agent_->has_detector();
  action_names_ = names(agent_->model().action_names());
  class_names_ = names(agent_->model().class_names());
  for (std::size_t i = 0; i < action_names_.size(); ++i) {
    manipulation_.push_back(agent_->model().action_kinds()[i] == static_cast<uint8_t>(lwit::ActionKind::kManip));
  }
  views_.reset(new lwit::ViewDetections[lwit::kK]);
  if (threads != 1) pool_.reset(new lwit::ThreadPool(threads));
}

PyAgent::~PyAgent() = default;

std::unique_lock<std::mutex> PyAgent::lock(const char* what) {
  std::unique_lock<std::mutex> guard(mutex_, std::defer_lock);
  {
    py::gil_scoped_release released;  // another thread may hold the agent in a step
    guard.lock();
  }
  if (!agent_) raise_runtime_error(std::string("lwit.Agent.") + what + ": the agent is closed");
  return guard;
}

lwit::Executor& PyAgent::executor() { return pool_ ? *pool_ : lwit::serial_executor(); }

int PyAgent::threads() const { return pool_ ? pool_->threads() : 1; }

py::object PyAgent::begin_episode(const std::string& goal, const std::vector<std::string>& instructions) {
  auto guard = lock("begin_episode");
  std::vector<const char*> texts;
  for (const std::string& s : instructions) texts.push_back(s.c_str());
  int unknown = 0;
  lwit::Status s;
  {
    py::gil_scoped_release released;
    s = agent_->begin_episode(goal.c_str(), texts.data(), static_cast<int>(texts.size()), executor(),
                              &unknown);
  }
  if (!s.ok()) raise_status(s);
  return py::int_(unknown);
}

const uint8_t* PyAgent::frame_pixels(const py::object& frame, int k) {
  const std::string where = "step: " + view_label("frames", k);
  if (!py::isinstance<py::array>(frame)) {
    raise_type_error(where + ": a numpy array expected, got " + type_name(frame));
  }
  const py::array a = py::reinterpret_borrow<py::array>(frame);
  if (a.dtype().kind() != 'u' || a.itemsize() != 1) {
    raise_value_error(where + ": dtype " + dtype_name(a) + ", expected uint8");
  }
  if (a.ndim() != 3 || a.shape(2) != 3) {
    raise_value_error(where + ": shape " + shape_text(a) + ", expected (height, width, 3) RGB");
  }
  if (a.shape(0) != lwit::kH || a.shape(1) != lwit::kW) {
    raise_value_error(where + ": shape " + shape_text(a) + ", the agent takes " + std::to_string(lwit::kH) +
                      "x" + std::to_string(lwit::kW) + " frames");
  }
  const uint8_t* base = static_cast<const uint8_t*>(a.data());
  if (a.strides(0) == lwit::kW * 3 && a.strides(1) == 3 && a.strides(2) == 1) return base;
  // Any other layout (a view of a larger image, a transposed or reversed array): packed
  // into this view's staging buffer.
  std::vector<uint8_t>& packed = staging_[k];
  packed.resize(static_cast<std::size_t>(lwit::kH) * lwit::kW * 3);
  copy_strided_u8(a, packed.data());
  return packed.data();
}

py::dict PyAgent::step(const py::sequence& frames) {
  auto guard = lock("step");
  check_view_count(frames, "step: frames");
  py::object held[lwit::kK];  // kept alive while the GIL is released, whatever the sequence
  const uint8_t* pixels[lwit::kK];
  for (int k = 0; k < lwit::kK; ++k) {
    held[k] = frames[k];
    pixels[k] = frame_pixels(held[k], k);
  }
  const bool active = agent_->policy().state().active != 0;
  lwit::AgentStepResult r;
  lwit::Status s;
  {
    py::gil_scoped_release released;
    s = agent_->step(pixels, executor(), &r);
  }
  if (!s.ok()) raise_status(s, !active);
  return result(r);
}

void PyAgent::fill_view(const py::handle& view, int k, lwit::ViewDetections* out) {
  const std::string where = "step_detections: " + view_label("views", k);
  if (!PyMapping_Check(view.ptr()) || py::isinstance<py::str>(view)) {
    raise_type_error(where + ": a mapping with features, boxes, scores, labels expected, got " +
                     type_name(view));
  }
  const py::object v = py::reinterpret_borrow<py::object>(view);
  const auto part = [&](const char* key) {
    if (!v.contains(key)) raise_value_error(where + ": no '" + key + "'");
    return v[key];
  };
  const py::array scores = float_array(part("scores"), where + ".scores", {-1});
  const py::ssize_t n = scores.shape(0);
  if (n > lwit::kN) {
    raise_value_error(where + ".scores: " + std::to_string(n) + " detections, at most " + std::to_string(lwit::kN));
  }
  const py::array features = float_array(part("features"), where + ".features", {n, lwit::kF});
  const py::array boxes = float_array(part("boxes"), where + ".boxes", {n, 4});
  const py::array labels = int_array(part("labels"), where + ".labels", {n});
  const int64_t* label = static_cast<const int64_t*>(labels.data());
  for (py::ssize_t i = 0; i < n; ++i) {
    if (label[i] < 1 || label[i] >= lwit::kC) {
      raise_value_error(where + ".labels: label " + std::to_string(label[i]) + " at row " + std::to_string(i) +
                        " is outside 1.." + std::to_string(lwit::kC - 1));
    }
  }
  // As lwit-run fills them from .npy files: padding rows zero, no source proposal.
  out->count = static_cast<int32_t>(n);
  std::memset(out->boxes, 0, sizeof(out->boxes));
  std::memset(out->labels, 0, sizeof(out->labels));
  std::memset(out->scores, 0, sizeof(out->scores));
  std::memset(out->features, 0, sizeof(out->features));
  for (int i = 0; i < lwit::kN; ++i) out->proposal[i] = -1;
  for (py::ssize_t i = 0; i < n; ++i) out->labels[i] = static_cast<int32_t>(label[i]);
  std::memcpy(out->scores, scores.data(), static_cast<std::size_t>(n) * sizeof(float));
  std::memcpy(out->boxes, boxes.data(), static_cast<std::size_t>(n) * 4 * sizeof(float));
  std::memcpy(out->features, features.data(), static_cast<std::size_t>(n) * lwit::kF * sizeof(float));
}

py::dict PyAgent::step_detections(const py::sequence& views, const py::object& center_masks) {
  auto guard = lock("step_detections");
  check_view_count(views, "step_detections: views");
  for (int k = 0; k < lwit::kK; ++k) fill_view(views[k], k, &views_[k]);
  py::array masks;
  const float* mask_data = nullptr;
  if (!center_masks.is_none()) {
    masks = float_array(center_masks, "step_detections: center_masks",
                        {views_[lwit::kCenter].count, lwit::kH, lwit::kW});
    mask_data = static_cast<const float*>(masks.data());
  }
  const bool active = agent_->policy().state().active != 0;
  lwit::AgentStepResult r;
  lwit::Status s;
  {
    py::gil_scoped_release released;  // masks is held by this frame
    s = agent_->step_detections(views_.get(), mask_data, executor(), &r);
  }
  if (!s.ok()) raise_status(s, !active);
  return result(r);
}

void PyAgent::close() {
  std::unique_lock<std::mutex> guard(mutex_, std::defer_lock);
  {
    py::gil_scoped_release released;
    guard.lock();
  }
  agent_.reset();
  pool_.reset();
  workspace_.reset();
  views_.reset();
  model_.close();
  for (std::vector<uint8_t>& s : staging_) std::vector<uint8_t>().swap(s);
}

py::list PyAgent::action_names() const { return py::cast(action_names_); }
py::list PyAgent::class_names() const { return py::cast(class_names_); }

}  // namespace lwit_py
