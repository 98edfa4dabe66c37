// Helpers of the int8 kernel tests: deterministic random operands, the bodies to run (from
// LWIT_INT8_ISA, or every one available), and the reference call matching each kernel call.
#pragma once

#include "lwit/executor.h"

#include <cstdint>
#include <vector>

#include "kernels/int8/int8_body.h"
#include "kernels/int8/int8_dispatch.h"
#include "kernels/int8/int8_gemm.h"

namespace int8_test {

// Runs work on each executor so that a pool's worker threads have started (their start-up
// allocates, under ASan too) before a test counts the kernels' allocations.
inline void warm_up(lwit::Executor* const* executors, int count) {
  for (int i = 0; i < count; ++i) {
    for (int round = 0; round < 4; ++round) {
      executors[i]->parallel_for(1024, 1, [](void*, int64_t, int64_t) {}, nullptr);
    }
  }
}

struct Rng {
  uint64_t s;
  explicit Rng(uint64_t seed) : s(seed * 0x9E3779B97F4A7C15ull + 1) {}
  uint32_t next() {
    s = s * 6364136223846793005ull + 1442695040888963407ull;
    return uint32_t(s >> 33);
  }
  int range(int lo, int hi) { return lo + int(next() % uint32_t(hi - lo + 1)); }
};

// Weights padded to ldw = round_up(K, 4) + extra, the padding of each row zero up to
// round_up(K, 4) and garbage after it (never read); values in [lo, hi].
struct Weights {
  int M = 0, K = 0, ldw = 0;
  std::vector<int8_t> data;
  std::vector<int32_t> row_sums;
  lwit::Int8Weights view() const { return lwit::Int8Weights{data.data(), ldw, row_sums.data()}; }
};
Weights random_weights(int M, int K, Rng& rng, int lo = -128, int hi = 127, int extra = 0);

// Per-channel requantisation parameters (multipliers and shifts in the allowed ranges,
// typical and extreme), bias in [-bias_range, bias_range].
struct Requant {
  std::vector<int32_t> bias, mult, shift;
  lwit::Int8Requant rq;
};
Requant random_requant(int M, Rng& rng, int zx, int zo, int bias_range, bool with_bias = true);

std::vector<uint8_t> random_u8(std::size_t n, Rng& rng, int lo = 0, int hi = 255);

// Every int8 body this build and CPU have, plain first (a test that loops over the bodies
// itself with kernels::set_int8_isa, instead of one body per run).
inline std::vector<lwit::kernels::Int8Isa> available_int8_isas() {
  using lwit::kernels::Int8Isa;
  std::vector<Int8Isa> v;
  for (Int8Isa isa : {Int8Isa::kPlain, Int8Isa::kAvx2, Int8Isa::kAvxVnni, Int8Isa::kAvx512Bw,
                      Int8Isa::kAvx512Vnni, Int8Isa::kNeon, Int8Isa::kNeonDot}) {
    if (lwit::kernels::int8_isa_available(isa)) v.push_back(isa);
  }
  return v;
}

// A body to run the tests on, by name, with its installer.
struct Body {
  const char* name;
  const lwit::int8_detail::Int8GemmBody* body;
};
// LWIT_INT8_ISA=name: that body alone (exit 77, "skipped", when this CPU lacks it; a test
// harness that requires it sets LWIT_INT8_REQUIRE=1 to make that a failure instead);
// unset: the dispatched body. "avx512vnni-emulated" / "avxvnni-emulated": the VNNI
// bodies' loops with vpdpbusd emulated (int8_bodies_emulated.cpp).
std::vector<Body> bodies_under_test();

}  // namespace int8_test
