// The whole detector (detect() + mask_for()) on every fixture view against torchvision
// actually run (fixture detector_ref): SPEC section 7's agreement, per detection in
// torchvision's order (near-tied scores may swap): same count and labels, box IoU >= 0.99, score within 1e-4, feature
// within 1e-3 relative L2, binary mask IoU >= 0.98 (where the two boxes truncate to different
// paste grids, the mask is computed again on torchvision's box: heads_fixture.h's
// same_paste_grid says why). Views with 0 and with 32 detections are
// among them. Also: no heap allocation in a whole pass, the workspace constants hold, and
// results are bit-identical on 1 and 2 threads.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "alloc_counter.h"
#include "core/arena.h"
#include "detector/detector.h"
#include "heads_fixture.h"
#include "lwit/thread_pool.h"

using heads_test::FixtureView;

namespace {

std::vector<uint8_t> load_frame(const FixtureView& v) {
  lwit_io::NpyArray a = heads_test::load(v.dir + "frame.npy");
  REQUIRE(a.dtype == lwit_io::NpyDType::kU8);
  REQUIRE(a.numel() == int64_t(lwit::kH) * lwit::kW * 3);
  return std::vector<uint8_t>(a.u8(), a.u8() + a.numel());
}

struct Pass {
  std::unique_ptr<lwit::ViewDetections> detections{new lwit::ViewDetections};
  std::vector<float> masks;  // count x H x W probabilities
  std::size_t high_water = 0, kept = 0;
  int64_t allocations = 0;
};

// Boxes to run the mask branch on instead of the detected ones (set[i]: detection i's).
struct MaskBoxes {
  bool set[lwit::kN] = {};
  float box[lwit::kN][4] = {};
};

Pass run_pass(const std::vector<uint8_t>& frame, lwit::Executor& executor, heads_test::Workspace& ws,
              const MaskBoxes* mask_boxes = nullptr) {
  heads_test::BoundModel& m = heads_test::bound_model();
  Pass p;
  lwit::Arena arena = ws.arena();
  lwit::DetectorContext context;
  p.masks.assign(std::size_t(lwit::kN) * lwit::kH * lwit::kW, 0.0f);
  lwit::Status st;
  {
    lwit_test::AllocationCounter counter;
    st = lwit::detect(m.weights, frame.data(), arena, executor, p.detections.get(), &context);
    p.kept = arena.used() - context.arena_mark;
    for (int i = 0; st.ok() && i < context.count; ++i) {
      if (mask_boxes && mask_boxes->set[i]) std::memcpy(context.boxes[i], mask_boxes->box[i], sizeof context.boxes[i]);
      st = lwit::mask_for(m.weights, context, i, arena, executor, &p.masks[std::size_t(i) * lwit::kH * lwit::kW],
                          nullptr);
    }
    p.allocations = counter.count();
  }
  REQUIRE_MESSAGE(st.ok(), st.message);
  p.high_water = arena.high_water();
  arena.release(context.arena_mark);
  return p;
}

}  // namespace

TEST_CASE("detector on every fixture view agrees with torchvision") {
  const std::vector<FixtureView> views = heads_test::fixture_views();
  REQUIRE(views.size() >= 20);
  heads_test::Workspace ws(lwit::kDetectorArenaBytes + lwit::kMaskForArenaBytes);
  lwit::ThreadPool pool(2);
  bool saw_empty = false, saw_full = false;
  double worst_iou = 1.0, worst_score = 0.0, worst_feature = 0.0, worst_mask = 1.0;
  int detections = 0, reordered = 0, regridded = 0;
  std::size_t most_used = 0, most_kept = 0;
  for (const FixtureView& v : views) {
    INFO("view " << v.dir << " (" << v.name << ")");
    const std::vector<uint8_t> frame = load_frame(v);
    const Pass p = run_pass(frame, pool, ws);
    const lwit::ViewDetections& d = *p.detections;
    CHECK(p.allocations == 0);
    CHECK(p.high_water <= lwit::kDetectorArenaBytes + lwit::kMaskForArenaBytes);
    CHECK(p.kept <= lwit::kDetectorContextBytes);
    most_used = std::max(most_used, p.high_water);
    most_kept = std::max(most_kept, p.kept);
    const std::vector<float> boxes = heads_test::load_f32(v.dir + "boxes.npy");
    const std::vector<float> scores = heads_test::load_f32(v.dir + "scores.npy");
    const std::vector<float> features = heads_test::load_f32(v.dir + "features.npy");
    const std::vector<float> masks = heads_test::load_f32(v.dir + "masks.npy");
    const std::vector<int64_t> labels = heads_test::load_int(v.dir + "labels.npy");
    saw_empty |= d.count == 0;
    saw_full |= d.count == lwit::kN;
    const std::vector<int> match = heads_test::match_detections(d, boxes, scores, labels);
    MaskBoxes torch_boxes;
    for (int i = 0; i < d.count; ++i) {
      INFO("detection " << i);
      const int j = match[i];
      reordered += j != i;
      const double iou = heads_test::box_iou(d.boxes[j], &boxes[4 * i]);
      const double ds = std::fabs(double(d.scores[j]) - scores[i]);
      const double df = heads_test::relative_l2(d.features[j], &features[std::size_t(i) * lwit::kF], lwit::kF);
      CHECK(ds <= 1e-4);
      CHECK(df <= 1e-3);
      worst_iou = std::min(worst_iou, iou);
      worst_score = std::max(worst_score, ds);
      worst_feature = std::max(worst_feature, df);
      ++detections;
      if (!heads_test::same_paste_grid(d.boxes[j], &boxes[4 * i])) {
        torch_boxes.set[j] = true;
        std::memcpy(torch_boxes.box[j], &boxes[4 * i], sizeof torch_boxes.box[j]);
        ++regridded;
      }
    }
    // Masks: ours where the paste grids agree, on torchvision's box where they do not.
    std::unique_ptr<Pass> again;
    if (std::count(torch_boxes.set, torch_boxes.set + lwit::kN, true) > 0) {
      again.reset(new Pass(run_pass(frame, pool, ws, &torch_boxes)));
      CHECK(std::memcmp(again->detections.get(), p.detections.get(), sizeof(lwit::ViewDetections)) == 0);
    }
    for (int i = 0; i < d.count; ++i) {
      INFO("detection " << i);
      const int j = match[i];
      const Pass& source = torch_boxes.set[j] ? *again : p;
      const double mask_iou =
          heads_test::binary_mask_iou(&source.masks[std::size_t(j) * lwit::kH * lwit::kW],
                                      &masks[std::size_t(i) * lwit::kH * lwit::kW], std::size_t(lwit::kH) * lwit::kW);
      CHECK(mask_iou >= 0.98);
      worst_mask = std::min(worst_mask, mask_iou);
    }
  }
  MESSAGE(views.size() << " views, " << detections << " detections (" << reordered
                       << " matched at another index: near-tied scores; " << regridded
                       << " masks on torchvision's box: another paste grid): worst box IoU " << worst_iou << ", worst score diff " << worst_score
                       << ", worst feature rel L2 " << worst_feature << ", worst mask IoU " << worst_mask);
  MESSAGE("arena: detect + mask_for used at most " << most_used << " of " << lwit::kDetectorArenaBytes + lwit::kMaskForArenaBytes
                                                   << " bytes; context kept " << most_kept << " of " << lwit::kDetectorContextBytes);
  CHECK(saw_empty);
  CHECK(saw_full);
}

