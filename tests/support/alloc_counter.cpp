// Allocation hooks. Without sanitizers we replace operator new/delete and the malloc
// family (forwarding to glibc's __libc_* entry points); under AddressSanitizer, which
// owns malloc, we use its allocation hooks instead.
#include "alloc_counter.h"

#include <atomic>
#include <cstdlib>
#include <new>

namespace lwit_test {
namespace {
std::atomic<bool> g_counting{false};
std::atomic<int64_t> g_count{0};

inline void note_allocation() {
  if (g_counting.load(std::memory_order_relaxed)) g_count.fetch_add(1, std::memory_order_relaxed);
}
}  // namespace

void start_counting_allocations() {
  g_count.store(0);
  g_counting.store(true);
}
int64_t stop_counting_allocations() {
  g_counting.store(false);
  return g_count.load();
}
int64_t allocations_counted() { return g_count.load(); }

bool allocation_counting_works() {
  const bool was = g_counting.load();
  const int64_t before = g_count.load();
  g_counting.store(true);
  void* volatile p = std::malloc(24);
  std::free(p);
  int* volatile q = new int(3);
  delete q;
  const int64_t seen = g_count.load() - before;
  g_count.store(before);
  g_counting.store(was);
  return seen == 2;
}

}  // namespace lwit_test

#if defined(__SANITIZE_ADDRESS__)

#if __has_include(<sanitizer/allocator_interface.h>)
#include <sanitizer/allocator_interface.h>
#else
// GCC's Debian packages ship libasan without the interface headers: declare the one
// hook function we use (stable public ASan interface).
extern "C" int __sanitizer_install_malloc_and_free_hooks(
    void (*malloc_hook)(const volatile void*, size_t), void (*free_hook)(const volatile void*));
#endif

extern "C" void __sanitizer_print_stack_trace();

namespace {
// LWIT_TRACE_ALLOCATIONS=1: each counted allocation's stack on stderr (to find the caller).
const bool g_trace = [] {
  const char* e = std::getenv("LWIT_TRACE_ALLOCATIONS");
  return e && *e == '1';
}();
void malloc_hook(const volatile void*, size_t) {
  if (g_trace && lwit_test::g_counting.load(std::memory_order_relaxed)) __sanitizer_print_stack_trace();
  lwit_test::note_allocation();
}
void free_hook(const volatile void*) {}
struct InstallHooks {
  InstallHooks() { __sanitizer_install_malloc_and_free_hooks(malloc_hook, free_hook); }
} install_hooks;
}  // namespace

#else  // plain build: replace the allocation functions

extern "C" {
void* __libc_malloc(size_t);
void* __libc_calloc(size_t, size_t);
void* __libc_realloc(void*, size_t);
void* __libc_memalign(size_t, size_t);
void __libc_free(void*);

void* malloc(size_t n) {
  lwit_test::note_allocation();
  return __libc_malloc(n);
}
void* calloc(size_t n, size_t m) {
  lwit_test::note_allocation();
  return __libc_calloc(n, m);
}
void* realloc(void* p, size_t n) {
  lwit_test::note_allocation();
  return __libc_realloc(p, n);
}
void free(void* p) { __libc_free(p); }
void* aligned_alloc(size_t align, size_t n) {
  lwit_test::note_allocation();
  return __libc_memalign(align, n);
}
void* memalign(size_t align, size_t n) {
  lwit_test::note_allocation();
  return __libc_memalign(align, n);
}
int posix_memalign(void** out, size_t align, size_t n) {
  lwit_test::note_allocation();
  void* p = __libc_memalign(align, n);
  if (!p) return 12;  // ENOMEM
  *out = p;
  return 0;
}
}  // extern "C"

namespace {
void* counted_new(size_t n) {
  lwit_test::note_allocation();
  void* p = __libc_malloc(n ? n : 1);
  if (!p) std::abort();
  return p;
}
void* counted_new_aligned(size_t n, std::align_val_t a) {
  lwit_test::note_allocation();
  void* p = __libc_memalign(static_cast<size_t>(a), n ? n : 1);
  if (!p) std::abort();
  return p;
}
}  // namespace

void* operator new(size_t n) { return counted_new(n); }
void* operator new[](size_t n) { return counted_new(n); }
void* operator new(size_t n, const std::nothrow_t&) noexcept { return counted_new(n); }
void* operator new[](size_t n, const std::nothrow_t&) noexcept { return counted_new(n); }
void* operator new(size_t n, std::align_val_t a) { return counted_new_aligned(n, a); }
void* operator new[](size_t n, std::align_val_t a) { return counted_new_aligned(n, a); }
void* operator new(size_t n, std::align_val_t a, const std::nothrow_t&) noexcept { return counted_new_aligned(n, a); }
void* operator new[](size_t n, std::align_val_t a, const std::nothrow_t&) noexcept { return counted_new_aligned(n, a); }
void operator delete(void* p) noexcept { __libc_free(p); }
void operator delete[](void* p) noexcept { __libc_free(p); }
void operator delete(void* p, size_t) noexcept { __libc_free(p); }
void operator delete[](void* p, size_t) noexcept { __libc_free(p); }
void operator delete(void* p, std::align_val_t) noexcept { __libc_free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { __libc_free(p); }
void operator delete(void* p, size_t, std::align_val_t) noexcept { __libc_free(p); }
void operator delete[](void* p, size_t, std::align_val_t) noexcept { __libc_free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { __libc_free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { __libc_free(p); }

#endif
