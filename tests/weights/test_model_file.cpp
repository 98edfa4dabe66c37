// The reader on valid files written by the Python writer (tests/weights/
// make_weight_fixtures.py): meta, every dtype and rank, lookup, string lists, vocabulary,
// and CRC-32 against a plain bitwise implementation.
#include <doctest/doctest.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include "kernels/winograd_conv3x3.h"
#include "lwit/model_file.h"
#include "lwit/sizes.h"
#include "weight_file_buffer.h"

using lwit::DType;
using lwit::ModelFile;
using lwit::Status;
using lwit::StringList;
using lwit::TensorView;
using lwit_test::FileBuffer;

namespace {

// The vocabulary of make_weight_fixtures.py (VOCAB).
const char* const kVocab[] = {"<<pad>>", "<<seg>>", "<<goal>>", "<<unk>>", "the", "apple",
                              "put", "knife", "a", "tomato", "\xc3\xbc" "ber", "a1"};
constexpr uint32_t kVocabSize = sizeof(kVocab) / sizeof(kVocab[0]);

uint32_t naive_crc32(const uint8_t* p, std::size_t n) {
  uint32_t c = 0xFFFFFFFFu;
  for (std::size_t i = 0; i < n; ++i) {
    c ^= p[i];
    for (int k = 0; k < 8; ++k) c = (c & 1) ? (c >> 1) ^ 0xEDB88320u : c >> 1;
  }
  return ~c;
}

std::vector<std::string> read_lines(const std::string& path) {
  std::vector<std::string> out;
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    if (!line.empty()) out.push_back(line);
  }
  return out;
}

std::string str(const StringList& l, uint32_t i) { return std::string(l.str(i), l.len(i)); }

struct Opened {
  FileBuffer file = lwit_test::read_file(lwit_test::weights_fixture("small.lwt"));
  ModelFile model;
  Status status = model.open(file.data(), file.size());
};

}  // namespace

TEST_CASE("crc32 matches the IEEE check value and a bitwise implementation") {
  CHECK(lwit::crc32("123456789", 9) == 0xCBF43926u);
  CHECK(lwit::crc32("", 0) == 0u);
  std::vector<uint8_t> bytes(300);
  for (std::size_t i = 0; i < bytes.size(); ++i) bytes[i] = static_cast<uint8_t>(i * 37 + 11);
  for (std::size_t start = 0; start < 8; ++start) {
    for (std::size_t n = 0; start + n <= bytes.size(); n += 1 + n / 8) {
      CHECK(lwit::crc32(bytes.data() + start, n) == naive_crc32(bytes.data() + start, n));
    }
  }
  // Incremental use: crc(a + b) = crc(b, crc(a)).
  const uint32_t a = lwit::crc32(bytes.data(), 123);
  CHECK(lwit::crc32(bytes.data() + 123, 177, a) == naive_crc32(bytes.data(), 300));
}

TEST_CASE("small.lwt opens and its meta is the writer's") {
  Opened o;
  REQUIRE_MESSAGE(!o.file.empty(), "missing fixture small.lwt");
  REQUIRE_MESSAGE(o.status.ok(), o.status.message);
  CHECK(o.model.is_open());
  CHECK(o.model.data() == o.file.data());
  CHECK(o.model.size() == o.file.size());
  const lwit::ModelMeta& m = o.model.meta();
  CHECK(m.d == 512);
  CHECK(m.N == 32);
  CHECK(m.K == 5);
  CHECK(m.F == 1024);
  CHECK(m.E == 300);
  CHECK(m.H == 300);
  CHECK(m.W == 300);
  CHECK(m.C == 119);
  CHECK(m.NA == 12);
  CHECK(m.NO == 119);
  CHECK(m.Lmax == 32);
  CHECK(m.Tmax == 96);
  CHECK(m.V == kVocabSize);
  CHECK(m.pad == 320);
  CHECK(m.rpn_pre_nms_top_n == 1000);
  CHECK(m.rpn_post_nms_top_n == 1000);
  CHECK(m.rpn_nms_thresh == 0.7f);
  CHECK(m.rpn_score_thresh == 0.0f);
  CHECK(m.box_score_thresh == 0.05f);
  CHECK(m.box_nms_thresh == 0.5f);
  CHECK(m.mask_thresh == 0.5f);
  CHECK(m.bn_eps == 1e-5f);
  CHECK(m.image_mean[0] == 0.485f);
  CHECK(m.image_mean[2] == 0.406f);
  CHECK(m.image_std[1] == 0.224f);
  CHECK(m.quantization == 0);
  CHECK(m.contents == 3);
}

