// The policy's episode state and memory: zero heap allocations over whole episodes (1 and 2
// threads), and errors (bad texts, too many tokens or instructions, bad detection counts,
// too small a workspace, stepping a finished episode) that leave the state untouched; bind's
// tables memory: null or too small refused with nothing changed, any alignment the same bits.
#include <algorithm>
#include <cstdint>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "alloc_counter.h"
#include "doctest/doctest.h"
#include "lwit/policy.h"
#include "lwit/thread_pool.h"
#include "policy_fixture.h"

using policy_test::Episode;
using policy_test::tables_memory;
using policy_test::workspace;

TEST_CASE("whole episodes make no heap allocation") {
  REQUIRE(lwit_test::allocation_counting_works());
  auto m = policy_test::load_model("policy.lwt");
  lwit::Policy policy;
  REQUIRE(policy.bind(m->model, tables_memory().data(), lwit::kPolicyTablesBytes).ok());
  const Episode e = policy_test::load_episode("mixed");
  auto result = std::make_unique<lwit::PolicyStepResult>();
  lwit::ThreadPool pool(2);
  // Let the worker finish starting (its thread start-up allocates, asynchronously) before
  // counting: the pool's own allocations belong to its creation, not to the episode.
  lwit::parallel_for(pool, 2, 1, [](int64_t, int64_t) {});
  for (lwit::Executor* ex : {&lwit::serial_executor(), static_cast<lwit::Executor*>(&pool)}) {
    uint8_t* ws = workspace().data();
    int steps = 0;
    lwit_test::AllocationCounter counter;
    int unknown = 0;
    lwit::Status st = policy.begin_episode(e.goal.c_str(), e.instruction_ptrs.data(),
                                           static_cast<int>(e.instruction_ptrs.size()), ws,
                                           lwit::kPolicyWorkspaceBytes, *ex, &unknown);
    for (std::size_t f = 0; st.ok() && f < e.frames.size(); ++f) {
      st = policy.step(e.frames[f].get(), ws, lwit::kPolicyWorkspaceBytes, *ex, result.get());
      ++steps;
      if (result->done) break;
    }
    const int64_t allocations = counter.count();
    REQUIRE_MESSAGE(st.ok(), st.message);
    CHECK(steps > 10);
    CHECK_MESSAGE(allocations == 0, allocations << " allocations over " << steps << " steps with " << ex->threads() << " thread(s)");
  }
}

