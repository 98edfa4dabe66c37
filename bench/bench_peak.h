// The GFLOP/s and percent-of-FMA-peak counters of the benches, and the detector's
// multiply-accumulates they count. The peak is not measured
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

// Multiply-accumulates of resnet50 body + FPN at kPad x kPad (conv layers only).
inline double trunk_macs() {
  double macs = 64.0 * 3 * 49 * 160 * 160;
  const int blocks[4] = {3, 4, 6, 3};
  int side = 80, in_c = 64;
  for (int l = 0; l < 4; ++l) {
    const int width = 64 << l, out_c = 256 << l;
    for (int b = 0; b < blocks[l]; ++b) {
      const int in_side = side;
      const int out_side = (b == 0 && l > 0) ? side / 2 : side;
      macs += double(width) * in_c * in_side * in_side;                 // conv1
      macs += double(width) * width * 9 * out_side * out_side;          // conv2
      macs += double(out_c) * width * out_side * out_side;              // conv3
      if (b == 0) macs += double(out_c) * in_c * out_side * out_side;   // downsample
      in_c = out_c;
      side = out_side;
    }
  }
  for (int l = 0, s = 80; l < 4; ++l, s /= 2)
    macs += 256.0 * (256 << l) * s * s + 256.0 * 256 * 9 * s * s;  // inner + layer blocks
  return macs;
}

}  // namespace lwit_bench
