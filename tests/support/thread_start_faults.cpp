// See thread_start_faults.h.
#include "thread_start_faults.h"

#include <dlfcn.h>
#include <pthread.h>

#include <atomic>
#include <cerrno>
#include <system_error>
#include <thread>

namespace {

std::atomic<bool> g_failing{false};
std::atomic<int> g_allowed{0};
std::atomic<int> g_refused{0};

using PthreadCreate = int (*)(pthread_t*, const pthread_attr_t*, void* (*)(void*), void*);

PthreadCreate next_pthread_create() {
  static const PthreadCreate next = reinterpret_cast<PthreadCreate>(dlsym(RTLD_NEXT, "pthread_create"));
  return next;
}

// True when this call may create its thread (consumes one allowed start).
bool may_start() {
  if (!g_failing.load(std::memory_order_acquire)) return true;
  if (g_allowed.fetch_sub(1, std::memory_order_acq_rel) > 0) return true;
  g_refused.fetch_add(1, std::memory_order_relaxed);
  return false;
}

}  // namespace

extern "C" int pthread_create(pthread_t* thread, const pthread_attr_t* attr, void* (*start)(void*),
                              void* arg) {
  if (!may_start()) return EAGAIN;
  const PthreadCreate next = next_pthread_create();
  if (next == nullptr) return ENOSYS;
  return next(thread, attr, start, arg);
}

namespace lwit_test {

FailThreadStarts::FailThreadStarts(int allowed) {
  g_allowed.store(allowed, std::memory_order_relaxed);
  g_refused.store(0, std::memory_order_relaxed);
  g_failing.store(true, std::memory_order_release);
}

FailThreadStarts::~FailThreadStarts() { g_failing.store(false, std::memory_order_release); }

int FailThreadStarts::refused() const { return g_refused.load(std::memory_order_relaxed); }

bool thread_start_faults_work() {
  bool refused = false;
  {
    FailThreadStarts none(0);
    try {
      std::thread t([] {});
      t.join();
    } catch (const std::system_error&) {
      refused = true;
    }
  }
  bool started = false;
  std::thread t([&started] { started = true; });
  t.join();
  return refused && started;
}

}  // namespace lwit_test
