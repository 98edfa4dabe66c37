// GEMM, conv2d and the Winograd 3x3 conv on the shapes of the detector (ResNet-50 at
// 320x320, FPN, heads), and the machine's fp32 FMA peak (BM_FmaPeak).
// Counter "GFLOPs" = 2 * MACs per second, where for the Winograd conv the MACs are those
// of the direct convolution (out_c * H * W * in_c * 9): an effective rate, comparable with
// conv2d's and able to exceed the FMA peak. "pct_peak" = GFLOPs / (threads * the measured
// one-core FMA peak of the active body) * 100 (Google Benchmark prints it with a "/s": it
// is computed as a rate). The GFLOPs are wall-clock: on a loaded machine both drop.
#include <benchmark/benchmark.h>

#include <time.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <vector>

#if defined(__x86_64__)
#include <immintrin.h>
#elif defined(__aarch64__)
#include <arm_neon.h>
#endif

#include "core/arena.h"
#include "kernels/conv2d.h"
#include "kernels/dispatch.h"
#include "kernels/gemm.h"
#include "kernels/winograd_conv3x3.h"
#include "lwit/executor.h"
#include "lwit/thread_pool.h"

namespace {

// LWIT_ISA=plain|avx2|avx512|neon runs every benchmark on that GEMM body
// (kernels/dispatch.h); unset, on the one the dispatch picks for this CPU.
const bool kBodyChosen = [] {
  const char* name = std::getenv("LWIT_ISA");
  lwit::kernels::Isa isa;
  if (name && *name && !(lwit::kernels::isa_from_name(name, &isa) && lwit::kernels::set_isa(isa))) {
    std::fprintf(stderr, "LWIT_ISA=%s: not a kernel body available here\n", name);
    std::exit(2);
  }
  std::fprintf(stderr, "kernel body: %s\n", lwit::kernels::isa_name(lwit::kernels::active_isa()));
  return true;
}();

std::vector<float> filled(std::size_t n) {
  std::vector<float> v(n);
  for (std::size_t i = 0; i < n; ++i) v[i] = float(int(i % 17) - 8) * 0.01f;
  return v;
}

struct Scratch {
  std::vector<unsigned char> bytes = std::vector<unsigned char>(lwit::gemm_scratch_bytes() + 64);
  lwit::Arena arena{bytes.data(), lwit::gemm_scratch_bytes()};
};

// --- FMA peak: kChains independent FMA chains (more than latency x ports), so the loop
// is bound by FMA throughput alone. One function per body's instruction set; the plain
// body's is scalar std::fma.
constexpr int kChains = 16;

#if defined(__x86_64__)
__attribute__((target("avx512f"))) double fma_flops_avx512(long iters) {
  __m512 acc[kChains];
  for (int i = 0; i < kChains; ++i) acc[i] = _mm512_set1_ps(float(i) * 1e-3f);
  const __m512 a = _mm512_set1_ps(0.999999f), b = _mm512_set1_ps(1e-7f);
  for (long n = 0; n < iters; ++n)
    for (int i = 0; i < kChains; ++i) acc[i] = _mm512_fmadd_ps(acc[i], a, b);
  alignas(64) float lanes[16];
  float sink = 0;
  for (int i = 0; i < kChains; ++i) {
    _mm512_store_ps(lanes, acc[i]);
    for (float x : lanes) sink += x;
  }
  benchmark::DoNotOptimize(sink);
  return 2.0 * 16 * kChains * double(iters);
}
__attribute__((target("avx2,fma"))) double fma_flops_avx2(long iters) {
  __m256 acc[kChains];
  for (int i = 0; i < kChains; ++i) acc[i] = _mm256_set1_ps(float(i) * 1e-3f);
  const __m256 a = _mm256_set1_ps(0.999999f), b = _mm256_set1_ps(1e-7f);
  for (long n = 0; n < iters; ++n)
    for (int i = 0; i < kChains; ++i) acc[i] = _mm256_fmadd_ps(acc[i], a, b);
  alignas(32) float lanes[8];
  float sink = 0;
  for (int i = 0; i < kChains; ++i) {
    _mm256_store_ps(lanes, acc[i]);
    for (float x : lanes) sink += x;
  }
  benchmark::DoNotOptimize(sink);
  return 2.0 * 8 * kChains * double(iters);
}
#endif
#if defined(__aarch64__)
double fma_flops_neon(long iters) {
  float32x4_t acc[kChains];
  for (int i = 0; i < kChains; ++i) acc[i] = vdupq_n_f32(float(i) * 1e-3f);
  const float32x4_t a = vdupq_n_f32(0.999999f), b = vdupq_n_f32(1e-7f);
  for (long n = 0; n < iters; ++n)
    for (int i = 0; i < kChains; ++i) acc[i] = vfmaq_f32(b, acc[i], a);
  float sink = 0;
  for (int i = 0; i < kChains; ++i) sink += vaddvq_f32(acc[i]);
  benchmark::DoNotOptimize(sink);
  return 2.0 * 4 * kChains * double(iters);
}
#endif
double fma_flops_plain(long iters) {
  float acc[kChains];
  for (int i = 0; i < kChains; ++i) acc[i] = float(i) * 1e-3f;
  volatile float va = 0.999999f, vb = 1e-7f;
  const float a = va, b = vb;
  for (long n = 0; n < iters; ++n)
    for (int i = 0; i < kChains; ++i) acc[i] = std::fma(acc[i], a, b);
  float sink = 0;
  for (float x : acc) sink += x;
  benchmark::DoNotOptimize(sink);
  return 2.0 * kChains * double(iters);
}

// FLOPs of `iters` rounds of kChains FMAs on the active body's vectors.
double fma_flops(long iters) {
  switch (lwit::kernels::active_isa()) {
#if defined(__x86_64__)
    case lwit::kernels::Isa::kAvx512: return fma_flops_avx512(iters);
    case lwit::kernels::Isa::kAvx2: return fma_flops_avx2(iters);
#endif
#if defined(__aarch64__)
    case lwit::kernels::Isa::kNeon: return fma_flops_neon(iters);
#endif
    default: return fma_flops_plain(iters);
  }
}

// One core's FMA peak of the active body in GFLOP/s, measured once (best of 5 x ~20 ms)
// on the thread's CPU time, so that other processes on a loaded machine do not lower it.
double thread_seconds() {
  timespec t;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}

double fma_peak_gflops() {
  static const double peak = [] {
    double best = 0;
    for (int rep = 0; rep < 5; ++rep) {
      const double t0 = thread_seconds();
      const double flops = fma_flops(2000000);
      const double s = thread_seconds() - t0;
      if (flops / s > best) best = flops / s;
    }
    return best / 1e9;
  }();
  return peak;
}

void set_rate(benchmark::State& state, double flops, int threads) {
  state.counters["GFLOPs"] = benchmark::Counter(flops, benchmark::Counter::kIsIterationInvariantRate, benchmark::Counter::OneK::kIs1000);
  state.counters["GFLOPs"].value /= 1e9;
  // Filled in as a rate too, then scaled: pct of threads x one-core peak.
  state.counters["pct_peak"] = benchmark::Counter(flops, benchmark::Counter::kIsIterationInvariantRate, benchmark::Counter::OneK::kIs1000);
  state.counters["pct_peak"].value *= 100.0 / (1e9 * threads * fma_peak_gflops());
}

void BM_FmaPeak(benchmark::State& state) {
  double flops = 0;
  for (auto _ : state) flops = fma_flops(1000000);
  set_rate(state, flops, 1);
  state.SetLabel(lwit::kernels::isa_name(lwit::kernels::active_isa()));
}

// args: in_c, in_hw, out_c, kernel, stride[, threads]
void BM_Conv2d(benchmark::State& state) {
  lwit::ThreadPool pool(state.range(5) > 0 ? int(state.range(5)) : 1);
  const int c = int(state.range(0)), hw = int(state.range(1)), o = int(state.range(2));
  const int k = int(state.range(3)), s = int(state.range(4));
  const lwit::Conv2dShape shape = lwit::conv_shape(c, hw, hw, o, k, s, k / 2);
  const auto in = filled(std::size_t(c) * hw * hw);
  const auto w = filled(std::size_t(o) * shape.k_size());
  const auto bias = filled(o);
  std::vector<float> out(std::size_t(o) * shape.out_h() * shape.out_w());
  Scratch scratch;
  lwit::Conv2dEpilogue ep;
  ep.bias = bias.data();
  ep.relu = true;
  for (auto _ : state) {
    const lwit::Status st =
        lwit::conv2d(shape, in.data(), w.data(), ep, out.data(), scratch.arena, pool);
    if (!st.ok()) state.SkipWithError(st.message);
    benchmark::DoNotOptimize(out.data());
  }
  set_rate(state, 2.0 * shape.macs(), pool.threads());
}

// args: in_c, in_hw, out_c, tile (2 | 4), threads, weights (1: transformed once, outside
// the loop, as for the RPN's five levels or the mask head's RoIs; 0: per call, as
// winograd_conv3x3 does), batch (images per call).
void BM_Winograd(benchmark::State& state) {
  const int c = int(state.range(0)), hw = int(state.range(1)), o = int(state.range(2));
  const int tile = int(state.range(3));
  lwit::ThreadPool pool(int(state.range(4)));
  const bool pre = state.range(5) != 0;
  const int batch = state.range(6) > 0 ? int(state.range(6)) : 1;
  const lwit::Conv2dShape shape = lwit::conv_shape(c, hw, hw, o, 3, 1, 1);
  const auto in = filled(std::size_t(c) * hw * hw * batch);
  const auto w = filled(std::size_t(o) * shape.k_size());
  const auto bias = filled(o);
  std::vector<float> out(std::size_t(o) * hw * hw * batch);
  std::vector<float> u(lwit::winograd_weight_floats(tile, c, o));
  const std::size_t bytes = pre ? lwit::winograd_conv3x3_transformed_scratch_bytes(tile, c, o, hw, hw, batch)
                                : lwit::winograd_conv3x3_scratch_bytes(tile, c, o, hw, hw);
  std::vector<unsigned char> storage(bytes + 64);
  lwit::Arena arena(storage.data(), bytes);
  lwit::Conv2dEpilogue ep;
  ep.bias = bias.data();
  ep.relu = true;
  if (pre) {
    const lwit::Status st = lwit::winograd_transform_weights(tile, c, o, w.data(), u.data(), pool);
    if (!st.ok()) return state.SkipWithError(st.message);
  }
  for (auto _ : state) {
    const lwit::Status st =
        pre ? lwit::winograd_conv3x3_transformed(tile, shape, batch, in.data(), u.data(), ep,
                                                 out.data(), arena, pool)
            : lwit::winograd_conv3x3(tile, shape, in.data(), w.data(), ep, out.data(), arena, pool);
    if (!st.ok()) state.SkipWithError(st.message);
    benchmark::DoNotOptimize(out.data());
  }
  set_rate(state, 2.0 * shape.macs() * batch, pool.threads());
}

// The weight transform alone. args: in_c, out_c, tile, threads.
void BM_WinogradWeights(benchmark::State& state) {
  const int c = int(state.range(0)), o = int(state.range(1)), tile = int(state.range(2));
  lwit::ThreadPool pool(int(state.range(3)));
  const auto w = filled(std::size_t(o) * c * 9);
  std::vector<float> u(lwit::winograd_weight_floats(tile, c, o));
  for (auto _ : state) {
    const lwit::Status st = lwit::winograd_transform_weights(tile, c, o, w.data(), u.data(), pool);
    if (!st.ok()) state.SkipWithError(st.message);
    benchmark::DoNotOptimize(u.data());
  }
}

// args: M, N, K, trans_b
void BM_Gemm(benchmark::State& state) {
  const int M = int(state.range(0)), N = int(state.range(1)), K = int(state.range(2));
  const bool trans_b = state.range(3) != 0;
  const auto A = filled(std::size_t(M) * K), B = filled(std::size_t(K) * N), bias = filled(N);
  std::vector<float> C(std::size_t(M) * N);
  Scratch scratch;
  lwit::GemmEpilogue ep;
  ep.bias = bias.data();
  ep.bias_axis = lwit::BiasAxis::kPerCol;
  ep.relu = true;
  for (auto _ : state) {
    const lwit::Status st = lwit::gemm(M, N, K, A.data(), K, B.data(), trans_b ? K : N, trans_b,
                                       C.data(), N, ep, scratch.arena, lwit::serial_executor());
    if (!st.ok()) state.SkipWithError(st.message);
    benchmark::DoNotOptimize(C.data());
  }
  set_rate(state, 2.0 * M * N * double(K), 1);
}

}  // namespace

