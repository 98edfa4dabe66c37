// The int8 policy (SPEC section 8) of the int8 model fixture against its simulation
// (converters/lwit/int8_policy.py, fixture policy_int8) over the policy fixture's
// bring-your-own-detection episodes: the encoders' s_i and h_G codes and, after every
// timestep, both decoders' integer states (u8 h codes, int16 c) bit for bit; probabilities
// within the fp32 policy tests' 1e-4, the same actions, objects and mask detections.
// Also: the same bits at 1, 2 and 3 threads, and no heap allocation over whole episodes. The
// int8 body is LWIT_INT8_ISA's (ctest runs this once per body; the integer state must equal
// the simulation on each, so the bodies agree bit for bit).
#include <cmath>
#include <cstdint>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "alloc_counter.h"
#include "doctest/doctest.h"
#include "core/arena.h"
#include "kernels/int8/int8_dispatch.h"
#include "policy/int8_policy.h"
#include "lwit/policy.h"
#include "lwit/thread_pool.h"
#include "policy_fixture.h"

using policy_test::Episode;
using policy_test::tables_memory;
using policy_test::workspace;

namespace {

const char* kEpisodes[] = {"mixed", "sparse", "full", "unknown_words"};
constexpr float kTol = 1e-4f;

std::string sim_dir(const char* episode) {
  return std::string(LWIT_FIXTURES_DIR) + "/policy_int8/" + episode;
}

std::unique_ptr<policy_test::LoadedModel> load_int8() { return policy_test::load_model("../model_int8/model.lwt"); }

// What one episode's run leaves: each timestep and the episode state after it.
struct Run {
  lwit::PolicyEpisodeState begin{};
  std::vector<lwit::PolicyTimestep> timesteps;
  std::vector<lwit::PolicyEpisodeState> states;  // after the step that ran the timestep
  std::vector<int> per_step;                     // timesteps of each step
  bool done = false;
  int unknown = -1;
};

Run run_episode(lwit::Policy& policy, const Episode& e, lwit::Executor& ex) {
  Run run;
  auto result = std::make_unique<lwit::PolicyStepResult>();
  lwit::Status st = policy.begin_episode(e.goal.c_str(), e.instruction_ptrs.data(),
                                         static_cast<int>(e.instruction_ptrs.size()), workspace().data(),
                                         workspace().size(), ex, &run.unknown);
  REQUIRE_MESSAGE(st.ok(), st.message);
  run.begin = policy.state();
  for (const auto& frame : e.frames) {
    st = policy.step(frame.get(), workspace().data(), workspace().size(), ex, result.get());
    REQUIRE_MESSAGE(st.ok(), st.message);
    for (int i = 0; i < result->timestep_count; ++i) {
      run.timesteps.push_back(result->timesteps[i]);
      run.states.push_back(policy.state());
    }
    run.per_step.push_back(result->timestep_count);
    if (result->done) {
      run.done = true;
      break;
    }
  }
  return run;
}

template <typename T>
void check_codes(const T* got, const lwit_io::JsonValue& want, const char* what, int t) {
  std::vector<int> w;
  for (lwit_io::JsonValue v : want.elements()) w.push_back(static_cast<int>(v.number()));
  REQUIRE(w.size() == std::size_t(lwit::kD));
  int first = -1;
  for (int j = 0; j < lwit::kD && first < 0; ++j) first = int(got[j]) == w[j] ? -1 : j;
  CHECK_MESSAGE(first < 0, std::string(what) << " at t=" << t << ": element " << first << " is " << int(got[first < 0 ? 0 : first])
                                << ", the simulation's " << w[first < 0 ? 0 : first]);
}

void check_close(const float* got, const lwit_io::JsonValue& want, int n, const char* what, int t) {
  const std::vector<float> w = policy_test::floats(want);
  REQUIRE_MESSAGE(static_cast<int>(w.size()) == n, std::string(what) << " at t=" << t);
  for (int i = 0; i < n; ++i) {
    CHECK_MESSAGE(std::fabs(got[i] - w[i]) <= kTol, std::string(what) << "[" << i << "] at t=" << t << ": " << got[i] << " vs "
                                                           << w[i]);
  }
}

std::size_t g_compared = 0, g_total = 0;  // timesteps compared with the simulation, of all

void check_run(const Run& run, const Episode& e, const char* name) {
  lwit_io::JsonDocument begin;
  std::string error;
  REQUIRE_MESSAGE(lwit_io::read_json_file(sim_dir(name) + "/begin.json", &begin, &error), error);
  const std::vector<lwit_io::JsonDocument> sim = policy_test::read_jsonl(sim_dir(name) + "/reference.jsonl");
  CHECK(run.unknown == static_cast<int>(begin.root().find("unknown").number()));
  CHECK(run.done == begin.root().find("done").boolean());
  int i = 0;
  for (lwit_io::JsonValue s : begin.root().find("instructions").elements()) {
    const std::vector<float> want = policy_test::floats(s);
    CHECK_MESSAGE(std::memcmp(run.begin.instructions[i], want.data(), sizeof(float) * lwit::kD) == 0,
                  "s_" << i << " differs from the simulation's");
    ++i;
  }
  CHECK(i == e.instruction_ptrs.size());
  check_codes(run.begin.adec_hq, begin.root().find("adec_hq"), "h_G codes", -1);
  // The action decoder's input is quantised from fp32 products (attention, softmax) that the
  // runtime and the simulation compute in different orders: an element within kMargin codes
  // of a rounding boundary may round either way (they differ by at most about 1e-6 relative), and the recurrent state differs from there
  // on. The comparison stops before such a timestep (the simulation records each one's
  // margin); the runs are compared up to it, all their integer parts bit for bit.
  constexpr double kMargin = 1e-5;
  std::size_t compare = 0;
  while (compare < sim.size() && sim[compare].root().find("x_margin").number() >= kMargin) ++compare;
  MESSAGE(std::string(name) << ": " << compare << " of " << sim.size() << " timesteps compared"
               << std::string(compare < sim.size() ? " (then an input within 1e-5 codes of a rounding boundary)" : ""));
  g_compared += compare;
  g_total += sim.size();
  if (compare == sim.size()) REQUIRE(run.timesteps.size() == sim.size());
  REQUIRE(run.timesteps.size() >= compare);
  for (std::size_t t = 0; t < compare; ++t) {
    const lwit_io::JsonValue ref = sim[t].root();
    const lwit::PolicyTimestep& got = run.timesteps[t];
    const lwit::PolicyEpisodeState& st = run.states[t];
    CHECK(got.instr == static_cast<int>(ref.find("instr").number()));
    CHECK(got.action == static_cast<int>(ref.find("action_index").number()));
    CHECK(got.object == static_cast<int>(ref.find("object").number()));
    CHECK(got.mask_det == static_cast<int>(ref.find("mask_det").number()));
    check_close(got.p_action, ref.find("p_action"), lwit::kActions, "p_action", int(t));
    check_close(got.p_instr_action, ref.find("p_instr_action"), lwit::kNA, "p_instr_action", int(t));
    check_close(got.p_instr_object, ref.find("p_instr_object"), lwit::kNO, "p_instr_object", int(t));
    check_close(got.view_gate, ref.find("view_gate"), lwit::kK, "view_gate", int(t));
    check_close(got.p_mask, ref.find("p_mask"), got.p_mask_count, "p_mask", int(t));
    // The state after the step equals the one after its last timestep; compare that one.
    const bool last_of_step = t + 1 == run.states.size() || run.states[t + 1].t != st.t;
    if (!last_of_step) continue;
    const lwit_io::JsonValue q = ref.find("int8");
    check_codes(st.idec_hq_action, q.find("idec_hq_action"), "idec h codes (action)", int(t));
    check_codes(st.idec_cq_action, q.find("idec_cq_action"), "idec c (action)", int(t));
    check_codes(st.idec_hq_object, q.find("idec_hq_object"), "idec h codes (object)", int(t));
    check_codes(st.idec_cq_object, q.find("idec_cq_object"), "idec c (object)", int(t));
    check_codes(st.adec_hq, q.find("adec_hq"), "adec h codes", int(t));
    check_codes(st.adec_cq, q.find("adec_cq"), "adec c", int(t));
  }
}

}  // namespace

