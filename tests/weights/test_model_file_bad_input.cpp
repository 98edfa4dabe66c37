// The reader refuses every broken file with a message naming what is wrong, and a
// failed open leaves the ModelFile as it was. small.lwt is mutated in memory; where a
// mutation sits behind a checksum, the test recomputes the checksum so that the deeper
// check is the one that answers.
#include <doctest/doctest.h>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "lwit/model_file.h"
#include "weight_file_buffer.h"

namespace entry = lwit::file_layout::entry;
namespace header = lwit::file_layout::header;

using lwit::ModelFile;
using lwit::Status;
using lwit::StatusCode;
using lwit_test::contains;
using lwit_test::FileBuffer;

namespace {

FileBuffer small_file() {
  FileBuffer f = lwit_test::read_file(lwit_test::weights_fixture("small.lwt"));
  REQUIRE_MESSAGE(!f.empty(), "missing fixture small.lwt");
  return f;
}

Status open(const FileBuffer& f, bool verify_data = true) {
  ModelFile m;
  lwit::OpenOptions options;
  options.verify_data_checksums = verify_data;
  return m.open(f.data(), f.size(), options);
}

// Opens f, expects failure with a message containing `needle`.
void expect_refused(const FileBuffer& f, const char* needle,
                    StatusCode code = StatusCode::kBadModel) {
  const Status s = open(f);
  CHECK_FALSE(s.ok());
  CHECK(s.code == code);
  CHECK_MESSAGE(contains(s.message, needle), "message: '", s.message, "' lacks '",
                std::string(needle), "'");
}

}  // namespace

TEST_CASE("the unmodified file opens (the mutations below start from a good file)") {
  const Status s = open(small_file());
  CHECK_MESSAGE(s.ok(), s.message);
}

TEST_CASE("truncation anywhere is refused") {
  const FileBuffer f = small_file();
  const std::size_t structure_end = f.data_offset();
  std::vector<std::size_t> sizes;
  for (std::size_t n = 0; n <= structure_end; ++n) sizes.push_back(n);  // every byte
  for (std::size_t n = structure_end; n < f.size(); n += 7) sizes.push_back(n);
  // Section and tensor boundaries.
  sizes.push_back(f.size() - 1);
  for (uint32_t i = 0; i < f.tensor_count(); ++i) {
    const std::size_t off = f.u64(f.entry(i) + entry::kOffset), bytes = f.u64(f.entry(i) + entry::kBytes);
    sizes.push_back(off);
    sizes.push_back(off + bytes);
    sizes.push_back(off + bytes - 1);
  }
  int refused = 0, tried = 0;
  for (std::size_t n : sizes) {
    if (n >= f.size()) continue;
    ++tried;
    const FileBuffer cut = f.prefix(n);
    const Status s = open(cut);
    if (!s.ok()) ++refused;
    CHECK_MESSAGE(!s.ok(), "truncated to ", n, " bytes was accepted");
    if (n >= 128) CHECK(contains(s.message, "file_bytes"));
  }
  CHECK(refused == tried);
  CHECK(tried > 3000);
  expect_refused(f.prefix(100), "shorter than the 128-byte header");
  // Trailing bytes are refused as well.
  expect_refused(f.prefix(f.size() + 64), "file_bytes");
}

TEST_CASE("every single bit flip is refused") {
  const FileBuffer f = small_file();
  FileBuffer g = f;
  int accepted = 0;
  for (std::size_t byte = 0; byte < f.size(); ++byte) {
    for (int bit = 0; bit < 8; ++bit) {
      g.data()[byte] ^= static_cast<uint8_t>(1u << bit);
      if (open(g).ok()) {
        ++accepted;
        FAIL_CHECK("bit ", bit, " of byte ", byte, " flipped was accepted");
      }
      g.data()[byte] = f.data()[byte];
    }
  }
  CHECK(accepted == 0);
}

TEST_CASE("without data checksums a data bit flip passes, a structure bit flip does not") {
  const FileBuffer f = small_file();
  FileBuffer g = f;
  const std::size_t data = f.u64(f.entry_of("detector.backbone.body.conv1.weight") + entry::kOffset);
  g.data()[data + 5] ^= 0x10;
  CHECK(open(g, false).ok());
  CHECK_FALSE(open(g, true).ok());
  g = f;
  g.data()[f.entry(2) + entry::kNdim + 2] ^= 1;  // ndim of an entry
  CHECK_FALSE(open(g, false).ok());
  g = f;
  g.data()[data - 1] ^= 1;  // padding before a tensor (not under any checksum)
  CHECK_FALSE(open(g, false).ok());
}

