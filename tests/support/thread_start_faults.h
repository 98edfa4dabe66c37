// Fault injection for thread creation. While a FailThreadStarts is alive, only the first
// `allowed` threads the process creates start; every later pthread_create fails with
// EAGAIN, as when the OS has no more threads to give, so std::thread throws
// std::system_error. For the ThreadPool's "run with the threads it got" path.
//
//   lwit_test::FailThreadStarts faults(1);   // one more thread may start
//   lwit::ThreadPool pool(4);                // gets 1 worker: pool.threads() == 2
//
// It works by defining pthread_create in the test program, which comes first in symbol
// lookup (before libc and libstdc++), forwarding to the next definition (libc's, or the
// sanitizer runtime's interceptor) when the thread is allowed. Link
// thread_start_faults.cpp into the test program itself (not a shared library).
#pragma once

namespace lwit_test {

class FailThreadStarts {
 public:
  explicit FailThreadStarts(int allowed);
  ~FailThreadStarts();  // thread creation works again
  FailThreadStarts(const FailThreadStarts&) = delete;
  FailThreadStarts& operator=(const FailThreadStarts&) = delete;
  // pthread_create calls refused since construction.
  int refused() const;
};

// True when the interposed pthread_create is the one std::thread calls (checked by the
// tests before they rely on it).
bool thread_start_faults_work();

}  // namespace lwit_test