TEST_CASE("the int8 policy equals its simulation over whole episodes") {
  auto m = load_int8();
  REQUIRE(m->model.meta().quantization == 1);
  lwit::Policy policy;
  const lwit::Status st = policy.bind(m->model, tables_memory().data(), lwit::kPolicyTablesBytes);
  REQUIRE_MESSAGE(st.ok(), st.message);
  REQUIRE(policy.weights().precision == lwit::PolicyPrecision::kInt8);
  CHECK(policy.weights().vis_proj.weight == nullptr);  // no fp32 copy bound
  lwit::ThreadPool pool(2);
  int completes_in_a_row = 0;
  g_compared = g_total = 0;
  for (const char* name : kEpisodes) {
    const std::string episode = name;
    CAPTURE(episode);
    const Episode e = policy_test::load_episode(name);
    const Run run = run_episode(policy, e, pool);
    check_run(run, e, name);
    for (int n : run.per_step) completes_in_a_row = n - 1 > completes_in_a_row ? n - 1 : completes_in_a_row;
  }
  CHECK(completes_in_a_row >= 2);  // the hard case: COMPLETE twice in one step (then the last instruction)
  MESSAGE(g_compared << " of " << g_total << " timesteps compared");
  CHECK(g_compared * 4 >= g_total);  // not cut short at the start
}