TEST_CASE("header fields: each refusal names the field") {
  const FileBuffer f = small_file();
  auto header = [&](std::size_t off, uint64_t v, bool wide) {
    FileBuffer g = f;
    if (wide) {
      g.put_u64(off, v);
    } else {
      g.put_u32(off, static_cast<uint32_t>(v));
    }
    g.fix_header_crc();
    return g;
  };
  {
    FileBuffer g = f;
    g.data()[3] = 'X';
    g.fix_header_crc();
    expect_refused(g, "magic");
  }
  expect_refused(header(header::kVersion, 2, false), "version 2");
  expect_refused(header(header::kHeaderBytesField, 64, false), "header_bytes is 64");
  expect_refused(header(header::kFileBytes, f.size() + 64, true), "file_bytes");
  expect_refused(header(header::kMetaOffset, 192, true), "meta_offset is 192");
  expect_refused(header(header::kMetaBytes, 128, false), "meta_bytes is 128");
  expect_refused(header(header::kTableEntryBytes, 64, false), "table_entry_bytes is 64");
  expect_refused(header(header::kTensorCount, 0, false), "tensor_count is 0");
  expect_refused(header(header::kTensorCount, 65537, false), "tensor_count is 65537");
  expect_refused(header(header::kTensorCount, 0xFFFFFFFFu, false), "tensor_count is 4294967295");
  expect_refused(header(header::kTensorCount, 65536, false), "runs past the end");
  expect_refused(header(header::kTableOffset, f.table_offset() + 8, true), "table_offset");
  expect_refused(header(header::kTableOffset, 320, true), "table_offset");
  expect_refused(header(header::kTableOffset, ~uint64_t{63}, true), "table_offset");
  expect_refused(header(header::kTableOffset, f.size(), true), "runs past the end");
  expect_refused(header(header::kDataOffset, f.data_offset() + 8, true), "data_offset");
  expect_refused(header(header::kDataOffset, f.data_offset() - 64, true), "data_offset");
  expect_refused(header(header::kDataOffset, ~uint64_t{63}, true), "data_offset");
  expect_refused(header(header::kDataBytes, f.size(), true), "data_bytes");
  expect_refused(header(header::kDataBytes, 0, true), "data_bytes");
  expect_refused(header(header::kReservedBegin + 24, 1, false), "header reserved bytes");
  {
    FileBuffer g = f;
    g.data()[20] ^= 1;  // without the fix-up the header checksum answers
    expect_refused(g, "header checksum mismatch");
  }
  {  // fewer entries: the dropped entry is left in what is now padding before the data
    FileBuffer g = header(header::kTensorCount, f.tensor_count() - 1, false);
    g.fix_table_crc();
    expect_refused(g, "padding between the meta, table and data sections");
  }
}

TEST_CASE("meta sizes of another build are refused naming the field") {
  const FileBuffer f = small_file();
  struct Field {
    std::size_t offset;
    const char* name;
    uint32_t good;
  };
  const Field fields[] = {{0, "d", 512},    {4, "N", 32},     {8, "K", 5},
                          {12, "F", 1024},  {16, "E", 300},   {20, "H", 300},
                          {24, "W", 300},   {28, "C", 119},   {32, "N_A", 12},
                          {36, "N_O", 119}, {40, "L_max", 32}, {44, "T_max", 96},
                          {52, "pad", 320}};
  for (const Field& field : fields) {
    FileBuffer g = f;
    REQUIRE(g.u32(128 + field.offset) == field.good);
    g.put_u32(128 + field.offset, field.good / 2);
    g.fix_meta_crc();
    const std::string want = std::string("meta field ") + field.name + " is " +
                             std::to_string(field.good / 2) + ", this build needs " +
                             std::to_string(field.good);
    const Status s = open(g);
    CHECK(s.code == StatusCode::kSizeMismatch);
    CHECK(std::string(s.message) == want);
  }
  // The same from a file the Python writer made with d = 256.
  const Status s = open(lwit_test::read_file(lwit_test::weights_fixture("bad_size_d.lwt")));
  CHECK(std::string(s.message) == "meta field d is 256, this build needs 512");
}

