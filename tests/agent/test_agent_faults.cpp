// Fault injection on the agent and the policy with the policy fixtures (policy-only weight
// file, BYO episodes): every workspace size below the minimum is refused cleanly (nothing
// written, nothing changed), the minimum works at every alignment without a byte written
// outside it, a policy workspace of any size either gives the full-size result or is
// refused with the state untouched; a thread pool whose threads cannot all start gives
// the same results; two agents in two threads on one mapped model give what they give
// one after the other; a model file truncated while mapped raises SIGBUS on the next read
// (README: checked once, at init). The frames versions are in test_agent_frames_faults.cpp.
#include <doctest/doctest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "agent_runs.h"
#include "lwit/agent.h"
#include "lwit/policy.h"
#include "lwit/thread_pool.h"
#include "mapped_file.h"
#include "test_harness.h"
#include "thread_start_faults.h"

using agent_runs::GuardedBuffer;
using agent_runs::LoadedEpisode;

namespace {

const std::string kFixtures = std::string(LWIT_FIXTURES_DIR) + "/policy";

const LoadedEpisode& episode(const char* name) {
  static LoadedEpisode mixed, full;
  LoadedEpisode& e = std::string(name) == "mixed" ? mixed : full;
  if (e.frames.empty()) agent_runs::load_episode(kFixtures + "/episodes/" + name, -1, &e);
  return e;
}

const lwit_io::MappedFile& model_file() {
  static lwit_io::MappedFile file;
  if (!file.data()) {
    std::string error;
    REQUIRE_MESSAGE(file.open(kFixtures + "/policy.lwt", &error), error);
  }
  return file;
}

std::vector<uint8_t> run(lwit::Agent& agent, const char* name, lwit::Executor& ex) {
  std::vector<uint8_t> bytes;
  const lwit::Status s = agent_runs::run_episode(agent, episode(name), false, ex, &bytes);
  REQUIRE_MESSAGE(s.ok(), s.message);
  REQUIRE(!bytes.empty());
  return bytes;
}

// The episode's bytes from an agent on an aligned workspace of the minimum size, serially.
const std::vector<uint8_t>& reference(const char* name) {
  static std::vector<uint8_t> mixed, full;
  std::vector<uint8_t>& ref = std::string(name) == "mixed" ? mixed : full;
  if (ref.empty()) {
    GuardedBuffer ws(lwit::kAgentWorkspaceBytes, 0);
    std::unique_ptr<lwit::Agent> agent(new lwit::Agent());
    const lwit::Status s = agent->init(model_file().data(), model_file().size(), ws.data(), ws.size());
    REQUIRE_MESSAGE(s.ok(), s.message);
    ref = run(*agent, name, lwit::serial_executor());
  }
  return ref;
}

// Sizes below `minimum`: each of the last `last` bytes, a sweep of `spaced` evenly spaced
// ones, and the small and power-of-two sizes.
std::vector<std::size_t> sizes_below(std::size_t minimum, std::size_t last = 64, std::size_t spaced = 64) {
  std::vector<std::size_t> sizes;
  for (std::size_t d = 1; d <= last; ++d) sizes.push_back(minimum - d);
  for (std::size_t i = 0; i < spaced; ++i) sizes.push_back(minimum / spaced * i);
  for (std::size_t p = 1; p < minimum; p *= 2) {
    sizes.push_back(p - 1);
    sizes.push_back(p);
  }
  return sizes;
}

bool same_bytes(const void* a, const void* b, std::size_t n) { return std::memcmp(a, b, n) == 0; }

}  // namespace

TEST_CASE("Agent::init: every size below kAgentWorkspaceBytes is refused, nothing written or changed") {
  GuardedBuffer ws(lwit::kAgentWorkspaceBytes, 0);
  std::unique_ptr<lwit::Agent> fresh(new lwit::Agent());
  for (std::size_t size : sizes_below(lwit::kAgentWorkspaceBytes)) {
    CAPTURE(size);
    const lwit::Status s = fresh->init(model_file().data(), model_file().size(), ws.data(), size);
    CHECK(s.code == lwit::StatusCode::kWorkspaceTooSmall);
    CHECK(std::strchr(s.message, '\n') == nullptr);
    CHECK_FALSE(fresh->initialised());
  }
  CHECK(ws.all_untouched());

  // An initialised agent refuses them the same way and runs on as before.
  GuardedBuffer own(lwit::kAgentWorkspaceBytes, 0);
  std::unique_ptr<lwit::Agent> agent(new lwit::Agent());
  REQUIRE(agent->init(model_file().data(), model_file().size(), own.data(), own.size()).ok());
  for (std::size_t size : sizes_below(lwit::kAgentWorkspaceBytes)) {
    CHECK(agent->init(model_file().data(), model_file().size(), ws.data(), size).code ==
          lwit::StatusCode::kWorkspaceTooSmall);
  }
  CHECK(ws.all_untouched());
  CHECK(agent->initialised());
  CHECK(run(*agent, "mixed", lwit::serial_executor()) == reference("mixed"));
}

