// The header and meta blocks of the weight file (weights/FORMAT.md): magic, version,
// checksums, section bounds, and the meta sizes against this build (lwit/sizes.h).
#include <cmath>
#include <cstdint>
#include <cstring>

#include "lwit/model_file.h"
#include "lwit/sizes.h"
#include "model_file_internal.h"

namespace lwit {
namespace weights_internal {
namespace {

constexpr uint32_t kVersion = 1;
constexpr uint64_t kHeaderBytes = file_layout::kHeaderBytes;
constexpr uint64_t kMetaBytes = file_layout::kMetaBlockBytes;
constexpr uint64_t kMetaUsedBytes = 120;  // fields; the rest is reserved (zero)
constexpr uint32_t kMaxTensors = 65536;
namespace header = file_layout::header;
constexpr uint64_t kHeaderReservedBegin = header::kReservedBegin, kHeaderCrcOffset = header::kHeaderCrc;

Status bad(const char* what) { return Status::Error(StatusCode::kBadModel, "%s", what); }

float load_f32(const uint8_t* p) {
  const uint32_t bits = load_u32(p);
  float f;
  std::memcpy(&f, &bits, sizeof(f));
  return f;
}

Header parse_header(const uint8_t* h) {
  Header x;
  x.version = load_u32(h + header::kVersion);
  x.header_bytes = load_u32(h + header::kHeaderBytesField);
  x.file_bytes = load_u64(h + header::kFileBytes);
  x.meta_offset = load_u64(h + header::kMetaOffset);
  x.meta_bytes = load_u32(h + header::kMetaBytes);
  x.tensor_count = load_u32(h + header::kTensorCount);
  x.table_offset = load_u64(h + header::kTableOffset);
  x.table_entry_bytes = load_u32(h + header::kTableEntryBytes);
  x.meta_crc = load_u32(h + header::kMetaCrc);
  x.data_offset = load_u64(h + header::kDataOffset);
  x.data_bytes = load_u64(h + header::kDataBytes);
  x.table_crc = load_u32(h + header::kTableCrc);
  x.header_crc = load_u32(h + kHeaderCrcOffset);
  return x;
}

}  // namespace

// Magic, version, header checksum, then the header's own fields and bounds.
Status check_header(const uint8_t* base, std::size_t size, Header* out) {
  if (size < kHeaderBytes) {
    return Status::Error(StatusCode::kBadModel,
                         "file is %zu bytes, shorter than the 128-byte header (truncated?)", size);
  }
  if (std::memcmp(base, "LWITMODL", 8) != 0) {
    return bad("not an lwit weight file (magic is not LWITMODL)");
  }
  const Header h = parse_header(base);
  if (h.version != kVersion) {
    return Status::Error(StatusCode::kBadModel, "version %u, this reader reads version %u",
                         h.version, kVersion);
  }
  if (h.header_bytes != kHeaderBytes) {
    return Status::Error(StatusCode::kBadModel, "header_bytes is %u, version 1 has 128",
                         h.header_bytes);
  }
  const uint32_t header_crc = crc32(base, kHeaderCrcOffset);
  if (header_crc != h.header_crc) {
    return Status::Error(StatusCode::kBadModel,
                         "header checksum mismatch (stored 0x%08x, computed 0x%08x)",
                         h.header_crc, header_crc);
  }
  if (!all_zero(base + kHeaderReservedBegin, kHeaderCrcOffset - kHeaderReservedBegin)) {
    return bad("header reserved bytes are not zero");
  }
  if (h.file_bytes != size) {
    return Status::Error(StatusCode::kBadModel,
                         "file_bytes is %llu but the buffer has %zu bytes (truncated?)",
                         static_cast<unsigned long long>(h.file_bytes), size);
  }
  if (h.meta_offset != kMetaOffset) {
    return Status::Error(StatusCode::kBadModel, "meta_offset is %llu, version 1 has 128",
                         static_cast<unsigned long long>(h.meta_offset));
  }
  if (h.meta_bytes != kMetaBytes) {
    return Status::Error(StatusCode::kBadModel, "meta_bytes is %u, version 1 has 256",
                         h.meta_bytes);
  }
  if (h.table_entry_bytes != kEntryBytes) {
    return Status::Error(StatusCode::kBadModel, "table_entry_bytes is %u, version 1 has 128",
                         h.table_entry_bytes);
  }
  if (h.tensor_count == 0 || h.tensor_count > kMaxTensors) {
    return Status::Error(StatusCode::kBadModel, "tensor_count is %u, must be 1..%u",
                         h.tensor_count, kMaxTensors);
  }
  const uint64_t meta_end = kMetaOffset + kMetaBytes;
  if (h.table_offset % kAlignment != 0 || h.table_offset < meta_end ||
      h.table_offset > h.file_bytes) {
    return Status::Error(StatusCode::kBadModel,
                         "table_offset %llu must be 64-aligned, >= %llu and inside the "
                         "%llu-byte file",
                         static_cast<unsigned long long>(h.table_offset),
                         static_cast<unsigned long long>(meta_end),
                         static_cast<unsigned long long>(h.file_bytes));
  }
  const uint64_t table_bytes = uint64_t{h.tensor_count} * kEntryBytes;
  if (table_bytes > h.file_bytes - h.table_offset) {
    return Status::Error(StatusCode::kBadModel,
                         "tensor table (%u entries at %llu) runs past the end of the "
                         "%llu-byte file",
                         h.tensor_count, static_cast<unsigned long long>(h.table_offset),
                         static_cast<unsigned long long>(h.file_bytes));
  }
  const uint64_t table_end = h.table_offset + table_bytes;
  if (h.data_offset % kAlignment != 0 || h.data_offset < table_end ||
      h.data_offset > h.file_bytes) {
    return Status::Error(StatusCode::kBadModel,
                         "data_offset %llu must be 64-aligned, >= the table end %llu and "
                         "inside the %llu-byte file",
                         static_cast<unsigned long long>(h.data_offset),
                         static_cast<unsigned long long>(table_end),
                         static_cast<unsigned long long>(h.file_bytes));
  }
  if (h.data_bytes != h.file_bytes - h.data_offset) {
    return Status::Error(StatusCode::kBadModel,
                         "data_bytes is %llu, data_offset + data_bytes must be file_bytes "
                         "(%llu)",
                         static_cast<unsigned long long>(h.data_bytes),
                         static_cast<unsigned long long>(h.file_bytes));
  }
  // Gaps between sections are zero, so that no byte of the file goes unchecked.
  if (!all_zero(base + meta_end, h.table_offset - meta_end) ||
      !all_zero(base + table_end, h.data_offset - table_end)) {
    return bad("padding between the meta, table and data sections is not zero");
  }
  *out = h;
  return Status::Ok();
}

Status check_meta(const uint8_t* m, uint32_t stored_crc, ModelMeta* out) {
  const uint32_t meta_crc = crc32(m, kMetaBytes);
  if (meta_crc != stored_crc) {
    return Status::Error(StatusCode::kBadModel,
                         "meta checksum mismatch (stored 0x%08x, computed 0x%08x)", stored_crc,
                         meta_crc);
  }
  if (!all_zero(m + kMetaUsedBytes, kMetaBytes - kMetaUsedBytes)) {
    return bad("meta reserved bytes are not zero");
  }
  ModelMeta meta;
  uint32_t* const u32_fields[] = {&meta.d,  &meta.N,    &meta.K,    &meta.F, &meta.E,
                                  &meta.H,  &meta.W,    &meta.C,    &meta.NA, &meta.NO,
                                  &meta.Lmax, &meta.Tmax, &meta.V, &meta.pad,
                                  &meta.rpn_pre_nms_top_n, &meta.rpn_post_nms_top_n};
  for (int i = 0; i < 16; ++i) *u32_fields[i] = load_u32(m + 4 * i);
  float* const f32_fields[] = {&meta.rpn_nms_thresh, &meta.rpn_score_thresh,
                               &meta.box_score_thresh, &meta.box_nms_thresh,
                               &meta.mask_thresh, &meta.bn_eps,
                               &meta.image_mean[0], &meta.image_mean[1], &meta.image_mean[2],
                               &meta.image_std[0], &meta.image_std[1], &meta.image_std[2]};
  for (int i = 0; i < 12; ++i) *f32_fields[i] = load_f32(m + 64 + 4 * i);
  meta.quantization = load_u32(m + 112);
  meta.contents = load_u32(m + 116);

  // The sizes of this build (lwit/sizes.h), named as in FORMAT.md.
  struct SizeField {
    const char* name;
    uint32_t value;
    int expected;
  };
  const SizeField sizes[] = {
      {"d", meta.d, kD},       {"N", meta.N, kN},         {"K", meta.K, kK},
      {"F", meta.F, kF},       {"E", meta.E, kE},         {"H", meta.H, kH},
      {"W", meta.W, kW},       {"C", meta.C, kC},         {"N_A", meta.NA, kNA},
      {"N_O", meta.NO, kNO},   {"L_max", meta.Lmax, kLMax}, {"T_max", meta.Tmax, kTMax},
      {"pad", meta.pad, kPad}};
  for (const SizeField& f : sizes) {
    if (f.value != static_cast<uint32_t>(f.expected)) {
      return Status::Error(StatusCode::kSizeMismatch, "meta field %s is %u, this build needs %d",
                           f.name, f.value, f.expected);
    }
  }
  if (meta.V == 0 || meta.V > INT32_MAX) {
    return Status::Error(StatusCode::kBadModel, "meta field V is %u, must be 1..%d", meta.V,
                         INT32_MAX);
  }
  if (meta.rpn_pre_nms_top_n == 0 || meta.rpn_post_nms_top_n == 0) {
    return bad("meta fields rpn_pre_nms_top_n and rpn_post_nms_top_n must be >= 1");
  }
  struct UnitField {
    const char* name;
    float value;
  };
  const UnitField thresholds[] = {{"rpn_nms_thresh", meta.rpn_nms_thresh},
                                  {"rpn_score_thresh", meta.rpn_score_thresh},
                                  {"box_score_thresh", meta.box_score_thresh},
                                  {"box_nms_thresh", meta.box_nms_thresh},
                                  {"mask_thresh", meta.mask_thresh}};
  for (const UnitField& f : thresholds) {
    if (!(f.value >= 0.0f && f.value <= 1.0f)) {  // also refuses NaN
      return Status::Error(StatusCode::kBadModel, "meta field %s is %g, must be in [0, 1]",
                           f.name, static_cast<double>(f.value));
    }
  }
  if (!(meta.bn_eps >= 0.0f && std::isfinite(meta.bn_eps))) {
    return Status::Error(StatusCode::kBadModel, "meta field bn_eps is %g, must be >= 0",
                         static_cast<double>(meta.bn_eps));
  }
  for (int c = 0; c < 3; ++c) {
    if (!std::isfinite(meta.image_mean[c]) ||
        !(meta.image_std[c] > 0.0f && std::isfinite(meta.image_std[c]))) {
      return Status::Error(StatusCode::kBadModel,
                           "meta image_mean/image_std channel %d is %g/%g: must be finite, "
                           "std > 0",
                           c, static_cast<double>(meta.image_mean[c]),
                           static_cast<double>(meta.image_std[c]));
    }
  }
  if (meta.quantization > 1) {
    return Status::Error(StatusCode::kBadModel,
                         "meta field quantization is %u, must be 0 (fp32) or 1 (int8)",
                         meta.quantization);
  }
  if (meta.contents & ~3u) {
    return Status::Error(StatusCode::kBadModel,
                         "meta field contents is 0x%x, only bits 0 (detector) and 1 (policy) "
                         "are defined",
                         meta.contents);
  }
  *out = meta;
  return Status::Ok();
}

}  // namespace weights_internal
}  // namespace lwit