TEST_CASE("the bound action decoder cell equals the simulation's on its inputs, every timestep") {
  // Given the simulation's x codes and state, the runtime's cell (the file's tensors as
  // bound, the active int8 body) gives the simulation's next state bit for bit, at every
  // timestep of every episode (also past where the end-to-end comparison stops).
  auto m = load_int8();
  lwit::Policy policy;
  REQUIRE(policy.bind(m->model, tables_memory().data(), lwit::kPolicyTablesBytes).ok());
  const lwit::Int8LstmCellWeights cell = lwit::int8_cell(policy.weights().int8.adec);
  std::vector<uint8_t> scratch_memory(lwit::int8_lstm_cell_scratch_bytes(lwit::kD, 1, cell.input) + 64);
  int checked = 0;
  for (const char* name : kEpisodes) {
    const std::string episode = name;
    CAPTURE(episode);
    lwit_io::JsonDocument begin;
    std::string error;
    REQUIRE_MESSAGE(lwit_io::read_json_file(sim_dir(name) + "/begin.json", &begin, &error), error);
    const std::vector<lwit_io::JsonDocument> sim = policy_test::read_jsonl(sim_dir(name) + "/reference.jsonl");
    std::vector<uint8_t> h, x;
    std::vector<int16_t> c(lwit::kD, 0);
    for (lwit_io::JsonValue v : begin.root().find("adec_hq").elements()) h.push_back(uint8_t(v.number()));
    for (std::size_t t = 0; t < sim.size(); ++t) {
      x.clear();
      for (lwit_io::JsonValue v : sim[t].root().find("adec_xq").elements()) x.push_back(uint8_t(v.number()));
      REQUIRE(x.size() == std::size_t(cell.input));
      lwit::Arena arena(scratch_memory.data(), scratch_memory.size());
      REQUIRE(lwit::int8_lstm_cell(cell, x.data(), h.data(), c.data(), h.data(), c.data(), arena,
                                   lwit::serial_executor()).ok());
      const lwit_io::JsonValue q = sim[t].root().find("int8");
      check_codes(h.data(), q.find("adec_hq"), "adec h codes", int(t));
      check_codes(c.data(), q.find("adec_cq"), "adec c", int(t));
      ++checked;
    }
  }
  CHECK(checked >= 60);
}

