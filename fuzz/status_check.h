// The fuzz targets' own oracles (besides the sanitizers): a failure of these is a finding,
// reported on stderr and turned into a crash so that libFuzzer keeps the input.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "lwit/status.h"

namespace lwit_fuzz {

inline void check(bool ok, const char* what) {
  if (ok) return;
  std::fprintf(stderr, "lwit fuzz oracle: %s\n", what);
  std::abort();
}

// An error Status has a message: non-empty, NUL-terminated inside its buffer, one line.
inline void check_status(const lwit::Status& s, const char* call) {
  if (s.ok()) return;
  const void* nul = std::memchr(s.message, '\0', sizeof(s.message));
  if (!nul || s.message[0] == '\0' || std::strchr(s.message, '\n') || std::strchr(s.message, '\r')) {
    std::fprintf(stderr, "lwit fuzz oracle: %s: error message is empty, unterminated or not one line\n", call);
    std::abort();
  }
}

// [p, p + n) lies inside [base, base + size).
inline void check_inside(const void* p, uint64_t n, const void* base, std::size_t size, const char* what) {
  const uintptr_t a = reinterpret_cast<uintptr_t>(p), b = reinterpret_cast<uintptr_t>(base);
  if (a < b || a - b > size || n > size - (a - b)) {
    std::fprintf(stderr, "lwit fuzz oracle: %s outside the file\n", what);
    std::abort();
  }
}

}  // namespace lwit_fuzz
