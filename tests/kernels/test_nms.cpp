// NMS against the naive greedy loop on every body of the kernel table: the same boxes kept in
// the same order (ties, identical boxes, zero boxes, thresholds, the float IoU against the
// double threshold); the detector's batched NMS (both paths) against a naive per-group NMS;
// top_k. No heap allocation.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <random>
#include <vector>

#include "alloc_counter.h"
#include "core/arena.h"
#include "detector/roi_heads.h"
#include "kernels/dispatch.h"
#include "kernels/nms.h"
#include "kernels/reference/nms.h"
#include "test_boxes.h"
#include "test_harness.h"

namespace {

using lwit_test::as_boxes;
using lwit_test::Box4;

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

TEST_CASE("nms keeps what the naive greedy loop keeps, in the same order") {
  std::mt19937 rng(11);
  const lwit::kernels::Isa initial = lwit::kernels::active_isa();
  for (int trial = 0; trial < 30; ++trial) {
    const int n = 1 + int(rng() % 400);
    std::vector<Box4> boxes = lwit_test::random_boxes(rng, n, trial % 2 ? 40.0f : 150.0f);
    std::vector<float> scores(n);
    for (float& s : scores) s = float(rng() % (trial % 3 == 0 ? 5 : 100000)) / 7.0f;  // ties every 3rd
    if (trial % 5 == 0) {  // identical and zero-area boxes
      for (int i = 0; i < n / 3; ++i) boxes[i] = boxes[0];
      for (int i = n / 3; i < n / 2; ++i) boxes[i].v[2] = boxes[i].v[0];
    }
    for (double t : {0.0, 0.3, 0.5, 0.7, 1.0}) {
      const std::vector<int64_t> want = naive_nms(boxes, scores, t);
      for (lwit::kernels::Isa isa : lwit_test::available_isas()) {  // every compiled copy of the suppression loop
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
  for (lwit::kernels::Isa isa : lwit_test::available_isas()) {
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
    std::vector<Box4> boxes = lwit_test::random_boxes(rng, n, 80.0f);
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
