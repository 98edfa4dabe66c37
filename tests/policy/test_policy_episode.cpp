// The whole C++ policy vs the PyTorch reference (converters/lwit/reference_policy.py) over
// whole episodes: every timestep's probabilities within 1e-4, the same actions and mask
// detections; bit-identical results for 1 and 2 threads.
#include <cmath>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "doctest/doctest.h"
#include "lwit/policy.h"
#include "lwit/thread_pool.h"
#include "policy_fixture.h"

using policy_test::Episode;
using policy_test::tables_memory;
using policy_test::workspace;

namespace {

const char* kEpisodes[] = {"mixed", "sparse", "full", "unknown_words"};
constexpr float kTol = 1e-4f;

struct Run {
  std::vector<lwit::PolicyTimestep> timesteps;
  std::vector<lwit::PolicyStepResult> steps;  // summary fields only
  bool done = false;
  int unknown = -1;
};

// Runs an episode over its frames (one step per frame) until done or out of frames.
Run run_episode(lwit::Policy& policy, const Episode& e, lwit::Executor& ex) {
  Run run;
  auto result = std::make_unique<lwit::PolicyStepResult>();
  lwit::Status st = policy.begin_episode(e.goal.c_str(), e.instruction_ptrs.data(),
                                         static_cast<int>(e.instruction_ptrs.size()),
                                         workspace().data(), workspace().size(), ex, &run.unknown);
  REQUIRE_MESSAGE(st.ok(), st.message);
  for (const auto& frame : e.frames) {
    st = policy.step(frame.get(), workspace().data(), workspace().size(), ex, result.get());
    REQUIRE_MESSAGE(st.ok(), st.message);
    for (int i = 0; i < result->timestep_count; ++i) run.timesteps.push_back(result->timesteps[i]);
    run.steps.push_back(*result);
    if (result->done) {
      run.done = true;
      break;
    }
  }
  return run;
}

float g_worst = 0;  // the largest difference seen, for the log

void check_close(const float* got, const std::vector<float>& want, int n, const char* what, int t) {
  REQUIRE_MESSAGE(static_cast<int>(want.size()) == n, what << " at t=" << t);
  float worst = 0;
  int at = 0;
  for (int i = 0; i < n; ++i) {
    const float d = std::fabs(got[i] - want[i]);
    if (!(d <= worst)) {
      worst = d;
      at = i;
    }
  }
  if (worst > g_worst) g_worst = worst;
  CHECK_MESSAGE(worst <= kTol, what << " at t=" << t << ": |" << got[at] << " - " << want[at]
                                    << "| = " << worst << " at index " << at);
}

}  // namespace

TEST_CASE("policy matches the PyTorch reference over whole episodes") {
  auto m = policy_test::load_model("policy.lwt");
  lwit::Policy policy;
  lwit::Status st = policy.bind(m->model, tables_memory().data(), lwit::kPolicyTablesBytes);
  REQUIRE_MESSAGE(st.ok(), st.message);
  for (const char* name : kEpisodes) {
    CAPTURE(name);
    const Episode e = policy_test::load_episode(name);
    const Run run = run_episode(policy, e, lwit::serial_executor());
    CHECK(run.unknown == static_cast<int>(e.summary.root().find("unknown_words").number()));
    CHECK(run.done == e.summary.root().find("done").boolean());
    REQUIRE(run.timesteps.size() == e.reference.size());
    for (std::size_t i = 0; i < e.reference.size(); ++i) {
      const lwit::PolicyTimestep& got = run.timesteps[i];
      const lwit_io::JsonValue ref = e.reference[i].root();
      const int t = static_cast<int>(i);
      CHECK(got.t == t);
      CHECK(got.instr == static_cast<int>(ref.find("instr").number()));
      REQUIRE_MESSAGE(got.action == static_cast<int>(ref.find("action_index").number()), "t=" << t);
      CHECK(got.object == static_cast<int>(ref.find("object").number()));
      CHECK_MESSAGE(got.mask_det == static_cast<int>(ref.find("mask_det").number()), "t=" << t);
      check_close(got.p_action, policy_test::floats(ref.find("p_action")), lwit::kActions, "p_action", t);
      check_close(got.p_instr_action, policy_test::floats(ref.find("p_instr_action")), lwit::kNA,
                  "p_instr_action", t);
      check_close(got.p_instr_object, policy_test::floats(ref.find("p_instr_object")), lwit::kNO,
                  "p_instr_object", t);
      check_close(got.view_gate, policy_test::floats(ref.find("view_gate")), lwit::kK, "view_gate", t);
      const std::vector<float> p_mask = policy_test::floats(ref.find("p_mask"));
      REQUIRE(got.p_mask_count == static_cast<int>(p_mask.size()));
      if (!p_mask.empty()) check_close(got.p_mask, p_mask, got.p_mask_count, "p_mask", t);
    }
    // One robot action per step, returned with its mask detection.
    for (const auto& s : run.steps) {
      if (s.done) {
        CHECK(s.action == -1);
        continue;
      }
      const lwit::PolicyTimestep& last = s.timesteps[s.timestep_count - 1];
      CHECK(s.action == last.action);
      CHECK(s.action != lwit::kComplete);
      CHECK(s.mask_det == last.mask_det);
      CHECK(s.has_mask_det == (last.mask_det >= 0));
      for (int i = 0; i + 1 < s.timestep_count; ++i) CHECK(s.timesteps[i].action == lwit::kComplete);
    }
    MESSAGE(std::string(name) << ": " << run.timesteps.size() << " timesteps, " << run.steps.size()
                 << " steps, largest probability difference so far " << g_worst);
  }
}

TEST_CASE("policy results are bit-identical for 1 and 2 threads") {
  auto m = policy_test::load_model("policy.lwt");
  lwit::Policy policy;
  REQUIRE(policy.bind(m->model, tables_memory().data(), lwit::kPolicyTablesBytes).ok());
  lwit::ThreadPool pool(2);
  for (const char* name : {"mixed", "full"}) {
    CAPTURE(name);
    const Episode e = policy_test::load_episode(name);
    const Run serial = run_episode(policy, e, lwit::serial_executor());
    const Run threaded = run_episode(policy, e, pool);
    REQUIRE(serial.timesteps.size() == threaded.timesteps.size());
    CHECK(std::memcmp(serial.timesteps.data(), threaded.timesteps.data(),
                      serial.timesteps.size() * sizeof(lwit::PolicyTimestep)) == 0);
  }
}