// ResNet-50 body at 320 x 320 (one of each kind), FPN layer/inner blocks, RPN head conv.
BENCHMARK(BM_Conv2d)
    ->ArgNames({"C", "HW", "O", "k", "s", "threads"})
    ->Args({3, 320, 64, 7, 2, 1})       // conv1
    ->Args({64, 80, 64, 1, 1, 1})       // layer1 conv1
    ->Args({64, 80, 64, 3, 1, 1})       // layer1 conv2
    ->Args({64, 80, 256, 1, 1, 1})      // layer1 conv3 / downsample
    ->Args({128, 80, 128, 3, 2, 1})     // layer2.0 conv2 (stride in the 3x3)
    ->Args({256, 80, 512, 1, 2, 1})     // layer2.0 downsample 1x1 stride 2
    ->Args({256, 20, 256, 3, 1, 1})     // layer3 conv2
    ->Args({512, 10, 512, 3, 1, 1})     // layer4 conv2
    ->Args({1024, 20, 256, 1, 1, 1})    // FPN inner block 2
    ->Args({256, 80, 256, 3, 1, 1})     // FPN layer block 0 / RPN head conv
    ->Args({256, 14, 256, 3, 1, 1})     // mask head conv (one RoI)
    ->Args({256, 80, 256, 3, 1, 2})     // the largest, on 2 threads
    ->Args({64, 80, 64, 3, 1, 2})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// TwoMLPHead fc6 / fc7 with 1000 proposals (y = x W^T), and a square reference.
