// all_masks() after detect() on every fixture view against torchvision's masks, with
// test_detector_full's matching and mask criterion (binary IoU >= 0.98, on torchvision's box
// where the paste grids differ), in the stated
// workspace with no heap allocation. (Apart from test_mask_batch: a whole-suite pass of
// detect() per view, left out of the sanitizer run by its "parity" label.)
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

#include "alloc_counter.h"
#include "core/arena.h"
#include "detector/detector.h"
#include "heads_fixture.h"
#include "lwit/thread_pool.h"

// As test_detector_full (same matching and mask criterion), with all_masks() for the masks.
TEST_CASE("detect + all_masks on every fixture view agrees with torchvision's masks") {
  heads_test::BoundModel& m = heads_test::bound_model();
  heads_test::Workspace ws(lwit::kDetectorArenaBytes);
  heads_test::Workspace masks_ws(lwit::kAllMasksArenaBytes);  // exactly the stated bound
  lwit::ThreadPool pool(2);
  double worst_mask = 1.0;
  int detections = 0, regridded = 0;
  std::size_t most_used = 0;
  std::vector<float> got(std::size_t(lwit::kN) * lwit::kH * lwit::kW), regridded_masks(got.size());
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
    const std::vector<int> match = heads_test::match_detections(d, boxes, scores, labels);
    // Where the two boxes truncate to different paste grids, compare the masks all_masks()
    // makes on torchvision's boxes (heads_fixture.h's same_paste_grid says why).
    lwit::DetectorContext on_torch_boxes = c;
    bool regrid[lwit::kN] = {};
    for (int i = 0; i < d.count; ++i) {
      const int j = match[i];
      regrid[j] = !heads_test::same_paste_grid(d.boxes[j], &boxes[4 * i]);
      if (regrid[j]) std::memcpy(on_torch_boxes.boxes[j], &boxes[4 * i], sizeof on_torch_boxes.boxes[j]);
      regridded += regrid[j];
    }
    if (std::count(regrid, regrid + lwit::kN, true) > 0) {
      REQUIRE(lwit::all_masks(m.weights, on_torch_boxes, masks_arena, pool, regridded_masks.data(), nullptr).ok());
    }
    for (int i = 0; i < d.count; ++i) {
      INFO("detection " << i);
      const int j = match[i];
      const float* mine = &(regrid[j] ? regridded_masks : got)[std::size_t(j) * lwit::kH * lwit::kW];
      const double iou = heads_test::binary_mask_iou(mine, &masks[std::size_t(i) * lwit::kH * lwit::kW],
                                                     std::size_t(lwit::kH) * lwit::kW);
      CHECK(iou >= 0.98);
      worst_mask = std::min(worst_mask, iou);
      ++detections;
    }
  }
  MESSAGE(detections << " detections (" << regridded << " masks on torchvision's box: another paste grid): worst mask IoU " << worst_mask << "; all_masks arena: at most " << most_used
                     << " of " << lwit::kAllMasksArenaBytes << " bytes");
}
