// Reader (and a small writer) of NumPy .npy files: the format the "bring your own
// detections" episodes and the test fixtures use. Part of lwit_io, outside the runtime:
// allocates, uses std::vector/std::string, never throws.
//
//   lwit_io::NpyArray a;
//   std::string error;
//   if (!lwit_io::read_npy("boxes.npy", &a, &error)) { fprintf(stderr, "%s\n", error.c_str()); }
//   const float* boxes = a.f32();   // a.shape == {n, 4}
//
// Accepted: format versions 1.0, 2.0 and 3.0; C order; little-endian (or byte-order-free)
// float32 (<f4), int64 (<i8), int32 (<i4) and uint8 (|u1). Anything else is refused with a
// one-line message that names the file and what is wrong.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "file_util.h"

namespace lwit_io {

enum class NpyDType { kF32, kI64, kI32, kU8 };
const char* npy_dtype_name(NpyDType t);  // "float32", "int64", ...
std::size_t npy_dtype_size(NpyDType t);

struct NpyArray {
  NpyDType dtype = NpyDType::kF32;
  std::vector<int64_t> shape;  // empty for a 0-d array
  std::vector<uint8_t> bytes;  // numel() * item size, C order, little-endian

  int64_t numel() const;
  // Typed views of bytes (the caller checks dtype first; nullptr when it differs).
  const float* f32() const;
  const int64_t* i64() const;
  const int32_t* i32() const;
  const uint8_t* u8() const;
  // "(3, 4)"-style text of the shape, for messages.
  std::string shape_string() const;
};

// Reads a whole .npy file. On failure returns false and sets *error to a one-line reason
// starting with the path; *out is then unspecified.
// Only a regular file of at most limit bytes is read (see file_util.h).
bool read_npy(const std::string& path, NpyArray* out, std::string* error,
              const ReadLimit& limit = kAnyFileLimit);

// Parses .npy bytes already in memory (name is used in messages only).
bool parse_npy(const uint8_t* data, std::size_t size, const std::string& name, NpyArray* out,
               std::string* error);

// Writes a version 1.0 .npy file (little-endian, C order). For tests and tools.
bool write_npy(const std::string& path, NpyDType dtype, const std::vector<int64_t>& shape,
               const void* data, std::string* error);

}  // namespace lwit_io
