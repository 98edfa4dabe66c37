// A bump allocator over the caller's workspace. Every buffer the runtime uses is
// carved from it; nothing touches the heap. Allocation failure returns nullptr and
// is sticky (failed()), so a stage can allocate its buffers and check once.
#pragma once

#include <cstddef>
#include <cstdint>

#include "lwit/sizes.h"

namespace lwit {

class Arena {
 public:
  Arena() = default;
  Arena(void* base, std::size_t bytes) : base_(static_cast<uint8_t*>(base)), size_(bytes) {}

  template <typename T>
  T* alloc(std::size_t count) {
    return static_cast<T*>(alloc_bytes(count * sizeof(T)));
  }

  void* alloc_bytes(std::size_t bytes) {
    const std::uintptr_t start = reinterpret_cast<std::uintptr_t>(base_) + used_;
    const std::size_t pad = (kAlignment - start % kAlignment) % kAlignment;
    if (failed_ || bytes > size_ || pad + bytes > size_ - used_) {
      failed_ = true;
      return nullptr;
    }
    used_ += pad + bytes;
    if (used_ > high_water_) high_water_ = used_;
    return base_ + used_ - bytes;
  }

  // The next `bytes` of this arena, allocated, as an arena of their own: a nested call's
  // planned bytes, which it cannot exceed. An arena that refuses every allocation if they
  // are not free (this arena then failed()).
  Arena carve(std::size_t bytes) {
    void* base = alloc_bytes(bytes);
    return base != nullptr ? Arena(base, bytes) : Arena();
  }

  // Scoped reuse: everything allocated after mark() is released by release(mark).
  std::size_t mark() const { return used_; }
  void release(std::size_t mark) { used_ = mark < used_ ? mark : used_; }

  bool failed() const { return failed_; }
  std::size_t used() const { return used_; }
  std::size_t high_water() const { return high_water_; }
  std::size_t capacity() const { return size_; }

 private:
  uint8_t* base_ = nullptr;
  std::size_t size_ = 0;
  std::size_t used_ = 0;
  std::size_t high_water_ = 0;
  bool failed_ = false;
};

// Scoped reuse on every path: everything allocated from the arena after construction is
// released when the scope ends, whichever return the function takes.
class ArenaScope {
 public:
  explicit ArenaScope(Arena& arena) : arena_(arena), mark_(arena.mark()) {}
  ~ArenaScope() { arena_.release(mark_); }
  ArenaScope(const ArenaScope&) = delete;
  ArenaScope& operator=(const ArenaScope&) = delete;

 private:
  Arena& arena_;
  std::size_t mark_;
};

}  // namespace lwit