TEST_CASE("other meta fields") {
  const FileBuffer f = small_file();
  auto meta_u32 = [&](std::size_t off, uint32_t v) {
    FileBuffer g = f;
    g.put_u32(128 + off, v);
    g.fix_meta_crc();
    return g;
  };
  auto meta_f32 = [&](std::size_t off, float v) {
    FileBuffer g = f;
    g.put_f32(128 + off, v);
    g.fix_meta_crc();
    return g;
  };
  expect_refused(meta_u32(48, 0), "meta field V is 0");
  expect_refused(meta_u32(56, 0), "rpn_pre_nms_top_n");
  expect_refused(meta_u32(60, 0), "rpn_post_nms_top_n");
  expect_refused(meta_f32(64, NAN), "rpn_nms_thresh");
  expect_refused(meta_f32(68, -0.5f), "rpn_score_thresh");
  expect_refused(meta_f32(72, 1.5f), "box_score_thresh");
  expect_refused(meta_f32(76, INFINITY), "box_nms_thresh");
  expect_refused(meta_f32(80, NAN), "mask_thresh");
  expect_refused(meta_f32(84, -1e-5f), "bn_eps");
  expect_refused(meta_f32(92, NAN), "image_mean");
  expect_refused(meta_f32(104, 0.0f), "image_std");
  expect_refused(meta_u32(112, 2), "quantization is 2");
  expect_refused(meta_u32(116, 4), "contents is 0x4");
  expect_refused(meta_u32(200, 1), "meta reserved bytes");
  {
    FileBuffer g = f;
    g.data()[128 + 7] ^= 4;
    expect_refused(g, "meta checksum mismatch");
  }
  // V not matching the vocabulary (writer-made file).
  expect_refused(lwit_test::read_file(lwit_test::weights_fixture("bad_meta_v.lwt")),
                 "meta.vocab holds 12 strings, meta field V needs 13");
}

TEST_CASE("tensor table entries") {
  const FileBuffer f = small_file();
  const char* const kName = "detector.backbone.body.conv1.weight";
  const std::size_t e = f.entry_of(kName);
  auto entry_u32 = [&](std::size_t field, uint32_t v) {
    FileBuffer g = f;
    g.put_u32(e + field, v);
    g.fix_table_crc();
    return g;
  };
  auto entry_u64 = [&](std::size_t field, uint64_t v) {
    FileBuffer g = f;
    g.put_u64(e + field, v);
    g.fix_table_crc();
    return g;
  };
  const uint64_t offset = f.u64(e + entry::kOffset), bytes = f.u64(e + entry::kBytes);

  expect_refused(entry_u32(entry::kDtype, 6), "unknown dtype 6");
  expect_refused(entry_u32(entry::kDtype, 1), "bytes is 192, i8 [4,3,2,2] needs 48");
  expect_refused(entry_u32(entry::kNdim, 5), "ndim 5, at most 4");
  expect_refused(entry_u32(entry::kNdim, 3), "unused dim 3 is 2, must be 0");
  expect_refused(entry_u32(entry::kShape + 4, 0), "dim 1 is 0");
  expect_refused(entry_u32(entry::kShape, 5), "bytes is 192, f32 [5,3,2,2] needs 240");
  {
    FileBuffer g = f;
    for (int i = 0; i < 4; ++i) g.put_u32(e + entry::kShape + 4 * i, 0xFFFFFFFFu);
    g.fix_table_crc();
    expect_refused(g, "shape overflows 64 bits");
  }
  expect_refused(entry_u64(entry::kBytes, bytes + 4), "bytes is 196");
  expect_refused(entry_u64(entry::kOffset, offset + 4), "is not 64-aligned");
  expect_refused(entry_u64(entry::kOffset, f.size()), "outside the data section");
  expect_refused(entry_u64(entry::kOffset, f.size() - 64), "outside the data section");
  expect_refused(entry_u64(entry::kOffset, ~uint64_t{63}), "outside the data section");
  expect_refused(entry_u64(entry::kOffset, f.table_offset()), "outside the data section");
  expect_refused(entry_u32(entry::kCrc, f.u32(e + entry::kCrc) ^ 1), "data checksum mismatch");
  expect_refused(entry_u32(entry::kReservedBegin + 8, 9), "reserved bytes are not zero");
  {
    const Status s = open(entry_u32(entry::kCrc, f.u32(e + entry::kCrc) ^ 1));
    CHECK(contains(s.message, kName));
  }
}

