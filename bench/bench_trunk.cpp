// Backbone + FPN on one view (preprocessed frame -> pyramid), 1 and 2 threads.
// Needs the test fixtures (ctest -R fixtures_model): ${build}/fixtures/model/model.lwt and
// ${build}/fixtures/detector/view12/frame.npy. Counter "GFLOPs" uses the trunk's MACs;
// "peak%" divides it by threads x LWIT_PEAK_GFLOPS (bench_peak.h).
#include <benchmark/benchmark.h>

#include <cstdio>
#include <string>
#include <vector>

#include "bench_peak.h"
#include "core/arena.h"
#include "detector/preprocess.h"
#include "detector/trunk.h"
#include "detector/trunk_plan.h"
#include "lwit/model_file.h"
#include "lwit/thread_pool.h"
#include "mapped_file.h"
#include "npy.h"

namespace {

struct Setup {
  lwit_io::MappedFile file;
  lwit::ModelFile model;
  lwit::TrunkWeights trunk;
  std::vector<float> image = std::vector<float>(lwit::kPreprocessedFloats);
  std::vector<unsigned char> workspace = std::vector<unsigned char>(lwit::kTrunkArenaBytes + 64);
  bool ok = false;
  Setup() {
    std::string error;
    const std::string dir = LWIT_FIXTURES_DIR;
    lwit_io::NpyArray frame;
    if (!file.open(dir + "/model/model.lwt", &error) ||
        !lwit_io::read_npy(dir + "/detector/view12/frame.npy", &frame, &error)) {
      std::fprintf(stderr, "bench_trunk: %s (run ctest -R fixtures_model first)\n", error.c_str());
      return;
    }
    lwit::OpenOptions options;
    options.verify_data_checksums = false;
    if (!model.open(file.data(), file.size(), options).ok() || !lwit::bind_trunk(model, &trunk).ok()) return;
    lwit::preprocess_frame(frame.u8(), model.meta().image_mean, model.meta().image_std, image.data());
    ok = true;
  }
};

void BM_Trunk(benchmark::State& state) {
  static Setup setup;
  if (!setup.ok) {
    state.SkipWithError("fixtures missing");
    return;
  }
  lwit::ThreadPool pool(int(state.range(0)));
  const lwit_bench::WallTimer timer;
  for (auto _ : state) {
    lwit::Arena arena(setup.workspace.data(), lwit::kTrunkArenaBytes);
    lwit::FpnFeatures pyramid;
    const lwit::Status st = lwit::run_trunk(setup.trunk, setup.image.data(), arena, pool, &pyramid);
    if (!st.ok()) state.SkipWithError(st.message);
    benchmark::DoNotOptimize(pyramid.level[0]);
  }
  lwit_bench::set_gflops(state, timer, lwit_bench::trunk_macs(), int(state.range(0)));
  state.counters["GMACs"] = lwit_bench::trunk_macs() / 1e9;
}

}  // namespace

BENCHMARK(BM_Trunk)->ArgName("threads")->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

BENCHMARK_MAIN();
