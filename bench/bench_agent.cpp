// One full agent step: the detector over the K = 5 views, the policy (COMPLETE loop
// included) and the mask of the selected center-view object, on an example episode's frame
// with the test fixtures' model (run ctest -R fixtures_model first). Each iteration starts a
// fresh episode (not timed) and times one Agent::step.
//
//   BM_AgentStep/threads:N             the agent as lwit-run runs it (kAgentConcurrentWorkspaceBytes:
//                                      two one-thread lanes of views when N >= 2)
//   BM_AgentStepSerialViews/threads:N  the minimum workspace (kAgentWorkspaceBytes): views one
//                                      at a time, each with N threads inside
//
// LWIT_BENCH_EPISODE (a folder of examples/episodes, default heat_potato) and
// LWIT_BENCH_FRAME (default 3) choose the frame; the default's first step is a manipulation,
// so the mask is part of it (counter "mask" = 1; "timesteps" = policy timesteps run).
// bench/compare_agent_torch.py times the same step in PyTorch side by side.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstdlib>
#include <initializer_list>
#include <memory>
#include <string>
#include <vector>

#include "episode.h"
#include "lwit/agent.h"
#include "lwit/thread_pool.h"
#include "mapped_file.h"

namespace {

[[noreturn]] void die(const std::string& what) {
  std::fprintf(stderr, "bench_agent: %s\n", what.c_str());
  std::exit(1);
}

struct Workspace {
  explicit Workspace(std::size_t bytes) : data(std::aligned_alloc(lwit::kAlignment, bytes)), size(bytes) {}
  ~Workspace() { std::free(data); }
  void* data;
  std::size_t size;
};

struct Setup {
  lwit_io::MappedFile file;
  lwit_io::Episode episode;
  lwit_io::FrameData frame;
  const uint8_t* views[lwit::kK] = {};
  std::vector<const char*> instructions;
  Workspace concurrent{lwit::kAgentConcurrentWorkspaceBytes};
  Workspace minimum{lwit::kAgentWorkspaceBytes};
  std::unique_ptr<lwit::Agent> agent{new lwit::Agent()};         // on `concurrent`
  std::unique_ptr<lwit::Agent> serial_agent{new lwit::Agent()};  // on `minimum`

  Setup() {
    std::string error;
    const char* name = std::getenv("LWIT_BENCH_EPISODE");
    const char* index = std::getenv("LWIT_BENCH_FRAME");
    const std::string dir = std::string(LWIT_SOURCE_DIR) + "/examples/episodes/" + (name ? name : "heat_potato");
    const std::string model = std::string(LWIT_FIXTURES_DIR) + "/model/model.lwt";
    if (!file.open(model, &error)) die(error + " (run ctest -R fixtures_model first)");
    if (!lwit_io::read_episode(dir, &episode, &error)) die(error);
    if (!lwit_io::load_frame(episode, index ? std::atoi(index) : 3, &frame, &error)) die(error);
    for (int k = 0; k < lwit::kK; ++k) {
      if (!frame.has_image[k]) die("the frame has no image for view " + std::to_string(k));
      views[k] = frame.images[k].pixels.data();
    }
    for (const std::string& t : episode.instructions) instructions.push_back(t.c_str());
    lwit::OpenOptions options;
    options.verify_data_checksums = false;
    lwit::Status s = agent->init(file.data(), file.size(), concurrent.data, concurrent.size, options);
    if (s.ok()) s = serial_agent->init(file.data(), file.size(), minimum.data, minimum.size, options);
    if (!s.ok()) die(s.message);
    if (!agent->concurrent_views() || serial_agent->concurrent_views()) die("unexpected workspace layouts");
    // One warm-up step per agent on 2 threads, so that every workspace page the
    // benchmarks use is resident before the first timed step.
    lwit::ThreadPool pool(2);
    for (lwit::Agent* a : {agent.get(), serial_agent.get()}) {
      lwit::AgentStepResult r;
      s = a->begin_episode(episode.goal.c_str(), instructions.data(), static_cast<int>(instructions.size()), pool);
      if (s.ok()) s = a->step(views, pool, &r);
      if (!s.ok()) die(s.message);
    }
    std::fprintf(stderr, "bench_agent: %s frame %s; workspace %zu B (concurrent views) and %zu B (minimum)\n",
                 dir.c_str(), index ? index : "3", concurrent.size, minimum.size);
  }
};

Setup& setup() {
  static Setup s;
  return s;
}

lwit::Executor& executor_for(int threads) {
  static lwit::ThreadPool two(2);
  return threads == 1 ? lwit::serial_executor() : static_cast<lwit::Executor&>(two);
}

void run_steps(benchmark::State& state, lwit::Agent& agent) {
  Setup& s = setup();
  lwit::Executor& ex = executor_for(int(state.range(0)));
  lwit::AgentStepResult r;
  for (auto _ : state) {
    state.PauseTiming();
    lwit::Status st = agent.begin_episode(s.episode.goal.c_str(), s.instructions.data(),
                                          static_cast<int>(s.instructions.size()), ex);
    state.ResumeTiming();
    if (st.ok()) st = agent.step(s.views, ex, &r);
    if (!st.ok()) {
      state.SkipWithError(st.message);
      return;
    }
    benchmark::DoNotOptimize(r.mask);
  }
  state.counters["mask"] = r.has_mask ? 1 : 0;
  state.counters["timesteps"] = r.policy ? r.policy->timestep_count : 0;
}

void BM_AgentStep(benchmark::State& state) { run_steps(state, *setup().agent); }
void BM_AgentStepSerialViews(benchmark::State& state) { run_steps(state, *setup().serial_agent); }

BENCHMARK(BM_AgentStep)->ArgName("threads")->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_AgentStepSerialViews)->ArgName("threads")->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
