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

// "RGB8", "BGR8", "RGBA8" or "BGRA8" (lwit::pixel_format_name), else ValueError.
lwit::PixelFormat pixel_format(const std::string& name) {
  for (lwit::PixelFormat f : {lwit::PixelFormat::kRGB8, lwit::PixelFormat::kBGR8, lwit::PixelFormat::kRGBA8,
                              lwit::PixelFormat::kBGRA8}) {
    if (name == lwit::pixel_format_name(f)) return f;
  }
  raise_value_error("step: format '" + name + "': RGB8, BGR8, RGBA8 or BGRA8 expected");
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
  {
    const lwit::Status opened = model_.open(model_path.c_str());
    // A file that cannot be opened or mapped: OSError; an empty one: ValueError (bad model).
    if (opened.code == lwit::StatusCode::kInvalidArgument) raise_os_error(opened.message);
    if (!opened.ok()) raise_status(opened);
  }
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
  for (int a = 0; a < lwit::kActions; ++a) action_names_.emplace_back(agent_->action_name(a));
  for (int c = 0; c < lwit::kC; ++c) class_names_.emplace_back(agent_->object_name(c));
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

py::list PyAgent::begin_episode(const std::string& goal, const std::vector<std::string>& instructions) {
  auto guard = lock("begin_episode");
  std::vector<const char*> texts;
  for (const std::string& s : instructions) texts.push_back(s.c_str());
  lwit::UnknownWords unknown;
  lwit::Status s;
  {
    py::gil_scoped_release released;
    s = agent_->begin_episode(goal.c_str(), texts.data(), static_cast<int>(texts.size()), executor(),
                              &unknown);
  }
  if (!s.ok()) raise_status(s);
  py::list words;
  for (int i = 0; i < unknown.listed(); ++i) {
    const lwit::UnknownWord& w = unknown.words[i];
    const std::string& text = w.text < 0 ? goal : instructions[static_cast<std::size_t>(w.text)];
    words.append(py::str(text.substr(w.offset, w.length)));
  }
  return words;
}

lwit::Frame PyAgent::frame_of(const py::object& frame, int k, lwit::PixelFormat format) {
  const std::string where = "step: " + view_label("frames", k);
  if (!py::isinstance<py::array>(frame)) {
    raise_type_error(where + ": a numpy array expected, got " + type_name(frame));
  }
  const py::array a = py::reinterpret_borrow<py::array>(frame);
  if (a.dtype().kind() != 'u' || a.itemsize() != 1) {
    raise_value_error(where + ": dtype " + dtype_name(a) + ", expected uint8");
  }
  const int channels = lwit::bytes_per_pixel(format);
  if (a.ndim() != 3 || a.shape(2) != channels) {
    raise_value_error(where + ": shape " + shape_text(a) + ", expected (height, width, " + std::to_string(channels) +
                      ") for " + lwit::pixel_format_name(format));
  }
  if (a.shape(0) != lwit::kH || a.shape(1) != lwit::kW) {
    raise_value_error(where + ": shape " + shape_text(a) + ", the agent takes " + std::to_string(lwit::kH) +
                      "x" + std::to_string(lwit::kW) + " frames (lwit.convert_frame is not bound yet)");
  }
  // Pixels packed within rows, rows at any forward stride (a crop of a larger image
  // included): read in place.
  if (a.strides(2) == 1 && a.strides(1) == channels && a.strides(0) >= lwit::kW * channels) {
    lwit::Frame f;
    f.data = static_cast<const uint8_t*>(a.data());
    f.width = lwit::kW;
    f.height = lwit::kH;
    f.stride = static_cast<std::size_t>(a.strides(0));
    f.format = format;
    return f;
  }
  // Any other layout (a transposed or reversed array, a channel subset): packed into this
  // view's staging buffer.
  std::vector<uint8_t>& packed = staging_[k];
  packed.resize(static_cast<std::size_t>(lwit::kH) * lwit::kW * static_cast<std::size_t>(channels));
  copy_strided_u8(a, packed.data());
  return lwit::packed_frame(packed.data(), lwit::kW, lwit::kH, format);
}

py::dict PyAgent::step(const py::sequence& frames, const std::string& format) {
  auto guard = lock("step");
  check_view_count(frames, "step: frames");
  const lwit::PixelFormat pixels = pixel_format(format);
  py::object held[lwit::kK];  // kept alive while the GIL is released, whatever the sequence
  lwit::Frame views[lwit::kK];
  for (int k = 0; k < lwit::kK; ++k) {
    held[k] = frames[k];
    views[k] = frame_of(held[k], k, pixels);
  }
  const bool active = agent_->policy().state().active != 0;
  lwit::AgentStepResult r;
  lwit::Status s;
  {
    py::gil_scoped_release released;
    s = agent_->step(views, executor(), &r);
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