TEST_CASE("Agent: the minimum workspace works at any alignment and is never overrun") {
  const LoadedEpisode& e = episode("mixed");
  std::unique_ptr<lwit::Agent> agent(new lwit::Agent());
  std::vector<uint8_t> first_step;  // of an aligned workspace
  static_assert(lwit::kAlignment == 64, "the offsets below span one alignment");
  // Offsets past a kAlignment (64) boundary: each init binds the policy's tables (costly),
  // so a sample of the 64, the edges included.
  for (std::size_t offset : {0, 1, 2, 3, 4, 5, 7, 8, 15, 16, 17, 31, 32, 33, 62, 63}) {
    CAPTURE(offset);
    GuardedBuffer ws(lwit::kAgentWorkspaceBytes, offset);
    lwit::OpenOptions options;  // the checksums were verified by reference(): not again at every offset
    options.verify_data_checksums = offset == 0;
    const lwit::Status s = agent->init(model_file().data(), model_file().size(), ws.data(), ws.size(), options);
    REQUIRE_MESSAGE(s.ok(), s.message);
    CHECK_FALSE(agent->concurrent_views());
    // The whole episode at a few offsets, its first step at every one.
    if (offset == 1 || offset == 63) {
      CHECK(run(*agent, "mixed", lwit::serial_executor()) == reference("mixed"));
    } else {
      lwit::AgentStepResult r;
      REQUIRE(agent->begin_episode(e.episode.goal.c_str(), e.instructions.data(),
                                   static_cast<int>(e.instructions.size()), lwit::serial_executor()).ok());
      REQUIRE(agent->step_detections(e.frames[0].detections.get(), nullptr, lwit::serial_executor(), &r).ok());
      std::vector<uint8_t> bytes;
      agent_runs::append_result(r, &bytes);
      if (first_step.empty()) first_step = bytes;
      CHECK(bytes == first_step);
    }
    CHECK(ws.intact());
    CHECK(agent->workspace_high_water() <= ws.size());
  }
  // Either side of the concurrent layout's size, misaligned.
  for (std::size_t size : {lwit::kAgentConcurrentWorkspaceBytes - 1, lwit::kAgentConcurrentWorkspaceBytes}) {
    GuardedBuffer ws(size, 63);
    std::unique_ptr<lwit::Agent> agent(new lwit::Agent());
    REQUIRE(agent->init(model_file().data(), model_file().size(), ws.data(), ws.size()).ok());
    CHECK(agent->concurrent_views() == (size == lwit::kAgentConcurrentWorkspaceBytes));
    lwit::ThreadPool pool(2);
    CHECK(run(*agent, "full", pool) == reference("full"));
    CHECK(ws.intact());
  }
}