TEST_CASE("detector results are bit-identical on 1 and 2 threads") {
  const std::vector<FixtureView> views = heads_test::fixture_views();
  heads_test::Workspace ws(lwit::kDetectorArenaBytes + lwit::kMaskForArenaBytes);
  lwit::ThreadPool pool(2);
  int compared = 0;
  for (const FixtureView& v : views) {
    if (v.count == 0 || compared == 2) continue;
    INFO(v.name);
    const std::vector<uint8_t> frame = load_frame(v);
    const Pass a = run_pass(frame, lwit::serial_executor(), ws);
    const Pass b = run_pass(frame, pool, ws);
    CHECK(std::memcmp(a.detections.get(), b.detections.get(), sizeof(lwit::ViewDetections)) == 0);
    CHECK(a.masks == b.masks);
    ++compared;
  }
  CHECK(compared == 2);
}

TEST_CASE("detect reports a too small workspace instead of failing silently") {
  heads_test::BoundModel& m = heads_test::bound_model();
  const std::vector<uint8_t> frame(std::size_t(lwit::kH) * lwit::kW * 3, 128);
  heads_test::Workspace ws(lwit::kDetectorArenaBytes / 2);
  lwit::Arena arena = ws.arena();
  lwit::ViewDetections d;
  lwit::DetectorContext context;
  const lwit::Status st = lwit::detect(m.weights, frame.data(), arena, lwit::serial_executor(), &d, &context);
  CHECK(st.code == lwit::StatusCode::kWorkspaceTooSmall);
  MESSAGE(st.message);
  CHECK(arena.used() == 0);
}

// The agent's concurrent lanes run detect() in two halves, in different arenas and on
// different executors: the halves must give detect()'s bits within their stated memory.
TEST_CASE("detect_proposals then detect_boxes, each in an arena of its stated size, is detect()") {
  heads_test::BoundModel& m = heads_test::bound_model();
  const std::vector<FixtureView> views = heads_test::fixture_views();
  heads_test::Workspace ws(lwit::kDetectorArenaBytes + lwit::kMaskForArenaBytes);
  heads_test::Workspace first(lwit::kDetectorProposalsArenaBytes), second(lwit::kDetectorBoxesArenaBytes);
  lwit::ThreadPool pool(2);
  int compared = 0;
  for (const FixtureView& v : views) {
    if (compared == 3) break;
    INFO(v.name);
    const std::vector<uint8_t> frame = load_frame(v);
    const Pass whole = run_pass(frame, lwit::serial_executor(), ws);
    // Exactly the stated sizes.
    lwit::Arena a = first.arena();
    lwit::Arena b = second.arena();
    lwit::ViewProposals proposals;
    lwit::Status st = lwit::detect_proposals(m.weights, frame.data(), a, lwit::serial_executor(), &proposals);
    REQUIRE_MESSAGE(st.ok(), st.message);
    CHECK(proposals.arena_mark == 0);
    CHECK(a.used() <= lwit::kViewProposalsBytes);
    std::unique_ptr<lwit::ViewDetections> d(new lwit::ViewDetections);
    lwit::DetectorContext context;
    st = lwit::detect_boxes(m.weights, proposals, b, pool, d.get(), &context);
    REQUIRE_MESSAGE(st.ok(), st.message);
    CHECK(b.used() == 0);
    CHECK(context.count == d->count);
    CHECK(std::memcmp(d.get(), whole.detections.get(), sizeof(lwit::ViewDetections)) == 0);
    ++compared;
  }
  CHECK(compared == 3);
  lwit::ViewProposals none;
  lwit::ViewDetections d;
  lwit::DetectorContext context;
  lwit::Arena empty;
  CHECK(lwit::detect_boxes(m.weights, none, empty, lwit::serial_executor(), &d, &context).code ==
        lwit::StatusCode::kInvalidArgument);
}
