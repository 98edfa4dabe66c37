// RoIAlign against its naive reference, bit for bit, on every body of the kernel table
// (plain, AVX2, AVX-512, NEON): the CHW and channels-last paths (borders, degenerate and tiny
// boxes, all levels, both pooled sizes, aligned or not), the channels-last copy, and the
// detector's box RoIAlign over the whole pyramid on 1, 2 and 3 threads. No heap allocation.
#include <doctest/doctest.h>

#include <array>
#include <cmath>
#include <cstring>
#include <random>
#include <vector>

#include "alloc_counter.h"
#include "core/arena.h"
#include "detector/roi_heads.h"
#include "kernels/dispatch.h"
#include "kernels/reference/roi_align.h"
#include "kernels/roi_align.h"
#include "lwit/thread_pool.h"
#include "test_boxes.h"
#include "test_harness.h"

namespace {

using lwit_test::as_boxes;
using lwit_test::Box4;

std::vector<std::array<float, 4>> test_boxes(std::mt19937& rng, float image) {
  std::vector<std::array<float, 4>> boxes = {
      {0.0f, 0.0f, image, image},        {image - 3.0f, image - 3.0f, image, image},
      {0.0f, 0.0f, 0.5f, 0.5f},          {image - 0.1f, 10.0f, image, 10.1f},
      {50.0f, 50.0f, 50.0f, 50.0f},      {-20.0f, -20.0f, 30.0f, 30.0f},
      {image - 10.0f, -5.0f, image + 30.0f, 40.0f}, {image + 5.0f, image + 5.0f, image + 25.0f, image + 25.0f},
      {100.0f, 100.0f, 100.3f, 180.0f},  {0.0f, 0.0f, 320.0f, 320.0f},
  };
  std::uniform_real_distribution<float> pos(0.0f, image), side(0.5f, 200.0f);
  for (int i = 0; i < 30; ++i) {
    const float x = pos(rng), y = pos(rng);
    boxes.push_back({x, y, x + side(rng), y + side(rng)});
  }
  return boxes;
}

}  // namespace

TEST_CASE("roi_align (CHW and channels-last bodies) equals the naive reference bit for bit") {
  std::mt19937 rng(7);
  // The AVX-512 CHW body's row path takes the boxes inside the map whose x span is at most
  // 32 pixels at pooled 7 / 14, ratio 1 / 2; the other boxes and ratios 3 and 5 fall back.
  // 5: the channels-last body's one-channel remainder only; 83: a 64-channel pass, a
  // 16-channel pass and a remainder (several 64-channel passes: the 256-channel test
  // below). Every compiled copy of each body (plain, AVX2, AVX-512, NEON). Pooled 14 at ratio 5
  // (70 sample columns) builds the sample table in two chunks of x coordinates.
  const lwit::kernels::Isa initial = lwit::kernels::active_isa();
  for (int channels : {5, 83}) {
    for (int level = 0; level < 4; ++level) {
      const int size = 80 >> level;
      const std::vector<float> feature = lwit_test::normal_floats(rng, std::size_t(channels) * size * size);
      std::vector<float> hwc(feature.size());
      for (int c = 0; c < channels; ++c)
        for (int p = 0; p < size * size; ++p) hwc[std::size_t(p) * channels + c] = feature[std::size_t(c) * size * size + p];
      for (int pooled : {7, 14}) {
        for (bool aligned : {false, true}) {
          for (int ratio : {1, 2, 3, 5}) {
            if (channels > 5 && ratio >= 3) continue;  // keeps the test fast; 5 covers it
            if (ratio == 5 && pooled != 14) continue;
            lwit::RoiAlignShape s;
            s.channels = channels;
            s.height = s.width = size;
            s.pooled_h = s.pooled_w = pooled;
            s.sampling_ratio = ratio;
            s.spatial_scale = 1.0f / float(4 << level);
            s.aligned = aligned;
            std::vector<lwit::RoiAlignSample> samples(s.samples());
            for (const auto& box : test_boxes(rng, 300.0f)) {
              std::vector<float> naive(std::size_t(channels) * pooled * pooled, -2.0f);
              lwit::reference::roi_align(s, feature.data(), box.data(), naive.data());
              INFO("channels " << channels << " level " << level << " pooled " << pooled << " aligned "
                               << aligned << " ratio " << ratio << " box " << box[0] << "," << box[1]
                               << "," << box[2] << "," << box[3]);
              // Every body on the CHW map and on a transposed (channels-last) copy of it.
              for (lwit::kernels::Isa isa : lwit_test::available_isas()) {
                if (!lwit::kernels::set_isa(isa)) continue;
                std::vector<float> fast(naive.size(), -1.0f);
                {
                  lwit_test::AllocationCounter counter;
                  lwit::roi_align(s, feature.data(), box.data(), samples.data(), fast.data());
                  CHECK(counter.count() == 0);
                }
                INFO("body " << lwit::kernels::isa_name(isa));
                CHECK(std::memcmp(fast.data(), naive.data(), fast.size() * sizeof(float)) == 0);
                std::vector<float> from_hwc(fast.size(), -3.0f);
                {
                  lwit_test::AllocationCounter counter;
                  lwit::roi_align_hwc(s, hwc.data(), box.data(), samples.data(), from_hwc.data());
                  CHECK(counter.count() == 0);
                }
                CHECK(std::memcmp(from_hwc.data(), naive.data(), fast.size() * sizeof(float)) == 0);
              }
              lwit::kernels::set_isa(initial);
            }
          }
        }
      }
    }
  }
}

