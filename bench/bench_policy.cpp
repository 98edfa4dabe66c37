// Policy speed: episode start (language encoders over the goal and instructions) and one
// step on K views of N = 32 detections each (the projection of all detections plus the
// policy timesteps it runs). Inputs are the policy fixtures (run ctest -R fixtures_policy
// first). Reports ms per policy timestep as a counter, and the gemv body that ran (the
// GEMM's ISA: LWIT_ISA is not read here; the widest the CPU has).
//
//   bench_policy [--benchmark_filter=...]   (threads: the /1 and /2 variants)
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "json.h"
#include "kernels/gemv.h"
#include "lwit/policy.h"
#include "lwit/thread_pool.h"
#include "mapped_file.h"
#include "npy.h"

namespace {

const std::string kDir = std::string(LWIT_FIXTURES_DIR) + "/policy";

[[noreturn]] void die(const std::string& what) {
  std::fprintf(stderr, "bench_policy: %s\n", what.c_str());
  std::exit(1);
}

struct Fixture {
  lwit_io::MappedFile file;
  lwit::ModelFile model;
  lwit::Policy policy;
  std::string goal;
  std::vector<std::string> instructions;
  std::vector<const char*> instruction_ptrs;
  std::vector<std::unique_ptr<lwit::ViewDetections[]>> frames;
  std::vector<uint8_t> workspace = std::vector<uint8_t>(lwit::kPolicyWorkspaceBytes);
  std::vector<uint8_t> tables = std::vector<uint8_t>(lwit::kPolicyTablesBytes);
};

void load_view(const std::string& prefix, lwit::ViewDetections* v) {
  lwit_io::NpyArray f, s, b;
  std::string error;
  if (!lwit_io::read_npy(prefix + ".features.npy", &f, &error) ||
      !lwit_io::read_npy(prefix + ".scores.npy", &s, &error) ||
      !lwit_io::read_npy(prefix + ".boxes.npy", &b, &error)) {
    die(error);
  }
  v->count = static_cast<int32_t>(s.numel());
  std::copy(f.f32(), f.f32() + f.numel(), &v->features[0][0]);
  std::copy(s.f32(), s.f32() + s.numel(), v->scores);
  std::copy(b.f32(), b.f32() + b.numel(), &v->boxes[0][0]);
  for (int i = 0; i < v->count; ++i) v->labels[i] = 1, v->proposal[i] = -1;
}

// The "full" episode: 32 detections in every view.
Fixture& fixture() {
  static Fixture* fx = [] {
    auto* f = new Fixture;
    std::string error;
    if (!f->file.open(kDir + "/policy.lwt", &error)) die(error + " (run ctest -R fixtures_policy)");
    lwit::Status st = f->model.open(f->file.data(), f->file.size());
    if (!st.ok()) die(st.message);
    st = f->policy.bind(f->model, f->tables.data(), f->tables.size());
    if (!st.ok()) die(st.message);
    const std::string dir = kDir + "/episodes/full";
    lwit_io::JsonDocument doc;
    if (!lwit_io::read_json_file(dir + "/episode.json", &doc, &error)) die(error);
    const lwit_io::JsonValue ep = doc.root();
    f->goal = ep.find("goal").string();
    for (lwit_io::JsonValue s : ep.find("instructions").elements()) f->instructions.push_back(s.string());
    for (const auto& s : f->instructions) f->instruction_ptrs.push_back(s.c_str());
    static const char* kViews[lwit::kK] = {"center", "left", "right", "up", "down"};
    for (lwit_io::JsonValue frame : ep.find("frames").elements()) {
      std::unique_ptr<lwit::ViewDetections[]> views(new lwit::ViewDetections[lwit::kK]);
      for (int k = 0; k < lwit::kK; ++k) {
        load_view(dir + "/" + frame.find("detections").find(kViews[k]).string(), &views[k]);
      }
      f->frames.push_back(std::move(views));
    }
    return f;
  }();
  return *fx;
}

lwit::Executor& executor_for(int threads) {
  static lwit::ThreadPool pool(2);
  return threads == 1 ? lwit::serial_executor() : static_cast<lwit::Executor&>(pool);
}

void begin(Fixture& f, lwit::Executor& ex) {
  const lwit::Status st =
      f.policy.begin_episode(f.goal.c_str(), f.instruction_ptrs.data(),
                             static_cast<int>(f.instruction_ptrs.size()), f.workspace.data(),
                             f.workspace.size(), ex);
  if (!st.ok()) die(st.message);
}

void BM_PolicyBeginEpisode(benchmark::State& state) {
  Fixture& f = fixture();
  lwit::Executor& ex = executor_for(static_cast<int>(state.range(0)));
  for (auto _ : state) begin(f, ex);
  state.counters["instructions"] = static_cast<double>(f.instructions.size());
}

// Steps over the episode's frames (restarting the episode when it is done, untimed).
void run_steps(benchmark::State& state, bool empty_views) {
  Fixture& f = fixture();
  lwit::Executor& ex = executor_for(static_cast<int>(state.range(0)));
  auto result = std::make_unique<lwit::PolicyStepResult>();
  static lwit::ViewDetections* empty = [] {
    auto* v = new lwit::ViewDetections[lwit::kK];
    for (int k = 0; k < lwit::kK; ++k) v[k].count = 0;
    return v;
  }();
  begin(f, ex);
  std::size_t frame = 0;
  int64_t timesteps = 0;
  for (auto _ : state) {
    const lwit::ViewDetections* views = empty_views ? empty : f.frames[frame].get();
    const lwit::Status st = f.policy.step(views, f.workspace.data(), f.workspace.size(), ex,
                                          result.get());
    if (!st.ok()) die(st.message);
    timesteps += result->timestep_count;
    frame = (frame + 1) % f.frames.size();
    if (result->done) {
      state.PauseTiming();
      begin(f, ex);
      state.ResumeTiming();
    }
  }
  state.SetLabel(std::string("gemv body ") + lwit::gemv_body_name());
  state.counters["timesteps"] = static_cast<double>(timesteps);
  // Seconds per policy timestep (over real time: see UseRealTime below).
  state.counters["per_timestep"] = benchmark::Counter(
      static_cast<double>(timesteps), benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

// K views of 32 detections each: the projection of 160 detections + the timesteps.
void BM_PolicyStep(benchmark::State& state) { run_steps(state, false); }
// No detections at all: the cost of the policy timesteps alone.
void BM_PolicyStepNoDetections(benchmark::State& state) { run_steps(state, true); }

// Real time: with a thread pool the calling thread's CPU time would miss the workers.
BENCHMARK(BM_PolicyBeginEpisode)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_PolicyStep)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_PolicyStepNoDetections)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
