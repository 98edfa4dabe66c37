// The default Executor: a fixed pool of threads that an application creates once.
//
//   lwit::ThreadPool pool(4);       // 3 worker threads + the calling thread
//   agent.step(..., pool, ...);     // the runtime calls pool.parallel_for
//
// Its worker slots are a fixed array inside the object (at most kMaxPoolThreads threads):
// lwit code never calls new or malloc. Creating the OS threads, once, in the constructor, is
// the only place resources are taken (the C++ library allocates each thread's state and
// stack); parallel_for never allocates. If the OS refuses a thread, the pool runs with the
// threads it got (threads() says how many; results are bit-identical for any count); no
// exception leaves the constructor.
// Work is split deterministically: [0, n) becomes min(threads, n / grain) contiguous
// chunks of near-equal size, chunk 0 runs on the calling thread and chunk i on worker i.
// parallel_for blocks until every chunk is done. Calls from several application threads
// are serialised; a parallel_for called from inside a chunk runs serially on that thread.
// Lives in lwit_threads, not in the runtime library (the runtime never creates threads).
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <thread>

#include "lwit/executor.h"
#include "lwit/export.h"

namespace lwit {

// Most threads one pool runs (the calling thread included); more are clamped to it.
constexpr int kMaxPoolThreads = 64;

class LWIT_API ThreadPool final : public Executor {
 public:
  // threads >= 1 (the calling thread counts); 0 or less means hardware_concurrency();
  // clamped to kMaxPoolThreads.
  explicit ThreadPool(int threads);
  ~ThreadPool() override;  // stops and joins the workers
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  int threads() const override { return threads_; }
  void parallel_for(int64_t n, int64_t grain, RangeFn fn, void* ctx) override;

  // The chunk [*begin, *end) of [0, n) that participant `index` of `chunks` runs.
  static void chunk_range(int64_t n, int64_t chunks, int64_t index, int64_t* begin, int64_t* end);
  // How many chunks parallel_for(n, grain) uses on `threads` threads.
  static int64_t chunk_count(int64_t n, int64_t grain, int threads);

 private:
  struct Job {
    RangeFn fn = nullptr;
    void* ctx = nullptr;
    int64_t n = 0;
    int64_t chunks = 0;
  };

  void worker_loop(int index);
  bool called_from_pool() const;

  int threads_ = 1;
  std::thread workers_[kMaxPoolThreads - 1];  // the first threads_ - 1 are running

  std::mutex call_mutex_;  // one parallel_for at a time
  std::atomic<std::thread::id> caller_{};

  std::mutex mutex_;  // guards job_, generation_ changes and stop_
  std::condition_variable work_ready_;
  std::condition_variable work_done_;
  Job job_;
  std::atomic<uint64_t> generation_{0};
  std::atomic<int64_t> pending_{0};  // worker chunks of the current job not yet done
  int started_ = 0;                  // workers inside worker_loop (the constructor waits for all)
  bool stop_ = false;
};

}  // namespace lwit
