// Test helpers: a weight file in a 64-byte aligned heap buffer (the tests mutate copies
// of it), little-endian field access, and checksum fix-ups so that a mutation reaches
// the check behind the checksums.
#pragma once

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <utility>

#include "lwit/model_file.h"
#include "lwit/model_file_layout.h"

namespace lwit_test {

class FileBuffer {
 public:
  FileBuffer() = default;
  // size bytes, 64-aligned at data() + misalign.
  explicit FileBuffer(std::size_t size, std::size_t misalign = 0)
      : storage_(new uint8_t[size + 128]()), size_(size), misalign_(misalign) {
    const auto addr = reinterpret_cast<std::uintptr_t>(storage_.get());
    data_ = storage_.get() + (64 - addr % 64) % 64 + misalign;
  }
  FileBuffer(const FileBuffer& other) : FileBuffer(other.size_, other.misalign_) {
    std::copy_n(other.data_, size_, data_);  // memcpy: GCC 12 -Wrestrict false positive
  }
  FileBuffer& operator=(const FileBuffer& other) {
    FileBuffer copy(other);
    std::swap(storage_, copy.storage_);
    std::swap(data_, copy.data_);
    std::swap(size_, copy.size_);
    std::swap(misalign_, copy.misalign_);
    return *this;
  }
  // The first size bytes of this file (a truncated copy), at the given misalignment.
  FileBuffer prefix(std::size_t size, std::size_t misalign = 0) const {
    FileBuffer out(size, misalign);
    std::memcpy(out.data_, data_, size < size_ ? size : size_);
    return out;
  }

  uint8_t* data() { return data_; }
  const uint8_t* data() const { return data_; }
  std::size_t size() const { return size_; }
  bool empty() const { return size_ == 0; }

  uint32_t u32(std::size_t off) const {
    uint32_t v = 0;
    for (int i = 3; i >= 0; --i) v = v << 8 | data_[off + i];
    return v;
  }
  uint64_t u64(std::size_t off) const { return u32(off) | uint64_t{u32(off + 4)} << 32; }
  void put_u32(std::size_t off, uint32_t v) {
    for (int i = 0; i < 4; ++i) data_[off + i] = static_cast<uint8_t>(v >> (8 * i));
  }
  void put_u64(std::size_t off, uint64_t v) {
    put_u32(off, static_cast<uint32_t>(v));
    put_u32(off + 4, static_cast<uint32_t>(v >> 32));
  }
  void put_f32(std::size_t off, float f) {
    uint32_t bits;
    std::memcpy(&bits, &f, 4);
    put_u32(off, bits);
  }

  // Header fields (FORMAT.md).
  uint32_t tensor_count() const { return u32(lwit::file_layout::header::kTensorCount); }
  uint64_t table_offset() const { return u64(lwit::file_layout::header::kTableOffset); }
  uint64_t data_offset() const { return u64(lwit::file_layout::header::kDataOffset); }
  std::size_t entry(uint32_t i) const { return table_offset() + lwit::file_layout::kEntryBytes * i; }
  // Table index of a tensor by name, or -1.
  int index_of(const char* name) const {
    for (uint32_t i = 0; i < tensor_count(); ++i) {
      if (std::strcmp(reinterpret_cast<const char*>(data_ + entry(i)), name) == 0) return int(i);
    }
    return -1;
  }
  std::size_t entry_of(const char* name) const {
    const int i = index_of(name);
    if (i < 0) std::abort();
    return entry(static_cast<uint32_t>(i));
  }

  // Recompute the checksums (innermost first) so a mutation passes them.
  void fix_header_crc() {
    using namespace lwit::file_layout;
    put_u32(header::kHeaderCrc, lwit::crc32(data_, header::kHeaderCrc));
  }
  void fix_meta_crc() {
    using namespace lwit::file_layout;
    put_u32(header::kMetaCrc, lwit::crc32(data_ + kMetaAt, kMetaBlockBytes));
    fix_header_crc();
  }
  void fix_table_crc() {
    put_u32(lwit::file_layout::header::kTableCrc,
            lwit::crc32(data_ + table_offset(), lwit::file_layout::kEntryBytes * tensor_count()));
    fix_header_crc();
  }
  void fix_tensor_crc(uint32_t i) {
    const std::size_t e = entry(i);
    namespace entry = lwit::file_layout::entry;
    put_u32(e + entry::kCrc, lwit::crc32(data_ + u64(e + entry::kOffset), u64(e + entry::kBytes)));
    fix_table_crc();
  }

 private:
  std::unique_ptr<uint8_t[]> storage_;
  uint8_t* data_ = nullptr;
  std::size_t size_ = 0;
  std::size_t misalign_ = 0;
};

// Reads a file into a 64-aligned buffer; empty on failure (the test then fails on it).
inline FileBuffer read_file(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) return FileBuffer();
  std::fseek(f, 0, SEEK_END);
  const long size = std::ftell(f);
  std::fseek(f, 0, SEEK_SET);
  FileBuffer out(static_cast<std::size_t>(size));
  const std::size_t got = std::fread(out.data(), 1, out.size(), f);
  std::fclose(f);
  if (got != out.size()) return FileBuffer();
  return out;
}

inline std::string weights_fixture(const char* name) {
  return std::string(LWIT_FIXTURES_DIR) + "/weights/" + name;
}

inline bool contains(const char* haystack, const char* needle) {
  return std::strstr(haystack, needle) != nullptr;
}

}  // namespace lwit_test
