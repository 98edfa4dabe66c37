// Reader of the lwit weight file (weights/FORMAT.md), used in place.
//
// ModelFile::open validates the whole buffer (structure, bounds, overlaps, alignment,
// dtypes, sizes against this build, string lists, checksums) and then only keeps
// pointers into it: the caller keeps the buffer (an mmap, flash, or memory) alive and
// unchanged while the ModelFile and anything bound from it are used.
// Never allocates, never throws; every error names the field or tensor at fault.
#pragma once

#include <cstddef>
#include <cstdint>
#include <initializer_list>

#include "lwit/export.h"
#include "lwit/status.h"

namespace lwit {

enum class DType : uint32_t { kF32 = 0, kI8 = 1, kU8 = 2, kI32 = 3, kU32 = 4, kI16 = 5 };
LWIT_API const char* dtype_name(DType t);  // "f32", ...; "?" for an unknown value
LWIT_API std::size_t dtype_size(DType t);  // 0 for an unknown value

// Tensor layouts (the entry's `layout` field, FORMAT.md "Layouts"). The shape is always the
// logical one; the layout says how its elements are stored.
constexpr uint32_t kLayoutRowMajor = 0;  // exactly as in PyTorch
// A 2-D [out, in] tensor (an FC weight) as panels of kFcPanelRows rows, each stored [in]
// [kFcPanelRows] (k-major: the panel transposed), panels one after another, the last one
// zero-padded: element (o, i) at ((o / 32) * in + i) * 32 + o % 32; bytes =
// ceil(out / 32) * 32 * in * dtype size. The B operand of gemm_prepacked_b (kernels/gemm.h).
constexpr uint32_t kLayoutFcPanels = 1;
constexpr uint32_t kFcPanelRows = 32;
// An f32 3x3 conv weight [out, in, 3, 3] as its Winograd F(4x4, 3x3) transform U = G g G^T:
// exactly what winograd_transform_weights(kWinogradTileF4, in, out, w, u) writes
// (kernels/winograd_conv3x3.h): kWinogradF4Points planes [out][in] (point xi = 6 r + c of
// U), each followed by kWinogradF4PointPad zero floats; bytes = 36 * (out * in + 16) * 4.
// Stored as a companion `<conv>.weight_wf4` of the row-major `<conv>.weight` (FORMAT.md).
constexpr uint32_t kLayoutWinogradF4 = 2;
constexpr uint32_t kWinogradF4Points = 36;
constexpr uint32_t kWinogradF4PointPad = 16;
// An int8 weight (i8, ndim >= 2: [out, in] or [out, in, kh, kw]) as out rows of K = the
// product of the other dims, each row zero-padded to a multiple of 4 bytes: element (o, k)
// at o * round_up(K, 4) + k; bytes = out * round_up(K, 4). The W operand of the int8 GEMM
// (kernels/int8/int8_gemm.h), read in place.
constexpr uint32_t kLayoutInt8Rows4 = 4;
// "row-major", "fc-panels-32", "winograd-f4", "int8-rows4"; "reserved" otherwise
LWIT_API const char* layout_name(uint32_t layout);

struct LWIT_API TensorView {
  const char* name = nullptr;  // NUL-terminated, inside the file
  DType dtype = DType::kF32;
  uint32_t ndim = 0;
  uint32_t shape[4] = {0, 0, 0, 0};
  uint32_t layout = 0;          // kLayoutRowMajor, kLayoutFcPanels, kLayoutWinogradF4, ... (FORMAT.md)
  const void* data = nullptr;   // 64-byte aligned, inside the file
  uint64_t bytes = 0;           // as stored: numel x dtype size, or the layout's padded size

