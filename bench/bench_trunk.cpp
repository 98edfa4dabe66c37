// Backbone + FPN on one view (preprocessed frame -> pyramid), 1 and 2 threads: fp32
// (BM_Trunk) and int8 (BM_Int8Trunk, detector/int8/int8_trunk.h, on the active int8 body;
// LWIT_INT8_ISA=name picks another). Needs the test fixtures (ctest -R fixtures_model_int8):
// ${build}/fixtures/model/model.lwt, model_int8/model.lwt and detector/view12/frame.npy. Counter "GFLOPs" uses the trunk's MACs;
// "peak%" divides it by threads x LWIT_PEAK_GFLOPS (bench_peak.h).
#include <benchmark/benchmark.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "bench_peak.h"
#include "core/arena.h"
#include "detector/int8/int8_trunk.h"
#include "detector/int8/int8_trunk_plan.h"
#include "detector/preprocess.h"
#include "detector/trunk.h"
#include "detector/trunk_plan.h"
#include "kernels/int8/int8_dispatch.h"
#include "lwit/model_file.h"
#include "lwit/thread_pool.h"
#include "mapped_file.h"
#include "npy.h"

namespace {

// The first 64-byte aligned byte of a workspace allocated 64 bytes too large: the plans
// count from an aligned start.
unsigned char* aligned(std::vector<unsigned char>& workspace) {
  return workspace.data() + (64 - reinterpret_cast<std::uintptr_t>(workspace.data()) % 64) % 64;
}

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
    lwit::Arena arena(aligned(setup.workspace), lwit::kTrunkArenaBytes);
    lwit::FpnFeatures pyramid;
    const lwit::Status st = lwit::run_trunk(setup.trunk, setup.image.data(), arena, pool, &pyramid);
    if (!st.ok()) state.SkipWithError(st.message);
    benchmark::DoNotOptimize(pyramid.level[0]);
  }
  lwit_bench::set_gflops(state, timer, lwit_bench::trunk_macs(), int(state.range(0)));
  state.counters["GMACs"] = lwit_bench::trunk_macs() / 1e9;
}

struct Int8Setup {
  lwit_io::MappedFile file;
  lwit::ModelFile model;
  lwit::Int8TrunkWeights trunk;
  std::vector<unsigned char> workspace = std::vector<unsigned char>(lwit::kInt8TrunkArenaBytes + 64);
  bool ok = false;
  Int8Setup() {
    std::string error;
    if (!file.open(std::string(LWIT_FIXTURES_DIR) + "/model_int8/model.lwt", &error)) {
      std::fprintf(stderr, "bench_trunk: %s (run ctest -R fixtures_model_int8 first)\n", error.c_str());
      return;
    }
    lwit::OpenOptions options;
    options.verify_data_checksums = false;
    if (!model.open(file.data(), file.size(), options).ok()) return;
    const lwit::Status st = lwit::bind_int8_trunk(model, &trunk);
    if (!st.ok()) std::fprintf(stderr, "bench_trunk: %s\n", st.message);
    const char* isa = std::getenv("LWIT_INT8_ISA");
    lwit::kernels::Int8Isa want;
    if (isa && *isa && (!lwit::kernels::int8_isa_from_name(isa, &want) || !lwit::kernels::set_int8_isa(want))) {
      std::fprintf(stderr, "bench_trunk: LWIT_INT8_ISA=%s not available\n", isa);
      return;
    }
    ok = st.ok();
  }
};

void BM_Int8Trunk(benchmark::State& state) {
  static Setup fp32;  // the same preprocessed view
  static Int8Setup setup;
  if (!fp32.ok || !setup.ok) {
    state.SkipWithError("fixtures missing");
    return;
  }
  lwit::ThreadPool pool(int(state.range(0)));
  const lwit_bench::WallTimer timer;
  for (auto _ : state) {
    lwit::Arena arena(aligned(setup.workspace), lwit::kInt8TrunkArenaBytes);
    lwit::Int8Pyramid pyramid;
    const lwit::Status st = lwit::run_int8_trunk(setup.trunk, fp32.image.data(), arena, pool, &pyramid);
    if (!st.ok()) state.SkipWithError(st.message);
    benchmark::DoNotOptimize(pyramid.level[0]);
  }
  state.SetLabel(lwit::kernels::int8_isa_name(lwit::kernels::active_int8_isa()));
  state.counters["GMACs"] = lwit_bench::trunk_macs() / 1e9;
}

}  // namespace

BENCHMARK(BM_Int8Trunk)->ArgName("threads")->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Trunk)->ArgName("threads")->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

BENCHMARK_MAIN();
