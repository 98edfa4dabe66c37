#include "lwit/thread_pool.h"

#include <system_error>

namespace lwit {
namespace {

// Spin this many rounds before sleeping on a condition variable: a policy step issues
// many short parallel_for calls, and waking a sleeping thread costs tens of microseconds.
constexpr int kSpinRounds = 2000;

}  // namespace

int64_t ThreadPool::chunk_count(int64_t n, int64_t grain, int threads) {
  if (n <= 0) return 0;
  const int64_t g = grain < 1 ? 1 : grain;
  int64_t chunks = n / g;
  if (chunks < 1) chunks = 1;
  if (chunks > threads) chunks = threads;
  return chunks;
}

void ThreadPool::chunk_range(int64_t n, int64_t chunks, int64_t index, int64_t* begin,
                             int64_t* end) {
  // The first n % chunks chunks get one item more; no n * index overflow.
  const int64_t base = n / chunks, extra = n % chunks;
  *begin = index * base + (index < extra ? index : extra);
  *end = *begin + base + (index < extra ? 1 : 0);
}

ThreadPool::ThreadPool(int threads) {
  if (threads <= 0) {
    const unsigned hw = std::thread::hardware_concurrency();
    threads = hw == 0 ? 1 : static_cast<int>(hw);
  }
  if (threads > kMaxPoolThreads) threads = kMaxPoolThreads;
  // threads_ counts the calling thread and the workers started so far: a worker only reads
  // it through jobs, which start after the constructor.
  threads_ = 1;
  for (int i = 0; i < threads - 1; ++i) {
    try {
      workers_[i] = std::thread(&ThreadPool::worker_loop, this, i + 1);
    } catch (const std::system_error&) {
      break;  // the OS gave no more threads: run with those we have
    }
    ++threads_;
  }
  // Wait until every worker runs its loop: a thread's start-up (the C library's and, under
  // ASan, the sanitizer's per-thread set-up, which allocates) then happens inside the
  // constructor, never during the first parallel_for.
  std::unique_lock<std::mutex> lock(mutex_);
  work_done_.wait(lock, [this] { return started_ == threads_ - 1; });
}

ThreadPool::~ThreadPool() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
    generation_.fetch_add(1, std::memory_order_release);
  }
  work_ready_.notify_all();
  for (int i = 0; i < threads_ - 1; ++i) workers_[i].join();
}

bool ThreadPool::called_from_pool() const {
  const std::thread::id self = std::this_thread::get_id();
  if (caller_.load(std::memory_order_acquire) == self) return true;
  for (int i = 0; i < threads_ - 1; ++i) {
    if (workers_[i].get_id() == self) return true;
  }
  return false;
}

void ThreadPool::parallel_for(int64_t n, int64_t grain, RangeFn fn, void* ctx) {
  if (n <= 0) return;
  const int64_t chunks = chunk_count(n, grain, threads_);
  if (chunks == 1 || called_from_pool()) {
    fn(ctx, 0, n);
    return;
  }
  std::lock_guard<std::mutex> call(call_mutex_);
  caller_.store(std::this_thread::get_id(), std::memory_order_release);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    job_ = Job{fn, ctx, n, chunks};
    pending_.store(chunks - 1, std::memory_order_relaxed);
    generation_.fetch_add(1, std::memory_order_release);
  }
  work_ready_.notify_all();

  int64_t begin, end;
  chunk_range(n, chunks, 0, &begin, &end);
  fn(ctx, begin, end);

  for (int spin = 0; spin < kSpinRounds; ++spin) {
    if (pending_.load(std::memory_order_acquire) == 0) break;
    if (spin > 64) std::this_thread::yield();
  }
  if (pending_.load(std::memory_order_acquire) != 0) {
    std::unique_lock<std::mutex> lock(mutex_);
    work_done_.wait(lock, [this] { return pending_.load(std::memory_order_acquire) == 0; });
  }
  caller_.store(std::thread::id(), std::memory_order_release);
}

void ThreadPool::worker_loop(int index) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    ++started_;
  }
  work_done_.notify_all();
  uint64_t seen = 0;
  for (;;) {
    // Wait for a new generation: spin a little, then sleep.
    for (int spin = 0; spin < kSpinRounds; ++spin) {
      if (generation_.load(std::memory_order_acquire) != seen) break;
      if (spin > 64) std::this_thread::yield();
    }
    Job job;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      work_ready_.wait(lock, [&] { return generation_.load(std::memory_order_acquire) != seen; });
      if (stop_) return;
      // Job and generation are read together under the lock: a consistent snapshot.
      seen = generation_.load(std::memory_order_acquire);
      job = job_;
    }
    if (index >= job.chunks) continue;  // not needed for this job
    int64_t begin, end;
    chunk_range(job.n, job.chunks, index, &begin, &end);
    job.fn(job.ctx, begin, end);
    if (pending_.fetch_sub(1, std::memory_order_acq_rel) == 1) {
      std::lock_guard<std::mutex> lock(mutex_);  // no lost wake-up of a sleeping caller
      work_done_.notify_one();
    }
  }
}

}  // namespace lwit