TEST_CASE("errors leave the episode state untouched") {
  auto m = policy_test::load_model("policy.lwt");
  lwit::Policy policy;
  REQUIRE(policy.bind(m->model, tables_memory().data(), lwit::kPolicyTablesBytes).ok());
  const Episode e = policy_test::load_episode("mixed");
  lwit::Executor& ex = lwit::serial_executor();
  uint8_t* ws = workspace().data();
  const std::size_t wsb = workspace().size();
  auto result = std::make_unique<lwit::PolicyStepResult>();
  const int L = static_cast<int>(e.instruction_ptrs.size());
  REQUIRE(policy.begin_episode(e.goal.c_str(), e.instruction_ptrs.data(), L, ws, wsb, ex).ok());
  for (int f = 0; f < 3; ++f) REQUIRE(policy.step(e.frames[f].get(), ws, wsb, ex, result.get()).ok());

  std::vector<uint8_t> before(sizeof(lwit::PolicyEpisodeState));
  std::memcpy(before.data(), &policy.state(), before.size());
  auto unchanged = [&]() {
    return std::memcmp(before.data(), &policy.state(), before.size()) == 0;
  };
  auto begin_fails = [&](const char* goal, const std::vector<const char*>& instr, const char* what) {
    CAPTURE(what);
    int unknown = 12345;
    const lwit::Status st = policy.begin_episode(goal, instr.data(), static_cast<int>(instr.size()),
                                                 ws, wsb, ex, &unknown);
    CHECK(!st.ok());
    CHECK(std::strlen(st.message) > 0);
    CHECK(unknown == 12345);
    CHECK(unchanged());
    return std::string(st.message);
  };

  std::string long_text;
  for (int i = 0; i < lwit::kTMax + 1; ++i) long_text += "go ";
  std::string max_text;
  for (int i = 0; i < lwit::kTMax; ++i) max_text += "go ";
  const std::vector<const char*> one = {"go to the sink"};
  CHECK(begin_fails(long_text.c_str(), one, "goal too long").find("97 tokens") != std::string::npos);
  CHECK(begin_fails("go", {"pick up", long_text.c_str()}, "instruction too long").find("instruction 1")
        != std::string::npos);
  std::vector<const char*> many(lwit::kLMax + 1, "go to the sink");
  CHECK(begin_fails("go", many, "too many instructions").find("33 instructions") != std::string::npos);
  CHECK(begin_fails("", one, "empty goal").find("goal") != std::string::npos);
  CHECK(begin_fails(" \t\n", one, "blank goal").find("empty") != std::string::npos);
  CHECK(begin_fails("go", {"walk", ""}, "empty instruction").find("instruction 1") != std::string::npos);
  CHECK(begin_fails("zzzz qqqq", one, "goal without known word").find("vocabulary") != std::string::npos);
  CHECK(begin_fails("go", {"xyzzy plugh"}, "instruction without known word").find("vocabulary")
        != std::string::npos);
  begin_fails("go", {}, "no instructions");
  begin_fails(nullptr, one, "null goal");
  begin_fails("go", {nullptr}, "null instruction");
  {  // too small a workspace
    const lwit::Status st = policy.begin_episode("go", one.data(), 1, ws, 1000, ex);
    CHECK(st.code == lwit::StatusCode::kWorkspaceTooSmall);
    CHECK(unchanged());
  }
  {  // a bad detection count, and too small a workspace, in step
    auto views = std::make_unique<lwit::ViewDetections[]>(lwit::kK);
    std::memcpy(static_cast<void*>(views.get()), e.frames[3].get(), sizeof(lwit::ViewDetections) * lwit::kK);
    views[2].count = lwit::kN + 1;
    lwit::Status st = policy.step(views.get(), ws, wsb, ex, result.get());
    CHECK(st.code == lwit::StatusCode::kBadInput);
    CHECK(std::string(st.message).find("view 2") != std::string::npos);
    CHECK(unchanged());
    views[2].count = -1;
    CHECK(!policy.step(views.get(), ws, wsb, ex, result.get()).ok());
    CHECK(unchanged());
    st = policy.step(e.frames[3].get(), ws, 4096, ex, result.get());
    CHECK(st.code == lwit::StatusCode::kWorkspaceTooSmall);
    CHECK(unchanged());
  }
  // Exactly T_max tokens and L_max instructions are accepted.
  std::vector<const char*> lmax(lwit::kLMax, max_text.c_str());
  CHECK(policy.begin_episode(max_text.c_str(), lmax.data(), lwit::kLMax, ws, wsb, ex).ok());
  CHECK(policy.state().instruction_count == lwit::kLMax);

  // After done, step is refused and changes nothing.
  const Episode sparse = policy_test::load_episode("sparse");
  REQUIRE(sparse.summary.root().find("done").boolean());
  REQUIRE(policy.begin_episode(sparse.goal.c_str(), sparse.instruction_ptrs.data(),
                               static_cast<int>(sparse.instruction_ptrs.size()), ws, wsb, ex).ok());
  bool done = false;
  for (const auto& frame : sparse.frames) {
    REQUIRE(policy.step(frame.get(), ws, wsb, ex, result.get()).ok());
    if ((done = result->done)) break;
  }
  REQUIRE(done);
  std::memcpy(before.data(), &policy.state(), before.size());
  const lwit::Status st = policy.step(sparse.frames[0].get(), ws, wsb, ex, result.get());
  CHECK(st.code == lwit::StatusCode::kEpisodeDone);
  CHECK(unchanged());
}

TEST_CASE("bind refuses missing and mis-shaped tensors by name") {
  lwit::Policy policy;
  {
    auto m = policy_test::load_model("bad_policy_missing.lwt");
    const lwit::Status st = policy.bind(m->model, tables_memory().data(), lwit::kPolicyTablesBytes);
    CHECK(!st.ok());
    CHECK_MESSAGE(std::string(st.message).find("policy.enc_goal.weight_ih_l0") != std::string::npos,
                  st.message);
    CHECK(!policy.bound());
  }
  {
    auto m = policy_test::load_model("bad_policy_shape.lwt");
    const lwit::Status st = policy.bind(m->model, tables_memory().data(), lwit::kPolicyTablesBytes);
    CHECK(!st.ok());
    CHECK_MESSAGE(std::string(st.message).find("policy.enc_goal.weight_ih_l0") != std::string::npos,
                  st.message);
    CHECK_MESSAGE(std::string(st.message).find("shape") != std::string::npos, st.message);
  }
  {
    auto m = policy_test::load_model("vocab_nounk.lwt");  // meta.contents = 0
    const lwit::Status st = policy.bind(m->model, tables_memory().data(), lwit::kPolicyTablesBytes);
    CHECK(!st.ok());
    CHECK_MESSAGE(std::string(st.message).find("no policy") != std::string::npos, st.message);
  }
  {  // a step or episode start without weights
    int count = 0;
    const char* instr[] = {"go"};
    CHECK(!policy.begin_episode("go", instr, 1, workspace().data(), workspace().size(),
                                lwit::serial_executor(), &count).ok());
  }
}