TEST_CASE("roi_align_channels_last is the transposed copy on every body") {
  std::mt19937 rng(11);
  const lwit::kernels::Isa initial = lwit::kernels::active_isa();
  // 16 and 256: whole vectors; 37: two 16-channel blocks and a remainder. Pixel ranges
  // start and end off any vector boundary.
  for (int channels : {16, 37, 256}) {
    const int height = 9, width = 13, plane = height * width;
    const std::vector<float> chw = lwit_test::normal_floats(rng, std::size_t(channels) * plane);
    for (const std::array<int, 2>& range : std::vector<std::array<int, 2>>{{0, plane}, {5, 6}, {3, 100}, {17, 50}}) {
      std::vector<float> want(chw.size(), -1.0f);
      for (int p = range[0]; p < range[1]; ++p)
        for (int c = 0; c < channels; ++c) want[std::size_t(p) * channels + c] = chw[std::size_t(c) * plane + p];
      for (lwit::kernels::Isa isa : lwit_test::available_isas()) {
        if (!lwit::kernels::set_isa(isa)) continue;
        std::vector<float> got(chw.size(), -1.0f);
        {
          lwit_test::AllocationCounter counter;
          lwit::roi_align_channels_last(chw.data(), channels, plane, range[0], range[1], got.data());
          CHECK(counter.count() == 0);
        }
        INFO("body " << lwit::kernels::isa_name(isa) << " channels " << channels << " pixels " << range[0] << ".."
                     << range[1]);
        CHECK(std::memcmp(got.data(), want.data(), got.size() * sizeof(float)) == 0);
      }
      lwit::kernels::set_isa(initial);
    }
  }
}

TEST_CASE("box RoIAlign over the channels-last pyramid: bit-identical to the CHW path on 1, 2 and 3 threads") {
  std::mt19937 rng(13);
  std::vector<std::vector<float>> levels;
  lwit::FpnFeatures pyramid;
  for (int l = 0; l < lwit::kRoiLevels; ++l) {
    const int size = lwit::fpn_level_size(l);
    levels.push_back(lwit_test::normal_floats(rng, std::size_t(lwit::kFpnChannels) * size * size));
    pyramid.level[l] = levels.back().data();
    pyramid.height[l] = pyramid.width[l] = size;
  }
  // 600 boxes: two visiting-order blocks of up to 512; every level; edge cases.
  std::vector<Box4> boxes = lwit_test::random_boxes(rng, 590, 320.0f);
  const float nan = std::nanf("");
  for (const Box4& b : std::vector<Box4>{{{0, 0, 0, 0}}, {{-50, -50, 10, 10}}, {{290, 290, 400, 400}}, {{0, 0, 300, 300}},
                                        {{nan, 10, 20, 30}}, {{5, 5, 5.5f, 300}}, {{100, 100, 100, 100}},
                                        {{1e9f, 1e9f, 2e9f, 2e9f}}, {{-1e9f, 0, 0, 1}}, {{7, 3, 2, 1}}}) {
    boxes.push_back(b);
  }
  const int n = int(boxes.size());
  const std::size_t row = lwit::kBoxHeadInputs;
  std::vector<unsigned char> memory(std::size_t(40) << 20);
  std::vector<float> want(row * n, -1.0f);
  {
    lwit::Arena arena(memory.data(), memory.size());
    REQUIRE(lwit::multiscale_roi_align(pyramid, as_boxes(boxes), n, lwit::kBoxPool, want.data(), arena,
                                       lwit::serial_executor()).ok());
  }
  lwit::ThreadPool two(2), three(3);
  lwit::Executor* executors[] = {&lwit::serial_executor(), &two, &three};
  for (lwit::Executor* executor : executors) {
    INFO("threads " << executor->threads());
    lwit::Arena arena(memory.data(), memory.size());
    lwit::ChannelsLastPyramid hwc;
    REQUIRE(lwit::make_channels_last_pyramid(pyramid, arena, *executor, &hwc).ok());
    int misplaced = 0;
    for (int l = 0; l < lwit::kRoiLevels; ++l) {
      const int plane = pyramid.height[l] * pyramid.width[l];
      for (int c = 0; c < lwit::kFpnChannels; ++c)
        for (int p = 0; p < plane; ++p)
          misplaced += hwc.level[l][std::size_t(p) * lwit::kFpnChannels + c] != levels[l][std::size_t(c) * plane + p];
    }
    CHECK(misplaced == 0);
    std::vector<float> got(want.size(), -2.0f);
    REQUIRE(lwit::multiscale_roi_align_hwc(pyramid, hwc, as_boxes(boxes), n, lwit::kBoxPool, got.data(), arena,
                                           *executor).ok());
    CHECK(std::memcmp(got.data(), want.data(), want.size() * sizeof(float)) == 0);
  }
}

TEST_CASE("roi_align of a region outside the map is zero; inside a constant map it is the constant") {
  lwit::RoiAlignShape s;
  s.channels = 2;
  s.height = s.width = 10;
  s.pooled_h = s.pooled_w = 7;
  s.spatial_scale = 1.0f;
  std::vector<float> feature(200, 3.5f);
  std::vector<lwit::RoiAlignSample> samples(s.samples());
  std::vector<float> out(2 * 49);
  const float outside[4] = {20.0f, 20.0f, 30.0f, 30.0f};
  lwit::roi_align(s, feature.data(), outside, samples.data(), out.data());
  for (float v : out) CHECK(v == 0.0f);
  const float inside[4] = {1.0f, 2.0f, 8.0f, 9.0f};
  lwit::roi_align(s, feature.data(), inside, samples.data(), out.data());
  for (float v : out) CHECK(v == doctest::Approx(3.5f).epsilon(1e-6));
}
