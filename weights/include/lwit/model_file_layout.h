// Byte offsets of the weight file's fixed fields (weights/FORMAT.md, the tables "Header" and
// "Tensor table"), for the reader and for tools and tests that build or patch files: each
// offset is written here once.
#pragma once

#include <cstdint>

namespace lwit {
namespace file_layout {

constexpr uint64_t kHeaderBytes = 128;
namespace header {
constexpr uint64_t kMagic = 0;               // char[8]
constexpr uint64_t kVersion = 8;             // u32
constexpr uint64_t kHeaderBytesField = 12;   // u32
constexpr uint64_t kFileBytes = 16;          // u64
constexpr uint64_t kMetaOffset = 24;         // u64
constexpr uint64_t kMetaBytes = 32;          // u32
constexpr uint64_t kTensorCount = 36;        // u32
constexpr uint64_t kTableOffset = 40;        // u64
constexpr uint64_t kTableEntryBytes = 48;    // u32
constexpr uint64_t kMetaCrc = 52;            // u32
constexpr uint64_t kDataOffset = 56;         // u64
constexpr uint64_t kDataBytes = 64;          // u64
constexpr uint64_t kTableCrc = 72;           // u32
constexpr uint64_t kReservedBegin = 76;      // u8[48], zero
constexpr uint64_t kHeaderCrc = 124;         // u32: CRC-32 of bytes [0, kHeaderCrc)
}  // namespace header

constexpr uint64_t kMetaAt = 128;            // the meta block's offset
constexpr uint64_t kMetaBlockBytes = 256;

constexpr uint64_t kEntryBytes = 128;        // one tensor-table entry
namespace entry {
constexpr uint64_t kName = 0;                // char[64], NUL-padded
constexpr uint64_t kNameBytes = 64;
constexpr uint64_t kDtype = 64;              // u32
constexpr uint64_t kNdim = 68;               // u32
constexpr uint64_t kShape = 72;              // u32[4]
constexpr uint64_t kOffset = 88;             // u64
constexpr uint64_t kBytes = 96;              // u64
constexpr uint64_t kCrc = 104;               // u32
constexpr uint64_t kLayout = 108;            // u32
constexpr uint64_t kReservedBegin = 112;     // u8[16], zero
}  // namespace entry

}  // namespace file_layout
}  // namespace lwit
