// The agent on frames (the full converted model, fixture model_ref): a whole (two-frame)
// example episode runs without a heap allocation in both workspace layouts (the minimum,
// views one at a time; and kAgentConcurrentWorkspaceBytes, two one-thread lanes) and
// gives bit-identical detections, masks and policy records for every layout, thread count
// and executor. Agreement with torchvision and the reference policy is checked end to end
// through lwit-run (check_pipeline.py).
#include <doctest/doctest.h>

#include <cstdlib>
#include <cstring>
#include <initializer_list>
#include <memory>
#include <string>
#include <vector>

#include "agent/agent_plan.h"
#include "agent_result_bytes.h"
#include "alloc_counter.h"
#include "episode.h"
#include "lwit/agent.h"
#include "lwit/thread_pool.h"
#include "mapped_file.h"
#include "test_harness.h"

namespace {

using lwit_test::Workspace;  // tests/support/test_harness.h

struct Frames {
  lwit_io::Episode episode;
  std::vector<lwit_io::FrameData> frames;
  std::vector<const char*> instructions;
};

// The first `count` frames of an example episode.
void load_frames(const char* name, int count, Frames* out) {
  std::string error;
  const std::string dir = std::string(LWIT_SOURCE_DIR) + "/examples/episodes/" + name;
  REQUIRE_MESSAGE(lwit_io::read_episode(dir, &out->episode, &error), error);
  out->frames.resize(static_cast<std::size_t>(count));
  for (int i = 0; i < count; ++i) {
    REQUIRE_MESSAGE(lwit_io::load_frame(out->episode, i, &out->frames[i], &error), error);
  }
  for (const std::string& t : out->episode.instructions) out->instructions.push_back(t.c_str());
}

// Every output of a whole episode (begin_episode, then a step per frame until done) as bytes;
// the allocations counted across it. No doctest macro inside the counted region.
std::vector<uint8_t> run_episode(lwit::Agent& agent, const Frames& e, lwit::Executor& ex, int64_t* allocations,
                                 int* masks) {
  std::vector<uint8_t> bytes;
  bytes.reserve(4 << 20);  // appending below never reallocates
  lwit::AgentStepResult r;
  lwit::Status error;
  *masks = 0;
  {
    lwit_test::AllocationCounter counter;
    error = agent.begin_episode(e.episode.goal.c_str(), e.instructions.data(),
                                static_cast<int>(e.instructions.size()), ex);
    for (std::size_t i = 0; error.ok() && i < e.frames.size(); ++i) {
      const uint8_t* views[lwit::kK];
      for (int k = 0; k < lwit::kK; ++k) views[k] = e.frames[i].images[k].pixels.data();
      error = agent.step(views, ex, &r);
      if (!error.ok()) break;
      lwit_test::append_result(r, &bytes);
      *masks += r.has_mask ? 1 : 0;
      if (r.done) break;
    }
    *allocations = counter.count();
  }
  REQUIRE_MESSAGE(error.ok(), error.message);
  return bytes;
}

// One agent and executor of a comparison.
struct Run {
  const char* name;
  lwit::Agent* agent;
  lwit::Executor* executor;
};

// Each run's whole episode: no heap allocation, the step's mask path covered, and the same
// bytes as the first run's.
template <std::size_t N>
void check_runs(const Run (&runs)[N], const Frames& episode) {
  std::vector<uint8_t> reference;
  for (const Run& run : runs) {
    CAPTURE(run.name);
    int64_t allocations = -1;
    int masks = 0;
    const std::vector<uint8_t> bytes = run_episode(*run.agent, episode, *run.executor, &allocations, &masks);
    CHECK(allocations == 0);
    CHECK(masks > 0);
    if (reference.empty()) reference = bytes;
    CHECK(bytes == reference);
  }
}

// One fixture model file mapped, and an agent on it in each workspace layout: the minimum
// one (views detected one at a time) and the concurrent one.
struct TwoAgents {
  lwit_io::MappedFile file;
  Workspace minimum{lwit::kAgentWorkspaceBytes}, concurrent{lwit::kAgentConcurrentWorkspaceBytes};
  std::unique_ptr<lwit::Agent> serial_views{new lwit::Agent()}, concurrent_views{new lwit::Agent()};
  explicit TwoAgents(const char* fixture) {
    std::string error;
    REQUIRE_MESSAGE(file.open(std::string(LWIT_FIXTURES_DIR) + "/" + fixture, &error), error);
    lwit::Status s = serial_views->init(file.data(), file.size(), minimum.data, minimum.size);
    REQUIRE_MESSAGE(s.ok(), s.message);
    s = concurrent_views->init(file.data(), file.size(), concurrent.data, concurrent.size);
    REQUIRE_MESSAGE(s.ok(), s.message);
  }
};

}  // namespace

