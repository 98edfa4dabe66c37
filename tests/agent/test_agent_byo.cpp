// The agent on "bring your own perception" episodes (the policy fixtures, policy-only
// weight file): zero heap allocations across whole episodes, bit-identical records across
// runs and thread counts, and its errors. The agreement of these records with the PyTorch
// reference is checked end to end through lwit-run (check_lwit_run_byo.py).
#include <doctest/doctest.h>

#include <cstdlib>
#include <cmath>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "agent_result_bytes.h"
#include "alloc_counter.h"
#include "episode.h"
#include "lwit/agent.h"
#include "lwit/thread_pool.h"
#include "mapped_file.h"
#include "test_harness.h"

namespace {

const std::string kFixtures = std::string(LWIT_FIXTURES_DIR) + "/policy";

using lwit_test::Workspace;  // tests/support/test_harness.h

struct LoadedEpisode {
  lwit_io::Episode episode;
  std::vector<lwit_io::FrameData> frames;
  std::vector<const char*> instructions;
};

LoadedEpisode load(const std::string& name) {
  LoadedEpisode e;
  std::string error;
  REQUIRE_MESSAGE(lwit_io::read_episode(kFixtures + "/episodes/" + name, &e.episode, &error), error);
  e.frames.resize(e.episode.frames.size());
  for (std::size_t i = 0; i < e.frames.size(); ++i) {
    REQUIRE_MESSAGE(lwit_io::load_frame(e.episode, static_cast<int>(i), &e.frames[i], &error), error);
  }
  for (const std::string& s : e.episode.instructions) e.instructions.push_back(s.c_str());
  return e;
}

// Every policy record and selected detection of a whole episode, as bytes. No doctest
// macro inside the counted region (they may allocate): the first error is kept instead.
std::vector<uint8_t> run_episode(lwit::Agent& agent, const LoadedEpisode& e, lwit::Executor& ex,
                                 int64_t* allocations) {
  std::vector<uint8_t> bytes;
  bytes.reserve(4 << 20);  // inserting below never reallocates
  lwit::AgentStepResult r;
  lwit::Status error;
  {
    lwit_test::AllocationCounter counter;
    error = agent.begin_episode(e.episode.goal.c_str(), e.instructions.data(),
                                static_cast<int>(e.instructions.size()), ex);
    for (std::size_t i = 0; error.ok() && i < e.frames.size(); ++i) {
      error = agent.step_detections(e.frames[i].detections.get(), nullptr, ex, &r);
      if (!error.ok()) break;
      for (int i = 0; i < r.policy->timestep_count; ++i) lwit_test::append_timestep(r.policy->timesteps[i], &bytes);
      const int32_t picked[3] = {r.action, r.object_det, r.object_label};
      lwit_test::append_bytes(picked, 3, &bytes);
      if (r.done) break;
    }
    *allocations = counter.count();
  }
  REQUIRE_MESSAGE(error.ok(), error.message);
  return bytes;
}

struct Fixture {
  lwit_io::MappedFile file;
  Workspace workspace{lwit::kAgentWorkspaceBytes};
  std::unique_ptr<lwit::Agent> agent{new lwit::Agent()};
  Fixture() {
    std::string error;
    REQUIRE_MESSAGE(file.open(kFixtures + "/policy.lwt", &error), error);
    const lwit::Status s = agent->init(file.data(), file.size(), workspace.data, lwit::kAgentWorkspaceBytes);
    REQUIRE_MESSAGE(s.ok(), s.message);
  }
};

}  // namespace

TEST_CASE("whole BYO episodes: no heap allocation, identical across runs and thread counts") {
  REQUIRE(lwit_test::allocation_counting_works());
  Fixture fx;
  CHECK_FALSE(fx.agent->has_detector());
  lwit::ThreadPool pool(2);
  for (const char* name : {"mixed", "full", "unknown_words", "sparse"}) {
    CAPTURE(name);
    const LoadedEpisode e = load(name);
    int64_t a1 = -1, a3 = -1;
    const std::vector<uint8_t> first = run_episode(*fx.agent, e, lwit::serial_executor(), &a1);
    // The same episode again on the same agent (skipped in the sanitizer run: test_rounds).
    for (int round = 1; round < lwit_test::test_rounds(2); ++round) {
      int64_t a2 = -1;
      const std::vector<uint8_t> again = run_episode(*fx.agent, e, lwit::serial_executor(), &a2);
      CHECK(a2 == 0);
      CHECK(first == again);
    }
    const std::vector<uint8_t> threaded = run_episode(*fx.agent, e, pool, &a3);
    CHECK(a1 == 0);
    CHECK(a3 == 0);
    CHECK(!first.empty());
    CHECK(first == threaded);
  }
  // The workspace constant covers what was used.
  CHECK(fx.agent->workspace_high_water() <= lwit::kAgentWorkspaceBytes);
}

