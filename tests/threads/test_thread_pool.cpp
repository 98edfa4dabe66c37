// The default thread pool: deterministic contiguous chunks, every index exactly once,
// the calling thread takes part, bit-identical results for any thread count, no
// allocation per call, no deadlock over many calls, nested and concurrent callers.
#include <doctest/doctest.h>

#include <atomic>
#include <cmath>
#include <cstring>
#include <thread>
#include <vector>

#include "alloc_counter.h"
#include "lwit/thread_pool.h"

using lwit::ThreadPool;

namespace {

struct Coverage {
  std::vector<std::atomic<int>> hits;
  explicit Coverage(int64_t n) : hits(static_cast<std::size_t>(n)) {}
  static void run(void* ctx, int64_t begin, int64_t end) {
    auto* self = static_cast<Coverage*>(ctx);
    for (int64_t i = begin; i < end; ++i) self->hits[static_cast<std::size_t>(i)]++;
  }
  bool each_once() const {
    for (const auto& h : hits) {
      if (h.load() != 1) return false;
    }
    return true;
  }
};

// Per-item work with a long floating-point dependency chain.
void compute(void* ctx, int64_t begin, int64_t end) {
  float* out = static_cast<float*>(ctx);
  for (int64_t i = begin; i < end; ++i) {
    float acc = 0.0f;
    for (int k = 0; k < 50; ++k) acc = acc * 0.999f + std::sin(0.001f * static_cast<float>(i * 50 + k));
    out[i] = acc;
  }
}

// Records the chunks that were run and on which thread.
struct ChunkLog {
  static constexpr int kMax = 64;
  std::atomic<int> count{0};
  int64_t begin[kMax], end[kMax];
  std::thread::id thread[kMax];
  static void run(void* ctx, int64_t b, int64_t e) {
    auto* self = static_cast<ChunkLog*>(ctx);
    const int slot = self->count.fetch_add(1);
    if (slot >= kMax) return;
    self->begin[slot] = b;
    self->end[slot] = e;
    self->thread[slot] = std::this_thread::get_id();
  }
};

}  // namespace

TEST_CASE("chunk_range splits [0, n) into contiguous near-equal chunks") {
  for (int64_t n : {1, 2, 3, 7, 8, 100, 1001}) {
    for (int64_t chunks = 1; chunks <= 9 && chunks <= n; ++chunks) {
      int64_t expected_begin = 0;
      for (int64_t i = 0; i < chunks; ++i) {
        int64_t b, e;
        ThreadPool::chunk_range(n, chunks, i, &b, &e);
        CHECK(b == expected_begin);
        CHECK(e - b >= n / chunks);
        CHECK(e - b <= n / chunks + 1);
        expected_begin = e;
      }
      CHECK(expected_begin == n);
    }
  }
  int64_t b, e;  // no overflow for huge n
  ThreadPool::chunk_range(INT64_MAX, 4, 3, &b, &e);
  CHECK(e == INT64_MAX);
  CHECK(ThreadPool::chunk_count(0, 1, 4) == 0);
  CHECK(ThreadPool::chunk_count(3, 1, 4) == 3);
  CHECK(ThreadPool::chunk_count(100, 50, 4) == 2);
  CHECK(ThreadPool::chunk_count(100, 0, 4) == 4);
  CHECK(ThreadPool::chunk_count(10, 100, 4) == 1);
}

TEST_CASE("every index is covered exactly once, for any thread count, n and grain") {
  for (int threads : {1, 2, 3, 4}) {
    ThreadPool pool(threads);
    CHECK(pool.threads() == threads);
    for (int64_t n : {1, 2, 3, 4, 5, 17, 1000}) {
      for (int64_t grain : {0, 1, 3, 64}) {
        Coverage c(n);
        pool.parallel_for(n, grain, &Coverage::run, &c);
        CHECK_MESSAGE(c.each_once(), "threads ", threads, " n ", n, " grain ", grain);
      }
    }
  }
}

TEST_CASE("chunks are the deterministic split and chunk 0 runs on the calling thread") {
  ThreadPool pool(4);
  for (int64_t n : {3, 4, 10, 1003}) {
    ChunkLog log;
    pool.parallel_for(n, 1, &ChunkLog::run, &log);
    const int64_t chunks = ThreadPool::chunk_count(n, 1, 4);
    REQUIRE(log.count.load() == chunks);
    for (int64_t i = 0; i < chunks; ++i) {
      int64_t b, e;
      ThreadPool::chunk_range(n, chunks, i, &b, &e);
      bool found = false;
      for (int k = 0; k < chunks; ++k) {
        if (log.begin[k] == b && log.end[k] == e) {
          found = true;
          const bool on_caller = log.thread[k] == std::this_thread::get_id();
          CHECK(on_caller == (i == 0));
        }
      }
      CHECK(found);
    }
  }
}

