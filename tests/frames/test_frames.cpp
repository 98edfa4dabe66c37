// Frame descriptors (lwit/frame.h): check_frame's refusals, convert_frame's refusals (the
// output untouched), its identity at the same size in every format, no heap allocation,
// and the detector's preprocessing giving the same floats for every format and stride.
// convert_frame's resampling is compared with torch by check_convert_frame.py.
#include <doctest/doctest.h>

#include <cstring>
#include <string>
#include <vector>

#include "alloc_counter.h"
#include "detector/preprocess.h"
#include "lwit/frame.h"

namespace {

// A kW x kH RGB8 test image, and the same pixels in `format` with `pad` bytes after each row.
std::vector<uint8_t> test_rgb() {
  std::vector<uint8_t> rgb(lwit::kModelFrameBytes);
  uint32_t x = 12345;
  for (uint8_t& b : rgb) {
    x = x * 1664525u + 1013904223u;
    b = static_cast<uint8_t>(x >> 24);
  }
  return rgb;
}

std::vector<uint8_t> in_format(const std::vector<uint8_t>& rgb, lwit::PixelFormat format, std::size_t pad,
                               lwit::Frame* frame) {
  const int bpp = lwit::bytes_per_pixel(format);
  const std::size_t stride = std::size_t(lwit::kW) * bpp + pad;
  std::vector<uint8_t> out(stride * lwit::kH, 0xEE);
  const bool bgr = format == lwit::PixelFormat::kBGR8 || format == lwit::PixelFormat::kBGRA8;
  for (int y = 0; y < lwit::kH; ++y) {
    for (int x = 0; x < lwit::kW; ++x) {
      const uint8_t* s = &rgb[(std::size_t(y) * lwit::kW + x) * 3];
      uint8_t* d = &out[y * stride + std::size_t(x) * bpp];
      d[0] = bgr ? s[2] : s[0];
      d[1] = s[1];
      d[2] = bgr ? s[0] : s[2];
      if (bpp == 4) d[3] = static_cast<uint8_t>(x * 7 + y);
    }
  }
  *frame = lwit::Frame{out.data(), lwit::kW, lwit::kH, stride, format};
  return out;
}

const lwit::PixelFormat kFormats[] = {lwit::PixelFormat::kRGB8, lwit::PixelFormat::kBGR8, lwit::PixelFormat::kRGBA8,
                                      lwit::PixelFormat::kBGRA8};

bool has(const lwit::Status& s, const char* text) { return std::string(s.message).find(text) != std::string::npos; }

}  // namespace

TEST_CASE("check_frame refuses what cannot be read, naming it") {
  uint8_t px[16] = {};
  lwit::Frame f = lwit::packed_frame(px, 2, 2, lwit::PixelFormat::kRGBA8);
  CHECK(f.stride == 8);
  CHECK(lwit::check_frame(f).ok());
  lwit::Frame bad = f;
  bad.data = nullptr;
  CHECK(has(lwit::check_frame(bad, "frame 3"), "frame 3: data is null"));
  bad = f;
  bad.stride = 7;
  lwit::Status s = lwit::check_frame(bad);
  CHECK(s.code == lwit::StatusCode::kInvalidArgument);
  CHECK(has(s, "row stride 7 bytes is less than width x 4 bytes (8) for RGBA8"));
  bad = f;
  bad.width = 0;
  CHECK(has(lwit::check_frame(bad), "size 0x2"));
  bad = f;
  bad.format = static_cast<lwit::PixelFormat>(9);
  CHECK(has(lwit::check_frame(bad), "unknown pixel format 9"));
  bad = f;
  bad.height = 3;
  bad.stride = SIZE_MAX / 2;
  CHECK(has(lwit::check_frame(bad), "overflow"));
  CHECK(lwit::bytes_per_pixel(lwit::PixelFormat::kBGR8) == 3);
  CHECK(std::string(lwit::pixel_format_name(lwit::PixelFormat::kBGRA8)) == "BGRA8");
}

