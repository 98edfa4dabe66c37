// A ThreadPool whose threads cannot all start (pthread_create refused, as when the OS is
// out of threads: thread_start_faults.h) runs with the threads it got: threads() says how
// many, every index still runs exactly once, the results are bit-identical to the serial
// executor's, and it stops cleanly. The agent-level check is in tests/agent/test_agent_faults.cpp.
#include <doctest/doctest.h>

#include <atomic>
#include <cmath>
#include <cstring>
#include <vector>

#include "lwit/thread_pool.h"
#include "thread_start_faults.h"

using lwit::ThreadPool;

namespace {

void compute(void* ctx, int64_t begin, int64_t end) {
  float* out = static_cast<float*>(ctx);
  for (int64_t i = begin; i < end; ++i) {
    float acc = 0.0f;
    for (int k = 0; k < 50; ++k) acc = acc * 0.999f + std::sin(0.001f * static_cast<float>(i * 50 + k));
    out[i] = acc;
  }
}

bool covers_each_once(lwit::Executor& ex, int64_t n, int64_t grain) {
  std::vector<std::atomic<int>> hits(static_cast<std::size_t>(n));
  lwit::parallel_for(ex, n, grain, [&](int64_t b, int64_t e) {
    for (int64_t i = b; i < e; ++i) hits[static_cast<std::size_t>(i)]++;
  });
  for (const auto& h : hits) {
    if (h.load() != 1) return false;
  }
  return true;
}

}  // namespace

TEST_CASE("the fault injection works: std::thread fails while it is on, starts again after") {
  REQUIRE(lwit_test::thread_start_faults_work());
}

TEST_CASE("a pool whose threads cannot all start runs with those it got, same results") {
  REQUIRE(lwit_test::thread_start_faults_work());
  const int64_t n = 4099;
  std::vector<float> serial(n);
  lwit::serial_executor().parallel_for(n, 1, &compute, serial.data());
  for (int requested : {2, 3, 4, 8}) {
    for (int allowed = 0; allowed < requested - 1; ++allowed) {
      CAPTURE(requested);
      CAPTURE(allowed);
      lwit_test::FailThreadStarts faults(allowed);
      ThreadPool pool(requested);
      CHECK(pool.threads() == allowed + 1);
      CHECK(faults.refused() == 1);  // the pool stops asking at the first refusal
      for (int64_t count : {1, 2, 3, 5, 17, 1000}) {
        for (int64_t grain : {0, 1, 3}) CHECK(covers_each_once(pool, count, grain));
      }
      for (int repeat = 0; repeat < 3; ++repeat) {
        std::vector<float> out(n, -1.0f);
        pool.parallel_for(n, repeat == 0 ? 1 : 7, &compute, out.data());
        CHECK(std::memcmp(out.data(), serial.data(), n * sizeof(float)) == 0);
      }
      // Nested calls still run serially inside a chunk.
      std::vector<std::atomic<int>> hits(8 * 8);
      lwit::parallel_for(pool, 8, 1, [&](int64_t b, int64_t e) {
        for (int64_t i = b; i < e; ++i) {
          lwit::parallel_for(pool, 8, 1, [&](int64_t b2, int64_t e2) {
            for (int64_t j = b2; j < e2; ++j) hits[static_cast<std::size_t>(i * 8 + j)]++;
          });
        }
      });
      for (const auto& h : hits) CHECK(h.load() == 1);
    }  // the pool joins the workers it has
  }
  // With thread creation working again, a new pool gets all its threads.
  ThreadPool pool(4);
  CHECK(pool.threads() == 4);
}
