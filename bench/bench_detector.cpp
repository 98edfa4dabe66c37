// The detector per view and per stage (after the trunk), 1 and 2 threads, on a fixture frame.
// Needs the test fixtures (ctest -R fixtures_model): ${build}/fixtures/model/model.lwt and
// ${build}/fixtures/detector/<view>/frame.npy (view12 "busy0", 32 detections, unless
// LWIT_BENCH_VIEW names another view folder). Counter "GFLOPs" = 2 x the stage's
// multiply-accumulates per second (dense layers only, counted as direct convolutions even
// where Winograd does fewer: all_masks; RoIAlign, NMS and sorting excluded);
// "peak%" = GFLOPs / (threads x the per-core FMA peak): LWIT_PEAK_GFLOPS (per core, default
// 227, this machine's measured AVX-512 FMA peak per core, issue 6) -- set it for another CPU
// (bench_peak.h). The whole-view benchmarks count the trunk, RPN head, box head (and masks).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "bench_peak.h"
#include "core/arena.h"
#include "detector/detector.h"
#include "detector/int8/int8_detector.h"
#include "int8_select.h"
#include "lwit/thread_pool.h"
#include "mapped_file.h"
#include "npy.h"

namespace {

struct Setup {
  lwit_io::MappedFile file;
  lwit::ModelFile model;
  lwit::DetectorWeights weights;
  lwit_io::NpyArray frame;
  std::vector<unsigned char> workspace =
      std::vector<unsigned char>(lwit::kDetectorContextBytes + lwit::kDetectorArenaBytes +
                                 std::max(lwit::kMaskForArenaBytes, lwit::kAllMasksArenaBytes) + 64);
  // The view's pyramid and proposals, computed once for the per-stage benchmarks.
  lwit::DetectorContext context;
  std::unique_ptr<lwit::Proposals> proposals{new lwit::Proposals};
  std::unique_ptr<lwit::ViewDetections> detections{new lwit::ViewDetections};
  std::size_t pyramid_end = 0;
  bool ok = false;

  lwit::Arena arena() { return lwit::Arena(workspace.data(), workspace.size() - 64); }

