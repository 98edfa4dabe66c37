// Fault injection on the agent with frames (the full converted model, fixture model_ref):
// the minimum and the concurrent workspace, misaligned, are never overrun; a thread pool
// whose threads cannot all start gives the same results in both layouts (with one thread
// the concurrent layout detects the views one at a time, with two it runs its two lanes);
// two agents in two threads on one mapped model give what they give one after the other.
// The BYO versions (and the size sweeps) are in test_agent_faults.cpp.
#include <doctest/doctest.h>

#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "agent_runs.h"
#include "lwit/agent.h"
#include "lwit/thread_pool.h"
#include "mapped_file.h"
#include "thread_start_faults.h"

using agent_runs::GuardedBuffer;

namespace {

struct Setup {
  lwit_io::MappedFile file;
  agent_runs::LoadedEpisode episode;
  std::vector<uint8_t> reference;  // minimum layout, serial executor, aligned
  Setup() {
    std::string error;
    REQUIRE_MESSAGE(file.open(std::string(LWIT_FIXTURES_DIR) + "/model/model.lwt", &error), error);
    agent_runs::load_episode(std::string(LWIT_SOURCE_DIR) + "/examples/episodes/heat_potato", 2, &episode);
  }
};

Setup& setup() {
  static Setup s;
  return s;
}

struct GuardedAgent {
  GuardedBuffer ws;
  std::unique_ptr<lwit::Agent> agent{new lwit::Agent()};
  GuardedAgent(std::size_t size, std::size_t offset) : ws(size, offset) {
    const lwit::Status s = agent->init(setup().file.data(), setup().file.size(), ws.data(), ws.size());
    REQUIRE_MESSAGE(s.ok(), s.message);
  }
  std::vector<uint8_t> run(lwit::Executor& ex) {
    std::vector<uint8_t> bytes;
    const lwit::Status s = agent_runs::run_episode(*agent, setup().episode, true, ex, &bytes);
    REQUIRE_MESSAGE(s.ok(), s.message);
    return bytes;
  }
};

const std::vector<uint8_t>& reference() {
  if (setup().reference.empty()) {
    GuardedAgent a(lwit::kAgentWorkspaceBytes, 0);
    setup().reference = a.run(lwit::serial_executor());
    REQUIRE(!setup().reference.empty());
    CHECK(a.ws.intact());
  }
  return setup().reference;
}

std::unique_ptr<lwit::ThreadPool> pool_that_got(int allowed, int requested) {
  lwit_test::FailThreadStarts faults(allowed);
  std::unique_ptr<lwit::ThreadPool> pool(new lwit::ThreadPool(requested));
  CHECK(pool->threads() == allowed + 1);
  return pool;
}

}  // namespace

TEST_CASE("misaligned minimum and concurrent workspaces are never overrun; pools short of threads, same results") {
  REQUIRE(lwit_test::thread_start_faults_work());
  const std::vector<uint8_t>& want = reference();
  {
    GuardedAgent minimum(lwit::kAgentWorkspaceBytes, 1);
    CHECK_FALSE(minimum.agent->concurrent_views());
    const std::unique_ptr<lwit::ThreadPool> one = pool_that_got(0, 3);
    CHECK(minimum.run(*one) == want);
    CHECK(minimum.ws.intact());
    CHECK(minimum.agent->workspace_high_water() <= minimum.ws.size());
  }
  GuardedAgent concurrent(lwit::kAgentConcurrentWorkspaceBytes, 63);
  CHECK(concurrent.agent->concurrent_views());
  // The pool got no worker: views one at a time in the concurrent workspace.
  const std::unique_ptr<lwit::ThreadPool> one = pool_that_got(0, 4);
  CHECK(concurrent.run(*one) == want);
  // The pool got one worker of three: the two lanes.
  const std::unique_ptr<lwit::ThreadPool> two = pool_that_got(1, 4);
  CHECK(concurrent.run(*two) == want);
  CHECK(concurrent.ws.intact());
  CHECK(concurrent.agent->workspace_high_water() <= concurrent.ws.size());
  CHECK(concurrent.agent->workspace_high_water() > lwit::kAgentWorkspaceBytes);  // the lanes ran
}

TEST_CASE("two agents with frames in two threads on one mapped model give what they give one after the other") {
  const std::vector<uint8_t>& want = reference();
  GuardedAgent a(lwit::kAgentWorkspaceBytes, 5), b(lwit::kAgentConcurrentWorkspaceBytes, 0);
  lwit::ThreadPool pool_b(2);
  std::vector<uint8_t> got_a, got_b;
  lwit::Status status_a, status_b;
  std::thread other([&] { status_b = agent_runs::run_episode(*b.agent, setup().episode, true, pool_b, &got_b); });
  status_a = agent_runs::run_episode(*a.agent, setup().episode, true, lwit::serial_executor(), &got_a);
  other.join();
  REQUIRE_MESSAGE(status_a.ok(), status_a.message);
  REQUIRE_MESSAGE(status_b.ok(), status_b.message);
  CHECK(got_a == want);
  CHECK(got_b == want);
  CHECK(a.ws.intact());
  CHECK(b.ws.intact());
}