TEST_CASE("tensors of every dtype and rank read in place") {
  Opened o;
  REQUIRE_MESSAGE(o.status.ok(), o.status.message);
  TensorView t;
  REQUIRE(o.model.require("detector.backbone.body.conv1.weight", DType::kF32, {4, 3, 2, 2}, &t).ok());
  CHECK(t.numel() == 48);
  CHECK(t.bytes == 48 * 4);
  CHECK(reinterpret_cast<std::uintptr_t>(t.data) % 64 == 0);
  CHECK(static_cast<const uint8_t*>(t.data) >= o.file.data());
  for (int i = 0; i < 48; ++i) CHECK(t.f32()[i] == 0.5f * i);

  REQUIRE(o.model.require("detector.backbone.body.conv1.bias", DType::kF32, {4}, &t).ok());
  CHECK(t.f32()[1] == -2.0f);
  CHECK(t.f32()[3] == 0.25f);

  REQUIRE(o.model.require("policy.scalar", DType::kF32, {}, &t).ok());
  CHECK(t.ndim == 0);
  CHECK(t.numel() == 1);
  CHECK(t.f32()[0] == 7.0f);

  REQUIRE(o.model.require("test.i8", DType::kI8, {3, 5}, &t).ok());
  for (int i = 0; i < 15; ++i) CHECK(t.i8()[i] == i - 7);
  REQUIRE(o.model.require("test.i16", DType::kI16, {7}, &t).ok());
  for (int i = 0; i < 7; ++i) CHECK(t.i16()[i] == -1000 * i);
  REQUIRE(o.model.require("test.i32", DType::kI32, {2, 2}, &t).ok());
  CHECK(t.i32()[2] == 2147483647);
  CHECK(t.i32()[3] == -2147483647 - 1);
  REQUIRE(o.model.require("test.u32", DType::kU32, {3}, &t).ok());
  CHECK(t.u32()[2] == 0xFFFFFFFFu);
  REQUIRE(o.model.require("test.u8_4d", DType::kU8, {2, 3, 4, 5}, &t).ok());
  for (int i = 0; i < 120; ++i) CHECK(t.u8()[i] == i % 251);
  REQUIRE(o.model.require("test.packed", DType::kF32, {2, 2}, &t, 3).ok());
  CHECK(t.layout == 3);
  // Layout 1: logical shape [5, 3], stored as one panel [3][32], rows 5..31 zero.
  REQUIRE(o.model.require("test.fc_panels", DType::kF32, {5, 3}, &t, lwit::kLayoutFcPanels).ok());
  CHECK(t.layout == lwit::kLayoutFcPanels);
  CHECK(t.numel() == 15);
  REQUIRE(t.bytes == 32 * 3 * sizeof(float));
  for (int i = 0; i < 3; ++i)
    for (int row = 0; row < 32; ++row) CHECK(t.f32()[i * 32 + row] == (row < 5 ? float(10 * row + i) : 0.0f));
  // Layout 2: logical [2, 3, 3, 3], stored as the C++ F(4,3) transform of the row-major
  // weight (36 planes of 2 x 3 floats + 16 zeros).
  TensorView raw;
  REQUIRE(o.model.require("test.conv3x3.weight", DType::kF32, {2, 3, 3, 3}, &raw).ok());
  REQUIRE(o.model.require("test.conv3x3.weight_wf4", DType::kF32, {2, 3, 3, 3}, &t, lwit::kLayoutWinogradF4).ok());
  CHECK(t.layout == lwit::kLayoutWinogradF4);
  CHECK(t.numel() == 54);
  REQUIRE(t.bytes == 36 * (2 * 3 + 16) * sizeof(float));
  REQUIRE(t.bytes == sizeof(float) * lwit::winograd_weight_floats(lwit::kWinogradTileF4, 3, 2));
  std::vector<float> u(t.bytes / sizeof(float), 0.0f);
  REQUIRE(lwit::winograd_transform_weights(lwit::kWinogradTileF4, 3, 2, raw.f32(), u.data(),
                                           lwit::serial_executor()).ok());
  CHECK(std::memcmp(u.data(), t.data, t.bytes) == 0);
  for (int xi = 0; xi < 36; ++xi)
    for (int k = 6; k < 22; ++k) CHECK(t.f32()[xi * 22 + k] == 0.0f);
  CHECK(t.f32()[0] == 0.0625f * raw.f32()[0]);  // U[0][0][0] = g[0][0] / 16
}

