// Helpers shared by the fuzz targets: fixture paths, a private scratch directory, whole-file
// writes and mapping the policy weight file once per process.
#pragma once

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

namespace lwit_fuzz {

// Where the generated fixtures are: $LWIT_FIXTURES_DIR, else the configured default.
inline std::string fixtures_dir() {
  const char* env = std::getenv("LWIT_FIXTURES_DIR");
  return env && *env ? env : LWIT_FUZZ_FIXTURES_DIR;
}

[[noreturn]] inline void die(const std::string& why) {
  std::fprintf(stderr, "fuzz target set-up failed: %s\n", why.c_str());
  std::abort();
}

// A directory of this process only (removed at exit by the OS's tmp cleaning, not by us: a
// crash must leave it for inspection). In /dev/shm when there is one: inputs are written
// there once per execution.
inline std::string scratch_dir() {
  static std::string dir = [] {
    std::string pattern = access("/dev/shm", W_OK) == 0 ? "/dev/shm/lwit-fuzz.XXXXXX"
                                                          : "/tmp/lwit-fuzz.XXXXXX";
    if (!mkdtemp(&pattern[0])) die("cannot create a scratch directory " + pattern);
    return pattern;
  }();
  return dir;
}

inline void write_whole(const std::string& path, const void* data, std::size_t size) {
  FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) die("cannot write " + path);
  if ((size && std::fwrite(data, 1, size, f) != size) || std::fclose(f) != 0) die("cannot write " + path);
}

// The whole file mapped read-only (page aligned: the 64 bytes the weight format needs);
// kept for the life of the process.
inline const void* map_file(const std::string& path, std::size_t* size) {
  const int fd = open(path.c_str(), O_RDONLY);
  struct stat st;
  if (fd < 0 || fstat(fd, &st) != 0 || st.st_size <= 0) {
    die(path + ": cannot open (build the fixtures first: scripts/test.sh, or set LWIT_FIXTURES_DIR)");
  }
  void* p = mmap(nullptr, static_cast<std::size_t>(st.st_size), PROT_READ, MAP_PRIVATE, fd, 0);
  close(fd);
  if (p == MAP_FAILED) die(path + ": cannot map");
  *size = static_cast<std::size_t>(st.st_size);
  return p;
}

// Reads a little-endian value of T from data at *at (zero past the end) and advances.
template <typename T>
T take(const uint8_t* data, std::size_t size, std::size_t* at) {
  T v{};
  uint8_t bytes[sizeof(T)] = {};
  for (std::size_t i = 0; i < sizeof(T); ++i) bytes[i] = *at + i < size ? data[*at + i] : 0;
  __builtin_memcpy(&v, bytes, sizeof(T));
  *at += sizeof(T);
  return v;
}

}  // namespace lwit_fuzz
