// A step's result as a dict of Python values and numpy arrays (copies: the agent's own
// result memory is reused by the next call). lwit/__init__.py turns it into a StepResult.
#include <cstring>

#include "arrays.h"
#include "py_agent.h"

namespace lwit_py {
namespace {

py::object name_or_none(const std::vector<std::string>& names, int32_t i) {
  if (i < 0 || static_cast<std::size_t>(i) >= names.size()) return py::none();
  return py::str(names[static_cast<std::size_t>(i)]);
}

py::dict view_detections(const lwit::ViewDetections& v) {
  const py::ssize_t n = v.count;
  py::array_t<float> boxes({n, py::ssize_t{4}});
  py::array_t<float> features({n, py::ssize_t{lwit::kF}});
  py::array_t<int64_t> labels(n);
  for (py::ssize_t i = 0; i < n; ++i) labels.mutable_data()[i] = v.labels[i];
  if (n > 0) {
    std::memcpy(boxes.mutable_data(), v.boxes, static_cast<std::size_t>(n) * 4 * sizeof(float));
    std::memcpy(features.mutable_data(), v.features, static_cast<std::size_t>(n) * lwit::kF * sizeof(float));
  }
  py::dict d;
  d["boxes"] = boxes;
  d["labels"] = labels;
  d["scores"] = float_vector(v.scores, n);
  d["features"] = features;
  return d;
}

}  // namespace

py::dict PyAgent::result(const lwit::AgentStepResult& r) const {
  py::dict d;
  d["done"] = r.done;
  d["action"] = r.done ? py::object(py::none()) : name_or_none(action_names_, r.action);
  d["action_index"] = r.action;
  d["manipulation"] = !r.done && agent_->action_kind(r.action) == lwit::ActionKind::kManip;
  d["object"] = r.has_object ? name_or_none(class_names_, r.object_label) : py::object(py::none());
  d["label"] = r.has_object ? py::object(py::int_(r.object_label)) : py::object(py::none());
  d["detection"] = r.has_object ? py::object(py::int_(r.object_det)) : py::object(py::none());
  d["score"] = r.has_object ? py::object(py::float_(r.object_score)) : py::object(py::none());
  d["box"] = r.has_object ? py::object(float_vector(r.object_box, 4)) : py::object(py::none());
  if (r.has_mask && r.mask) {
    py::array_t<bool> mask({py::ssize_t{lwit::kH}, py::ssize_t{lwit::kW}});
    bool* m = mask.mutable_data();
    for (int i = 0; i < lwit::kH * lwit::kW; ++i) m[i] = r.mask[i] != 0;
    d["mask"] = mask;
  } else {
    d["mask"] = py::none();
  }

  const lwit::PolicyStepResult& p = *r.policy;
  py::list steps;
  for (int i = 0; i < p.timestep_count; ++i) {
    const lwit::PolicyTimestep& ts = p.timesteps[i];
    py::dict t;
    t["t"] = ts.t;
    t["instr"] = ts.instr;
    t["action"] = name_or_none(action_names_, ts.action);
    t["action_index"] = ts.action;
    t["mask_det"] = ts.mask_det;
    t["p_action"] = float_vector(ts.p_action, lwit::kActions);
    t["p_instr_action"] = float_vector(ts.p_instr_action, lwit::kNA);
    t["p_instr_object"] = float_vector(ts.p_instr_object, lwit::kNO);
    t["view_gate"] = float_vector(ts.view_gate, lwit::kK);
    t["p_mask"] = float_vector(ts.p_mask, ts.p_mask_count);
    steps.append(t);
  }
  // The step's action distribution: that of its last timestep (the one that chose the action).
  d["p_action"] = p.timestep_count > 0
                      ? py::object(float_vector(p.timesteps[p.timestep_count - 1].p_action, lwit::kActions))
                      : py::object(py::none());
  d["timesteps"] = steps;
  py::list views;
  for (int k = 0; k < lwit::kK; ++k) views.append(view_detections(r.views[k]));
  d["detections"] = views;
  return d;
}

}  // namespace lwit_py