TEST_CASE("the table is sorted and tensor(i) agrees with find") {
  Opened o;
  REQUIRE_MESSAGE(o.status.ok(), o.status.message);
  REQUIRE(o.model.tensor_count() > 10);
  for (uint32_t i = 0; i < o.model.tensor_count(); ++i) {
    const TensorView t = o.model.tensor(i);
    if (i > 0) CHECK(std::strcmp(o.model.tensor(i - 1).name, t.name) < 0);
    TensorView found;
    REQUIRE(o.model.find(t.name, &found));
    CHECK(found.data == t.data);
    CHECK(found.name == t.name);
  }
  CHECK(o.model.tensor(o.model.tensor_count()).data == nullptr);
  CHECK_FALSE(o.model.find("detector", nullptr));
  CHECK_FALSE(o.model.find("", nullptr));
  CHECK_FALSE(o.model.find("zzz", nullptr));
  CHECK_FALSE(o.model.find(nullptr, nullptr));
}

TEST_CASE("require names the tensor and what differs") {
  Opened o;
  REQUIRE_MESSAGE(o.status.ok(), o.status.message);
  Status s = o.model.require("policy.adec.out.weight", DType::kF32, {13, 512}, nullptr);
  CHECK(s.code == lwit::StatusCode::kBadModel);
  CHECK(std::string(s.message) == "tensor policy.adec.out.weight: shape [13,512] expected, file has [12,8]");
  s = o.model.require("detector.x", DType::kF32, {1}, nullptr);
  CHECK(std::string(s.message) == "tensor detector.x missing");
  s = o.model.require("test.i8", DType::kF32, {3, 5}, nullptr);
  CHECK(std::string(s.message) == "tensor test.i8: dtype f32 expected, file has i8");
  s = o.model.require("test.i8", DType::kI8, {3, 5, 1}, nullptr);
  CHECK(std::string(s.message) == "tensor test.i8: shape [3,5,1] expected, file has [3,5]");
  s = o.model.require("policy.scalar", DType::kF32, {1}, nullptr);
  CHECK(std::string(s.message) == "tensor policy.scalar: shape [1] expected, file has []");
  s = o.model.require("test.packed", DType::kF32, {2, 2}, nullptr);
  CHECK(std::string(s.message) == "tensor test.packed: layout 0 (row-major) expected, file has 3 (reserved)");
  s = o.model.require("test.fc_panels", DType::kF32, {5, 3}, nullptr);
  CHECK(std::string(s.message) ==
        "tensor test.fc_panels: layout 0 (row-major) expected, file has 1 (fc-panels-32)");
  s = o.model.require("test.conv3x3.weight_wf4", DType::kF32, {2, 3, 3, 3}, nullptr);
  CHECK(std::string(s.message) ==
        "tensor test.conv3x3.weight_wf4: layout 0 (row-major) expected, file has 2 (winograd-f4)");
  s = o.model.require("test.conv3x3.weight", DType::kF32, {2, 3, 3, 3}, nullptr, lwit::kLayoutWinogradF4);
  CHECK(std::string(s.message) ==
        "tensor test.conv3x3.weight: layout 2 (winograd-f4) expected, file has 0 (row-major)");
  s = o.model.require("test.conv3x3.weight_wf4", DType::kF32, {3, 2, 3, 3}, nullptr, lwit::kLayoutWinogradF4);
  CHECK(std::string(s.message) ==
        "tensor test.conv3x3.weight_wf4: shape [3,2,3,3] expected, file has [2,3,3,3]");
  s = o.model.require("detector.backbone.body.conv1.bias", DType::kF32, {4}, nullptr, lwit::kLayoutFcPanels);
  CHECK(std::string(s.message) ==
        "tensor detector.backbone.body.conv1.bias: layout 1 (fc-panels-32) expected, file has 0 (row-major)");
  TensorView untouched;
  CHECK_FALSE(o.model.require("detector.x", DType::kF32, {1}, &untouched).ok());
  CHECK(untouched.data == nullptr);
}