TEST_CASE("whole episodes from frames: no heap allocation, identical across layouts, threads, executors") {
  REQUIRE(lwit_test::allocation_counting_works());
  const TwoAgents agents("model/model.lwt");
  lwit::Agent* serial_views = agents.serial_views.get();
  lwit::Agent* concurrent_views = agents.concurrent_views.get();
  REQUIRE(serial_views->has_detector());
  CHECK(std::string(serial_views->detector_precision()) == "fp32");
  CHECK_FALSE(serial_views->concurrent_views());
  CHECK(concurrent_views->concurrent_views());

  Frames episode;
  load_frames("heat_potato", 2, &episode);
  lwit::ThreadPool two(2), three(3);
  // Reports 2 threads but runs the items one by one in reverse order: a lane that depended
  // on another lane's order or grouping would show.
  lwit_test::ReverseExecutor reverse(2);
  const Run runs[] = {
      {"minimum workspace, 1 thread", serial_views, &lwit::serial_executor()},
      {"minimum workspace, 2 threads", serial_views, &two},
      {"concurrent workspace, 1 thread", concurrent_views, &lwit::serial_executor()},
      {"concurrent workspace, 2 threads", concurrent_views, &two},
      {"concurrent workspace, 3 threads", concurrent_views, &three},
      {"concurrent workspace, reverse-order lanes", concurrent_views, &reverse},
  };
  check_runs(runs, episode);
  MESSAGE("workspace high water: minimum layout ", serial_views->workspace_high_water(), " (plan ",
          lwit::agent_plan::kRequired, ", kAgentWorkspaceBytes ", lwit::kAgentWorkspaceBytes,
          "); concurrent layout ", concurrent_views->workspace_high_water(), " (plan ",
          lwit::agent_plan::kRequiredConcurrent, ", kAgentConcurrentWorkspaceBytes ",
          lwit::kAgentConcurrentWorkspaceBytes, ")");
  CHECK(serial_views->workspace_high_water() <= lwit::kAgentWorkspaceBytes);
  CHECK(concurrent_views->workspace_high_water() <= lwit::kAgentConcurrentWorkspaceBytes);
  // The second detector arena was used: the concurrent layout is needed, not just allowed.
  CHECK(concurrent_views->workspace_high_water() > lwit::kAgentWorkspaceBytes);
  // The plan (agent_plan.h over the stages' tables) is what a step uses, in both layouts:
  // the measured high-water mark (with the kAlignment allowance for the workspace's start)
  // equals it, and the public constants are it rounded up to a multiple of kAlignment.
  CHECK(serial_views->workspace_high_water() == lwit::agent_plan::kRequired);
  CHECK(concurrent_views->workspace_high_water() == lwit::agent_plan::kRequiredConcurrent);
  CHECK(lwit::kAgentWorkspaceBytes == lwit::agent_plan::align_up(lwit::agent_plan::kRequired));
  CHECK(lwit::kAgentConcurrentWorkspaceBytes == lwit::agent_plan::align_up(lwit::agent_plan::kRequiredConcurrent));
}

// Issue 14: the same Agent API on an int8 file (the int8 model fixture: its detector int8,
// its policy fp32), the precision read from the file. Its detections are checked against
// the simulation in tests/detector/test_detector_int8; here the whole episode runs without
// a heap allocation in both layouts (the int8 bindings at the scratch's end, agent_plan.h)
// and gives the same bytes for every layout and thread count.
TEST_CASE("whole episodes from frames with an int8 file: no heap allocation, identical across layouts") {
  const TwoAgents agents("model_int8/model.lwt");
  lwit::Agent* serial_views = agents.serial_views.get();
  lwit::Agent* concurrent_views = agents.concurrent_views.get();
  CHECK(std::string(serial_views->detector_precision()) == "int8");
  CHECK(std::string(serial_views->detector_kernel_body()) != "");
  MESSAGE("int8 detector body: " << std::string(serial_views->detector_kernel_body()));
  CHECK(concurrent_views->concurrent_views());

  Frames episode;
  load_frames("heat_potato", 2, &episode);
  lwit::ThreadPool two(2);
  const Run runs[] = {
      {"minimum workspace, 1 thread", serial_views, &lwit::serial_executor()},
      {"minimum workspace, 2 threads", serial_views, &two},
      {"concurrent workspace, 2 threads", concurrent_views, &two},
  };
  check_runs(runs, episode);
  MESSAGE("int8 workspace high water: minimum layout " << serial_views->workspace_high_water() << " of "
                                                       << lwit::kAgentWorkspaceBytes << "; concurrent layout "
                                                       << concurrent_views->workspace_high_water() << " of "
                                                       << lwit::kAgentConcurrentWorkspaceBytes);
  CHECK(serial_views->workspace_high_water() <= lwit::kAgentWorkspaceBytes);
  CHECK(concurrent_views->workspace_high_water() <= lwit::kAgentConcurrentWorkspaceBytes);
}
