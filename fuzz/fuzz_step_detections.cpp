// Agent::step_detections with arbitrary detections and center masks (the "bring your own
// perception" path) on the fixture policy.lwt. Input layout (short inputs read as zeros):
//   byte 0        flags: bit 0 center masks given, bits 1-2 steps - 1 (1..4 calls),
//                 bit 3 three instructions instead of one
//   bytes 1..5    one count per view: 0..32 as b % 33, except 0xFC..0xFF: -1, 33, INT32_MIN,
//                 INT32_MAX (must be refused)
//   then          per view, per valid row: box (4 x f32), label (i32), score (f32)
//   the rest      a pool of bytes that fills every valid row's features and the center
//                 masks, repeated cyclically (zeros when empty)
// Padding rows are NaN: the runtime must not read them. Oracles besides the sanitizers: a
// refusal has a one-line message; an accepted step has finite probabilities, an action in
// range (or done), a selected detection among the valid ones and a 0/1 mask.
#include <climits>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "fuzz_util.h"
#include "lwit/agent.h"
#include "lwit/executor.h"
#include "status_check.h"

namespace {

struct Setup {
  std::vector<uint8_t> workspace = std::vector<uint8_t>(lwit::kAgentWorkspaceBytes);
  lwit::Agent agent;
  lwit::ViewDetections views[lwit::kK];
  std::vector<float> masks = std::vector<float>(static_cast<std::size_t>(lwit::kN) * lwit::kH * lwit::kW);
};

Setup& setup() {
  static Setup* s = [] {
    auto* out = new Setup;
    std::size_t size = 0;
    const void* p = lwit_fuzz::map_file(lwit_fuzz::fixtures_dir() + "/policy/policy.lwt", &size);
    lwit::OpenOptions fast;
    fast.verify_data_checksums = false;  // the fixture is the converter's: its checksums held in ctest
    const lwit::Status st = out->agent.init(p, size, out->workspace.data(), out->workspace.size(), fast);
    if (!st.ok()) lwit_fuzz::die(std::string("policy/policy.lwt: ") + st.message);
    return out;
  }();
  return *s;
}

int32_t view_count(uint8_t b) {
  switch (b) {
    case 0xFC: return -1;
    case 0xFD: return lwit::kN + 1;
    case 0xFE: return INT32_MIN;
    case 0xFF: return INT32_MAX;
    default: return b % (lwit::kN + 1);
  }
}

// Fills n bytes at dst from the pool, cyclically from *at.
void fill(uint8_t* dst, std::size_t n, const uint8_t* pool, std::size_t pool_size, std::size_t* at) {
  if (pool_size == 0) {
    std::memset(dst, 0, n);
    return;
  }
  for (std::size_t done = 0; done < n;) {
    const std::size_t from = *at % pool_size;
    const std::size_t chunk = std::min(n - done, pool_size - from);
    std::memcpy(dst + done, pool + from, chunk);
    done += chunk;
    *at = from + chunk;
  }
}

void check_result(const lwit::AgentStepResult& r, const lwit::ViewDetections* views) {
  const lwit::PolicyStepResult& p = *r.policy;
  lwit_fuzz::check(p.timestep_count >= 1 && p.timestep_count <= lwit::kLMax, "step: timestep count out of range");
  for (int t = 0; t < p.timestep_count; ++t) {
    const lwit::PolicyTimestep& ts = p.timesteps[t];
    float sum = 0;
    for (float v : ts.p_action) {
      lwit_fuzz::check(std::isfinite(v) && v >= 0 && v <= 1, "step: an action probability is not in [0, 1]");
      sum += v;
    }
    lwit_fuzz::check(std::fabs(sum - 1) < 1e-3f, "step: action probabilities do not sum to 1");
    for (float v : ts.view_gate) lwit_fuzz::check(std::isfinite(v), "step: a view gate is not finite");
    lwit_fuzz::check(ts.p_mask_count >= 0 && ts.p_mask_count <= views[lwit::kCenter].count,
                     "step: p_mask_count outside the center's detections");
    for (int i = 0; i < ts.p_mask_count; ++i) {
      lwit_fuzz::check(std::isfinite(ts.p_mask[i]), "step: a mask probability is not finite");
    }
  }
  if (r.done) {
    lwit_fuzz::check(r.action == -1, "step: done with an action");
  } else {
    lwit_fuzz::check(r.action >= 0 && r.action < lwit::kNA, "step: action outside 0..kNA-1");
  }
  if (r.has_object) {
    lwit_fuzz::check(r.object_det >= 0 && r.object_det < views[lwit::kCenter].count,
                     "step: the selected detection is not a valid center row");
  }
  if (r.has_mask) {
    for (int i = 0; i < lwit::kH * lwit::kW; ++i) lwit_fuzz::check(r.mask[i] <= 1, "step: mask byte not 0/1");
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  Setup& s = setup();
  std::size_t at = 0;
  const uint8_t flags = lwit_fuzz::take<uint8_t>(data, size, &at);
  const bool with_masks = flags & 1;
  const int steps = 1 + ((flags >> 1) & 3);
  lwit::ViewDetections* views = s.views;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int k = 0; k < lwit::kK; ++k) {
    views[k].count = view_count(lwit_fuzz::take<uint8_t>(data, size, &at));
  }
  for (int k = 0; k < lwit::kK; ++k) {
    lwit::ViewDetections& v = views[k];
    const int valid = v.count >= 0 && v.count <= lwit::kN ? v.count : 0;
    for (int i = 0; i < lwit::kN; ++i) {
      const bool row = i < valid;
      for (float& b : v.boxes[i]) b = row ? lwit_fuzz::take<float>(data, size, &at) : nan;
      v.labels[i] = row ? lwit_fuzz::take<int32_t>(data, size, &at) : INT32_MIN;
      v.scores[i] = row ? lwit_fuzz::take<float>(data, size, &at) : nan;
      v.proposal[i] = -1;
    }
  }
  const uint8_t* pool = at < size ? data + at : nullptr;
  const std::size_t pool_size = at < size ? size - at : 0;
  std::size_t pool_at = 0;
  for (int k = 0; k < lwit::kK; ++k) {
    lwit::ViewDetections& v = views[k];
    const int valid = v.count >= 0 && v.count <= lwit::kN ? v.count : 0;
    fill(reinterpret_cast<uint8_t*>(v.features[0]), sizeof(float) * lwit::kF * valid, pool, pool_size, &pool_at);
    for (int i = valid; i < lwit::kN; ++i) std::fill(v.features[i], v.features[i] + lwit::kF, nan);
  }
  const int center = views[lwit::kCenter].count >= 0 && views[lwit::kCenter].count <= lwit::kN
                         ? views[lwit::kCenter].count : 0;
  if (with_masks) {
    fill(reinterpret_cast<uint8_t*>(s.masks.data()), sizeof(float) * lwit::kH * lwit::kW * center, pool,
         pool_size, &pool_at);
  }

  const char* one[] = {"Pick up the apple on the counter."};
  const char* three[] = {"Turn left and go to the counter.", "Pick up the apple on the counter.",
                         "Put the apple in the fridge."};
  const bool many = flags & 8;
  lwit::Status st = s.agent.begin_episode("Put a clean apple in the fridge.", many ? three : one,
                                          many ? 3 : 1, lwit::serial_executor());
  if (!st.ok()) lwit_fuzz::die(std::string("begin_episode: ") + st.message);
  for (int i = 0; i < steps; ++i) {
    lwit::AgentStepResult r;
    st = s.agent.step_detections(views, with_masks ? s.masks.data() : nullptr, lwit::serial_executor(), &r);
    lwit_fuzz::check_status(st, "Agent::step_detections");
    if (!st.ok()) break;
    check_result(r, views);
    if (r.done) break;
  }
  return 0;
}