TEST_CASE("bind refuses null or too small tables memory and changes nothing") {
  auto m = policy_test::load_model("policy.lwt");
  lwit::Policy policy;
  REQUIRE(policy.bind(m->model, tables_memory().data(), lwit::kPolicyTablesBytes).ok());
  const Episode e = policy_test::load_episode("mixed");
  lwit::Executor& ex = lwit::serial_executor();
  uint8_t* ws = workspace().data();
  const std::size_t wsb = workspace().size();
  auto result = std::make_unique<lwit::PolicyStepResult>();
  const int L = static_cast<int>(e.instruction_ptrs.size());
  REQUIRE(policy.begin_episode(e.goal.c_str(), e.instruction_ptrs.data(), L, ws, wsb, ex).ok());
  REQUIRE(policy.step(e.frames[0].get(), ws, wsb, ex, result.get()).ok());
  std::vector<uint8_t> before(sizeof(lwit::PolicyEpisodeState));
  std::memcpy(before.data(), &policy.state(), before.size());
  const lwit::PolicyTables* tables = policy.tables();
  REQUIRE(tables != nullptr);
  REQUIRE(reinterpret_cast<std::uintptr_t>(tables) % lwit::kAlignment == 0);
  const std::vector<uint8_t> tables_before(tables_memory());

  std::vector<uint8_t> small(lwit::kPolicyTablesBytes - 1, 0xab);
  lwit::Status st = policy.bind(m->model, small.data(), small.size());
  CHECK(st.code == lwit::StatusCode::kWorkspaceTooSmall);
  CHECK_MESSAGE(std::string(st.message).find("tables memory") != std::string::npos, st.message);
  CHECK_MESSAGE(std::string(st.message).find("kPolicyTablesBytes") != std::string::npos, st.message);
  CHECK(std::all_of(small.begin(), small.end(), [](uint8_t b) { return b == 0xab; }));
  st = policy.bind(m->model, nullptr, lwit::kPolicyTablesBytes);
  CHECK(st.code == lwit::StatusCode::kInvalidArgument);
  CHECK_MESSAGE(std::string(st.message).find("null") != std::string::npos, st.message);
  {  // a bad model with good tables memory: that memory is not written either
    auto bad = policy_test::load_model("bad_policy_shape.lwt");
    std::vector<uint8_t> fresh(lwit::kPolicyTablesBytes, 0xcd);
    CHECK(!policy.bind(bad->model, fresh.data(), fresh.size()).ok());
    CHECK(std::all_of(fresh.begin(), fresh.end(), [](uint8_t b) { return b == 0xcd; }));
  }
  CHECK(policy.bound());
  CHECK(policy.tables() == tables);
  CHECK(std::memcmp(before.data(), &policy.state(), before.size()) == 0);
  CHECK(tables_memory() == tables_before);
  // The episode goes on as if nothing happened.
  CHECK(policy.step(e.frames[1].get(), ws, wsb, ex, result.get()).ok());
}

TEST_CASE("tables memory of any alignment gives the same tables and results") {
  auto m = policy_test::load_model("policy.lwt");
  const Episode e = policy_test::load_episode("mixed");
  lwit::Policy aligned_policy, odd_policy;
  REQUIRE(aligned_policy.bind(m->model, tables_memory().data(), lwit::kPolicyTablesBytes).ok());
  std::vector<uint8_t> odd(lwit::kPolicyTablesBytes + 1);
  REQUIRE(odd_policy.bind(m->model, odd.data() + 1, lwit::kPolicyTablesBytes).ok());
  const uint8_t* odd_tables = reinterpret_cast<const uint8_t*>(odd_policy.tables());
  CHECK(odd_tables >= odd.data() + 1);
  CHECK(odd_tables + sizeof(lwit::PolicyTables) <= odd.data() + odd.size());
  CHECK(std::memcmp(aligned_policy.tables(), odd_policy.tables(), sizeof(lwit::PolicyTables)) == 0);
  lwit::Executor& ex = lwit::serial_executor();
  auto a = std::make_unique<lwit::PolicyStepResult>(), b = std::make_unique<lwit::PolicyStepResult>();
  const int L = static_cast<int>(e.instruction_ptrs.size());
  uint8_t* ws = workspace().data();
  const std::size_t wsb = workspace().size();
  REQUIRE(aligned_policy.begin_episode(e.goal.c_str(), e.instruction_ptrs.data(), L, ws, wsb, ex).ok());
  REQUIRE(odd_policy.begin_episode(e.goal.c_str(), e.instruction_ptrs.data(), L, ws, wsb, ex).ok());
  for (int f = 0; f < 4; ++f) {
    REQUIRE(aligned_policy.step(e.frames[f].get(), ws, wsb, ex, a.get()).ok());
    REQUIRE(odd_policy.step(e.frames[f].get(), ws, wsb, ex, b.get()).ok());
    REQUIRE(a->timestep_count == b->timestep_count);
    CHECK(std::memcmp(a->timesteps, b->timesteps, sizeof(lwit::PolicyTimestep) * a->timestep_count) == 0);
  }
}
