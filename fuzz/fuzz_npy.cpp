// The .npy reader of lwit_io (examples/common/npy.*): parse_npy on arbitrary bytes. An
// accepted array must be self-consistent: its bytes are numel x item size, its typed view
// matches its dtype, and write_npy + read_npy give the same array back.
#include <cstring>
#include <string>

#include "fuzz_util.h"
#include "npy.h"
#include "status_check.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  lwit_io::NpyArray a;
  std::string error;
  if (!lwit_io::parse_npy(data, size, "fuzz.npy", &a, &error)) {
    lwit_fuzz::check(!error.empty() && error.find('\n') == std::string::npos,
                     "parse_npy: a refusal's message is empty or not one line");
    return 0;
  }
  const int64_t n = a.numel();
  lwit_fuzz::check(n >= 0, "parse_npy: negative numel");
  lwit_fuzz::check(a.bytes.size() == static_cast<std::size_t>(n) * lwit_io::npy_dtype_size(a.dtype),
                   "parse_npy: bytes differ from numel x item size");
  // A typed view is nullptr for another dtype, and set for its own (an empty array's may be
  // nullptr: there is nothing to read).
  lwit_fuzz::check(a.dtype == lwit_io::NpyDType::kF32 ? (n == 0 || a.f32()) : !a.f32(), "f32() and dtype disagree");
  lwit_fuzz::check(a.dtype == lwit_io::NpyDType::kI64 ? (n == 0 || a.i64()) : !a.i64(), "i64() and dtype disagree");
  (void)a.shape_string();
  // Round trip through the writer (small arrays only: it writes a file).
  if (a.bytes.size() <= 4096) {
    const std::string path = lwit_fuzz::scratch_dir() + "/roundtrip.npy";
    lwit_fuzz::check(lwit_io::write_npy(path, a.dtype, a.shape, a.bytes.data(), &error),
                     "write_npy refused an array parse_npy accepted");
    lwit_io::NpyArray b;
    lwit_fuzz::check(lwit_io::read_npy(path, &b, &error), "read_npy refused what write_npy wrote");
    lwit_fuzz::check(b.dtype == a.dtype && b.shape == a.shape && b.bytes == a.bytes,
                     "write_npy + read_npy changed the array");
  }
  return 0;
}
