// The Python module's agent: a lwit::Agent with what the library leaves to its caller
// (the mapped model file, the workspace, the thread pool) and the conversions between
// numpy arrays and the agent's inputs and results.
//
// The module may allocate; the lwit library does not. The workspace and the pool's threads
// are allocated when the agent is created; a view's staging buffer (for frames whose memory
// layout the agent cannot read in place) the first time it is needed, then reused; all of
// it is freed by close(). Each step's results are new Python objects (copies).
// One call at a time per agent: each method takes the agent's mutex (waiting for it with
// the GIL released), and step() / step_detections() release the GIL while lwit runs.
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "lwit/agent.h"
#include "lwit/thread_pool.h"
#include "lwit/mapped_model.h"

namespace lwit_py {

namespace py = pybind11;

class PyAgent {
 public:
  PyAgent(const std::string& model_path, int threads);
  ~PyAgent();
  PyAgent(const PyAgent&) = delete;
  PyAgent& operator=(const PyAgent&) = delete;

  // Returns the words of goal and instructions not in the vocabulary (SPEC section 5
  // tokens; the first lwit::kMaxUnknownWords of them), goal first.
  py::list begin_episode(const std::string& goal, const std::vector<std::string>& instructions);
  // frames: kK arrays, SPEC view order, of pixels in `format` ("RGB8", "BGR8", "RGBA8",
  // "BGRA8"). Returns the result as a dict (lwit/__init__.py makes it a StepResult).
  py::dict step(const py::sequence& frames, const std::string& format);
  // views: kK mappings with features, boxes, scores, labels; center_masks: None or an
  // (n, kH, kW) array of the center view's mask probabilities.
  py::dict step_detections(const py::sequence& views, const py::object& center_masks);
  void close();

  bool closed() const { return agent_ == nullptr; }
  int threads() const;
  bool has_detector() const { return has_detector_; }
  const std::string& model_path() const { return model_path_; }
  py::list action_names() const;
  py::list class_names() const;

 private:
  // Locks the agent (with the GIL released while waiting) and checks it is open.
  std::unique_lock<std::mutex> lock(const char* what);
  lwit::Executor& executor();
  // The frame as the agent reads it: the array's own memory when its pixels are packed
  // within rows (any row stride), else a packed copy in staging_[k].
  lwit::Frame frame_of(const py::object& frame, int k, lwit::PixelFormat format);
  void fill_view(const py::handle& view, int k, lwit::ViewDetections* out);
  py::dict result(const lwit::AgentStepResult& r) const;  // results.cpp

  struct FreeDeleter {
    void operator()(void* p) const;
  };
  // What lwit-run gives: on >= 2 threads the views are detected in two lanes.
  static constexpr std::size_t kWorkspaceBytes = lwit::kAgentConcurrentWorkspaceBytes;

  std::mutex mutex_;
  std::string model_path_;
  lwit::MappedModel model_;
  std::unique_ptr<void, FreeDeleter> workspace_;
  std::unique_ptr<lwit::Agent> agent_;
  std::unique_ptr<lwit::ThreadPool> pool_;  // null: serial (threads=1)
  std::vector<std::string> action_names_, class_names_;
  bool has_detector_ = false;
  std::unique_ptr<lwit::ViewDetections[]> views_;  // step_detections' input
  std::vector<uint8_t> staging_[lwit::kK];  // frames that cannot be read in place
};

}  // namespace lwit_py