TEST_CASE("Policy: a workspace of any size gives the full-size result, or is refused with the state untouched") {
  const LoadedEpisode& e = episode("mixed");
  lwit::ModelFile model;
  REQUIRE(model.open(model_file().data(), model_file().size()).ok());
  std::vector<uint8_t> tables(lwit::kPolicyTablesBytes);
  lwit::Policy policy;
  REQUIRE(policy.bind(model, tables.data(), tables.size()).ok());
  lwit::Executor& ex = lwit::serial_executor();
  const int count = static_cast<int>(e.instructions.size());
  const char* goal = e.episode.goal.c_str();
  std::unique_ptr<lwit::PolicyStepResult> result(new lwit::PolicyStepResult());
  const auto step_bytes = [&]() {
    std::vector<uint8_t> bytes;
    agent_runs::append_policy_result(*result, &bytes);
    return bytes;
  };

  // References at the documented size.
  GuardedBuffer full(lwit::kPolicyWorkspaceBytes, 0);
  REQUIRE(policy.begin_episode(goal, e.instructions.data(), count, full.data(), full.size(), ex).ok());
  const lwit::PolicyEpisodeState begun = policy.state();
  REQUIRE(policy.step(e.frames[0].detections.get(), full.data(), full.size(), ex, result.get()).ok());
  const lwit::PolicyEpisodeState stepped = policy.state();
  const std::vector<uint8_t> step_reference = step_bytes();
  CHECK(full.intact());

  // A Policy is a plain value (its tables are shared): each try starts from a copy.
  REQUIRE(policy.begin_episode(goal, e.instructions.data(), count, full.data(), full.size(), ex).ok());
  const lwit::Policy after_begin = policy;
  REQUIRE(policy.step(e.frames[0].detections.get(), full.data(), full.size(), ex, result.get()).ok());
  const lwit::Policy after_step = policy;

  std::vector<std::size_t> sizes = sizes_below(lwit::kPolicyWorkspaceBytes, 8, 16);
  sizes.push_back(lwit::kPolicyWorkspaceBytes);
  for (std::size_t offset : {std::size_t(0), std::size_t(63)}) {
    // The smallest size that works for this step (refusals are cheap: the check comes
    // before any compute), then each byte around it.
    std::size_t lo = 0, hi = lwit::kPolicyWorkspaceBytes;
    GuardedBuffer probe(lwit::kPolicyWorkspaceBytes, offset);
    while (lo + 1 < hi) {
      const std::size_t mid = lo + (hi - lo) / 2;
      lwit::Policy p = after_begin;
      (p.step(e.frames[0].detections.get(), probe.data(), mid, ex, result.get()).ok() ? hi : lo) = mid;
    }
    MESSAGE("offset ", offset, ": the first step works from ", hi, " bytes (kPolicyWorkspaceBytes ",
            lwit::kPolicyWorkspaceBytes, ")");
    std::vector<std::size_t> all = sizes;
    for (std::size_t s = hi > 16 ? hi - 16 : 0; s <= hi + 16 && s <= lwit::kPolicyWorkspaceBytes; ++s) all.push_back(s);

    GuardedBuffer ws(lwit::kPolicyWorkspaceBytes, offset);
    for (std::size_t size : all) {
      CAPTURE(offset);
      CAPTURE(size);
      ws.rearm(size);  // only the first `size` bytes are given
      // begin_episode, over an episode in progress.
      lwit::Policy p = after_step;
      lwit::Status s = p.begin_episode(goal, e.instructions.data(), count, ws.data(), size, ex);
      if (s.ok()) {
        CHECK(same_bytes(&p.state(), &begun, sizeof(begun)));
      } else {
        CHECK(s.code == lwit::StatusCode::kWorkspaceTooSmall);
        CHECK(same_bytes(&p.state(), &stepped, sizeof(stepped)));
      }
      CHECK(ws.intact(size));
      // step, right after begin_episode.
      p = after_begin;
      s = p.step(e.frames[0].detections.get(), ws.data(), size, ex, result.get());
      if (s.ok()) {
        CHECK(size >= hi);
        CHECK(same_bytes(&p.state(), &stepped, sizeof(stepped)));
        CHECK(step_bytes() == step_reference);
      } else {
        CHECK(size < hi);
        CHECK(s.code == lwit::StatusCode::kWorkspaceTooSmall);
        CHECK(same_bytes(&p.state(), &begun, sizeof(begun)));
      }
      CHECK(ws.intact(size));
    }
  }
}

TEST_CASE("a thread pool whose threads cannot all start gives the same results") {
  REQUIRE(lwit_test::thread_start_faults_work());
  GuardedBuffer ws(lwit::kAgentWorkspaceBytes, 0);
  std::unique_ptr<lwit::Agent> agent(new lwit::Agent());
  REQUIRE(agent->init(model_file().data(), model_file().size(), ws.data(), ws.size()).ok());
  for (int allowed = 0; allowed <= 2; ++allowed) {
    CAPTURE(allowed);
    std::unique_ptr<lwit::ThreadPool> pool;
    {
      lwit_test::FailThreadStarts faults(allowed);
      pool.reset(new lwit::ThreadPool(4));
    }
    CHECK(pool->threads() == allowed + 1);
    for (const char* name : {"mixed", "full"}) CHECK(run(*agent, name, *pool) == reference(name));
  }
}