  int64_t numel() const;  // 1 for ndim 0
  const float* f32() const { return static_cast<const float*>(data); }
  const int8_t* i8() const { return static_cast<const int8_t*>(data); }
  const uint8_t* u8() const { return static_cast<const uint8_t*>(data); }
  const int32_t* i32() const { return static_cast<const int32_t*>(data); }
  const uint32_t* u32() const { return static_cast<const uint32_t*>(data); }
  const int16_t* i16() const { return static_cast<const int16_t*>(data); }
};

// A list of strings stored in the file (not NUL-terminated: use ptr + len).
struct StringList {
  uint32_t count = 0;
  const uint32_t* offsets = nullptr;  // count + 1, offsets[0] = 0, non-decreasing
  const char* bytes = nullptr;
  const char* str(uint32_t i) const { return bytes + offsets[i]; }
  uint32_t len(uint32_t i) const { return offsets[i + 1] - offsets[i]; }
};

struct ModelMeta {
  uint32_t d, N, K, F, E, H, W, C, NA, NO, Lmax, Tmax, V, pad;
  uint32_t rpn_pre_nms_top_n, rpn_post_nms_top_n;
  float rpn_nms_thresh, rpn_score_thresh, box_score_thresh, box_nms_thresh, mask_thresh;
  float bn_eps;
  float image_mean[3], image_std[3];
  uint32_t quantization;  // 0 fp32, 1 int8
  uint32_t contents;      // bit 0 detector, bit 1 policy
};

struct OpenOptions {
  // Verify every tensor's CRC-32 (reads the whole file once). Turning it off only
  // skips the data checksums; the structure, the string lists and the zero padding
  // are always checked.
  bool verify_data_checksums = true;
};

class LWIT_API ModelFile {
 public:
  // data must be 64-byte aligned (mmap gives page alignment) and size the exact file
  // size. On failure returns the reason and leaves *this as it was.
  Status open(const void* data, std::size_t size, const OpenOptions& options = OpenOptions());

  bool is_open() const { return base_ != nullptr; }
  const void* data() const { return base_; }
  std::size_t size() const { return size_; }
  const ModelMeta& meta() const { return meta_; }
  uint32_t tensor_count() const { return count_; }
  TensorView tensor(uint32_t index) const;  // empty view when index >= tensor_count()

  // Binary search by name; false when absent.
  bool find(const char* name, TensorView* out) const;

  // find + check dtype, exact shape and layout; the error names the tensor and what
  // differs, e.g. "tensor policy.adec.out.weight: shape [13,512] expected, file has
  // [12,512]", "tensor detector.x missing" or "tensor detector.y: layout 1 (fc-panels-32)
  // expected, file has 0 (row-major)". out may be null (presence check).
  Status require(const char* name, DType dtype, std::initializer_list<uint32_t> shape,
                 TensorView* out, uint32_t layout = 0) const;

  // `meta.<list>` + `meta.<list>.offsets` (the standard lists are validated at open;
  // any other list is validated here).
  Status strings(const char* list, StringList* out) const;

  // The lists validated at open: meta.class_names (C), meta.action_names (N_A + 1),
  // meta.view_names (K), meta.vocab (V), meta.action_kinds (N_A + 1 values: 0 nav,
  // 1 manip, 2 virtual = COMPLETE only).
  const StringList& class_names() const { return class_names_; }
  const StringList& action_names() const { return action_names_; }
  const StringList& view_names() const { return view_names_; }
  const StringList& vocab() const { return vocab_; }
  const uint8_t* action_kinds() const { return action_kinds_; }

  // Index of `word` (len bytes) in the vocabulary via meta.vocab.sorted, or -1.
  int32_t vocab_index(const char* word, uint32_t len) const;

 private:
  // Binds and validates the standard lists (model_file_lists.cpp); open's last step.
  Status bind_lists();

  const uint8_t* base_ = nullptr;
  std::size_t size_ = 0;
  uint32_t count_ = 0;
  const uint8_t* table_ = nullptr;
  ModelMeta meta_{};
  StringList class_names_{};
  StringList action_names_{};
  StringList view_names_{};
  StringList vocab_{};
  const uint8_t* action_kinds_ = nullptr;
  const uint32_t* vocab_sorted_ = nullptr;
};

// CRC-32 (IEEE, as zlib.crc32). crc = previous value for incremental use (0 to start).
// Portable slicing-by-8.
LWIT_API uint32_t crc32(const void* data, std::size_t bytes, uint32_t crc = 0);

}  // namespace lwit
