// The defined content of an AgentStepResult as bytes, to compare two runs bit for bit
// (detections, mask, every policy record). Test-only: allocates (std::vector).
#pragma once

#include <cstdint>
#include <vector>

#include "lwit/agent.h"

namespace lwit_test {

template <typename T>
void append_bytes(const T* v, std::size_t n, std::vector<uint8_t>* out) {
  const uint8_t* p = reinterpret_cast<const uint8_t*>(v);
  out->insert(out->end(), p, p + n * sizeof(T));
}

inline void append_views(const lwit::ViewDetections* views, std::vector<uint8_t>* out) {
  for (int k = 0; k < lwit::kK; ++k) {
    const lwit::ViewDetections& v = views[k];
    const std::size_t n = static_cast<std::size_t>(v.count);
    append_bytes(&v.count, 1, out);
    append_bytes(&v.boxes[0][0], 4 * n, out);
    append_bytes(v.labels, n, out);
    append_bytes(v.scores, n, out);
    append_bytes(&v.features[0][0], lwit::kF * n, out);
  }
}

// One policy record's defined fields (p_mask beyond p_mask_count is not defined).
inline void append_timestep(const lwit::PolicyTimestep& ts, std::vector<uint8_t>* out) {
  const int32_t t[6] = {ts.t, ts.instr, ts.action, ts.object, ts.mask_det, ts.p_mask_count};
  append_bytes(t, 6, out);
  append_bytes(ts.p_action, lwit::kActions, out);
  append_bytes(ts.p_instr_action, lwit::kNA, out);
  append_bytes(ts.p_instr_object, lwit::kNO, out);
  append_bytes(ts.view_gate, lwit::kK, out);
  append_bytes(ts.p_mask, static_cast<std::size_t>(ts.p_mask_count), out);
}

// A policy step's result: its decisions and every record.
inline void append_policy_result(const lwit::PolicyStepResult& p, std::vector<uint8_t>* out) {
  const int32_t head[6] = {p.done ? 1 : 0, p.action, p.object, p.has_mask_det ? 1 : 0, p.mask_det, p.timestep_count};
  append_bytes(head, 6, out);
  for (int i = 0; i < p.timestep_count; ++i) append_timestep(p.timesteps[i], out);
}

// An agent step's result: the selected object, every view's detections, the mask and the
// policy's result.
inline void append_result(const lwit::AgentStepResult& r, std::vector<uint8_t>* out) {
  const int32_t ints[7] = {r.done ? 1 : 0, r.action, r.object, r.object_det, r.object_label,
                           r.has_object ? 1 : 0, r.has_mask ? 1 : 0};
  append_bytes(ints, 7, out);
  append_bytes(&r.object_score, 1, out);
  append_bytes(r.object_box, 4, out);
  append_views(r.views, out);
  if (r.has_mask) append_bytes(r.mask, static_cast<std::size_t>(lwit::kH) * lwit::kW, out);
  append_policy_result(*r.policy, out);
}

}  // namespace lwit_test
