// The int8 kernels (kernels/int8/int8_gemm.h) on the detector's shapes, beside their fp32
// counterparts in bench_kernels.cpp (linked into the same program: BM_Gemm's fc6 row and
// BM_Conv2d's 256 -> 256 3x3 at 80x80), and the int8 dot-product peaks (BM_VnniPeak beside
// BM_FmaPeak; BM_Int8PairsPeak, the vpmaddwd pair form the non-VNNI bodies use).
// Counters: "GMACs" multiply-accumulates per wall-clock second; "pct_vnni" = GMACs /
// (threads x one-core VNNI peak) x 100, the peak being BM_VnniPeak's measurement where the
// CPU has AVX-512 VNNI, else LWIT_VNNI_PEAK_GMACS (default 420: issue 14's measured vpdpbusd
// zmm rate of a Zen 5 core, not this CPU's). LWIT_INT8_ISA=name picks the int8 body.
#include <benchmark/benchmark.h>

#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <vector>

#if defined(__x86_64__)
#include <immintrin.h>
#endif

#include "core/arena.h"
#include "int8_select.h"
#include "kernels/int8/int8_dispatch.h"
#include "kernels/int8/int8_gemm.h"
#include "lwit/thread_pool.h"

namespace {

using lwit::kernels::Int8Isa;

#if defined(__x86_64__)
// 24 independent accumulators, `iterations` x 24 instructions of 64 (zmm) MACs each.
__attribute__((target("avx512f,avx512bw,avx512vnni"))) int64_t vnni_loop(long iterations) {
  __m512i acc[24];
  for (int i = 0; i < 24; ++i) acc[i] = _mm512_set1_epi32(i);
  const __m512i a = _mm512_set1_epi32(0x01020304), b = _mm512_set1_epi32(0x05060708);
  for (long it = 0; it < iterations; ++it) {
#pragma GCC unroll 24
    for (int i = 0; i < 24; ++i) acc[i] = _mm512_dpbusd_epi32(acc[i], a, b);
    __asm__ volatile("" : "+v"(acc[0]), "+v"(acc[5]), "+v"(acc[11]), "+v"(acc[23]));
  }
  __m512i s = acc[0];
  for (int i = 1; i < 24; ++i) s = _mm512_add_epi32(s, acc[i]);
  alignas(64) int32_t lanes[16];
  _mm512_store_si512(lanes, s);
  int64_t sum = 0;
  for (int32_t v : lanes) sum += v;
  return sum;
}

// The non-VNNI bodies' inner step: two vpmaddwd + two vpaddd per 64 u8 x s8 MACs.
__attribute__((target("avx512f,avx512bw"))) int64_t pairs_loop(long iterations) {
  __m512i acc[12];
  for (int i = 0; i < 12; ++i) acc[i] = _mm512_set1_epi32(i);
  const __m512i a = _mm512_set1_epi16(3), b = _mm512_set1_epi16(5), c = _mm512_set1_epi16(7);
  for (long it = 0; it < iterations; ++it) {
#pragma GCC unroll 12
    for (int i = 0; i < 12; ++i)
      acc[i] = _mm512_add_epi32(acc[i], _mm512_add_epi32(_mm512_madd_epi16(a, b), _mm512_madd_epi16(c, b)));
    __asm__ volatile("" : "+v"(acc[0]), "+v"(acc[5]), "+v"(acc[11]));
  }
  __m512i s = acc[0];
  for (int i = 1; i < 12; ++i) s = _mm512_add_epi32(s, acc[i]);
  alignas(64) int32_t lanes[16];
  _mm512_store_si512(lanes, s);
  int64_t sum = 0;
  for (int32_t v : lanes) sum += v;
  return sum;
}
#endif

bool cpu_has_vnni512() { return lwit::kernels::int8_isa_available(Int8Isa::kAvx512Vnni); }

// One-core GMAC/s of `loop` (best of 5 timed runs), `macs_per_iteration` per iteration.
template <typename Loop>
double measure_gmacs(Loop loop, double macs_per_iteration) {
  double best = 0;
  for (int run = 0; run < 5; ++run) {
    const long n = 2000000;
    const auto t0 = std::chrono::steady_clock::now();
    benchmark::DoNotOptimize(loop(n));
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double g = macs_per_iteration * n / s / 1e9;
    best = g > best ? g : best;
  }
  return best;
}

double vnni_peak_gmacs() {
  static const double peak = [] {
#if defined(__x86_64__)
    if (cpu_has_vnni512()) return measure_gmacs(&vnni_loop, 24.0 * 64);
#endif
    const char* env = std::getenv("LWIT_VNNI_PEAK_GMACS");
    const double v = env ? std::atof(env) : 0.0;
    return v > 0.0 ? v : 420.0;
  }();
  return peak;
}

void set_int8_rate(benchmark::State& state, double macs, int threads) {
  state.counters["GMACs"] = benchmark::Counter(macs / 1e9, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["pct_vnni"] = benchmark::Counter(macs * 100.0 / (1e9 * threads * vnni_peak_gmacs()),
                                                  benchmark::Counter::kIsIterationInvariantRate);
}

#if defined(__x86_64__)
// The loop's one-core rate (iterations of `instructions` x 64 MACs) where `available`.
template <typename Loop>
void run_peak(benchmark::State& state, bool available, const char* missing, Loop loop, int instructions) {
  if (!available) {
    state.SkipWithError(missing);
    return;
  }
  int64_t sink = 0;
  for (auto _ : state) sink += loop(1000000);
  benchmark::DoNotOptimize(sink);
  set_int8_rate(state, 1000000.0 * instructions * 64, 1);
}

void BM_VnniPeak(benchmark::State& state) {
  run_peak(state, cpu_has_vnni512(), "this CPU has no AVX-512 VNNI", &vnni_loop, 24);
}

void BM_Int8PairsPeak(benchmark::State& state) {
  run_peak(state, lwit::kernels::int8_isa_available(Int8Isa::kAvx512Bw), "this CPU has no AVX-512BW", &pairs_loop, 12);
}
#endif

struct Operands {
  std::vector<int8_t> w;
  std::vector<int32_t> row_sums, bias, mult, shift;
  lwit::Int8Weights weights;
  lwit::Int8Requant rq;
  Operands(int M, int K) : w(std::size_t(M) * ((K + 3) / 4 * 4)), row_sums(M), bias(M, 1000),
                           mult(M, 1 << 30), shift(M, 40) {
    const int ldw = (K + 3) / 4 * 4;
    uint32_t s = 12345;
    for (int i = 0; i < M; ++i)
      for (int k = 0; k < K; ++k) {
        s = s * 1664525u + 1013904223u;
        w[std::size_t(i) * ldw + k] = int8_t(s >> 24);
      }
    lwit::int8_row_sums(w.data(), M, K, ldw, row_sums.data());
    weights = lwit::Int8Weights{w.data(), ldw, row_sums.data()};
    rq.bias = bias.data();
    rq.input_zero_point = 3;
    rq.multiplier = mult.data();
    rq.shift = shift.data();
    rq.output_zero_point = 0;
  }
};

std::vector<uint8_t> filled_u8(std::size_t n) {
  std::vector<uint8_t> v(n);
  uint32_t s = 777;
  for (auto& x : v) {
    s = s * 1664525u + 1013904223u;
    x = uint8_t(s >> 24);
  }
  return v;
}

struct Int8Scratch {
  std::vector<unsigned char> storage = std::vector<unsigned char>(lwit::kInt8GemmScratchBytes + 64);
  lwit::Arena arena{storage.data(), lwit::kInt8GemmScratchBytes};
};

// Times call() (a kernel returning Status, writing y) and sets the rate counters.
template <typename Call>
void time_int8(benchmark::State& state, double macs, int threads, const std::vector<uint8_t>& y, Call call) {
  for (auto _ : state) {
    const lwit::Status st = call();
    if (!st.ok()) state.SkipWithError(st.message);
    benchmark::DoNotOptimize(y.data());
  }
  set_int8_rate(state, macs, threads);
}

// args: out features, batch rows, K, threads. FC as the box head runs it: x [rows x K] u8,
// out [rows x features] u8 (transposed store), ReLU.
void BM_Int8Fc(benchmark::State& state) {
  if (!lwit_bench::select_int8_body(state)) return;
  const int M = int(state.range(0)), N = int(state.range(1)), K = int(state.range(2));
  lwit::ThreadPool pool(int(state.range(3)));
  Operands op(M, K);
  op.rq.out_min = 0;
  const auto x = filled_u8(std::size_t(N) * K);
  std::vector<uint8_t> y(std::size_t(N) * M);
  lwit::Int8Output out;
  out.u8 = y.data();
  out.ld = M;
  out.transposed = true;
  Int8Scratch scratch;
  time_int8(state, double(M) * N * K, pool.threads(), y, [&] {
    return lwit::int8_gemm_xt(M, N, K, op.weights, x.data(), K, op.rq, out, scratch.arena, pool);
  });
}

// args: M, N, K, threads: X a plain u8 [K x N] (a conv's GEMM without the im2col).
void BM_Int8Gemm(benchmark::State& state) {
  if (!lwit_bench::select_int8_body(state)) return;
  const int M = int(state.range(0)), N = int(state.range(1)), K = int(state.range(2));
  lwit::ThreadPool pool(int(state.range(3)));
  Operands op(M, K);
  const auto x = filled_u8(std::size_t(K) * N);
  std::vector<uint8_t> y(std::size_t(M) * N);
  lwit::Int8Output out;
  out.u8 = y.data();
  out.ld = N;
  Int8Scratch scratch;
  time_int8(state, double(M) * N * K, pool.threads(), y, [&] {
    return lwit::int8_gemm(M, N, K, op.weights, x.data(), N, op.rq, out, scratch.arena, pool);
  });
}

// args: in_c, hw, out_c, kernel, stride, threads (conv2d's BM_Conv2d arguments).
void BM_Int8Conv2d(benchmark::State& state) {
  if (!lwit_bench::select_int8_body(state)) return;
  const int c = int(state.range(0)), hw = int(state.range(1)), o = int(state.range(2));
  const int k = int(state.range(3)), s = int(state.range(4));
  lwit::ThreadPool pool(int(state.range(5)));
  const lwit::Conv2dShape shape = lwit::conv_shape(c, hw, hw, o, k, s, k / 2);
  Operands op(o, shape.k_size());
  op.rq.out_min = 0;
  const auto in = filled_u8(std::size_t(c) * hw * hw);
  std::vector<uint8_t> y(std::size_t(o) * shape.out_h() * shape.out_w());
  lwit::Int8Output out;
  out.u8 = y.data();
  Int8Scratch scratch;
  time_int8(state, shape.macs(), pool.threads(), y, [&] {
    return lwit::int8_conv2d(shape, in.data(), op.weights, op.rq, out, scratch.arena, pool);
  });
}

}  // namespace

#if defined(__x86_64__)
BENCHMARK(BM_VnniPeak)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Int8PairsPeak)->Unit(benchmark::kMillisecond);
#endif
BENCHMARK(BM_Int8Fc)
    ->ArgNames({"M", "N", "K", "threads"})
    ->Args({1024, 1000, 12544, 1})  // box head fc6
    ->Args({1024, 1000, 1024, 1})   // fc7
    ->Args({1024, 1000, 12544, 2})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_Int8Gemm)
    ->ArgNames({"M", "N", "K", "threads"})
    ->Args({256, 6400, 2304, 1})  // the 256 -> 256 3x3 conv at 80x80 as a plain GEMM
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_Int8Conv2d)
    ->ArgNames({"C", "HW", "O", "k", "s", "threads"})
    ->Args({256, 80, 256, 3, 1, 1})  // FPN layer block 0 / RPN head conv
    ->Args({64, 80, 64, 3, 1, 1})    // layer1 conv2
    ->Args({64, 80, 256, 1, 1, 1})   // layer1 conv3
    ->Args({3, 320, 64, 7, 2, 1})    // conv1
    ->Args({256, 80, 256, 3, 1, 2})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