TEST_CASE("results are bit-identical for 1, 2 and 4 threads") {
  const int64_t n = 4099;
  std::vector<float> serial(n), two(n), four(n);
  lwit::serial_executor().parallel_for(n, 1, &compute, serial.data());
  ThreadPool p2(2), p4(4);
  p2.parallel_for(n, 1, &compute, two.data());
  p4.parallel_for(n, 7, &compute, four.data());
  CHECK(std::memcmp(serial.data(), two.data(), n * sizeof(float)) == 0);
  CHECK(std::memcmp(serial.data(), four.data(), n * sizeof(float)) == 0);
  ThreadPool p1(1);
  std::vector<float> one(n);
  p1.parallel_for(n, 1, &compute, one.data());
  CHECK(std::memcmp(serial.data(), one.data(), n * sizeof(float)) == 0);
}

TEST_CASE("n = 0 and n < 0 call nothing") {
  ThreadPool pool(4);
  ChunkLog log;
  pool.parallel_for(0, 1, &ChunkLog::run, &log);
  pool.parallel_for(-5, 1, &ChunkLog::run, &log);
  CHECK(log.count.load() == 0);
}

TEST_CASE("parallel_for allocates nothing") {
  REQUIRE(lwit_test::allocation_counting_works());
  ThreadPool pool(4);
  Coverage c(1000);
  std::vector<float> out(1000);
  pool.parallel_for(1000, 1, &Coverage::run, &c);  // warm-up
  int64_t allocations = -1;
  {
    lwit_test::AllocationCounter counter;
    for (int i = 0; i < 500; ++i) {
      pool.parallel_for(1000, 1, &compute, out.data());
      pool.parallel_for(3, 1, &compute, out.data());
      lwit::parallel_for(pool, 100, 10, [&](int64_t b, int64_t e) { compute(out.data(), b, e); });
    }
    allocations = counter.count();
  }
  CHECK(allocations == 0);
}

TEST_CASE("many repeated calls do not deadlock and stay correct") {
  for (int threads : {2, 4}) {
    ThreadPool pool(threads);
    std::vector<std::atomic<int64_t>> totals(8);
    for (int call = 0; call < 10000; ++call) {
      const int64_t n = 1 + call % 8;
      lwit::parallel_for(pool, n, 1, [&](int64_t b, int64_t e) {
        for (int64_t i = b; i < e; ++i) totals[static_cast<std::size_t>(i)]++;
      });
    }
    // Index i is in range for calls with n > i: 10000 * (8 - i) / 8 calls.
    for (int64_t i = 0; i < 8; ++i) CHECK(totals[static_cast<std::size_t>(i)].load() == 1250 * (8 - i));
  }
}

TEST_CASE("a parallel_for inside a chunk runs serially on that thread") {
  ThreadPool pool(4);
  std::vector<std::atomic<int>> hits(16 * 16);
  lwit::parallel_for(pool, 16, 1, [&](int64_t b, int64_t e) {
    for (int64_t i = b; i < e; ++i) {
      lwit::parallel_for(pool, 16, 1, [&](int64_t b2, int64_t e2) {
        for (int64_t j = b2; j < e2; ++j) hits[static_cast<std::size_t>(i * 16 + j)]++;
      });
    }
  });
  for (const auto& h : hits) CHECK(h.load() == 1);
}

TEST_CASE("concurrent callers from two application threads are serialised") {
  ThreadPool pool(3);
  Coverage a(5000), b(5000);
  std::thread other([&] {
    for (int i = 0; i < 200; ++i) {
      Coverage c(100);
      pool.parallel_for(100, 1, &Coverage::run, &c);
      if (!c.each_once()) a.hits[0]++;  // recorded as a failure below
    }
  });
  for (int i = 0; i < 200; ++i) {
    Coverage c(100);
    pool.parallel_for(100, 1, &Coverage::run, &c);
    if (!c.each_once()) b.hits[0]++;
  }
  other.join();
  CHECK(a.hits[0].load() == 0);
  CHECK(b.hits[0].load() == 0);
}

TEST_CASE("threads <= 0 means the hardware's thread count") {
  ThreadPool pool(0);
  CHECK(pool.threads() >= 1);
  Coverage c(50);
  pool.parallel_for(50, 1, &Coverage::run, &c);
  CHECK(c.each_once());
}

TEST_CASE("more threads than kMaxPoolThreads are clamped to it, and every index still runs once") {
  ThreadPool pool(lwit::kMaxPoolThreads + 10);
  CHECK(pool.threads() == lwit::kMaxPoolThreads);
  Coverage c(1000);
  pool.parallel_for(1000, 1, &Coverage::run, &c);
  CHECK(c.each_once());
}
