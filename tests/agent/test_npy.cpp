// lwit_io's .npy reader: good files of every dtype, and one-line errors for bad ones.
#include <doctest/doctest.h>
#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "file_util.h"
#include "npy.h"

namespace {

std::string temp_path(const char* name) {
  return std::string("/tmp/lwit_test_npy_") + std::to_string(getpid()) + "_" + name;
}

// A .npy file with the given header dict and payload, written byte by byte.
std::string write_raw(const char* name, const std::string& dict, const std::vector<uint8_t>& payload,
                      int version = 1) {
  std::string header = dict;
  header += '\n';
  std::vector<uint8_t> file = {0x93, 'N', 'U', 'M', 'P', 'Y', static_cast<uint8_t>(version), 0};
  if (version == 1) {
    file.push_back(static_cast<uint8_t>(header.size() & 0xff));
    file.push_back(static_cast<uint8_t>(header.size() >> 8));
  } else {
    for (int i = 0; i < 4; ++i) file.push_back(static_cast<uint8_t>(header.size() >> (8 * i)));
  }
  file.insert(file.end(), header.begin(), header.end());
  file.insert(file.end(), payload.begin(), payload.end());
  const std::string path = temp_path(name);
  std::string error;
  REQUIRE(lwit_io::write_file(path, file.data(), file.size(), &error));
  return path;
}

std::string read_error(const std::string& path) {
  lwit_io::NpyArray a;
  std::string error;
  CHECK_FALSE(lwit_io::read_npy(path, &a, &error));
  std::remove(path.c_str());
  CHECK(error.find(path) == 0);             // names the file
  CHECK(error.find('\n') == std::string::npos);  // one line
  return error;
}

}  // namespace

TEST_CASE("round trip of every dtype through write_npy/read_npy") {
  const std::string path = temp_path("rt.npy");
  std::string error;
  lwit_io::NpyArray a;

  const float f[6] = {1.5f, -2.f, 3.25f, 0.f, 1e-30f, 7.f};
  REQUIRE(lwit_io::write_npy(path, lwit_io::NpyDType::kF32, {2, 3}, f, &error));
  REQUIRE(lwit_io::read_npy(path, &a, &error));
  CHECK(a.dtype == lwit_io::NpyDType::kF32);
  CHECK(a.shape == std::vector<int64_t>{2, 3});
  CHECK(std::memcmp(a.f32(), f, sizeof(f)) == 0);
  CHECK(a.i64() == nullptr);

  const int64_t l[3] = {1, -5, 118};
  REQUIRE(lwit_io::write_npy(path, lwit_io::NpyDType::kI64, {3}, l, &error));
  REQUIRE(lwit_io::read_npy(path, &a, &error));
  CHECK(a.shape_string() == "(3,)");
  CHECK(std::memcmp(a.i64(), l, sizeof(l)) == 0);

  const int32_t i[2] = {7, -7};
  REQUIRE(lwit_io::write_npy(path, lwit_io::NpyDType::kI32, {1, 2}, i, &error));
  REQUIRE(lwit_io::read_npy(path, &a, &error));
  CHECK(std::memcmp(a.i32(), i, sizeof(i)) == 0);

  const uint8_t u[4] = {0, 1, 254, 255};
  REQUIRE(lwit_io::write_npy(path, lwit_io::NpyDType::kU8, {2, 1, 2}, u, &error));
  REQUIRE(lwit_io::read_npy(path, &a, &error));
  CHECK(a.numel() == 4);
  CHECK(std::memcmp(a.u8(), u, sizeof(u)) == 0);

  REQUIRE(lwit_io::write_npy(path, lwit_io::NpyDType::kF32, {0, 1024}, f, &error));
  REQUIRE(lwit_io::read_npy(path, &a, &error));
  CHECK(a.numel() == 0);
  CHECK(a.shape == std::vector<int64_t>{0, 1024});
  std::remove(path.c_str());
}

