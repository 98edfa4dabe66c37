#include "npy.h"

#include <cctype>
#include <cstdio>
#include <cstring>
#include <limits>
#include <utility>

#include "file_util.h"
#include "text.h"

namespace lwit_io {
namespace {

bool host_is_little_endian() {
  const uint16_t probe = 1;
  uint8_t first;
  std::memcpy(&first, &probe, 1);
  return first == 1;
}

// Reverses each item's bytes in place (only needed on big-endian hosts).
void swap_items(uint8_t* data, std::size_t items, std::size_t item_size) {
  for (std::size_t i = 0; i < items; ++i) {
    uint8_t* p = data + i * item_size;
    for (std::size_t a = 0, b = item_size - 1; a < b; ++a, --b) std::swap(p[a], p[b]);
  }
}

// The header is a Python dict literal, e.g.
//   {'descr': '<f4', 'fortran_order': False, 'shape': (3, 4), }
// This parser accepts exactly that grammar: string keys; string, bool or int-tuple values.
class HeaderParser {
 public:
  HeaderParser(const std::string& text) : s_(text) {}

  bool parse(std::string* descr, bool* fortran, std::vector<int64_t>* shape, std::string* why) {
    bool have_descr = false, have_fortran = false, have_shape = false;
    if (!expect('{', why)) return false;
    while (true) {
      skip_space();
      if (peek() == '}') { ++i_; break; }
      std::string key;
      if (!parse_string(&key, why) || !expect(':', why)) return false;
      skip_space();
      if (key == "descr") {
        if (!parse_string(descr, why)) return false;
        have_descr = true;
      } else if (key == "fortran_order") {
        if (!parse_bool(fortran, why)) return false;
        have_fortran = true;
      } else if (key == "shape") {
        if (!parse_shape(shape, why)) return false;
        have_shape = true;
      } else {
        *why = "unknown header key " + quoted(key);
        return false;
      }
      skip_space();
      if (peek() == ',') { ++i_; continue; }
      if (peek() == '}') { ++i_; break; }
      *why = "expected ',' or '}' in the header at byte " + std::to_string(i_);
      return false;
    }
    if (!have_descr || !have_fortran || !have_shape) {
      *why = std::string("header lacks '") +
             (!have_descr ? "descr" : !have_fortran ? "fortran_order" : "shape") + "'";
      return false;
    }
    return true;
  }

 private:
  char peek() const { return i_ < s_.size() ? s_[i_] : '\0'; }
  void skip_space() {
    while (i_ < s_.size() && std::isspace(static_cast<unsigned char>(s_[i_]))) ++i_;
  }
  bool expect(char c, std::string* why) {
    skip_space();
    if (peek() != c) {
      *why = std::string("expected '") + c + "' in the header at byte " + std::to_string(i_);
      return false;
    }
    ++i_;
    return true;
  }
  bool parse_string(std::string* out, std::string* why) {
    skip_space();
    const char quote = peek();
    if (quote != '\'' && quote != '"') {
      *why = "expected a quoted string in the header at byte " + std::to_string(i_);
      return false;
    }
    const std::size_t end = s_.find(quote, i_ + 1);
    if (end == std::string::npos) {
      *why = "unterminated string in the header";
      return false;
    }
    *out = s_.substr(i_ + 1, end - i_ - 1);
    i_ = end + 1;
    return true;
  }
  bool parse_bool(bool* out, std::string* why) {
    if (s_.compare(i_, 4, "True") == 0) { *out = true; i_ += 4; return true; }
    if (s_.compare(i_, 5, "False") == 0) { *out = false; i_ += 5; return true; }
    *why = "expected True or False for 'fortran_order'";
    return false;
  }
  bool parse_shape(std::vector<int64_t>* shape, std::string* why) {
    shape->clear();
    if (!expect('(', why)) return false;
    while (true) {
      skip_space();
      if (peek() == ')') { ++i_; return true; }
      if (!std::isdigit(static_cast<unsigned char>(peek()))) {
        *why = "expected a non-negative integer in 'shape' at byte " + std::to_string(i_);
        return false;
      }
      int64_t dim = 0;
      while (std::isdigit(static_cast<unsigned char>(peek()))) {
        if (dim > (std::numeric_limits<int64_t>::max() - 9) / 10) {
          *why = "a dimension in 'shape' is too large";
          return false;
        }
        dim = dim * 10 + (s_[i_++] - '0');
      }
      shape->push_back(dim);
      skip_space();
      if (peek() == ',') { ++i_; continue; }
      if (peek() == ')') { ++i_; return true; }
      *why = "expected ',' or ')' in 'shape' at byte " + std::to_string(i_);
      return false;
    }
  }