TEST_CASE("layout 1 entries: 2 dims, bytes of whole 32-row panels") {
  const FileBuffer f = small_file();
  auto mutated = [&](const char* name, std::size_t field, uint64_t v, bool wide = false) {
    FileBuffer g = f;
    const std::size_t e = g.entry_of(name);
    if (wide) {
      g.put_u64(e + field, v);
    } else {
      g.put_u32(e + field, uint32_t(v));
    }
    g.fix_table_crc();
    return g;
  };
  const char* const kFc = "test.fc_panels";  // f32 [5, 3] in layout 1: one panel, 384 bytes
  REQUIRE(f.u64(f.entry_of(kFc) + entry::kBytes) == 384);
  expect_refused(mutated(kFc, 96, 380, true), "tensor test.fc_panels: bytes is 380, f32 [5,3] in layout fc-panels-32 needs 384");
  expect_refused(mutated(kFc, 108, 0), "tensor test.fc_panels: bytes is 384, f32 [5,3] needs 60");
  expect_refused(mutated(kFc, 72, 33), "bytes is 384, f32 [33,3] in layout fc-panels-32 needs 768");
  // 32 rows still fit the one panel: the same bytes are a valid [32, 3].
  CHECK(open(mutated(kFc, 72, 32)).ok());
  expect_refused(mutated("policy.adec.out.weight", 108, 1),
                 "tensor policy.adec.out.weight: bytes is 384, f32 [12,8] in layout fc-panels-32 needs 1024");
  expect_refused(mutated("detector.backbone.body.conv1.weight", 108, 1),
                 "tensor detector.backbone.body.conv1.weight: layout 1 (fc-panels-32) needs 2 dims [out, in], file has 4");
  expect_refused(mutated("detector.backbone.body.conv1.bias", 108, 1), "needs 2 dims [out, in], file has 1");
  {
    // numel x 4 fits 64 bits, the padded panels do not: (2^32 - 31) rows -> 2^32, x 2^30 x 4.
    FileBuffer g = mutated(kFc, 72, 0xFFFFFFE1u);
    g.put_u32(g.entry_of(kFc) + entry::kShape + 4, 1u << 30);
    g.fix_table_crc();
    expect_refused(g, "tensor test.fc_panels: shape overflows 64 bits");
  }
}

TEST_CASE("layout 2 entries: f32 [out,in,3,3], bytes of 36 padded planes") {
  const FileBuffer f = small_file();
  auto mutated = [&](const char* name, std::size_t field, uint64_t v, bool wide = false) {
    FileBuffer g = f;
    const std::size_t e = g.entry_of(name);
    if (wide) {
      g.put_u64(e + field, v);
    } else {
      g.put_u32(e + field, uint32_t(v));
    }
    g.fix_table_crc();
    return g;
  };
  const char* const kWf4 = "test.conv3x3.weight_wf4";  // f32 [2,3,3,3]: 36 x (6 + 16) x 4 bytes
  REQUIRE(f.u64(f.entry_of(kWf4) + entry::kBytes) == 3168);
  expect_refused(mutated(kWf4, 96, 3164, true),
                 "tensor test.conv3x3.weight_wf4: bytes is 3164, f32 [2,3,3,3] in layout winograd-f4 needs 3168");
  expect_refused(mutated(kWf4, 108, 0), "tensor test.conv3x3.weight_wf4: bytes is 3168, f32 [2,3,3,3] needs 216");
  expect_refused(mutated(kWf4, 72, 3), "bytes is 3168, f32 [3,3,3,3] in layout winograd-f4 needs 3600");
  // [3, 2, 3, 3] has the same out x in: the same bytes are valid (require tells them apart).
  {
    FileBuffer g = mutated(kWf4, 72, 3);
    g.put_u32(g.entry_of(kWf4) + entry::kShape + 4, 2);
    g.fix_table_crc();
    CHECK(open(g).ok());
  }
  expect_refused(mutated(kWf4, 84, 2),
                 "tensor test.conv3x3.weight_wf4: layout 2 (winograd-f4) needs an f32 [out,in,3,3], file has f32 [2,3,3,2]");
  expect_refused(mutated(kWf4, 64, 3),  // i32: same element size
                 "layout 2 (winograd-f4) needs an f32 [out,in,3,3], file has i32 [2,3,3,3]");
  expect_refused(mutated("policy.adec.out.weight", 108, 2),
                 "tensor policy.adec.out.weight: layout 2 (winograd-f4) needs an f32 [out,in,3,3], file has f32 [12,8]");
  expect_refused(mutated("test.u8_4d", 108, 2), "needs an f32 [out,in,3,3], file has u8 [2,3,4,5]");
  expect_refused(mutated("detector.backbone.body.conv1.weight", 108, 2),
                 "needs an f32 [out,in,3,3], file has f32 [4,3,2,2]");
  {
    // numel x 4 = 2^57 x 36 fits 64 bits, the 36 planes of 2^57 + 16 floats do not.
    FileBuffer g = mutated(kWf4, 72, 1u << 31);
    g.put_u32(g.entry_of(kWf4) + entry::kShape + 4, 1u << 26);
    g.fix_table_crc();
    expect_refused(g, "tensor test.conv3x3.weight_wf4: shape overflows 64 bits");
  }
}

