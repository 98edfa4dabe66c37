// Helpers shared by the reader's source files (not part of the public API).
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>

#include "lwit/model_file.h"
#include "lwit/model_file_layout.h"

namespace lwit {
namespace weights_internal {

constexpr uint64_t kMetaOffset = file_layout::kMetaAt;
constexpr uint64_t kEntryBytes = file_layout::kEntryBytes;  // one tensor-table entry
constexpr uint32_t kNameBytes = uint32_t(file_layout::entry::kNameBytes);  // NUL-padded

// The fixed header fields (offsets in FORMAT.md).
struct Header {
  uint32_t version, header_bytes;
  uint64_t file_bytes, meta_offset;
  uint32_t meta_bytes, tensor_count;
  uint64_t table_offset;
  uint32_t table_entry_bytes, meta_crc;
  uint64_t data_offset, data_bytes;
  uint32_t table_crc, header_crc;
};

// Magic, version, header checksum, then the header's fields and section bounds.
Status check_header(const uint8_t* base, std::size_t size, Header* out);
// The meta block: checksum, sizes against this build, settings.
Status check_meta(const uint8_t* meta, uint32_t stored_crc, ModelMeta* out);

// The values of a quantisation parameter tensor, recognised by its name's suffix
// (FORMAT.md "Quantisation"): `.scale`, `.input_scale`, `.output_scale` f32, finite and
// > 0; `.multiplier` i32 in [0, 2^31); `.shift` i32 in [1, 62]; `.input_zero_point`,
// `.output_zero_point` i32 in [0, 255]. Other tensors pass.
Status check_quantization_values(const char* name, DType dtype, const uint8_t* data,
                                 uint64_t bytes);

inline bool all_zero(const uint8_t* p, uint64_t n) {
  for (uint64_t i = 0; i < n; ++i) {
    if (p[i] != 0) return false;
  }
  return true;
}

// Little-endian loads assembled from bytes: no alignment requirement.
inline uint32_t load_u32(const uint8_t* p) {
  return static_cast<uint32_t>(p[0]) | static_cast<uint32_t>(p[1]) << 8 |
         static_cast<uint32_t>(p[2]) << 16 | static_cast<uint32_t>(p[3]) << 24;
}
inline uint64_t load_u64(const uint8_t* p) {
  return static_cast<uint64_t>(load_u32(p)) | static_cast<uint64_t>(load_u32(p + 4)) << 32;
}

// "[13,512]" into out (truncated to cap); "[]" for ndim 0.
inline void format_shape(const uint32_t* shape, uint32_t ndim, char* out, std::size_t cap) {
  std::size_t used = 0;
  used += std::snprintf(out, cap, "[");
  for (uint32_t i = 0; i < ndim && used < cap; ++i) {
    used += std::snprintf(out + used, cap - used, i ? ",%u" : "%u", shape[i]);
  }
  if (used < cap) std::snprintf(out + used, cap - used, "]");
}

}  // namespace weights_internal
}  // namespace lwit