  const std::string& s_;
  std::size_t i_ = 0;
};

bool dtype_from_descr(const std::string& descr, NpyDType* out) {
  // '<' little-endian, '|' not applicable (1-byte types); '=' native is accepted on LE hosts.
  const bool le = host_is_little_endian();
  if (descr == "<f4" || (le && descr == "=f4")) { *out = NpyDType::kF32; return true; }
  if (descr == "<i8" || (le && descr == "=i8")) { *out = NpyDType::kI64; return true; }
  if (descr == "<i4" || (le && descr == "=i4")) { *out = NpyDType::kI32; return true; }
  if (descr == "|u1" || descr == "<u1" || descr == "=u1") { *out = NpyDType::kU8; return true; }
  return false;
}

const char* descr_of(NpyDType t) {
  switch (t) {
    case NpyDType::kF32: return "<f4";
    case NpyDType::kI64: return "<i8";
    case NpyDType::kI32: return "<i4";
    case NpyDType::kU8: return "|u1";
  }
  return "?";
}

uint32_t read_le(const uint8_t* p, int bytes) {
  uint32_t v = 0;
  for (int i = bytes - 1; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}

}  // namespace

const char* npy_dtype_name(NpyDType t) {
  switch (t) {
    case NpyDType::kF32: return "float32";
    case NpyDType::kI64: return "int64";
    case NpyDType::kI32: return "int32";
    case NpyDType::kU8: return "uint8";
  }
  return "?";
}

std::size_t npy_dtype_size(NpyDType t) {
  switch (t) {
    case NpyDType::kF32: return 4;
    case NpyDType::kI64: return 8;
    case NpyDType::kI32: return 4;
    case NpyDType::kU8: return 1;
  }
  return 0;
}

int64_t NpyArray::numel() const {
  int64_t n = 1;
  for (int64_t d : shape) n *= d;
  return n;
}

const float* NpyArray::f32() const {
  return dtype == NpyDType::kF32 ? reinterpret_cast<const float*>(bytes.data()) : nullptr;
}
const int64_t* NpyArray::i64() const {
  return dtype == NpyDType::kI64 ? reinterpret_cast<const int64_t*>(bytes.data()) : nullptr;
}
const int32_t* NpyArray::i32() const {
  return dtype == NpyDType::kI32 ? reinterpret_cast<const int32_t*>(bytes.data()) : nullptr;
}
const uint8_t* NpyArray::u8() const {
  return dtype == NpyDType::kU8 ? bytes.data() : nullptr;
}

std::string NpyArray::shape_string() const {
  std::string s = "(";
  for (std::size_t i = 0; i < shape.size(); ++i) {
    if (i) s += ", ";
    s += std::to_string(shape[i]);
  }
  if (shape.size() == 1) s += ",";
  return s + ")";
}

bool parse_npy(const uint8_t* data, std::size_t size, const std::string& name, NpyArray* out,
               std::string* error) {
  auto fail = [&](const std::string& why) {
    *error = name + ": " + why;
    return false;
  };
  static const uint8_t kMagic[6] = {0x93, 'N', 'U', 'M', 'P', 'Y'};
  if (size < 6 || std::memcmp(data, kMagic, 6) != 0) return fail("not a .npy file (bad magic)");
  if (size < 8) return fail("truncated header");
  const int major = data[6];
  if (major < 1 || major > 3) return fail("unsupported .npy version " + std::to_string(major));
  const std::size_t len_bytes = major == 1 ? 2 : 4;
  const std::size_t prefix = 8 + len_bytes;
  if (size < prefix) return fail("truncated header");
  const std::size_t header_len = read_le(data + 8, static_cast<int>(len_bytes));
  if (header_len > size - prefix) return fail("truncated header");
  const std::string header(reinterpret_cast<const char*>(data + prefix), header_len);

  std::string descr, why;
  bool fortran = false;
  std::vector<int64_t> shape;
  if (!HeaderParser(header).parse(&descr, &fortran, &shape, &why)) return fail("bad header: " + why);
  NpyDType dtype;
  if (!dtype_from_descr(descr, &dtype)) {
    return fail("unsupported dtype " + quoted(descr) +
                " (expected little-endian float32 <f4, int64 <i8, int32 <i4 or uint8 |u1)");
  }
  if (fortran) return fail("Fortran-order arrays are not supported (save in C order)");

  const std::size_t item = npy_dtype_size(dtype);
  // numel x item must fit in int64 at every prefix of the shape (numel() multiplies in order).
  uint64_t numel = 1;
  for (int64_t d : shape) {
    if (d != 0 && numel > std::numeric_limits<int64_t>::max() / item / static_cast<uint64_t>(d)) {
      return fail("shape is too large");
    }
    numel *= static_cast<uint64_t>(d);
  }
  const uint64_t payload = numel * item;
  const std::size_t have = size - prefix - header_len;
  out->dtype = dtype;
  out->shape = shape;
  if (have < payload) {
    return fail("truncated data: shape " + out->shape_string() + " of " + npy_dtype_name(dtype) +
                " needs " + std::to_string(payload) + " bytes, file has " + std::to_string(have));
  }
  if (have > payload) {
    return fail(std::to_string(have - payload) + " unexpected bytes after the data of shape " +
                out->shape_string());
  }
  out->bytes.assign(data + prefix + header_len, data + prefix + header_len + payload);
  if (!host_is_little_endian() && item > 1) swap_items(out->bytes.data(), numel, item);
  return true;
}

bool read_npy(const std::string& path, NpyArray* out, std::string* error, const ReadLimit& limit) {
  std::vector<uint8_t> data;
  if (!read_file(path, &data, error, limit)) return false;
  return parse_npy(data.data(), data.size(), path, out, error);
}

bool write_npy(const std::string& path, NpyDType dtype, const std::vector<int64_t>& shape,
               const void* data, std::string* error) {
  NpyArray shape_only;
  shape_only.shape = shape;
  std::string header = std::string("{'descr': '") + descr_of(dtype) +
                       "', 'fortran_order': False, 'shape': " + shape_only.shape_string() + ", }";
  // Pad with spaces so that the data starts on a 64-byte boundary; end with '\n'.
  const std::size_t unpadded = 10 + header.size() + 1;
  header.append((64 - unpadded % 64) % 64, ' ');
  header += '\n';
  std::vector<uint8_t> file = {0x93, 'N', 'U', 'M', 'P', 'Y', 1, 0,
                               static_cast<uint8_t>(header.size() & 0xff),
                               static_cast<uint8_t>(header.size() >> 8)};
  file.insert(file.end(), header.begin(), header.end());
  const std::size_t item = npy_dtype_size(dtype);
  const std::size_t payload = static_cast<std::size_t>(shape_only.numel()) * item;
  const std::size_t start = file.size();
  const uint8_t* bytes = static_cast<const uint8_t*>(data);
  file.insert(file.end(), bytes, bytes + payload);
  if (!host_is_little_endian() && item > 1) swap_items(file.data() + start, payload / item, item);
  return write_file(path, file.data(), file.size(), error);
}

}  // namespace lwit_io
