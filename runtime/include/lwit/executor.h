// Threads come from the caller: the runtime only ever asks an Executor to run a
// range of independent work items. Work is split so that each item is computed
// the same way whatever the thread count, so results are bit-identical for any
// executor (no reduction is ever split across threads).
#pragma once

#include <cstdint>
#include <type_traits>

#include "lwit/export.h"

namespace lwit {

// fn(ctx, begin, end) processes items [begin, end). Plain function pointer + context:
// no std::function, no allocation.
using RangeFn = void (*)(void* ctx, int64_t begin, int64_t end);

class LWIT_API Executor {
 public:
  virtual ~Executor() = default;
  // Number of threads that may run work concurrently (>= 1).
  virtual int threads() const = 0;
  // Runs fn over [0, n) and returns when all of it is done. grain is the smallest
  // chunk worth handing to a thread. Must not allocate.
  virtual void parallel_for(int64_t n, int64_t grain, RangeFn fn, void* ctx) = 0;
};

// An executor that runs everything on the calling thread.
LWIT_API Executor& serial_executor();

// Convenience: run a lambda/functor over [0, n) on an executor without allocating.
template <typename F>
void parallel_for(Executor& ex, int64_t n, int64_t grain, F&& body) {
  using Body = typename std::remove_reference<F>::type;
  ex.parallel_for(
      n, grain,
      [](void* ctx, int64_t begin, int64_t end) { (*static_cast<Body*>(ctx))(begin, end); },
      const_cast<void*>(static_cast<const void*>(&body)));
}

}  // namespace lwit