TEST_CASE("agent errors leave it usable") {
  Fixture fx;
  lwit::AgentStepResult r;
  const LoadedEpisode e = load("mixed");
  lwit::Executor& ex = lwit::serial_executor();

  lwit::Status s = fx.agent->step_detections(e.frames[0].detections.get(), nullptr, ex, &r);
  CHECK_FALSE(s.ok());  // no episode yet
  const uint8_t* frames[lwit::kK] = {};
  s = fx.agent->step(frames, ex, &r);
  CHECK(s.code == lwit::StatusCode::kInvalidArgument);
  CHECK(std::string(s.message).find("no detector") != std::string::npos);

  s = fx.agent->begin_episode("", e.instructions.data(), static_cast<int>(e.instructions.size()), ex);
  CHECK_FALSE(s.ok());
  s = fx.agent->begin_episode(e.episode.goal.c_str(), e.instructions.data(),
                              static_cast<int>(e.instructions.size()), ex);
  REQUIRE_MESSAGE(s.ok(), s.message);
  std::unique_ptr<lwit::ViewDetections[]> bad(new lwit::ViewDetections[lwit::kK]);
  std::memcpy(static_cast<void*>(bad.get()), e.frames[0].detections.get(), sizeof(lwit::ViewDetections) * lwit::kK);
  bad[lwit::kUp].count = lwit::kN + 1;
  s = fx.agent->step_detections(bad.get(), nullptr, ex, &r);
  CHECK(s.code == lwit::StatusCode::kBadInput);
  CHECK(std::string(s.message).find("33 detections") != std::string::npos);
  // Absurd or non-finite detections are refused (3e38 features gave NaN probabilities).
  bad[lwit::kUp].count = e.frames[0].detections[lwit::kUp].count;
  int view = -1;
  for (int k = 0; k < lwit::kK && view < 0; ++k) view = bad[k].count > 0 ? k : -1;
  REQUIRE(view >= 0);
  struct Case { float* where; float value; const char* needle; };
  const Case cases[] = {{&bad[view].features[0][5], 3e38f, "feature 5 is 3e+38"},
                        {&bad[view].features[0][0], std::nanf(""), "feature 0 is nan"},
                        {&bad[view].scores[0], 1.5f, "score 1.5"},
                        {&bad[view].boxes[0][2], INFINITY, "box coordinate inf"}};
  for (const Case& c : cases) {
    const float saved = *c.where;
    *c.where = c.value;
    s = fx.agent->step_detections(bad.get(), nullptr, ex, &r);
    CHECK(s.code == lwit::StatusCode::kBadInput);
    CHECK_MESSAGE(std::string(s.message).find(c.needle) != std::string::npos, s.message);
    *c.where = saved;
  }
  bad[view].labels[0] = 0;
  s = fx.agent->step_detections(bad.get(), nullptr, ex, &r);
  CHECK_MESSAGE(std::string(s.message).find("label 0") != std::string::npos, s.message);
  s = fx.agent->step_detections(e.frames[0].detections.get(), nullptr, ex, &r);
  CHECK_MESSAGE(s.ok(), s.message);

  lwit::Agent fresh;
  s = fresh.begin_episode("a", e.instructions.data(), 1, ex);
  CHECK(std::string(s.message).find("before init") != std::string::npos);
  Workspace ws(lwit::kAgentWorkspaceBytes);
  s = fresh.init(fx.file.data(), fx.file.size(), ws.data, lwit::kAgentWorkspaceBytes / 2);
  CHECK(s.code == lwit::StatusCode::kWorkspaceTooSmall);
  s = fresh.init(fx.file.data(), fx.file.size() - 64, ws.data, lwit::kAgentWorkspaceBytes);
  CHECK(s.code == lwit::StatusCode::kBadModel);
  CHECK_FALSE(fresh.initialised());
}

