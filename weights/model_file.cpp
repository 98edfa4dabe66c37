// The weight-file reader (weights/FORMAT.md): open() and the tensor table. open() checks
// everything into a local ModelFile and assigns it to *this only at the end, so a failed
// open leaves *this as it was. Header and meta: model_file_header.cpp; string lists:
// model_file_lists.cpp. Fields are read with byte-assembled little-endian loads, and every
// bound is checked before it is used, so no file can lead to an out-of-bounds access.
#include "lwit/model_file.h"

#include <cstdint>
#include <cstdio>
#include <cstring>

#include "lwit/sizes.h"
#include "model_file_internal.h"

namespace lwit {
namespace {

using weights_internal::all_zero;
using weights_internal::check_header;
using weights_internal::check_meta;
using weights_internal::format_shape;
using weights_internal::Header;
using weights_internal::kEntryBytes;
using weights_internal::kMetaOffset;
using weights_internal::kNameBytes;
namespace entry = file_layout::entry;
using weights_internal::load_u32;
using weights_internal::load_u64;


bool host_is_little_endian() {
  const uint32_t one = 1;
  uint8_t first;
  std::memcpy(&first, &one, 1);
  return first == 1;
}

// The stored bytes of t given its row-major bytes (numel x dtype size, no overflow): a
// layout with padding stores more. Layout 1 (FC panels) rounds the rows up to whole
// panels and needs 2 dims; layout 2 (Winograd F(4,3)) stores 36 padded planes [out][in] and
// needs an f32 [out, in, 3, 3]. Other values are recorded, not interpreted: their data is
// numel x dtype size (FORMAT.md).
Status fc_panel_bytes(const TensorView& t, uint64_t* bytes) {
  if (t.ndim != 2) {
    return Status::Error(StatusCode::kBadModel, "tensor %s: layout 1 (%s) needs 2 dims [out, in], file has %u",
                         t.name, layout_name(t.layout), t.ndim);
  }
  const uint64_t rows = (uint64_t{t.shape[0]} + kFcPanelRows - 1) / kFcPanelRows * kFcPanelRows;
  const uint64_t per_row = *bytes / t.shape[0];  // in x dtype size: exact, no overflow
  if (per_row > UINT64_MAX / rows) {
    return Status::Error(StatusCode::kBadModel, "tensor %s: shape overflows 64 bits", t.name);
  }
  *bytes = rows * per_row;
  return Status::Ok();
}

Status winograd_f4_bytes(const TensorView& t, uint64_t* bytes) {
  if (t.dtype != DType::kF32 || t.ndim != 4 || t.shape[2] != 3 || t.shape[3] != 3) {
    char shape[64];
    format_shape(t.shape, t.ndim, shape, sizeof(shape));
    return Status::Error(StatusCode::kBadModel,
                         "tensor %s: layout 2 (%s) needs an f32 [out,in,3,3], file has %s %s", t.name,
                         layout_name(t.layout), dtype_name(t.dtype), shape);
  }
  // out x in < 2^64 - 2^33 + 1 (two u32s), so + the pad cannot overflow.
  const uint64_t plane = uint64_t{t.shape[0]} * t.shape[1] + kWinogradF4PointPad;
  const uint64_t per_plane = kWinogradF4Points * sizeof(float);
  if (plane > UINT64_MAX / per_plane) {
    return Status::Error(StatusCode::kBadModel, "tensor %s: shape overflows 64 bits", t.name);
  }
  *bytes = plane * per_plane;
  return Status::Ok();
}

// Layout 4: an i8 [out, ...] as out rows of K = numel / out bytes, each padded to 4.
Status int8_rows4_bytes(const TensorView& t, uint64_t* bytes) {
  if (t.dtype != DType::kI8 || t.ndim < 2) {
    return Status::Error(StatusCode::kBadModel, "tensor %s: layout 4 (%s) needs an i8 of 2 to 4 dims, file has %s of %u",
                         t.name, layout_name(t.layout), dtype_name(t.dtype), t.ndim);
  }
  const uint64_t k = *bytes / t.shape[0];  // exact (i8: bytes = numel)
  const uint64_t padded = (k + 3) / 4 * 4;  // k < 2^62: no overflow
  if (padded > UINT64_MAX / t.shape[0]) {
    return Status::Error(StatusCode::kBadModel, "tensor %s: shape overflows 64 bits", t.name);
  }
  *bytes = padded * t.shape[0];
  return Status::Ok();
}

Status layout_bytes(const TensorView& t, uint64_t* bytes) {
  if (t.layout == kLayoutFcPanels) return fc_panel_bytes(t, bytes);
  if (t.layout == kLayoutWinogradF4) return winograd_f4_bytes(t, bytes);
  if (t.layout == kLayoutInt8Rows4) return int8_rows4_bytes(t, bytes);
  return Status::Ok();
}

bool layout_is_padded(uint32_t layout) {
  return layout == kLayoutFcPanels || layout == kLayoutWinogradF4 || layout == kLayoutInt8Rows4;
}

// One table entry: name rules and sort order, dtype, shape, size, placement.
// prev_name/prev_end describe the previous entry (nullptr / data_offset for the first).
Status check_entry(const uint8_t* base, const Header& h, uint32_t index, const char* prev_name,
                   uint64_t prev_end, TensorView* out) {
  const uint8_t* e = base + h.table_offset + uint64_t{index} * kEntryBytes;
  const char* name = reinterpret_cast<const char*>(e);
  uint32_t len = 0;
  while (len < kNameBytes && e[len] != 0) {
    if (e[len] < 0x21 || e[len] > 0x7E) {
      return Status::Error(StatusCode::kBadModel,
                           "tensor table entry %u: name byte %u is 0x%02x, names are "
                           "printable ASCII without spaces",
                           index, len, e[len]);
    }
    ++len;
  }
  if (len == kNameBytes) {
    return Status::Error(StatusCode::kBadModel,
                         "tensor table entry %u: name is not NUL-terminated within 64 bytes",
                         index);
  }
  if (len == 0) return Status::Error(StatusCode::kBadModel, "tensor table entry %u: empty name", index);
  if (!all_zero(e + len, kNameBytes - len)) {
    return Status::Error(StatusCode::kBadModel, "tensor %s: name is not NUL-padded", name);
  }
  if (prev_name && std::strcmp(prev_name, name) >= 0) {
    return Status::Error(StatusCode::kBadModel,
                         "tensor table not sorted by name: %s comes after %s", name, prev_name);
  }

  TensorView t;
  t.name = name;
  const uint32_t dtype = load_u32(e + entry::kDtype);
  t.dtype = static_cast<DType>(dtype);
  t.ndim = load_u32(e + entry::kNdim);
  for (int i = 0; i < 4; ++i) t.shape[i] = load_u32(e + entry::kShape + 4 * i);
  const uint64_t offset = load_u64(e + entry::kOffset);
  t.bytes = load_u64(e + entry::kBytes);
  t.layout = load_u32(e + entry::kLayout);

  const uint64_t elem = dtype_size(t.dtype);
  if (elem == 0) {
    return Status::Error(StatusCode::kBadModel, "tensor %s: unknown dtype %u", name, dtype);
  }
  if (t.ndim > 4) {
    return Status::Error(StatusCode::kBadModel, "tensor %s: ndim %u, at most 4", name, t.ndim);
  }
  uint64_t expected_bytes = elem;
  for (uint32_t i = 0; i < 4; ++i) {
    if (i < t.ndim && t.shape[i] == 0) {
      return Status::Error(StatusCode::kBadModel, "tensor %s: dim %u is 0", name, i);
    }
    if (i >= t.ndim && t.shape[i] != 0) {
      return Status::Error(StatusCode::kBadModel, "tensor %s: unused dim %u is %u, must be 0",
                           name, i, t.shape[i]);
    }
    if (i < t.ndim) {
      if (expected_bytes > UINT64_MAX / t.shape[i]) {
        return Status::Error(StatusCode::kBadModel, "tensor %s: shape overflows 64 bits", name);
      }
      expected_bytes *= t.shape[i];
    }
  }
  LWIT_RETURN_IF_ERROR(layout_bytes(t, &expected_bytes));
  if (t.bytes != expected_bytes) {
    char shape[64];
    format_shape(t.shape, t.ndim, shape, sizeof(shape));
    return Status::Error(StatusCode::kBadModel,
                         "tensor %s: bytes is %llu, %s %s%s%s needs %llu", name,
                         static_cast<unsigned long long>(t.bytes), dtype_name(t.dtype), shape,
                         layout_is_padded(t.layout) ? " in layout " : "",
                         layout_is_padded(t.layout) ? layout_name(t.layout) : "",
                         static_cast<unsigned long long>(expected_bytes));
  }
  if (offset % kAlignment != 0) {
    return Status::Error(StatusCode::kBadModel, "tensor %s: offset %llu is not 64-aligned",
                         name, static_cast<unsigned long long>(offset));
  }
  if (offset < h.data_offset || offset > h.file_bytes || t.bytes > h.file_bytes - offset) {
    return Status::Error(StatusCode::kBadModel,
                         "tensor %s: data [%llu, +%llu) is outside the data section "
                         "[%llu, %llu)",
                         name, static_cast<unsigned long long>(offset),
                         static_cast<unsigned long long>(t.bytes),
                         static_cast<unsigned long long>(h.data_offset),
                         static_cast<unsigned long long>(h.file_bytes));
  }
  // Data regions follow table order (FORMAT.md), so comparing each start with the
  // previous end proves that no two tensors overlap, in one pass and without memory.
  if (offset < prev_end) {
    return Status::Error(StatusCode::kBadModel,
                         "tensor %s: data at %llu overlaps or precedes the previous tensor "
                         "%s (ends at %llu); data must follow table order",
                         name, static_cast<unsigned long long>(offset),
                         prev_name ? prev_name : "(none)",
                         static_cast<unsigned long long>(prev_end));
  }
  if (!all_zero(e + entry::kReservedBegin, kEntryBytes - entry::kReservedBegin)) {
    return Status::Error(StatusCode::kBadModel, "tensor %s: reserved bytes are not zero", name);
  }
  t.data = base + offset;
  *out = t;
  return Status::Ok();
}

}  // namespace

const char* layout_name(uint32_t layout) {
  switch (layout) {
    case kLayoutRowMajor: return "row-major";
    case kLayoutFcPanels: return "fc-panels-32";
    case kLayoutWinogradF4: return "winograd-f4";
    case kLayoutInt8Rows4: return "int8-rows4";
  }
  return "reserved";
}

const char* dtype_name(DType t) {
  switch (t) {
    case DType::kF32: return "f32";
    case DType::kI8: return "i8";
    case DType::kU8: return "u8";
    case DType::kI32: return "i32";
    case DType::kU32: return "u32";
    case DType::kI16: return "i16";
  }
  return "?";
}

std::size_t dtype_size(DType t) {
  switch (t) {
    case DType::kF32: return 4;
    case DType::kI8: return 1;
    case DType::kU8: return 1;
    case DType::kI32: return 4;
    case DType::kU32: return 4;
    case DType::kI16: return 2;
  }
  return 0;
}

int64_t TensorView::numel() const {
  int64_t n = 1;
  for (uint32_t i = 0; i < ndim && i < 4; ++i) n *= shape[i];
  return n;
}

Status ModelFile::open(const void* data, std::size_t size, const OpenOptions& options) {
  if (data == nullptr) return Status::Error(StatusCode::kInvalidArgument, "model buffer is null");
  if (reinterpret_cast<std::uintptr_t>(data) % kAlignment != 0) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "model buffer at %p is not 64-byte aligned; map the file (mmap is "
                         "page-aligned) or copy it into a 64-byte aligned buffer",
                         data);
  }
  if (!host_is_little_endian()) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "weights are used in place and are little-endian: this host is not");
  }
  const uint8_t* base = static_cast<const uint8_t*>(data);
  Header h{};
  LWIT_RETURN_IF_ERROR(check_header(base, size, &h));

  ModelFile next;
  next.base_ = base;
  next.size_ = size;
  LWIT_RETURN_IF_ERROR(check_meta(base + kMetaOffset, h.meta_crc, &next.meta_));

  const uint8_t* table = base + h.table_offset;
  const uint32_t table_crc = crc32(table, uint64_t{h.tensor_count} * kEntryBytes);
  if (table_crc != h.table_crc) {
    return Status::Error(StatusCode::kBadModel,
                         "tensor table checksum mismatch (stored 0x%08x, computed 0x%08x)",
                         h.table_crc, table_crc);
  }
  // Pass 1, the structure of every entry; pass 2, the bytes: zero padding between
  // tensors and the data checksums.
  const char* prev_name = nullptr;
  uint64_t prev_end = h.data_offset;
  for (uint32_t i = 0; i < h.tensor_count; ++i) {
    TensorView t;
    LWIT_RETURN_IF_ERROR(check_entry(base, h, i, prev_name, prev_end, &t));
    prev_name = t.name;
    prev_end = static_cast<uint64_t>(static_cast<const uint8_t*>(t.data) - base) + t.bytes;
  }
  prev_end = h.data_offset;
  for (uint32_t i = 0; i < h.tensor_count; ++i) {
    const uint8_t* e = table + uint64_t{i} * kEntryBytes;
    const char* name = reinterpret_cast<const char*>(e);
    const uint64_t offset = load_u64(e + entry::kOffset), bytes = load_u64(e + entry::kBytes);
    if (!all_zero(base + prev_end, offset - prev_end)) {
      return Status::Error(StatusCode::kBadModel,
                           "tensor %s: padding before its data is not zero", name);
    }
    if (options.verify_data_checksums) {
      const uint32_t stored_crc = load_u32(e + entry::kCrc);
      const uint32_t data_crc = crc32(base + offset, bytes);
      if (data_crc != stored_crc) {
        return Status::Error(StatusCode::kBadModel,
                             "tensor %s: data checksum mismatch (stored 0x%08x, computed "
                             "0x%08x)",
                             name, stored_crc, data_crc);
      }
    }
    LWIT_RETURN_IF_ERROR(weights_internal::check_quantization_values(
        name, static_cast<DType>(load_u32(e + 64)), base + offset, bytes));
    prev_end = offset + bytes;
  }
  if (!all_zero(base + prev_end, h.file_bytes - prev_end)) {
    return Status::Error(StatusCode::kBadModel, "padding after the last tensor is not zero");
  }
  next.count_ = h.tensor_count;
  next.table_ = table;
  LWIT_RETURN_IF_ERROR(next.bind_lists());
  *this = next;
  return Status::Ok();
}