TEST_CASE("two agents in two threads on one mapped model give what they give one after the other") {
  struct Side {
    const char* name;
    GuardedBuffer ws{lwit::kAgentWorkspaceBytes, 7};
    std::unique_ptr<lwit::Agent> agent{new lwit::Agent()};
    std::vector<std::vector<uint8_t>> runs;
    lwit::Status status;
  };
  Side a, b;
  a.name = "mixed";
  b.name = "full";
  for (const char* name : {"mixed", "full"}) REQUIRE(!reference(name).empty());  // loaded before the threads
  for (Side* s : {&a, &b}) {
    REQUIRE(s->agent->init(model_file().data(), model_file().size(), s->ws.data(), s->ws.size()).ok());
  }
  lwit::ThreadPool pool_a(2), pool_b(2), shared(2);
  struct Setup {
    const char* what;
    lwit::Executor* ex_a;
    lwit::Executor* ex_b;
  };
  const Setup setups[] = {{"serial executors", &lwit::serial_executor(), &lwit::serial_executor()},
                          {"a pool each", &pool_a, &pool_b},
                          {"one shared pool", &shared, &shared}};
  // Each agent runs its episode twice in a row (once in the sanitizer run: test_rounds).
  const int rounds = lwit_test::test_rounds(2);
  for (const Setup& setup : setups) {
    CAPTURE(setup.what);
    const auto work = [rounds](Side* s, lwit::Executor* ex) {
      s->runs.assign(rounds, {});
      for (int i = 0; i < rounds && s->status.ok(); ++i) {
        s->status = agent_runs::run_episode(*s->agent, episode(s->name), false, *ex, &s->runs[i]);
      }
    };
    std::thread other(work, &b, setup.ex_b);
    work(&a, setup.ex_a);
    other.join();
    for (Side* s : {&a, &b}) {
      REQUIRE_MESSAGE(s->status.ok(), s->status.message);
      for (const std::vector<uint8_t>& bytes : s->runs) CHECK(bytes == reference(s->name));
      CHECK(s->ws.intact());
    }
  }
}

TEST_CASE("a model file truncated while mapped: SIGBUS at the next read; a new init refuses it") {
  const std::string path = std::string(LWIT_FIXTURES_DIR) + "/truncated_while_mapped.lwt";
  {
    std::ifstream in(kFixtures + "/policy.lwt", std::ios::binary);
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out << in.rdbuf();
    REQUIRE(out.good());
  }
  lwit_io::MappedFile file;
  std::string error;
  REQUIRE_MESSAGE(file.open(path, &error), error);
  GuardedBuffer ws(lwit::kAgentWorkspaceBytes, 0);
  std::unique_ptr<lwit::Agent> agent(new lwit::Agent());
  REQUIRE(agent->init(file.data(), file.size(), ws.data(), ws.size()).ok());  // checksums verified
  REQUIRE(truncate(path.c_str(), static_cast<off_t>(file.size() / 2)) == 0);

  // The mapping still claims the old size; reading past the new end of the file (here: an
  // init, which reads the whole file for the checksums) is a SIGBUS, in a child process.
  std::fflush(nullptr);
  const pid_t child = fork();
  REQUIRE(child >= 0);
  if (child == 0) {
    std::signal(SIGBUS, SIG_DFL);  // the default action, whatever a sanitizer installed
    const lwit::Status s = agent->init(file.data(), file.size(), ws.data(), ws.size());
    _exit(s.ok() ? 0 : 1);  // not reached: the read faults first
  }
  int status = 0;
  REQUIRE(waitpid(child, &status, 0) == child);
  CHECK(WIFSIGNALED(status));
  CHECK(WTERMSIG(status) == SIGBUS);

  // Mapped again, the cut file is refused at init with a one-line status.
  lwit_io::MappedFile again;
  REQUIRE_MESSAGE(again.open(path, &error), error);
  std::unique_ptr<lwit::Agent> fresh(new lwit::Agent());
  const lwit::Status s = fresh->init(again.data(), again.size(), ws.data(), ws.size());
  CHECK(s.code == lwit::StatusCode::kBadModel);
  MESSAGE("init on the cut file: ", s.message);
  std::remove(path.c_str());
}