TEST_CASE("layout 4 entries: an i8 of 2 to 4 dims, rows padded to 4 bytes") {
  const FileBuffer f = small_file();
  {
    // test.i8 [3,5] in layout 4 stores 3 rows of 8 bytes: its 15 bytes are refused.
    FileBuffer g = f;
    g.put_u32(g.entry_of("test.i8") + 108, lwit::kLayoutInt8Rows4);
    g.fix_table_crc();
    expect_refused(g, "tensor test.i8: bytes is 15, i8 [3,5] in layout int8-rows4 needs 24");
  }
  {
    FileBuffer g = f;
    g.put_u32(g.entry_of("test.u8_4d") + 108, lwit::kLayoutInt8Rows4);
    g.fix_table_crc();
    expect_refused(g, "tensor test.u8_4d: layout 4 (int8-rows4) needs an i8 of 2 to 4 dims, file has u8");
  }
  ModelFile m;
  REQUIRE(m.open(f.data(), f.size()).ok());
  lwit::TensorView t;
  REQUIRE(m.require("test.q.weight", lwit::DType::kI8, {2, 3, 2, 2}, &t, lwit::kLayoutInt8Rows4).ok());
  CHECK(t.bytes == 24);
}

TEST_CASE("quantisation parameters outside their rules are refused naming the tensor") {
  const struct {
    const char* file;
    const char* message;
  } cases[] = {
      {"bad_scale_zero.lwt", "tensor test.q.weight.scale: element 1 is 0; a scale must be finite and > 0"},
      {"bad_scale_negative.lwt", "tensor test.q.weight.scale: element 0 is -0.01; a scale must be finite and > 0"},
      {"bad_scale_nan.lwt", "tensor test.q.input_scale: element 0 is nan; a scale must be finite and > 0"},
      {"bad_scale_inf.lwt", "tensor test.q.output_scale: element 0 is inf; a scale must be finite and > 0"},
      {"bad_scale_dtype.lwt", "tensor test.q.input_scale: a quantisation scale must be f32, file has i32"},
      {"bad_multiplier.lwt", "tensor test.q.weight.multiplier: element 0 is -1; a multiplier must be in [0, 2147483647]"},
      {"bad_shift.lwt", "tensor test.q.weight.shift: element 1 is 63; a shift must be in [1, 62]"},
      {"bad_zero_point.lwt", "tensor test.q.input_zero_point: element 0 is 256; a zero point must be in [0, 255]"},
  };
  for (const auto& c : cases) {
    CAPTURE(std::string(c.file));
    const FileBuffer f = lwit_test::read_file(lwit_test::weights_fixture(c.file));
    REQUIRE_MESSAGE(!f.empty(), "missing fixture ", c.file);
    expect_refused(f, c.message);
    // Checked without the data checksums too: the values are read, not only summed.
    const Status s = open(f, false);
    CHECK_FALSE(s.ok());
  }
}

TEST_CASE("tensor names: NUL-terminated, printable, padded, strictly sorted") {
  const FileBuffer f = small_file();
  auto with_name = [&](uint32_t i, const char* bytes, std::size_t n) {
    FileBuffer g = f;
    std::memset(g.data() + g.entry(i), 0, 64);
    std::memcpy(g.data() + g.entry(i), bytes, n);
    g.fix_table_crc();
    return g;
  };
  const std::string a64(64, 'a');
  expect_refused(with_name(0, a64.data(), 64), "not NUL-terminated within 64 bytes");
  expect_refused(with_name(0, "", 0), "tensor table entry 0: empty name");
  expect_refused(with_name(0, "de tector", 9), "printable ASCII");
  expect_refused(with_name(0, "d\x01", 2), "name byte 1 is 0x01");
  expect_refused(with_name(0, "a\0b", 3), "not NUL-padded");
  // Duplicate: entry 1 gets entry 0's name.
  const char* first = reinterpret_cast<const char*>(f.data() + f.entry(0));
  expect_refused(with_name(1, first, std::strlen(first)), "not sorted by name");
  {  // Two names swapped (the data fields stay): names out of order.
    FileBuffer g = f;
    const std::size_t a = g.entry_of("meta.action_names"), b = a + 128;
    uint8_t tmp[64];
    std::memcpy(tmp, g.data() + a, 64);
    std::memcpy(g.data() + a, g.data() + b, 64);
    std::memcpy(g.data() + b, tmp, 64);
    g.fix_table_crc();
    expect_refused(g, "tensor table not sorted by name: meta.action_names comes after "
                      "meta.action_names.offsets");
  }
  {  // Two whole entries swapped: the first check to fail sees another tensor's data
     // where its padding should be.
    FileBuffer g = f;
    const std::size_t a = g.entry_of("meta.action_names"), b = a + 128;
    uint8_t tmp[128];
    std::memcpy(tmp, g.data() + a, 128);
    std::memcpy(g.data() + a, g.data() + b, 128);
    std::memcpy(g.data() + b, tmp, 128);
    g.fix_table_crc();
    CHECK_FALSE(open(g).ok());
  }
}