TEST_CASE("workspace sizes: the layout follows the size; too small or null is refused, agent untouched") {
  const LoadedEpisode e = load("mixed");
  lwit::Executor& ex = lwit::serial_executor();
  lwit_io::MappedFile file;
  std::string error;
  REQUIRE_MESSAGE(file.open(kFixtures + "/policy.lwt", &error), error);
  Workspace big(lwit::kAgentConcurrentWorkspaceBytes);
  REQUIRE(big.data);
  std::unique_ptr<lwit::Agent> agent(new lwit::Agent());

  // The minimum and anything below the concurrent size: views one at a time.
  lwit::Status s = agent->init(file.data(), file.size(), big.data, lwit::kAgentWorkspaceBytes);
  REQUIRE_MESSAGE(s.ok(), s.message);
  CHECK_FALSE(agent->concurrent_views());
  s = agent->init(file.data(), file.size(), big.data, lwit::kAgentConcurrentWorkspaceBytes - 1);
  REQUIRE_MESSAGE(s.ok(), s.message);
  CHECK_FALSE(agent->concurrent_views());
  s = agent->init(file.data(), file.size(), big.data, lwit::kAgentConcurrentWorkspaceBytes);
  REQUIRE_MESSAGE(s.ok(), s.message);
  CHECK(agent->concurrent_views());

  // One step of an episode, then a refused init: the agent still runs the same episode on,
  // giving what an agent that never saw the refused init gives.
  lwit::AgentStepResult r;
  s = agent->begin_episode(e.episode.goal.c_str(), e.instructions.data(), static_cast<int>(e.instructions.size()), ex);
  REQUIRE_MESSAGE(s.ok(), s.message);
  s = agent->step_detections(e.frames[0].detections.get(), nullptr, ex, &r);
  REQUIRE_MESSAGE(s.ok(), s.message);
  Workspace small(lwit::kAgentWorkspaceBytes);
  REQUIRE(small.data);
  s = agent->init(file.data(), file.size(), small.data, lwit::kAgentWorkspaceBytes - 1);
  CHECK(s.code == lwit::StatusCode::kWorkspaceTooSmall);
  CHECK(std::string(s.message).find("too small") != std::string::npos);
  s = agent->init(file.data(), file.size(), nullptr, lwit::kAgentConcurrentWorkspaceBytes);
  CHECK(s.code == lwit::StatusCode::kInvalidArgument);
  CHECK(agent->initialised());
  CHECK(agent->concurrent_views());
  s = agent->step_detections(e.frames[1].detections.get(), nullptr, ex, &r);
  REQUIRE_MESSAGE(s.ok(), s.message);
  std::vector<uint8_t> after;
  for (int i = 0; i < r.policy->timestep_count; ++i) lwit_test::append_timestep(r.policy->timesteps[i], &after);

  Fixture fx;  // an agent that never saw the refused init
  lwit::AgentStepResult q;
  s = fx.agent->begin_episode(e.episode.goal.c_str(), e.instructions.data(), static_cast<int>(e.instructions.size()), ex);
  REQUIRE_MESSAGE(s.ok(), s.message);
  s = fx.agent->step_detections(e.frames[0].detections.get(), nullptr, ex, &q);
  REQUIRE_MESSAGE(s.ok(), s.message);
  s = fx.agent->step_detections(e.frames[1].detections.get(), nullptr, ex, &q);
  REQUIRE_MESSAGE(s.ok(), s.message);
  std::vector<uint8_t> expected;
  for (int i = 0; i < q.policy->timestep_count; ++i) lwit_test::append_timestep(q.policy->timesteps[i], &expected);
  CHECK(!expected.empty());
  CHECK(after == expected);
  agent.reset();
}

TEST_CASE("the Agent object is small: the policy's tables are in the workspace, intact after steps") {
  static_assert(sizeof(lwit::Agent) < 256 * 1024, "the Agent object holds no big tables");
  MESSAGE("sizeof(lwit::Agent) = ", sizeof(lwit::Agent), ", kPolicyTablesBytes = ", lwit::kPolicyTablesBytes);
  Fixture fx;
  const lwit::PolicyTables* tables = fx.agent->policy().tables();
  REQUIRE(tables != nullptr);
  const uint8_t* ws = static_cast<const uint8_t*>(fx.workspace.data);
  const uint8_t* t = reinterpret_cast<const uint8_t*>(tables);
  CHECK(t >= ws);
  CHECK(t + sizeof(lwit::PolicyTables) <= ws + lwit::kAgentWorkspaceBytes);
  // The same tables as a Policy bound on its own (the agent's bind computes them unchanged).
  lwit::ModelFile model;
  REQUIRE(model.open(fx.file.data(), fx.file.size()).ok());
  std::vector<uint8_t> memory(lwit::kPolicyTablesBytes);
  std::unique_ptr<lwit::Policy> alone(new lwit::Policy());
  REQUIRE(alone->bind(model, memory.data(), memory.size()).ok());
  CHECK(std::memcmp(alone->tables(), tables, sizeof(lwit::PolicyTables)) == 0);
  // Steps use the rest of the workspace as scratch: the tables stay as they were.
  const LoadedEpisode e = load("full");
  int64_t allocations = -1;
  CHECK(!run_episode(*fx.agent, e, lwit::serial_executor(), &allocations).empty());
  CHECK(std::memcmp(alone->tables(), tables, sizeof(lwit::PolicyTables)) == 0);
}
