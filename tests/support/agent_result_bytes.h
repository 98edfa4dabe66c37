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

inline void append_result(const lwit::AgentStepResult& r, std::vector<uint8_t>* out) {
  const int32_t ints[7] = {r.done ? 1 : 0, r.action, r.object, r.object_det, r.object_label,
                           r.has_object ? 1 : 0, r.has_mask ? 1 : 0};
  append_bytes(ints, 7, out);
  append_bytes(&r.object_score, 1, out);
  append_bytes(r.object_box, 4, out);
  append_views(r.views, out);
  if (r.has_mask) append_bytes(r.mask, static_cast<std::size_t>(lwit::kH) * lwit::kW, out);
  for (int i = 0; i < r.policy->timestep_count; ++i) {
    const lwit::PolicyTimestep& ts = r.policy->timesteps[i];
    const int32_t t[6] = {ts.t, ts.instr, ts.action, ts.object, ts.mask_det, ts.p_mask_count};
    append_bytes(t, 6, out);
    append_bytes(ts.p_action, lwit::kActions, out);
    append_bytes(ts.p_instr_action, lwit::kNA, out);
    append_bytes(ts.p_instr_object, lwit::kNO, out);
    append_bytes(ts.view_gate, lwit::kK, out);
    append_bytes(ts.p_mask, static_cast<std::size_t>(ts.p_mask_count), out);
  }
}

}  // namespace lwit_test
