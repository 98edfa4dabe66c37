// The GFLOP/s and percent-of-FMA-peak counters of the benches. The peak is not measured
// here (a portable FMA-throughput loop needs ISA flags per target; bench_kernels'
// BM_FmaPeak measures it): it is the per-core figure LWIT_PEAK_GFLOPS names, default 227
// GFLOP/s, this machine's measured AVX-512 FMA peak per core (issue 6; about 451 on its two
// cores). Set LWIT_PEAK_GFLOPS for another CPU.
//   GFLOPs = 2 x multiply-accumulates per wall-clock second of the timed loop
//   peak%  = GFLOPs / (threads x LWIT_PEAK_GFLOPS) x 100
#pragma once

#include <benchmark/benchmark.h>

#include <chrono>
#include <cstdlib>

namespace lwit_bench {

inline double peak_gflops_per_core() {
  const char* env = std::getenv("LWIT_PEAK_GFLOPS");
  const double v = env ? std::atof(env) : 0.0;
  return v > 0.0 ? v : 227.0;
}

// Started just before a benchmark's timed loop (the benches use real time).
struct WallTimer {
  std::chrono::steady_clock::time_point start = std::chrono::steady_clock::now();
  double seconds() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }
};

// After the loop: `macs` per iteration on `threads` cores.
inline void set_gflops(benchmark::State& state, const WallTimer& timer, double macs, int threads) {
  const double seconds = timer.seconds();
  if (seconds <= 0.0 || state.iterations() == 0) return;
  const double gflops = 2.0 * macs * double(state.iterations()) / seconds / 1e9;
  state.counters["GFLOPs"] = gflops;
  state.counters["peak%"] = 100.0 * gflops / (peak_gflops_per_core() * threads);
}

}  // namespace lwit_bench
