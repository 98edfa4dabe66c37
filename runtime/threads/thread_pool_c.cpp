// The C API's thread pool (lwit/lwit.h): lwit::ThreadPool behind lwit_thread_pool. Part of
// lwit_threads, which allocates (the pool and its threads, once).
#include <new>

#include "lwit/lwit.h"
#include "lwit/thread_pool.h"

struct lwit_thread_pool {
  explicit lwit_thread_pool(int threads) : pool(threads) {}
  lwit::ThreadPool pool;
};

namespace {

void pool_parallel_for(void* user, int64_t n, int64_t grain, lwit_range_fn fn, void* ctx) {
  static_cast<lwit_thread_pool*>(user)->pool.parallel_for(n, grain, fn, ctx);
}

}  // namespace

extern "C" {

lwit_thread_pool* lwit_thread_pool_create(int threads) { return new (std::nothrow) lwit_thread_pool(threads); }

void lwit_thread_pool_destroy(lwit_thread_pool* pool) { delete pool; }

lwit_executor lwit_thread_pool_executor(lwit_thread_pool* pool) {
  lwit_executor e;
  e.threads = pool ? pool->pool.threads() : 1;
  e.parallel_for = pool ? pool_parallel_for : nullptr;
  e.user = pool;
  return e;
}

}  // extern "C"
