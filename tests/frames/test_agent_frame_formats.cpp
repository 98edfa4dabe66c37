// The agent on frames given as lwit::Frame (the full converted model, fixture model_ref):
// the same pixels as packed RGB8 pointers (the old overload), a packed RGB8 Frame, BGR8,
// RGBA8 and BGRA8 with padded rows give bit-identical steps, with no heap allocation; a
// frame of another size, stride or format is refused with a clear Status and the agent's
// state stays as it was (the next step gives the reference result).
#include <doctest/doctest.h>

#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "agent_fixture.h"
#include "agent_result_bytes.h"
#include "alloc_counter.h"
#include "episode.h"
#include "lwit/agent.h"
#include "lwit/thread_pool.h"

namespace {

// The frame's kK views in `format`, `pad` bytes after each row.
struct Converted {
  std::vector<uint8_t> pixels[lwit::kK];
  lwit::Frame frames[lwit::kK];
};

void convert(const lwit_io::FrameData& f, lwit::PixelFormat format, std::size_t pad, Converted* out) {
  const int bpp = lwit::bytes_per_pixel(format);
  const bool bgr = format == lwit::PixelFormat::kBGR8 || format == lwit::PixelFormat::kBGRA8;
  const std::size_t stride = std::size_t(lwit::kW) * bpp + pad;
  for (int k = 0; k < lwit::kK; ++k) {
    const uint8_t* rgb = f.images[k].pixels.data();
    std::vector<uint8_t>& p = out->pixels[k];
    p.assign(stride * lwit::kH, 0x77);
    for (int i = 0; i < lwit::kH * lwit::kW; ++i) {
      uint8_t* d = &p[(i / lwit::kW) * stride + std::size_t(i % lwit::kW) * bpp];
      d[0] = rgb[3 * i + (bgr ? 2 : 0)];
      d[1] = rgb[3 * i + 1];
      d[2] = rgb[3 * i + (bgr ? 0 : 2)];
      if (bpp == 4) d[3] = static_cast<uint8_t>(i);  // alpha must not matter
    }
    out->frames[k] = lwit::Frame{p.data(), lwit::kW, lwit::kH, stride, format};
  }
}

using Fixture = lwit_test::AgentFixture;

}  // namespace

TEST_CASE("every pixel format and stride gives the packed RGB8 step's bits, without a heap allocation") {
  REQUIRE(lwit_test::allocation_counting_works());
  Fixture fx;
  lwit::ThreadPool pool(2);
  lwit::AgentStepResult r;
  fx.begin(pool);
  const uint8_t* pointers[lwit::kK];
  for (int k = 0; k < lwit::kK; ++k) pointers[k] = fx.frame.images[k].pixels.data();
  lwit::Status s = fx.agent->step(pointers, pool, &r);
  REQUIRE_MESSAGE(s.ok(), s.message);
  std::vector<uint8_t> reference;
  lwit_test::append_result(r, &reference);

  struct Case {
    lwit::PixelFormat format;
    std::size_t pad;
  };
  const Case cases[] = {{lwit::PixelFormat::kRGB8, 0}, {lwit::PixelFormat::kBGR8, 0},
                        {lwit::PixelFormat::kRGBA8, 64}, {lwit::PixelFormat::kBGRA8, 0},
                        {lwit::PixelFormat::kBGRA8, 13}};
  for (const Case& c : cases) {
    CAPTURE(lwit::pixel_format_name(c.format));
    CAPTURE(c.pad);
    Converted frames;
    convert(fx.frame, c.format, c.pad, &frames);
    fx.begin(pool);
    int64_t allocations = -1;
    {
      lwit_test::AllocationCounter counter;
      s = fx.agent->step(frames.frames, pool, &r);
      allocations = counter.count();
    }
    REQUIRE_MESSAGE(s.ok(), s.message);
    CHECK(allocations == 0);
    std::vector<uint8_t> bytes;
    lwit_test::append_result(r, &bytes);
    CHECK(bytes == reference);
  }
}

TEST_CASE("frames of another size, stride or format are refused before anything changes") {
  Fixture fx;
  lwit::Executor& ex = lwit::serial_executor();
  lwit::AgentStepResult r;
  fx.begin(ex);
  Converted good;
  convert(fx.frame, lwit::PixelFormat::kRGB8, 0, &good);
  const lwit::PolicyEpisodeState before = fx.agent->policy().state();

  struct Bad {
    const char* expect;
    void (*spoil)(lwit::Frame*);
  };
  const Bad bads[] = {
      {"frame 2 (right) is 640x480: the model takes 300x300 (lwit::convert_frame resizes)",
       [](lwit::Frame* f) { f[2].width = 640, f[2].height = 480, f[2].stride = 640 * 3; }},
      {"frame 0 (center) is 300x299", [](lwit::Frame* f) { f[0].height = 299; }},
      {"frame 4 (down): row stride 899 bytes is less than width x 3 bytes (900) for RGB8",
       [](lwit::Frame* f) { f[4].stride = 899; }},
      {"frame 1 (left): unknown pixel format 7", [](lwit::Frame* f) { f[1].format = static_cast<lwit::PixelFormat>(7); }},
      {"frame 3 (up) is null", [](lwit::Frame* f) { f[3].data = nullptr; }},
  };
  for (const Bad& b : bads) {
    CAPTURE(b.expect);
    lwit::Frame frames[lwit::kK];
    std::memcpy(frames, good.frames, sizeof(frames));
    b.spoil(frames);
    const lwit::Status s = fx.agent->step(frames, ex, &r);
    CHECK(s.code == lwit::StatusCode::kInvalidArgument);
    CHECK_MESSAGE(std::string(s.message).find(b.expect) != std::string::npos, s.message);
  }
  CHECK(fx.agent->step(static_cast<const lwit::Frame*>(nullptr), ex, &r).code == lwit::StatusCode::kInvalidArgument);
  CHECK(std::memcmp(&before, &fx.agent->policy().state(), sizeof(before)) == 0);
}