BENCHMARK(BM_Gemm)
    ->ArgNames({"M", "N", "K", "tB"})
    ->Args({1000, 1024, 12544, 1})
    ->Args({1000, 1024, 1024, 1})
    ->Args({512, 512, 512, 0})
    ->Args({256, 6400, 2304, 0})  // FPN layer block 0 as a plain GEMM (no im2col)
    ->Args({64, 6400, 576, 0})    // layer1 conv2 as a plain GEMM
    ->Unit(benchmark::kMillisecond);

BENCHMARK(BM_FmaPeak)->Unit(benchmark::kMillisecond);

// The detector's stride-1 3x3 convs: im2col conv2d vs Winograd, 1 and 2 threads.
#define LWIT_CONV3X3_SHAPES(X)                                                        \
  X(256, 80) X(256, 40) X(256, 20) X(256, 10) X(256, 5) /* FPN layer blocks / RPN */ \
  X(64, 80) X(128, 40) X(256, 20) X(512, 10)            /* bottleneck conv2s */
void conv3x3_im2col_args(benchmark::internal::Benchmark* b) {
  b->ArgNames({"C", "HW", "O", "k", "s", "threads"});
#define X(ch, hw) b->Args({ch, hw, ch, 3, 1, 1}); b->Args({ch, hw, ch, 3, 1, 2});
  LWIT_CONV3X3_SHAPES(X)
#undef X
}
void conv3x3_winograd_args(benchmark::internal::Benchmark* b) {
  b->ArgNames({"C", "HW", "O", "tile", "threads", "pre", "batch"});
  for (int tile : {2, 4}) {
#define X(ch, hw) b->Args({ch, hw, ch, tile, 1, 0, 1}); b->Args({ch, hw, ch, tile, 2, 0, 1});
    LWIT_CONV3X3_SHAPES(X)
#undef X
    b->Args({256, 80, 256, tile, 1, 1, 1});  // weights transformed once (RPN levels)
    b->Args({256, 80, 256, tile, 2, 1, 1});
    b->Args({256, 14, 256, tile, 1, 1, 1});  // mask head conv, one RoI
    b->Args({256, 14, 256, tile, 1, 1, 8});  // mask head conv, 8 RoIs per call
    b->Args({256, 14, 256, tile, 2, 1, 8});
  }
}
BENCHMARK(BM_Conv2d)->Apply(conv3x3_im2col_args)->Name("BM_Conv3x3Im2col")
    ->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Conv2d)->ArgNames({"C", "HW", "O", "k", "s", "threads"})
    ->Args({256, 14, 256, 3, 1, 1})->Name("BM_Conv3x3Im2col_mask")
    ->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Winograd)->Apply(conv3x3_winograd_args)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_WinogradWeights)->ArgNames({"C", "O", "tile", "threads"})
    ->Args({256, 256, 2, 1})->Args({256, 256, 4, 1})->Args({256, 256, 4, 2})
    ->Args({512, 512, 4, 1})->Args({64, 64, 4, 1})
    ->Unit(benchmark::kMillisecond)->UseRealTime();

BENCHMARK_MAIN();
