// all_masks() after detect() on every fixture view against torchvision's masks, with
// test_detector_full's matching and mask criterion (binary IoU >= 0.98), in the stated
// workspace with no heap allocation. (Apart from test_mask_batch: a whole-suite pass of
// detect() per view, left out of the sanitizer run by its "parity" label.)
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "alloc_counter.h"
#include "core/arena.h"
#include "detector/detector.h"
#include "heads_fixture.h"
#include "lwit/thread_pool.h"

namespace {

double binary_iou(const float* a, const float* b, std::size_t n) {
  int inter = 0, uni = 0;
  for (std::size_t k = 0; k < n; ++k) {
    inter += (a[k] > 0.5f) && (b[k] > 0.5f);
    uni += (a[k] > 0.5f) || (b[k] > 0.5f);
  }
  return uni ? double(inter) / uni : 1.0;
}

}  // namespace

// As test_detector_full (same matching and mask criterion), with all_masks() for the masks.
TEST_CASE("detect + all_masks on every fixture view agrees with torchvision's masks") {
  heads_test::BoundModel& m = heads_test::bound_model();
  heads_test::Workspace ws(lwit::kDetectorArenaBytes);
  heads_test::Workspace masks_ws(lwit::kAllMasksArenaBytes);  // exactly the stated bound
  lwit::ThreadPool pool(2);
  double worst_mask = 1.0;
  int detections = 0;
  std::size_t most_used = 0;
  std::vector<float> got(std::size_t(lwit::kN) * lwit::kH * lwit::kW);
  for (const heads_test::FixtureView& v : heads_test::fixture_views()) {
    INFO(v.name);
    lwit_io::NpyArray frame = heads_test::load(v.dir + "frame.npy");
    lwit::Arena arena = ws.arena();
    lwit::ViewDetections d;
    lwit::DetectorContext c;
    REQUIRE(lwit::detect(m.weights, frame.u8(), arena, pool, &d, &c).ok());
    lwit::Arena masks_arena = masks_ws.arena();
    lwit::Status st;
    int64_t allocations = 0;
    {
      lwit_test::AllocationCounter counter;
      st = lwit::all_masks(m.weights, c, masks_arena, pool, got.data(), nullptr);
      allocations = counter.count();
    }
    REQUIRE_MESSAGE(st.ok(), st.message);
    CHECK(allocations == 0);
    CHECK(masks_arena.used() == 0);
    CHECK(masks_arena.high_water() <= lwit::kAllMasksArenaBytes);
    most_used = std::max(most_used, masks_arena.high_water());
    const std::vector<float> boxes = heads_test::load_f32(v.dir + "boxes.npy");
    const std::vector<float> scores = heads_test::load_f32(v.dir + "scores.npy");
    const std::vector<float> masks = heads_test::load_f32(v.dir + "masks.npy");
    const std::vector<int64_t> labels = heads_test::load_int(v.dir + "labels.npy");
    REQUIRE(d.count == int(scores.size()));
    std::vector<bool> used(d.count, false);
    for (int i = 0; i < d.count; ++i) {
      INFO("detection " << i);
      int j = -1;
      for (int k0 = 0; k0 < d.count && j < 0; ++k0) {
        const int k = k0 == 0 ? i : (k0 <= i ? k0 - 1 : k0);  // i first, then the others
        if (used[k] || d.labels[k] != labels[i]) continue;
        if (k != i && std::fabs(double(scores[k]) - scores[i]) > 1e-4) continue;
        if (heads_test::box_iou(d.boxes[k], &boxes[4 * i]) >= 0.99) j = k;
      }
      REQUIRE_MESSAGE(j >= 0, "no detection with label " << labels[i] << " and IoU >= 0.99");
      used[j] = true;
      const double iou = binary_iou(&got[std::size_t(j) * lwit::kH * lwit::kW], &masks[std::size_t(i) * lwit::kH * lwit::kW],
                                    std::size_t(lwit::kH) * lwit::kW);
      CHECK(iou >= 0.98);
      worst_mask = std::min(worst_mask, iou);
      ++detections;
    }
  }
  MESSAGE(detections << " detections: worst mask IoU " << worst_mask << "; all_masks arena: at most " << most_used
                     << " of " << lwit::kAllMasksArenaBytes << " bytes");
}