  Setup() {
    std::string error;
    const std::string dir = LWIT_FIXTURES_DIR;
    const char* view = std::getenv("LWIT_BENCH_VIEW");
    const std::string frame_path = dir + "/detector/" + (view ? view : "view12") + "/frame.npy";
    if (!file.open(dir + "/model/model.lwt", &error) || !lwit_io::read_npy(frame_path, &frame, &error)) {
      std::fprintf(stderr, "bench_detector: %s (run ctest -R fixtures_model first)\n", error.c_str());
      return;
    }
    lwit::OpenOptions options;
    options.verify_data_checksums = false;
    lwit::Status st = model.open(file.data(), file.size(), options);
    if (st.ok()) st = lwit::bind_detector(model, &weights);
    if (!st.ok() || frame.dtype != lwit_io::NpyDType::kU8 || frame.numel() != lwit::kH * lwit::kW * 3) {
      std::fprintf(stderr, "bench_detector: %s\n", st.ok() ? "bad frame" : st.message);
      return;
    }
    // detect() once: its context (image + pyramid) stays at the start of the workspace.
    lwit::Arena a = arena();
    st = lwit::detect(weights, frame.u8(), a, lwit::serial_executor(), detections.get(), &context);
    if (st.ok()) {
      pyramid_end = a.used();
      st = lwit::run_rpn(weights.rpn, weights.rpn_config, context.pyramid, a, lwit::serial_executor(),
                         proposals.get());
    }
    if (!st.ok()) {
      std::fprintf(stderr, "bench_detector: %s\n", st.message);
      return;
    }
    std::fprintf(stderr, "bench_detector: %s: %d proposals, %d detections; workspace: detect %zu B, "
                 "context %zu B, mask_for %zu B, all_masks %zu B\n", frame_path.c_str(), proposals->count,
                 detections->count, lwit::kDetectorArenaBytes, lwit::kDetectorContextBytes, lwit::kMaskForArenaBytes,
                 lwit::kAllMasksArenaBytes);
    ok = true;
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

// An arena after the kept pyramid (the per-stage benchmarks' scratch).
lwit::Arena stage_arena(Setup& s) {
  lwit::Arena a = s.arena();
  a.alloc_bytes(s.pyramid_end);
  return a;
}

void set_gflops(benchmark::State& state, const lwit_bench::WallTimer& timer, double macs) {
  lwit_bench::set_gflops(state, timer, macs, int(state.range(0)));
}

double rpn_head_macs() {
  double cells = 0;
  for (int l = 0; l < lwit::kFpnLevels; ++l) cells += double(lwit::fpn_level_size(l)) * lwit::fpn_level_size(l);
  return cells * 256.0 * (256 * 9 + 15);
}
double box_head_macs(int n) { return double(n) * (12544.0 * 1024 + 1024.0 * 1024 + 1024.0 * 119 + 1024.0 * 476); }
double mask_macs() { return 4.0 * 256 * 256 * 9 * 196 + 256.0 * 256 * 4 * 196 + 256.0 * 784; }

#define LWIT_BENCH_SETUP(s)                  \
  Setup& s = setup();                        \
  if (!s.ok) {                               \
    state.SkipWithError("fixtures missing"); \
    return;                                  \
  }                                          \
  lwit::Executor& ex = executor_for(int(state.range(0)))

// The dense layers of detect(): trunk, RPN head, box head over the view's proposals.
double detect_macs(const Setup& s) {
  return lwit_bench::trunk_macs() + rpn_head_macs() + box_head_macs(s.proposals->count);
}

// Whole view: preprocess, trunk, RPN, box branch, postprocessing (no mask).
void BM_Detect(benchmark::State& state) {
  LWIT_BENCH_SETUP(s);
  lwit::Arena base = stage_arena(s);  // keep the setup's pyramid; detect after it
  const lwit_bench::WallTimer timer;
  for (auto _ : state) {
    lwit::Arena a = base;
    lwit::ViewDetections d;
    lwit::DetectorContext c;
    const lwit::Status st = lwit::detect(s.weights, s.frame.u8(), a, ex, &d, &c);
    if (!st.ok()) state.SkipWithError(st.message);
    benchmark::DoNotOptimize(d.count);
  }
  set_gflops(state, timer, detect_macs(s));
}

// Whole view plus the mask of its first detection (what the agent does for the center view).
void BM_DetectAndOneMask(benchmark::State& state) {
  LWIT_BENCH_SETUP(s);
  lwit::Arena base = stage_arena(s);
  std::vector<uint8_t> mask(lwit::kH * lwit::kW);
  for (auto _ : state) {
    lwit::Arena a = base;
    lwit::ViewDetections d;
    lwit::DetectorContext c;
    lwit::Status st = lwit::detect(s.weights, s.frame.u8(), a, ex, &d, &c);
    if (st.ok() && c.count > 0) st = lwit::mask_for(s.weights, c, 0, a, ex, nullptr, mask.data());
    if (!st.ok()) state.SkipWithError(st.message);
    benchmark::DoNotOptimize(mask.data());
  }
}

void BM_RpnHead(benchmark::State& state) {
  LWIT_BENCH_SETUP(s);
  std::vector<float> objectness(lwit::kTotalAnchors), deltas(4 * std::size_t(lwit::kTotalAnchors));
  const lwit_bench::WallTimer timer;
  for (auto _ : state) {
    lwit::Arena a = stage_arena(s);
    const lwit::Status st = lwit::rpn_head(s.weights.rpn, s.context.pyramid, a, ex, objectness.data(),
                                           reinterpret_cast<float(*)[4]>(deltas.data()));
    if (!st.ok()) state.SkipWithError(st.message);
  }
  set_gflops(state, timer, rpn_head_macs());
}

void BM_RpnFilter(benchmark::State& state) {
  LWIT_BENCH_SETUP(s);
  std::vector<float> objectness(lwit::kTotalAnchors), deltas(4 * std::size_t(lwit::kTotalAnchors));
  {
    lwit::Arena a = stage_arena(s);
    const lwit::Status st = lwit::rpn_head(s.weights.rpn, s.context.pyramid, a, ex, objectness.data(),
                                           reinterpret_cast<float(*)[4]>(deltas.data()));
    if (!st.ok()) return state.SkipWithError(st.message);
  }
  lwit::Proposals p;
  for (auto _ : state) {
    lwit::Arena a = stage_arena(s);
    const lwit::Status st = lwit::rpn_filter_proposals(objectness.data(), reinterpret_cast<float(*)[4]>(deltas.data()),
                                                       s.weights.rpn_config, a, &p);
    if (!st.ok()) state.SkipWithError(st.message);
  }
}

// The box branch's RoIAlign of all proposals: channels-last copy of the pyramid + 7x7 pooling.
void BM_BoxRoiAlign(benchmark::State& state) {
  LWIT_BENCH_SETUP(s);
  const int n = s.proposals->count;
  std::vector<float> out(std::size_t(n) * lwit::kBoxHeadInputs);
  for (auto _ : state) {
    lwit::Arena a = stage_arena(s);
    lwit::ChannelsLastPyramid hwc;
    lwit::Status st = lwit::make_channels_last_pyramid(s.context.pyramid, a, ex, &hwc);
    if (st.ok()) {
      st = lwit::multiscale_roi_align_hwc(s.context.pyramid, hwc, s.proposals->boxes, n, lwit::kBoxPool, out.data(),
                                          a, ex);
    }
    if (!st.ok()) state.SkipWithError(st.message);
  }
}

// The same over the CHW pyramid (torchvision's layout and loop order), for comparison.
void BM_BoxRoiAlignChw(benchmark::State& state) {
  LWIT_BENCH_SETUP(s);
  const int n = s.proposals->count;
  std::vector<float> out(std::size_t(n) * lwit::kBoxHeadInputs);
  for (auto _ : state) {
    lwit::Arena a = stage_arena(s);
    const lwit::Status st = lwit::multiscale_roi_align(s.context.pyramid, s.proposals->boxes, n, lwit::kBoxPool,
                                                       out.data(), a, ex);
    if (!st.ok()) state.SkipWithError(st.message);
  }
}

// RoIAlign (channels-last copy included) + TwoMLPHead + FastRCNNPredictor over all proposals.
void BM_BoxHead(benchmark::State& state) {
  LWIT_BENCH_SETUP(s);
  const lwit_bench::WallTimer timer;
  for (auto _ : state) {
    lwit::Arena a = stage_arena(s);
    lwit::BoxHeadOutputs head;
    const lwit::Status st = lwit::run_box_head(s.weights.box_head, s.context.pyramid, *s.proposals, a, ex, &head);
    if (!st.ok()) state.SkipWithError(st.message);
  }
  set_gflops(state, timer, box_head_macs(s.proposals->count));
}

void BM_Postprocess(benchmark::State& state) {
  LWIT_BENCH_SETUP(s);
  lwit::Arena keep = stage_arena(s);
  lwit::BoxHeadOutputs head;
  if (!lwit::run_box_head(s.weights.box_head, s.context.pyramid, *s.proposals, keep, ex, &head).ok()) {
    state.SkipWithError("box head failed");
    return;
  }
  for (auto _ : state) {
    lwit::Arena a = keep;
    lwit::ViewDetections d;
    const lwit::Status st = lwit::postprocess_detections(head, *s.proposals, s.weights.box_config, a, &d);
    if (!st.ok()) state.SkipWithError(st.message);
    benchmark::DoNotOptimize(d.count);
  }
}

// One detection's mask: RoIAlign 14x14, 4 convs, transposed conv, label logits, paste.
void BM_MaskFor(benchmark::State& state) {
  LWIT_BENCH_SETUP(s);
  if (s.context.count == 0) {
    state.SkipWithError("the view has no detection");
    return;
  }
  std::vector<float> prob(lwit::kH * lwit::kW);
  const lwit_bench::WallTimer timer;
  for (auto _ : state) {
    lwit::Arena a = stage_arena(s);
    const lwit::Status st = lwit::mask_for(s.weights, s.context, 0, a, ex, prob.data(), nullptr);
    if (!st.ok()) state.SkipWithError(st.message);
  }
  set_gflops(state, timer, mask_macs());
}

// Every detection's mask, the old way: mask_for() once per detection (N = 196 GEMMs).
void BM_MaskForEach(benchmark::State& state) {
  LWIT_BENCH_SETUP(s);
  std::vector<float> prob(std::size_t(lwit::kN) * lwit::kH * lwit::kW);
  const lwit_bench::WallTimer timer;
  for (auto _ : state) {
    lwit::Arena a = stage_arena(s);
    for (int i = 0; i < s.context.count; ++i) {
      const lwit::Status st =
          lwit::mask_for(s.weights, s.context, i, a, ex, prob.data() + std::size_t(i) * lwit::kH * lwit::kW, nullptr);
      if (!st.ok()) state.SkipWithError(st.message);
    }
  }
  set_gflops(state, timer, s.context.count * mask_macs());
  state.counters["masks"] = s.context.count;
}

// Every detection's mask through all_masks(): the mask head batched over kMaskBatch RoIs.
void BM_AllMasks(benchmark::State& state) {
  LWIT_BENCH_SETUP(s);
  std::vector<float> prob(std::size_t(lwit::kN) * lwit::kH * lwit::kW);
  const lwit_bench::WallTimer timer;
  for (auto _ : state) {
    lwit::Arena a = stage_arena(s);
    const lwit::Status st = lwit::all_masks(s.weights, s.context, a, ex, prob.data(), nullptr);
    if (!st.ok()) state.SkipWithError(st.message);
  }
  set_gflops(state, timer, s.context.count * mask_macs());
  state.counters["masks"] = s.context.count;
}

// A whole view with torchvision's full output: detect() + every detection's pasted mask
// probabilities (compare_torch.py's "32 masks" row against model(images)).
void BM_DetectAllMasks(benchmark::State& state) {
  LWIT_BENCH_SETUP(s);
  lwit::Arena base = stage_arena(s);
  std::vector<float> prob(std::size_t(lwit::kN) * lwit::kH * lwit::kW);
  int masks = 0;
  const lwit_bench::WallTimer timer;
  for (auto _ : state) {
    lwit::Arena a = base;
    lwit::ViewDetections d;
    lwit::DetectorContext c;
    lwit::Status st = lwit::detect(s.weights, s.frame.u8(), a, ex, &d, &c);
    if (st.ok()) st = lwit::all_masks(s.weights, c, a, ex, prob.data(), nullptr);
    if (!st.ok()) state.SkipWithError(st.message);
    masks = c.count;
    benchmark::DoNotOptimize(prob.data());
  }
  set_gflops(state, timer, detect_macs(s) + masks * mask_macs());
  state.counters["masks"] = masks;
}

// The int8 model fixture (${build}/fixtures/model_int8/model.lwt, ctest -R fixtures_model_int8)
// on the same frame: BM_DetectInt8 beside BM_Detect (the int8 body: kernels/int8's dispatch,
// LWIT_INT8_ISA overrides it).
struct Int8Setup {
  lwit_io::MappedFile file;
  lwit::ModelFile model;
  lwit::DetectorWeights weights;
  std::unique_ptr<lwit::Int8DetectorWeights> int8{new lwit::Int8DetectorWeights};
  std::vector<unsigned char> workspace =
      std::vector<unsigned char>(lwit::kDetectorArenaBytes + lwit::kMaskForArenaBytes + 64);
  bool ok = false;
  Int8Setup() {
    std::string error;
    if (!file.open(std::string(LWIT_FIXTURES_DIR) + "/model_int8/model.lwt", &error)) {
      std::fprintf(stderr, "bench_detector: %s (run ctest -R fixtures_model_int8 first)\n", error.c_str());
      return;
    }
    lwit::OpenOptions options;
    options.verify_data_checksums = false;
    lwit::Status st = model.open(file.data(), file.size(), options);
    if (st.ok()) st = lwit::bind_detector(model, &weights, int8.get());
    if (!st.ok()) std::fprintf(stderr, "bench_detector: int8: %s\n", st.message);
    ok = st.ok();
  }
};

void BM_DetectInt8(benchmark::State& state) {
  LWIT_BENCH_SETUP(s);
  if (!lwit_bench::select_int8_body(state)) return;
  static Int8Setup q;
  if (!q.ok) {
    state.SkipWithError("int8 fixture missing");
    return;
  }
  int detections = 0;
  for (auto _ : state) {
    lwit::Arena a(q.workspace.data(), q.workspace.size() - 64);
    lwit::ViewDetections d;
    lwit::DetectorContext c;
    const lwit::Status st = lwit::detect(q.weights, s.frame.u8(), a, ex, &d, &c);
    if (!st.ok()) state.SkipWithError(st.message);
    detections = d.count;
    benchmark::DoNotOptimize(d.count);
  }
  state.counters["detections"] = detections;
}

}  // namespace

#define LWIT_DETECTOR_BENCH(fn) \
  BENCHMARK(fn)->ArgName("threads")->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime()
LWIT_DETECTOR_BENCH(BM_Detect);
LWIT_DETECTOR_BENCH(BM_DetectInt8);
LWIT_DETECTOR_BENCH(BM_DetectAndOneMask);
LWIT_DETECTOR_BENCH(BM_DetectAllMasks);
LWIT_DETECTOR_BENCH(BM_RpnHead);
LWIT_DETECTOR_BENCH(BM_RpnFilter);
LWIT_DETECTOR_BENCH(BM_BoxRoiAlign);
LWIT_DETECTOR_BENCH(BM_BoxRoiAlignChw);
LWIT_DETECTOR_BENCH(BM_BoxHead);
LWIT_DETECTOR_BENCH(BM_Postprocess);
LWIT_DETECTOR_BENCH(BM_MaskFor);
LWIT_DETECTOR_BENCH(BM_MaskForEach);
LWIT_DETECTOR_BENCH(BM_AllMasks);

BENCHMARK_MAIN();