TEST_CASE("standard string lists match alfred/ and SPEC") {
  Opened o;
  REQUIRE_MESSAGE(o.status.ok(), o.status.message);
  const std::string alfred = std::string(LWIT_SOURCE_DIR) + "/converters/lwit/alfred/";
  const std::vector<std::string> classes = read_lines(alfred + "object_classes.txt");
  REQUIRE(classes.size() == lwit::kC);
  const StringList& c = o.model.class_names();
  REQUIRE(c.count == lwit::kC);
  for (uint32_t i = 0; i < c.count; ++i) CHECK(str(c, i) == classes[i]);

  const std::vector<std::string> action_lines = read_lines(alfred + "actions.txt");
  const StringList& a = o.model.action_names();
  REQUIRE(a.count == lwit::kActions);
  uint32_t i = 0;
  for (const std::string& line : action_lines) {
    if (line[0] == '#') continue;
    char name[64], kind[16];
    unsigned index = 0;
    REQUIRE(std::sscanf(line.c_str(), "%u %63s %15s", &index, name, kind) == 3);
    REQUIRE(index == i);
    CHECK(str(a, i) == name);
    const int code = std::string(kind) == "nav" ? 0 : std::string(kind) == "manip" ? 1 : 2;
    CHECK(o.model.action_kinds()[i] == code);
    ++i;
  }
  CHECK(i == lwit::kActions);
  CHECK(str(a, lwit::kComplete) == "COMPLETE");

  const StringList& v = o.model.view_names();
  REQUIRE(v.count == 5);
  CHECK(str(v, lwit::kCenter) == "center");
  CHECK(str(v, lwit::kDown) == "down");

  StringList via_strings;
  REQUIRE(o.model.strings("class_names", &via_strings).ok());
  CHECK(via_strings.bytes == c.bytes);
  CHECK(via_strings.count == c.count);
  const Status s = o.model.strings("nothing", &via_strings);
  CHECK(std::string(s.message) == "string list meta.nothing missing");
  CHECK(via_strings.bytes == c.bytes);  // untouched on failure
  CHECK_FALSE(o.model.strings("action_kinds", nullptr).ok());  // not a string list
}

TEST_CASE("vocabulary lookup through meta.vocab.sorted") {
  Opened o;
  REQUIRE_MESSAGE(o.status.ok(), o.status.message);
  const StringList& v = o.model.vocab();
  REQUIRE(v.count == kVocabSize);
  for (uint32_t i = 0; i < kVocabSize; ++i) {
    CHECK(str(v, i) == kVocab[i]);
    CHECK(o.model.vocab_index(kVocab[i], static_cast<uint32_t>(std::strlen(kVocab[i]))) == int32_t(i));
  }
  CHECK(o.model.vocab_index("appl", 4) == -1);
  CHECK(o.model.vocab_index("apples", 6) == -1);
  CHECK(o.model.vocab_index("", 0) == -1);
  CHECK(o.model.vocab_index("zebra", 5) == -1);
  CHECK(o.model.vocab_index("a", 1) == 8);
  CHECK(o.model.vocab_index("a1", 2) == 11);
  CHECK(o.model.vocab_index("knife and", 5) == 7);  // len, not NUL, ends the word
  CHECK(ModelFile().vocab_index("a", 1) == -1);    // nothing open
}

TEST_CASE("skipping data checksums still opens and reads the same") {
  FileBuffer file = lwit_test::read_file(lwit_test::weights_fixture("small.lwt"));
  ModelFile model;
  lwit::OpenOptions options;
  options.verify_data_checksums = false;
  const Status s = model.open(file.data(), file.size(), options);
  REQUIRE_MESSAGE(s.ok(), s.message);
  CHECK(model.vocab_index("tomato", 6) == 9);
}