TEST_CASE("overlapping tensors and data out of table order are refused") {
  const FileBuffer f = small_file();
  const uint32_t count = f.tensor_count();
  {  // entry 1's data placed on entry 0's
    FileBuffer g = f;
    g.put_u64(g.entry(1) + 88, g.u64(g.entry(0) + 88));
    g.fix_tensor_crc(1);
    expect_refused(g, "overlaps or precedes");
  }
  {  // a tensor's data placed one 64-byte block into the previous tensor's
    FileBuffer g = f;
    const uint32_t i = static_cast<uint32_t>(g.index_of("meta.class_names.offsets"));
    const std::size_t prev = g.entry(i - 1), e = g.entry(i);
    REQUIRE(g.u64(prev + 96) > 64);
    g.put_u64(e + 88, g.u64(prev + 88) + 64);
    g.fix_tensor_crc(i);
    expect_refused(g, "tensor meta.class_names.offsets: data at");
    expect_refused(g, "overlaps or precedes the previous tensor meta.class_names");
  }
  {  // two equal-size tensors with their data swapped: each CRC is right, order is not
    FileBuffer g = f;
    const std::size_t a = g.entry_of("detector.backbone.body.conv1.bias");
    const std::size_t b = g.entry_of("test.i32");
    REQUIRE(g.u64(a + 96) == g.u64(b + 96));
    const uint64_t off_a = g.u64(a + 88);
    const uint32_t crc_a = g.u32(a + 104);
    g.put_u64(a + 88, g.u64(b + 88));
    g.put_u32(a + 104, g.u32(b + 104));
    g.put_u64(b + 88, off_a);
    g.put_u32(b + 104, crc_a);
    g.fix_table_crc();
    expect_refused(g, "data must follow table order");
  }
  {  // non-zero padding between tensors and after the last one
    FileBuffer g = f;
    const std::size_t e = g.entry(0);
    const std::size_t end = g.u64(e + 88) + g.u64(e + 96);
    REQUIRE(end % 64 != 0);
    g.data()[end] = 1;
    expect_refused(g, "padding before its data is not zero");
    g = f;
    const std::size_t last = g.entry(count - 1);
    const std::size_t last_end = g.u64(last + 88) + g.u64(last + 96);
    REQUIRE(last_end < g.size());
    g.data()[g.size() - 1] = 1;
    expect_refused(g, "padding after the last tensor");
  }
}

TEST_CASE("string lists that break a rule") {
  struct Case {
    const char* file;
    const char* message;
  };
  const Case cases[] = {
      {"bad_class_count.lwt", "meta.class_names holds 118 strings, this build (C) needs 119"},
      {"bad_action_kind.lwt", "meta.action_kinds[3] (PickupObject) is 3, must be 0 (nav) or 1 (manip)"},
      {"bad_complete_kind.lwt", "meta.action_kinds[12] (COMPLETE) is 1, must be 2 (virtual)"},
      {"bad_action_kinds_dtype.lwt", "tensor meta.action_kinds: dtype u8 expected, file has u32"},
      {"bad_complete_not_last.lwt", "meta.action_names[12] is 'LookDown_15', must be COMPLETE"},
      {"bad_view_order.lwt", "meta.view_names[1] is 'right', must be left"},
      {"bad_view_control_bytes.lwt", "meta.view_names[1] is 'le\\x0aft\\xc3\\xa9', must be left"},
      {"bad_missing_view_offsets.lwt", "string list meta.view_names.offsets missing"},
      {"bad_vocab_unsorted.lwt", "meta.vocab.sorted is not in byte order at position 3"},
      {"bad_vocab_index.lwt", "meta.vocab.sorted[5] is 12, the vocabulary has 12 words"},
      {"bad_vocab_repeat.lwt", "meta.vocab.sorted repeats index"},
      {"bad_vocab_duplicate.lwt", "meta.vocab: word 'knife' appears twice (indices 7 and 11)"},
      {"bad_vocab_sorted_count.lwt", "tensor meta.vocab.sorted: shape [12] expected, file has [11]"},
      {"bad_offsets_decreasing.lwt", "meta.class_names.offsets[6] is"},
      {"bad_offsets_end.lwt", "meta.class_names.offsets ends at"},
      {"bad_offsets_start.lwt", "meta.view_names.offsets[0] is 1, must be 0"},
      {"bad_offsets_dtype.lwt", "tensor meta.view_names.offsets: must be u32 [n], file has i32 [6]"},
  };
  for (const Case& c : cases) {
    const FileBuffer f = lwit_test::read_file(lwit_test::weights_fixture(c.file));
    REQUIRE_MESSAGE(!f.empty(), "missing fixture ", c.file);
    const Status s = open(f);
    CHECK_MESSAGE(!s.ok(), c.file, " was accepted");
    CHECK_MESSAGE(contains(s.message, c.message), c.file, ": '", s.message, "'");
  }
}

