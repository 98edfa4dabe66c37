// The harness the C++ tests share: deterministic random data, exact comparison, executors
// that split work differently (real std::threads, or serial items in reverse order) to show
// that results do not depend on how work is split, and owned 64-byte aligned workspaces.
// Defined here once; every test area includes it (tests/CMakeLists.txt puts tests/support
// on the include path).
#pragma once

#include <cstddef>
#include <cstdint>
#include <cmath>
#include <cstdlib>
#include <random>
#include <thread>
#include <vector>

#include "core/arena.h"
#include "kernels/dispatch.h"
#include "lwit/executor.h"
#include "lwit/sizes.h"

namespace lwit_test {

// n floats in [lo, hi) from a fixed linear congruential stream: the same on every platform.
inline std::vector<float> random_floats(std::size_t n, uint32_t seed, float lo = -1.0f,
                                        float hi = 1.0f) {
  std::vector<float> v(n);
  uint64_t s = seed * 0x9E3779B97F4A7C15ull + 1;
  for (auto& x : v) {
    s = s * 6364136223846793005ull + 1442695040888963407ull;
    x = lo + (hi - lo) * float((s >> 40) & 0xFFFFFF) / float(1 << 24);
  }
  return v;
}

// n floats uniform in [-scale, scale) from std::mt19937(seed).
inline std::vector<float> uniform_floats(std::size_t n, uint32_t seed, float scale = 1.0f) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-scale, scale);
  std::vector<float> v(n);
  for (auto& x : v) x = u(rng);
  return v;
}

// n standard normal floats drawn from rng.
inline std::vector<float> normal_floats(std::mt19937& rng, std::size_t n) {
  std::normal_distribution<float> d(0.0f, 1.0f);
  std::vector<float> v(n);
  for (float& x : v) x = d(rng);
  return v;
}

// Index of the first element that differs as a value (-1 when all equal; -0 == 0).
inline long first_difference(const float* a, const float* b, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i)
    if (!(a[i] == b[i])) return long(i);
  return -1;
}

// The largest |a - b| / (1 + |b|) over n elements (NaN if any is NaN).
inline float worst_relative_error(const float* a, const float* b, std::size_t n) {
  float worst = 0.0f;
  for (std::size_t i = 0; i < n; ++i) {
    const float e = std::fabs(a[i] - b[i]) / (1.0f + std::fabs(b[i]));
    if (!(e <= worst)) worst = e;
  }
  return worst;
}

// How many times a test repeats a whole run that it repeats only to run the same code again
// (never a different input, size or thread count): LWIT_TEST_ROUNDS when set to a positive
// number, else `rounds`. The sanitizer build's ctest sets 1 where a round takes minutes
// under ASan; the plain build's run repeats them.
inline int test_rounds(int rounds) {
  const char* e = std::getenv("LWIT_TEST_ROUNDS");
  const int n = e ? std::atoi(e) : 0;
  return n > 0 ? n : rounds;
}

// The kernel-table families this build and CPU have, plain first (kernels/dispatch.h): the
// tests run every body and compare it with the plain one.
inline std::vector<lwit::kernels::Isa> available_isas() {
  using lwit::kernels::Isa;
  std::vector<Isa> v;
  for (Isa isa : {Isa::kPlain, Isa::kAvx2, Isa::kAvx512, Isa::kNeon})
    if (lwit::kernels::isa_available(isa)) v.push_back(isa);
  return v;
}

// Splits [0, n) into `threads` contiguous chunks, each on its own std::thread.
class ThreadedExecutor final : public lwit::Executor {
 public:
  explicit ThreadedExecutor(int threads) : threads_(threads) {}
  int threads() const override { return threads_; }
  void parallel_for(int64_t n, int64_t /*grain*/, lwit::RangeFn fn, void* ctx) override {
    if (n <= 0) return;
    const int64_t parts = n < threads_ ? n : threads_;
    std::vector<std::thread> pool;
    for (int64_t t = 1; t < parts; ++t)
      pool.emplace_back([=] { fn(ctx, n * t / parts, n * (t + 1) / parts); });
    fn(ctx, 0, n / parts);
    for (auto& th : pool) th.join();
  }

 private:
  int threads_;
};

// Reports `threads` threads but runs [0, n) as single items in reverse order on the calling
// thread: any dependence on the order or grouping of work items would show.
class ReverseExecutor final : public lwit::Executor {
 public:
  explicit ReverseExecutor(int threads = 1) : threads_(threads) {}
  int threads() const override { return threads_; }
  void parallel_for(int64_t n, int64_t, lwit::RangeFn fn, void* ctx) override {
    for (int64_t i = n - 1; i >= 0; --i) fn(ctx, i, i + 1);
  }

 private:
  int threads_;
};

// `bytes` of heap memory aligned to lwit::kAlignment, owned by the test: an agent's or a
// stage's workspace of exactly the stated size.
struct Workspace {
  explicit Workspace(std::size_t bytes)
      : data(std::aligned_alloc(lwit::kAlignment,
                                (bytes + lwit::kAlignment - 1) / lwit::kAlignment * lwit::kAlignment)),
        size(bytes) {}
  ~Workspace() { std::free(data); }
  Workspace(const Workspace&) = delete;
  Workspace& operator=(const Workspace&) = delete;
  // An arena over exactly the workspace.
  lwit::Arena arena() const { return lwit::Arena(data, size); }

  void* data;
  std::size_t size;
};

// A workspace and an arena over it.
struct TestArena {
  explicit TestArena(std::size_t bytes) : memory(bytes), arena(memory.arena()) {}
  Workspace memory;
  lwit::Arena arena;
};

}  // namespace lwit_test
