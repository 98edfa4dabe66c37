// The detector heads' own kernels against their naive references: RoIAlign (borders,
// degenerate and tiny boxes, all levels, both pooled sizes, aligned or not) must be
// bit-identical; NMS must keep exactly what the naive greedy loop keeps in the same order
// (ties, identical boxes, zero boxes, thresholds); batched NMS's two paths must agree with a
// naive per-group NMS. No heap allocation in any of them.
#include <doctest/doctest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <random>
#include <vector>

#include "alloc_counter.h"
#include "core/arena.h"
#include "detector/roi_heads.h"
#include "kernels/dispatch.h"
#include "kernels/nms.h"
#include "kernels/reference/nms.h"
#include "kernels/reference/roi_align.h"
#include "kernels/roi_align.h"
#include "lwit/thread_pool.h"

namespace {

std::vector<float> random_vector(std::mt19937& rng, std::size_t n) {
  std::normal_distribution<float> d(0.0f, 1.0f);
  std::vector<float> v(n);
  for (float& x : v) x = d(rng);
  return v;
}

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

struct Box4 {
  float v[4];
};

std::vector<Box4> random_nms_boxes(std::mt19937& rng, int n, float max_side) {
  std::uniform_real_distribution<float> pos(0.0f, 300.0f), side(1.0f, max_side);
  std::vector<Box4> b(n);
  for (Box4& x : b) {
    x.v[0] = pos(rng);
    x.v[1] = pos(rng);
    x.v[2] = x.v[0] + side(rng);
    x.v[3] = x.v[1] + side(rng);
  }
  return b;
}

constexpr lwit::kernels::Isa kAllIsas[] = {lwit::kernels::Isa::kPlain, lwit::kernels::Isa::kAvx2,
                                           lwit::kernels::Isa::kAvx512, lwit::kernels::Isa::kNeon};

const float (*as_boxes(const std::vector<Box4>& b))[4] {
  return reinterpret_cast<const float(*)[4]>(b.data());
}

// The visiting order nms() uses: decreasing score, ties by increasing index.
std::vector<int64_t> sorted_order(const std::vector<float>& scores) {
  std::vector<int64_t> order(scores.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = int64_t(i);
  std::stable_sort(order.begin(), order.end(), [&](int64_t a, int64_t b) { return scores[a] > scores[b]; });
  return order;
}

std::vector<int64_t> run_nms(const std::vector<Box4>& boxes, const std::vector<float>& scores, double t) {
  std::vector<uint8_t> buffer(lwit::nms_scratch_bytes(int64_t(boxes.size())) + 64);
  lwit::Arena arena(buffer.data(), buffer.size());
  std::vector<int64_t> keep(boxes.size());
  const int64_t kept = lwit::nms(as_boxes(boxes), scores.data(), int64_t(boxes.size()), t, arena, keep.data());
  REQUIRE(kept >= 0);
  keep.resize(kept);
  return keep;
}

std::vector<int64_t> naive_nms(const std::vector<Box4>& boxes, const std::vector<float>& scores, double t) {
  const std::vector<int64_t> order = sorted_order(scores);
  std::vector<int64_t> keep(boxes.size());
  keep.resize(lwit::reference::nms_in_order(as_boxes(boxes), order.data(), int64_t(order.size()), t, keep.data()));
  return keep;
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
      const std::vector<float> feature = random_vector(rng, std::size_t(channels) * size * size);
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
              for (lwit::kernels::Isa isa : kAllIsas) {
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
    const std::vector<float> chw = random_vector(rng, std::size_t(channels) * plane);
    for (const std::array<int, 2>& range : std::vector<std::array<int, 2>>{{0, plane}, {5, 6}, {3, 100}, {17, 50}}) {
      std::vector<float> want(chw.size(), -1.0f);
      for (int p = range[0]; p < range[1]; ++p)
        for (int c = 0; c < channels; ++c) want[std::size_t(p) * channels + c] = chw[std::size_t(c) * plane + p];
      for (lwit::kernels::Isa isa : kAllIsas) {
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
    levels.push_back(random_vector(rng, std::size_t(lwit::kFpnChannels) * size * size));
    pyramid.level[l] = levels.back().data();
    pyramid.height[l] = pyramid.width[l] = size;
  }
  // 600 boxes: two visiting-order blocks of up to 512; every level; edge cases.
  std::vector<Box4> boxes = random_nms_boxes(rng, 590, 320.0f);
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

TEST_CASE("nms keeps what the naive greedy loop keeps, in the same order") {
  std::mt19937 rng(11);
  const lwit::kernels::Isa initial = lwit::kernels::active_isa();
  for (int trial = 0; trial < 30; ++trial) {
    const int n = 1 + int(rng() % 400);
    std::vector<Box4> boxes = random_nms_boxes(rng, n, trial % 2 ? 40.0f : 150.0f);
    std::vector<float> scores(n);
    for (float& s : scores) s = float(rng() % (trial % 3 == 0 ? 5 : 100000)) / 7.0f;  // ties every 3rd
    if (trial % 5 == 0) {  // identical and zero-area boxes
      for (int i = 0; i < n / 3; ++i) boxes[i] = boxes[0];
      for (int i = n / 3; i < n / 2; ++i) boxes[i].v[2] = boxes[i].v[0];
    }
    for (double t : {0.0, 0.3, 0.5, 0.7, 1.0}) {
      const std::vector<int64_t> want = naive_nms(boxes, scores, t);
      for (lwit::kernels::Isa isa : kAllIsas) {  // every compiled copy of the suppression loop
        if (!lwit::kernels::set_isa(isa)) continue;
        INFO("trial " << trial << " n " << n << " threshold " << t << " body " << lwit::kernels::isa_name(isa));
        CHECK(run_nms(boxes, scores, t) == want);
      }
      lwit::kernels::set_isa(initial);
    }
  }
}

TEST_CASE("nms compares the float IoU with the double threshold exactly") {
  // IoU of these two boxes in float, as nms computes it: 7 * 10 / (100 + 100 - 70).
  const std::vector<Box4> boxes = {Box4{{0.0f, 0.0f, 10.0f, 10.0f}}, Box4{{3.0f, 0.0f, 13.0f, 10.0f}}};
  const std::vector<float> scores = {2.0f, 1.0f};
  const float inter = 7.0f * 10.0f;
  const float iou = inter / (100.0f + 100.0f - inter);
  const double at = double(iou);
  const double below = std::nextafter(at, 0.0), above = std::nextafter(at, 1.0);  // not floats
  const lwit::kernels::Isa initial = lwit::kernels::active_isa();
  for (lwit::kernels::Isa isa : kAllIsas) {
    if (!lwit::kernels::set_isa(isa)) continue;
    INFO("body " << lwit::kernels::isa_name(isa));
    CHECK(run_nms(boxes, scores, at) == std::vector<int64_t>{0, 1});     // iou > at: false
    CHECK(run_nms(boxes, scores, above) == std::vector<int64_t>{0, 1});
    CHECK(run_nms(boxes, scores, below) == std::vector<int64_t>{0});     // iou > below: true
    CHECK(naive_nms(boxes, scores, below) == std::vector<int64_t>{0});
    CHECK(naive_nms(boxes, scores, at) == std::vector<int64_t>{0, 1});
  }
  lwit::kernels::set_isa(initial);
}

TEST_CASE("nms corner cases") {
  std::vector<Box4> boxes = {{{0, 0, 10, 10}}, {{0, 0, 10, 10}}, {{0, 0, 10, 10}}};
  std::vector<float> scores = {0.5f, 0.9f, 0.5f};
  CHECK(run_nms(boxes, scores, 0.5) == std::vector<int64_t>{1});
  CHECK(run_nms(boxes, scores, 1.0).size() == 3);  // IoU 1 is not > 1
  // Zero-area boxes: IoU is 0/0 = NaN, never > threshold: all kept.
  std::vector<Box4> zeros = {{{5, 5, 5, 5}}, {{5, 5, 5, 5}}};
  CHECK(run_nms(zeros, {0.2f, 0.1f}, 0.5) == std::vector<int64_t>{0, 1});
  CHECK(run_nms({}, {}, 0.5).empty());
  // An IoU equal to the threshold is kept; just above the threshold it is suppressed.
  std::vector<Box4> half = {{{0, 0, 10, 10}}, {{0, 0, 10, 20.0f / 3.0f}}};
  const float iou = lwit::reference::box_iou(half[0].v, half[1].v);
  CHECK(run_nms(half, {0.9f, 0.8f}, double(iou)).size() == 2);
  CHECK(run_nms(half, {0.9f, 0.8f}, std::nextafter(double(iou), 0.0)).size() == 1);
}

TEST_CASE("batched_nms: both paths equal a naive per-group nms on well-separated scores") {
  std::mt19937 rng(5);
  for (int n : {50, 999, 1000, 1001, 2500}) {
    std::vector<Box4> boxes = random_nms_boxes(rng, n, 80.0f);
    std::vector<float> scores(n);
    for (int i = 0; i < n; ++i) scores[i] = float(i) / float(n) + 0.25f / float(n) * float(rng() % 3);
    std::shuffle(scores.begin(), scores.end(), rng);
    std::vector<int32_t> groups(n);
    for (int32_t& g : groups) g = int32_t(rng() % 7);
    std::vector<uint8_t> buffer(lwit::batched_nms_scratch_bytes(n, 7) + 64);
    lwit::Arena arena(buffer.data(), buffer.size());
    std::vector<int64_t> keep(n);
    int64_t kept;
    {
      lwit_test::AllocationCounter counter;
      kept = lwit::batched_nms(as_boxes(boxes), scores.data(), groups.data(), n, 0.5, arena, keep.data());
      CHECK(counter.count() == 0);
    }
    REQUIRE(kept >= 0);
    keep.resize(kept);
    // Naive: per group in increasing index order, then all kept by decreasing score.
    std::vector<int64_t> expected;
    for (int32_t g = 0; g < 7; ++g) {
      std::vector<Box4> gb;
      std::vector<float> gs;
      std::vector<int64_t> members;
      for (int i = 0; i < n; ++i) {
        if (groups[i] == g) {
          gb.push_back(boxes[i]);
          gs.push_back(scores[i]);
          members.push_back(i);
        }
      }
      for (int64_t k : naive_nms(gb, gs, 0.5)) expected.push_back(members[k]);
    }
    std::sort(expected.begin(), expected.end(), [&](int64_t a, int64_t b) { return scores[a] > scores[b]; });
    INFO("n " << n);
    CHECK(keep == expected);
  }
}

TEST_CASE("top_k and sort order by decreasing score") {
  std::mt19937 rng(9);
  for (int n : {1, 10, 300, 5000, 70000}) {
    std::vector<float> scores(n);
    for (float& s : scores) s = float(rng() % 1000);
    std::vector<lwit::ScoredIndex> items(n);
    lwit::make_scored_indices(scores.data(), n, items.data());
    const int k = std::min(n, 1000);
    lwit::top_k_by_score(items.data(), n, k);
    std::vector<float> sorted = scores;
    std::sort(sorted.begin(), sorted.end(), std::greater<float>());
    for (int i = 0; i < k; ++i) {
      CHECK(items[i].score == sorted[i]);
      CHECK(scores[items[i].index] == items[i].score);
    }
  }
}