TEST_CASE("the buffer itself: null and misaligned base pointers") {
  const FileBuffer f = small_file();
  ModelFile m;
  Status s = m.open(nullptr, 1000);
  CHECK(s.code == StatusCode::kInvalidArgument);
  for (std::size_t misalign : {1, 4, 8, 16, 32, 63}) {
    const FileBuffer g = f.prefix(f.size(), misalign);
    s = m.open(g.data(), g.size());
    CHECK(s.code == StatusCode::kInvalidArgument);
    CHECK(contains(s.message, "not 64-byte aligned"));
  }
  CHECK_FALSE(m.is_open());
}

TEST_CASE("a failed open leaves the previously opened file in place") {
  const FileBuffer f = small_file();
  ModelFile m;
  REQUIRE(m.open(f.data(), f.size()).ok());
  const void* data = m.data();
  const uint32_t count = m.tensor_count();
  lwit::TensorView before;
  REQUIRE(m.find("test.i16", &before));

  std::vector<FileBuffer> bad;
  bad.push_back(f.prefix(f.size() - 1));
  bad.push_back(lwit_test::read_file(lwit_test::weights_fixture("bad_size_d.lwt")));
  bad.push_back(lwit_test::read_file(lwit_test::weights_fixture("bad_vocab_duplicate.lwt")));
  bad.push_back(lwit_test::read_file(lwit_test::weights_fixture("bad_view_order.lwt")));
  bad.push_back(f.prefix(f.size(), 8));
  FileBuffer flipped = f;
  flipped.data()[f.size() - 200] ^= 1;
  bad.push_back(flipped);
  for (const FileBuffer& b : bad) {
    REQUIRE_FALSE(m.open(b.data(), b.size()).ok());
    CHECK(m.is_open());
    CHECK(m.data() == data);
    CHECK(m.size() == f.size());
    CHECK(m.tensor_count() == count);
    CHECK(m.meta().V == 12);
    CHECK(m.meta().d == 512);
    lwit::TensorView after;
    REQUIRE(m.find("test.i16", &after));
    CHECK(after.data == before.data);
    CHECK(m.vocab_index("tomato", 6) == 9);
    CHECK(m.class_names().bytes >= reinterpret_cast<const char*>(f.data()));
    CHECK(m.class_names().bytes < reinterpret_cast<const char*>(f.data() + f.size()));
  }
}

namespace {

// What a successful open guarantees, checked from the outside: "" or what is violated.
const char* open_invariant_violated(const ModelFile& m, const FileBuffer& f) {
  const uint8_t* lo = f.data();
  const uint8_t* hi = f.data() + f.size();
  const uint8_t* prev_end = nullptr;
  for (uint32_t i = 0; i < m.tensor_count(); ++i) {
    const lwit::TensorView t = m.tensor(i);
    const uint8_t* p = static_cast<const uint8_t*>(t.data);
    if (p < lo || t.bytes > static_cast<uint64_t>(hi - p)) return "tensor outside the file";
    if (reinterpret_cast<std::uintptr_t>(p) % 64 != 0) return "tensor not aligned";
    if (t.layout == lwit::kLayoutFcPanels) {  // whole panels of 32 rows (FORMAT.md layout 1)
      if (t.ndim != 2) return "layout 1 without 2 dims";
      if ((uint64_t{t.shape[0]} + 31) / 32 * 32 * t.shape[1] * lwit::dtype_size(t.dtype) != t.bytes) return "bytes";
    } else if (t.layout == lwit::kLayoutWinogradF4) {  // 36 planes of out x in + 16 floats (layout 2)
      if (t.dtype != lwit::DType::kF32 || t.ndim != 4 || t.shape[2] != 3 || t.shape[3] != 3) {
        return "layout 2 not an f32 [out,in,3,3]";
      }
      if (36 * (uint64_t{t.shape[0]} * t.shape[1] + 16) * 4 != t.bytes) return "bytes";
    } else if (static_cast<uint64_t>(t.numel()) * lwit::dtype_size(t.dtype) != t.bytes) {
      return "bytes";
    }
    if (prev_end && p < prev_end) return "tensors overlap";
    prev_end = p + t.bytes;
  }
  for (const lwit::StringList* l :
       {&m.class_names(), &m.action_names(), &m.view_names(), &m.vocab()}) {
    for (uint32_t i = 0; i < l->count; ++i) {
      const uint8_t* s = reinterpret_cast<const uint8_t*>(l->str(i));
      if (s < lo || s + l->len(i) > hi) return "string outside the file";
    }
  }
  for (uint32_t i = 0; i < m.vocab().count; ++i) {
    if (m.vocab_index(m.vocab().str(i), m.vocab().len(i)) != int32_t(i)) return "vocab lookup";
  }
  return "";
}

}  // namespace