TensorView ModelFile::tensor(uint32_t index) const {
  TensorView t;
  if (index >= count_) return t;
  const uint8_t* e = table_ + uint64_t{index} * kEntryBytes;
  t.name = reinterpret_cast<const char*>(e);
  t.dtype = static_cast<DType>(load_u32(e + entry::kDtype));
  t.ndim = load_u32(e + entry::kNdim);
  for (int i = 0; i < 4; ++i) t.shape[i] = load_u32(e + entry::kShape + 4 * i);
  t.data = base_ + load_u64(e + entry::kOffset);
  t.bytes = load_u64(e + entry::kBytes);
  t.layout = load_u32(e + entry::kLayout);
  return t;
}

bool ModelFile::find(const char* name, TensorView* out) const {
  if (name == nullptr) return false;
  uint32_t lo = 0, hi = count_;
  while (lo < hi) {
    const uint32_t mid = lo + (hi - lo) / 2;
    const int c = std::strcmp(reinterpret_cast<const char*>(table_ + uint64_t{mid} * kEntryBytes),
                              name);
    if (c == 0) {
      if (out) *out = tensor(mid);
      return true;
    }
    if (c < 0) {
      lo = mid + 1;
    } else {
      hi = mid;
    }
  }
  return false;
}

Status ModelFile::require(const char* name, DType dtype, std::initializer_list<uint32_t> shape,
                          TensorView* out, uint32_t layout) const {
  if (shape.size() > 4) {
    return Status::Error(StatusCode::kInvalidArgument, "tensor %s: %zu dims asked, at most 4",
                         name ? name : "(null)", shape.size());
  }
  TensorView t;
  if (!find(name, &t)) {
    return Status::Error(StatusCode::kBadModel, "tensor %s missing", name ? name : "(null)");
  }
  if (t.dtype != dtype) {
    return Status::Error(StatusCode::kBadModel, "tensor %s: dtype %s expected, file has %s", name,
                         dtype_name(dtype), dtype_name(t.dtype));
  }
  uint32_t want[4] = {0, 0, 0, 0};
  uint32_t want_ndim = 0;
  for (uint32_t dim : shape) want[want_ndim++] = dim;
  bool same = want_ndim == t.ndim;
  for (uint32_t i = 0; same && i < want_ndim; ++i) same = want[i] == t.shape[i];
  if (!same) {
    char expected[64], actual[64];
    format_shape(want, want_ndim, expected, sizeof(expected));
    format_shape(t.shape, t.ndim, actual, sizeof(actual));
    return Status::Error(StatusCode::kBadModel, "tensor %s: shape %s expected, file has %s", name,
                         expected, actual);
  }
  if (t.layout != layout) {
    return Status::Error(StatusCode::kBadModel, "tensor %s: layout %u (%s) expected, file has %u (%s)",
                         name, layout, layout_name(layout), t.layout, layout_name(t.layout));
  }
  if (out) *out = t;
  return Status::Ok();
}

}  // namespace lwit