TEST_CASE("the int8 policy gives the same bits at 1, 2 and 3 threads, with no heap allocation") {
  REQUIRE(lwit_test::allocation_counting_works());
  auto m = load_int8();
  lwit::Policy policy;
  REQUIRE(policy.bind(m->model, tables_memory().data(), lwit::kPolicyTablesBytes).ok());
  lwit::ThreadPool two(2), three(3);
  lwit::parallel_for(two, 2, 1, [](int64_t, int64_t) {});  // the workers' start-up allocations first
  lwit::parallel_for(three, 3, 1, [](int64_t, int64_t) {});
  const Episode e = policy_test::load_episode("unknown_words");
  std::vector<std::vector<lwit::PolicyTimestep>> runs;
  for (lwit::Executor* ex : {&lwit::serial_executor(), static_cast<lwit::Executor*>(&two),
                             static_cast<lwit::Executor*>(&three)}) {
    std::vector<lwit::PolicyTimestep> timesteps;
    timesteps.reserve(4 * e.frames.size() * lwit::kLMax);
    auto result = std::make_unique<lwit::PolicyStepResult>();  // fresh: its unused entries are 0
    lwit::PolicyStepResult& r = *result;
    int64_t allocations = 0;
    {
      lwit_test::AllocationCounter counter;
      lwit::Status st = policy.begin_episode(e.goal.c_str(), e.instruction_ptrs.data(),
                                             static_cast<int>(e.instruction_ptrs.size()), workspace().data(),
                                             lwit::kPolicyWorkspaceBytes, *ex);
      for (std::size_t f = 0; st.ok() && f < e.frames.size(); ++f) {
        st = policy.step(e.frames[f].get(), workspace().data(), lwit::kPolicyWorkspaceBytes, *ex, &r);
        for (int i = 0; st.ok() && i < r.timestep_count; ++i) timesteps.push_back(r.timesteps[i]);
        if (r.done) break;
      }
      allocations = counter.count();
      REQUIRE_MESSAGE(st.ok(), st.message);
    }
    CHECK_MESSAGE(allocations == 0, allocations << " allocations with " << ex->threads() << " thread(s)");
    runs.push_back(timesteps);
  }
  for (std::size_t i = 1; i < runs.size(); ++i) {
    REQUIRE(runs[i].size() == runs[0].size());
    CHECK(std::memcmp(runs[i].data(), runs[0].data(), runs[0].size() * sizeof(lwit::PolicyTimestep)) == 0);
  }
}

TEST_CASE("every int8 body gives the simulation's bits") {
  using lwit::kernels::Int8Isa;
  auto m = load_int8();
  lwit::Policy policy;
  REQUIRE(policy.bind(m->model, tables_memory().data(), lwit::kPolicyTablesBytes).ok());
  const Int8Isa before = lwit::kernels::active_int8_isa();
  int bodies = 0;
  for (Int8Isa isa : {Int8Isa::kPlain, Int8Isa::kAvx2, Int8Isa::kAvxVnni, Int8Isa::kAvx512Bw, Int8Isa::kAvx512Vnni,
                      Int8Isa::kNeon, Int8Isa::kNeonDot}) {
    if (!lwit::kernels::set_int8_isa(isa)) continue;  // not in this build or on this CPU
    const std::string body = lwit::kernels::int8_isa_name(isa);
    CAPTURE(body);
    ++bodies;
    for (const char* name : {"sparse", "unknown_words"}) {
      const std::string episode = name;
      CAPTURE(episode);
      const Episode e = policy_test::load_episode(name);
      check_run(run_episode(policy, e, lwit::serial_executor()), e, name);
    }
  }
  REQUIRE(lwit::kernels::set_int8_isa(before));
  MESSAGE(bodies << " int8 bodies checked");
  CHECK(bodies >= 2);  // plain and at least one vector body
}