TEST_CASE("random corruption behind recomputed checksums: refused or consistent, never a crash") {
  // Under ASan/UBSan (scripts/test.sh --sanitize) this also proves that no field value
  // leads the reader out of bounds.
  const FileBuffer f = small_file();
  const std::size_t structure = f.data_offset();
  std::vector<uint32_t> meta_tensors;
  for (uint32_t i = 0; i < f.tensor_count(); ++i) {
    if (std::strncmp(reinterpret_cast<const char*>(f.data() + f.entry(i)), "meta.", 5) == 0) {
      meta_tensors.push_back(i);
    }
  }
  uint64_t state = 0x9E3779B97F4A7C15ull;
  auto next = [&state] {  // xorshift64*: deterministic, platform-independent
    state ^= state >> 12;
    state ^= state << 25;
    state ^= state >> 27;
    return state * 0x2545F4914F6CDD1Dull;
  };
  const uint64_t interesting[] = {0, 1, 63, 64, 128, 0xFFFFFFFFull, 0x100000000ull,
                                  ~uint64_t{0}, ~uint64_t{63}, f.size(), f.size() - 64};
  int refused = 0, accepted = 0;
  for (int iter = 0; iter < 20000; ++iter) {
    FileBuffer g = f;
    const int kind = static_cast<int>(next() % 3);
    if (kind == 0) {  // random bytes of the header, meta or table
      for (int k = 0, n = 1 + static_cast<int>(next() % 4); k < n; ++k) {
        g.data()[next() % structure] = static_cast<uint8_t>(next());
      }
    } else if (kind == 1) {  // an interesting value in a 4- or 8-byte field
      const std::size_t off = (next() % (structure / 4)) * 4;
      const uint64_t v = interesting[next() % (sizeof(interesting) / sizeof(interesting[0]))];
      if (off + 8 <= structure && next() % 2) {
        g.put_u64(off, v);
      } else {
        g.put_u32(off, static_cast<uint32_t>(v));
      }
    } else {  // bytes inside a metadata list, with its checksum recomputed
      const uint32_t t = meta_tensors[next() % meta_tensors.size()];
      const std::size_t off = g.u64(g.entry(t) + 88), bytes = g.u64(g.entry(t) + 96);
      for (int k = 0, n = 1 + static_cast<int>(next() % 3); k < n; ++k) {
        g.data()[off + next() % bytes] = static_cast<uint8_t>(next());
      }
      g.fix_tensor_crc(t);
    }
    // Recompute the structure checksums where the (maybe mutated) header still lets us.
    const uint64_t table_bytes = 128ull * g.tensor_count();
    if (g.tensor_count() <= 65536 && g.table_offset() <= g.size() &&
        table_bytes <= g.size() - g.table_offset()) {
      g.put_u32(72, lwit::crc32(g.data() + g.table_offset(), table_bytes));
    }
    g.put_u32(52, lwit::crc32(g.data() + 128, 256));
    g.fix_header_crc();

    ModelFile m;
    if (m.open(g.data(), g.size()).ok()) {
      ++accepted;
      const char* violated = open_invariant_violated(m, g);
      CHECK_MESSAGE(violated[0] == 0, "iteration ", iter, ": ", std::string(violated));
    } else {
      ++refused;
    }
  }
  MESSAGE("random corruption: ", refused, " refused, ", accepted, " accepted and consistent");
  CHECK(refused > 15000);
}