TEST_CASE("headers as numpy writes them (version 1 and 2, padding, spacing)") {
  lwit_io::NpyArray a;
  std::string error;
  std::vector<uint8_t> payload(8, 0);
  payload[0] = 1;
  std::string p = write_raw("v1.npy", "{'descr': '<i8', 'fortran_order': False, 'shape': (1,), }      ", payload);
  REQUIRE(lwit_io::read_npy(p, &a, &error));
  CHECK(a.i64()[0] == 1);
  std::remove(p.c_str());
  p = write_raw("v2.npy", "{\"descr\":\"<i4\",\"fortran_order\":False,\"shape\":(2,)}", payload, 2);
  REQUIRE(lwit_io::read_npy(p, &a, &error));
  CHECK(a.shape == std::vector<int64_t>{2});
  std::remove(p.c_str());
  p = write_raw("scalar.npy", "{'descr': '<f4', 'fortran_order': False, 'shape': (), }",
                std::vector<uint8_t>(4, 0));
  REQUIRE(lwit_io::read_npy(p, &a, &error));
  CHECK(a.shape.empty());
  CHECK(a.numel() == 1);
  std::remove(p.c_str());
}

TEST_CASE("bad files are refused with a reason") {
  const std::string dict = "{'descr': '<f4', 'fortran_order': False, 'shape': (2, 2), }";
  std::vector<uint8_t> p16(16, 0);

  CHECK(read_error(temp_path("missing.npy")).find("cannot open") != std::string::npos);

  std::string p = temp_path("magic.npy");
  std::string error;
  REQUIRE(lwit_io::write_file(p, "hello world, not npy", 20, &error));
  CHECK(read_error(p).find("bad magic") != std::string::npos);

  CHECK(read_error(write_raw("trunc.npy", dict, std::vector<uint8_t>(12, 0)))
            .find("truncated data") != std::string::npos);
  CHECK(read_error(write_raw("extra.npy", dict, std::vector<uint8_t>(20, 0)))
            .find("unexpected bytes") != std::string::npos);
  CHECK(read_error(write_raw("f8.npy", "{'descr': '<f8', 'fortran_order': False, 'shape': (2,), }", p16))
            .find("unsupported dtype '<f8'") != std::string::npos);
  CHECK(read_error(write_raw("be.npy", "{'descr': '>f4', 'fortran_order': False, 'shape': (2, 2), }", p16))
            .find("unsupported dtype '>f4'") != std::string::npos);
  CHECK(read_error(write_raw("fortran.npy", "{'descr': '<f4', 'fortran_order': True, 'shape': (2, 2), }", p16))
            .find("Fortran") != std::string::npos);
  CHECK(read_error(write_raw("noshape.npy", "{'descr': '<f4', 'fortran_order': False, }", p16))
            .find("lacks 'shape'") != std::string::npos);
  CHECK(read_error(write_raw("badshape.npy", "{'descr': '<f4', 'fortran_order': False, 'shape': (2, x), }", p16))
            .find("bad header") != std::string::npos);
  CHECK(read_error(write_raw("v9.npy", dict, p16, 9)).find("version 9") != std::string::npos);

  // What the header says is echoed escaped, on one line (read_error checks the line).
  CHECK(read_error(write_raw("key.npy", "{'descr': '<f4', 'sh\x01\nape': (2,), }", p16))
            .find("unknown header key 'sh\\x01\\nape'") != std::string::npos);
  CHECK(read_error(write_raw("descr.npy", "{'descr': '<f\r4', 'fortran_order': False, 'shape': (2,), }", p16))
            .find("unsupported dtype '<f\\r4'") != std::string::npos);
  const std::string fuzzed = LWIT_SOURCE_DIR "/fuzz/regressions/fuzz_npy/newline_in_unknown_header_key.npy";
  lwit_io::NpyArray fuzzed_array;
  CHECK_FALSE(lwit_io::read_npy(fuzzed, &fuzzed_array, &error));
  CHECK(error.find('\n') == std::string::npos);
  // An empty array whose other dimensions multiply past int64 (numel() would overflow).
  CHECK(read_error(write_raw("huge0.npy", "{'descr': '|u1', 'fortran_order': False, 'shape': (4294967296, 2147483649, 0), }", {}))
            .find("shape is too large") != std::string::npos);

  // Header length pointing past the end of the file.
  p = temp_path("hlen.npy");
  const uint8_t short_header[12] = {0x93, 'N', 'U', 'M', 'P', 'Y', 1, 0, 0xff, 0x7f, '{', '}'};
  REQUIRE(lwit_io::write_file(p, short_header, sizeof(short_header), &error));
  CHECK(read_error(p).find("truncated header") != std::string::npos);
}
