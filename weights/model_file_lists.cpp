// The string lists of the weight file (FORMAT.md, "Names"): class, action and view
// names, action kinds, and the vocabulary with its sorted index, validated at open and
// then read in place.
#include <cstdio>
#include <cstring>

#include "lwit/model_file.h"
#include "lwit/sizes.h"
#include "model_file_internal.h"

namespace lwit {
namespace {

using weights_internal::format_shape;

// Values of meta.action_kinds (FORMAT.md).
constexpr uint8_t kKindNav = 0, kKindManip = 1, kKindVirtual = 2;

// Byte order of (a, alen) vs (b, blen), as Python compares bytes.
int compare_bytes(const char* a, uint32_t alen, const char* b, uint32_t blen) {
  const uint32_t n = alen < blen ? alen : blen;
  const int c = n ? std::memcmp(a, b, n) : 0;
  if (c != 0) return c;
  return alen < blen ? -1 : (alen > blen ? 1 : 0);
}

// A string of the file made printable for a message: printable ASCII as is, any other
// byte (a newline, a NUL, UTF-8) as \xNN, cut with "..." where it would pass 60 bytes.
// A message is one line whatever the file holds.
struct Printable {
  char text[64 + 4];
  Printable(const char* s, uint32_t n) {
    std::size_t o = 0;
    for (uint32_t i = 0; i < n; ++i) {
      const unsigned char c = static_cast<unsigned char>(s[i]);
      const bool plain = c >= 0x20 && c < 0x7f && c != '\\';
      if (o + (plain ? 1 : 4) > 60) {
        std::memcpy(text + o, "...", 3);
        o += 3;
        break;
      }
      if (plain) {
        text[o++] = static_cast<char>(c);
      } else {
        std::snprintf(text + o, 5, "\\x%02x", c);
        o += 4;
      }
    }
    text[o] = '\0';
  }
};

Status check_1d(const TensorView& t, DType dtype) {
  if (t.dtype != dtype || t.ndim != 1) {
    char shape[64];
    format_shape(t.shape, t.ndim, shape, sizeof(shape));
    return Status::Error(StatusCode::kBadModel, "tensor %s: must be %s [n], file has %s %s",
                         t.name, dtype_name(dtype), dtype_name(t.dtype), shape);
  }
  return Status::Ok();
}

// meta.<list> + meta.<list>.offsets. expected_count < 0: any count; size_name names the
// meta size it must match.
Status load_list(const ModelFile& file, const char* list, int64_t expected_count,
                 const char* size_name, StringList* out) {
  char blob_name[weights_internal::kNameBytes], offsets_name[weights_internal::kNameBytes];
  const int n1 = std::snprintf(blob_name, sizeof(blob_name), "meta.%s", list);
  const int n2 = std::snprintf(offsets_name, sizeof(offsets_name), "meta.%s.offsets", list);
  if (n1 < 0 || n2 < 0 || n2 >= static_cast<int>(sizeof(offsets_name))) {
    return Status::Error(StatusCode::kInvalidArgument, "string list name '%s' is too long",
                         list);
  }
  TensorView blob, offsets;
  if (!file.find(blob_name, &blob)) {
    return Status::Error(StatusCode::kBadModel, "string list %s missing", blob_name);
  }
  if (!file.find(offsets_name, &offsets)) {
    return Status::Error(StatusCode::kBadModel, "string list %s missing", offsets_name);
  }
  LWIT_RETURN_IF_ERROR(check_1d(blob, DType::kU8));
  LWIT_RETURN_IF_ERROR(check_1d(offsets, DType::kU32));
  const uint32_t count = offsets.shape[0] - 1;
  if (expected_count >= 0 && count != expected_count) {
    return Status::Error(StatusCode::kBadModel, "%s holds %u strings, %s needs %lld",
                         blob_name, count, size_name, static_cast<long long>(expected_count));
  }
  const uint32_t* off = offsets.u32();
  if (off[0] != 0) {
    return Status::Error(StatusCode::kBadModel, "%s[0] is %u, must be 0", offsets_name, off[0]);
  }
  for (uint32_t i = 0; i < count; ++i) {
    if (off[i + 1] < off[i]) {
      return Status::Error(StatusCode::kBadModel, "%s[%u] is %u, less than [%u] = %u",
                           offsets_name, i + 1, off[i + 1], i, off[i]);
    }
  }
  if (off[count] != blob.bytes) {
    return Status::Error(StatusCode::kBadModel, "%s ends at %u, %s has %llu bytes", offsets_name,
                         off[count], blob_name, static_cast<unsigned long long>(blob.bytes));
  }
  out->count = count;
  out->offsets = off;
  out->bytes = static_cast<const char*>(blob.data);
  return Status::Ok();
}

bool equals(const StringList& l, uint32_t i, const char* s) {
  const std::size_t n = std::strlen(s);
  return l.len(i) == n && std::memcmp(l.str(i), s, n) == 0;
}

Status check_action_kinds(const ModelFile& file, const StringList& names, const uint8_t** out) {
  TensorView kinds;
  LWIT_RETURN_IF_ERROR(file.require("meta.action_kinds", DType::kU8, {kActions}, &kinds));
  const uint8_t* k = kinds.u8();
  for (uint32_t i = 0; i < static_cast<uint32_t>(kNA); ++i) {
    if (k[i] != kKindNav && k[i] != kKindManip) {
      return Status::Error(StatusCode::kBadModel,
                           "meta.action_kinds[%u] (%s) is %u, must be 0 (nav) or 1 (manip)", i,
                           Printable(names.str(i), names.len(i)).text, k[i]);
    }
  }
  if (k[kComplete] != kKindVirtual) {
    return Status::Error(StatusCode::kBadModel,
                         "meta.action_kinds[%d] (COMPLETE) is %u, must be 2 (virtual)", kComplete,
                         k[kComplete]);
  }
  *out = k;
  return Status::Ok();
}

// meta.vocab.sorted must list every word index once, in increasing byte order of the
// words. Strictly increasing words along the order, with every index < V, proves it is
// a permutation (and that the words are distinct) without any memory.
Status check_vocab_sorted(const ModelFile& file, const StringList& vocab,
                          const uint32_t** out) {
  TensorView sorted;
  LWIT_RETURN_IF_ERROR(file.require("meta.vocab.sorted", DType::kU32, {vocab.count}, &sorted));
  const uint32_t* s = sorted.u32();
  for (uint32_t k = 0; k < vocab.count; ++k) {
    if (s[k] >= vocab.count) {
      return Status::Error(StatusCode::kBadModel,
                           "meta.vocab.sorted[%u] is %u, the vocabulary has %u words", k, s[k],
                           vocab.count);
    }
    if (k == 0) continue;
    const uint32_t a = s[k - 1], b = s[k];
    const int c = compare_bytes(vocab.str(a), vocab.len(a), vocab.str(b), vocab.len(b));
    if (c < 0) continue;
    if (a == b) {
      return Status::Error(StatusCode::kBadModel, "meta.vocab.sorted repeats index %u at %u", a,
                           k);
    }
    if (c == 0) {
      return Status::Error(StatusCode::kBadModel,
                           "meta.vocab: word '%s' appears twice (indices %u and %u)",
                           Printable(vocab.str(a), vocab.len(a)).text, a, b);
    }
    return Status::Error(StatusCode::kBadModel,
                         "meta.vocab.sorted is not in byte order at position %u", k);
  }
  *out = s;
  return Status::Ok();
}

}  // namespace

Status ModelFile::bind_lists() {
  LWIT_RETURN_IF_ERROR(load_list(*this, "class_names", kC, "this build (C)", &class_names_));
  LWIT_RETURN_IF_ERROR(load_list(*this, "action_names", kActions, "this build (N_A + 1)", &action_names_));
  if (!equals(action_names_, kComplete, "COMPLETE")) {
    return Status::Error(StatusCode::kBadModel, "meta.action_names[%d] is '%s', must be COMPLETE",
                         kComplete,
                         Printable(action_names_.str(kComplete), action_names_.len(kComplete)).text);
  }
  LWIT_RETURN_IF_ERROR(check_action_kinds(*this, action_names_, &action_kinds_));
  LWIT_RETURN_IF_ERROR(load_list(*this, "view_names", kK, "this build (K)", &view_names_));
  // SPEC section 1 fixes the view order; the names make a file's order explicit.
  const char* const kViewNames[kK] = {"center", "left", "right", "up", "down"};
  for (uint32_t k = 0; k < static_cast<uint32_t>(kK); ++k) {
    if (!equals(view_names_, k, kViewNames[k])) {
      return Status::Error(StatusCode::kBadModel, "meta.view_names[%u] is '%s', must be %s", k,
                           Printable(view_names_.str(k), view_names_.len(k)).text, kViewNames[k]);
    }
  }
  LWIT_RETURN_IF_ERROR(load_list(*this, "vocab", meta_.V, "meta field V", &vocab_));
  return check_vocab_sorted(*this, vocab_, &vocab_sorted_);
}

Status ModelFile::strings(const char* list, StringList* out) const {
  if (!is_open()) return Status::Error(StatusCode::kInvalidArgument, "no model file is open");
  if (list == nullptr) return Status::Error(StatusCode::kInvalidArgument, "list name is null");
  StringList l;
  LWIT_RETURN_IF_ERROR(load_list(*this, list, -1, "", &l));
  if (out) *out = l;
  return Status::Ok();
}

int32_t ModelFile::vocab_index(const char* word, uint32_t len) const {
  if (vocab_sorted_ == nullptr || (word == nullptr && len > 0)) return -1;
  uint32_t lo = 0, hi = vocab_.count;
  while (lo < hi) {
    const uint32_t mid = lo + (hi - lo) / 2;
    const uint32_t w = vocab_sorted_[mid];
    const int c = compare_bytes(vocab_.str(w), vocab_.len(w), word, len);
    if (c == 0) return static_cast<int32_t>(w);
    if (c < 0) {
      lo = mid + 1;
    } else {
      hi = mid;
    }
  }
  return -1;
}

}  // namespace lwit