TEST_CASE("convert_frame: the identity at 300x300 in every format and stride, no heap, refusals write nothing") {
  REQUIRE(lwit_test::allocation_counting_works());
  const std::vector<uint8_t> rgb = test_rgb();
  std::vector<uint8_t> out(lwit::kModelFrameBytes);
  for (lwit::PixelFormat format : kFormats) {
    for (std::size_t pad : {std::size_t(0), std::size_t(5)}) {
      CAPTURE(lwit::pixel_format_name(format));
      CAPTURE(pad);
      lwit::Frame f;
      const std::vector<uint8_t> pixels = in_format(rgb, format, pad, &f);
      std::fill(out.begin(), out.end(), 0);
      int64_t allocations = -1;
      lwit::Status s;
      {
        lwit_test::AllocationCounter counter;
        s = lwit::convert_frame(f, nullptr, out.data(), lwit::kW, lwit::kH);
        allocations = counter.count();
      }
      REQUIRE_MESSAGE(s.ok(), s.message);
      CHECK(allocations == 0);
      CHECK(out == rgb);
    }
  }
  // A crop of the whole frame is the same; a crop copies its pixels at the same size.
  lwit::Frame f = lwit::model_frame(rgb.data());
  lwit::FrameRect all{0, 0, lwit::kW, lwit::kH};
  REQUIRE(lwit::convert_frame(f, &all, out.data(), lwit::kW, lwit::kH).ok());
  CHECK(out == rgb);
  lwit::FrameRect part{10, 20, 30, 40};
  std::vector<uint8_t> small(30 * 40 * 3);
  REQUIRE(lwit::convert_frame(f, &part, small.data(), 30, 40).ok());
  CHECK(std::memcmp(&small[0], &rgb[(20 * lwit::kW + 10) * 3], 30 * 3) == 0);
  CHECK(std::memcmp(&small[39 * 30 * 3], &rgb[(59 * lwit::kW + 10) * 3], 30 * 3) == 0);

  const std::vector<uint8_t> untouched(lwit::kModelFrameBytes, 0x5A);
  out = untouched;
  const lwit::FrameRect bad_crops[] = {{-1, 0, 10, 10}, {0, 0, 0, 10}, {295, 0, 6, 10}, {0, 291, 10, 10}};
  for (const lwit::FrameRect& c : bad_crops) {
    const lwit::Status s = lwit::convert_frame(f, &c, out.data(), lwit::kW, lwit::kH);
    CHECK(s.code == lwit::StatusCode::kInvalidArgument);
    CHECK(has(s, "crop"));
  }
  CHECK(has(lwit::convert_frame(f, nullptr, out.data(), 0, 300), "output size 0x300"));
  CHECK(has(lwit::convert_frame(f, nullptr, nullptr, 300, 300), "output is null"));
  lwit::Frame bad = f;
  bad.stride = 10;
  CHECK(has(lwit::convert_frame(bad, nullptr, out.data(), 300, 300), "convert_frame: source: row stride"));
  CHECK(out == untouched);
}

TEST_CASE("the detector's preprocessing reads every format and stride as the packed RGB8 frame, bit for bit") {
  const std::vector<uint8_t> rgb = test_rgb();
  const float mean[3] = {0.485f, 0.456f, 0.406f}, stdev[3] = {0.229f, 0.224f, 0.225f};
  std::vector<float> reference(lwit::kPreprocessedFloats), got(lwit::kPreprocessedFloats);
  lwit::preprocess_frame(rgb.data(), mean, stdev, reference.data());
  for (lwit::PixelFormat format : kFormats) {
    CAPTURE(lwit::pixel_format_name(format));
    lwit::Frame f;
    const std::vector<uint8_t> pixels = in_format(rgb, format, 3, &f);
    std::fill(got.begin(), got.end(), -1.0f);
    lwit::preprocess_frame(f, mean, stdev, got.data());
    CHECK(std::memcmp(got.data(), reference.data(), got.size() * sizeof(float)) == 0);
  }
}