TEST_CASE("an int8 layer written by the converter's int8 writer reads in place") {
  // int8_layer.lwt (make_weight_fixtures.py int8_layer_file): int8_layers.layer_tensors of a
  // conv [5, 3, 3, 3] whose weights are code(o, k) x 0.01 (o + 1), with a residual input.
  const FileBuffer file = lwit_test::read_file(lwit_test::weights_fixture("int8_layer.lwt"));
  REQUIRE_MESSAGE(!file.empty(), "missing fixture int8_layer.lwt");
  ModelFile model;
  const Status status = model.open(file.data(), file.size());
  REQUIRE_MESSAGE(status.ok(), status.message);
  CHECK(model.meta().quantization == 1);
  const auto code = [](int o, int k) { return k == 0 ? 127 : (o * 27 + k) * 37 % 255 - 127; };
  TensorView w, t;
  REQUIRE(model.require("detector.test.conv.weight", DType::kI8, {5, 3, 3, 3}, &w, lwit::kLayoutInt8Rows4).ok());
  REQUIRE(w.bytes == 5 * 28);  // K = 27, rows padded to 28
  for (int o = 0; o < 5; ++o) {
    for (int k = 0; k < 27; ++k) CHECK(w.i8()[o * 28 + k] == code(o, k));
    CHECK(w.i8()[o * 28 + 27] == 0);
  }
  REQUIRE(model.require("detector.test.conv.weight.scale", DType::kF32, {5}, &t).ok());
  for (int o = 0; o < 5; ++o) CHECK(std::fabs(t.f32()[o] / (0.01f * (o + 1)) - 1.0f) < 1e-6f);
  TensorView mult, shift, sums, bias, zp;
  REQUIRE(model.require("detector.test.conv.weight.multiplier", DType::kI32, {5}, &mult).ok());
  REQUIRE(model.require("detector.test.conv.weight.shift", DType::kI32, {5}, &shift).ok());
  REQUIRE(model.require("detector.test.conv.weight.row_sums", DType::kI32, {5}, &sums).ok());
  REQUIRE(model.require("detector.test.conv.bias", DType::kI32, {5}, &bias).ok());
  for (int o = 0; o < 5; ++o) {
    // mult x 2^-shift = input scale x weight scale / output scale = 0.02 x 0.01 (o + 1) / 0.05.
    const double real = std::ldexp(static_cast<double>(mult.i32()[o]), -shift.i32()[o]);
    CHECK(std::fabs(real / (0.004 * (o + 1)) - 1.0) < 1e-6);
    CHECK(mult.i32()[o] >= (1 << 30));
    int sum = 0;
    for (int k = 0; k < 27; ++k) sum += code(o, k);
    CHECK(sums.i32()[o] == sum);
  }
  CHECK(bias.i32()[0] == 2500);  // 0.5 / (0.02 x 0.01)
  CHECK(bias.i32()[4] == -2000);  // -2 / (0.02 x 0.05)
  REQUIRE(model.require("detector.test.conv.input_zero_point", DType::kI32, {1}, &zp).ok());
  CHECK(zp.i32()[0] == 3);
  REQUIRE(model.require("detector.test.conv.output_scale", DType::kF32, {1}, &t).ok());
  CHECK(t.f32()[0] == 0.05f);
  REQUIRE(model.require("detector.test.conv.res.input_zero_point", DType::kI32, {1}, &zp).ok());
  CHECK(zp.i32()[0] == 7);
  REQUIRE(model.require("detector.test.conv.res.multiplier", DType::kI32, {5}, &mult).ok());
  REQUIRE(model.require("detector.test.conv.res.shift", DType::kI32, {5}, &shift).ok());
  for (int o = 0; o < 5; ++o) {  // residual scale / (input scale x weight scale) = 0.1 / (0.0002 (o + 1))
    const double real = std::ldexp(static_cast<double>(mult.i32()[o]), -shift.i32()[o]);
    CHECK(std::fabs(real / (500.0 / (o + 1)) - 1.0) < 1e-6);
  }
}
