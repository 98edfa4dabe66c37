// The whole int8 detector (bind_detector of a quantization = 1 file, then detect() and
// mask_for() / all_masks()) against lwit.int8_reference's simulated_detector actually run by
// torchvision on the same frames (fixture int8_detections_ref, lwit.fixtures.int8_detections).
//
// Matching rules and tolerances are test_detector_full's (the fp32 detector vs torchvision),
// no wider: per detection in the simulation's order (near-tied scores may swap), same count
// and labels, box IoU >= 0.99, score within 1e-4, feature (fc7's dequantised codes) within
// 1e-3 relative L2, binary mask IoU >= 0.98 (on the simulation's box where the two boxes
// truncate to different paste grids). Why the int8 detector is not bit-exact to the
// simulation although every quantised layer is (test_int8_trunk): the fp32 parts between
// them (RPN 1x1 convs, box predictor, mask logits, softmax, exp) sum in another order than
// torch (~1e-6 relative, detector.h's numerics note), which moves proposals, scores and
// boxes by that much; a u8 code of fc6's input or the mask head's input flips only where a
// RoIAlign value sits within that distance of a rounding boundary, which moves a feature by
// one quantisation step in one of 1024 elements (far below 1e-3 relative L2).
//
// Also, on every int8 body the CPU has at 1 and 2 threads: results bit-identical to the
// compared run's (integer layers are exact, the fp32 parts do not depend on the int8 body or
// on the thread count), on the views with kN and with fewer (but some) detections: those run
// every layer and the box head on a full and on a partial RoI chunk, as the other views do;
// the dispatched body at 2 threads is the one compared on every view. No heap allocation; the
// workspace constants hold and each call's arena high water is its int8 plan; the two halves
// detect_proposals + detect_boxes give detect().
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "alloc_counter.h"
#include "core/arena.h"
#include "detector/detector.h"
#include "detector/int8/int8_detector.h"
#include "heads_fixture.h"
#include "../kernels/int8_test_util.h"
#include "kernels/int8/int8_dispatch.h"
#include "lwit/executor.h"
#include "lwit/thread_pool.h"
#include "test_harness.h"

namespace {

using lwit::kernels::Int8Isa;

const std::string kRefDir = std::string(LWIT_FIXTURES_DIR) + "/int8_detections/";
const std::string kInt8Model = std::string(LWIT_FIXTURES_DIR) + "/model_int8/model.lwt";

struct Int8Model {
  lwit_io::MappedFile file;
  lwit::ModelFile model;
  lwit::DetectorWeights weights;
  lwit::Int8DetectorWeights int8;
};

Int8Model& int8_model() {
  static std::unique_ptr<Int8Model> m;
  if (!m) {
    m.reset(new Int8Model);
    std::string error;
    REQUIRE_MESSAGE(m->file.open(kInt8Model, &error), error);
    const lwit::Status open = m->model.open(m->file.data(), m->file.size());
    REQUIRE_MESSAGE(open.ok(), open.message);
    const lwit::Status bind = lwit::bind_detector(m->model, &m->weights, &m->int8);
    REQUIRE_MESSAGE(bind.ok(), bind.message);
    REQUIRE(m->weights.precision == lwit::DetectorPrecision::kInt8);
  }
  return *m;
}

struct RefView {
  std::string dir, name;
  int count = 0;
};

std::vector<RefView> ref_views() {
  std::ifstream in(kRefDir + "views.txt");
  REQUIRE_MESSAGE(in.good(), "missing " << kRefDir << "views.txt (fixture int8_detections_ref)");
  std::vector<RefView> views;
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream fields(line);
    RefView v;
    std::string dir;
    if (!(fields >> dir >> v.name >> v.count)) continue;
    v.dir = kRefDir + dir + "/";
    views.push_back(v);
  }
  return views;
}

std::vector<uint8_t> load_frame(const RefView& v) {
  lwit_io::NpyArray a = heads_test::load(v.dir + "frame.npy");
  REQUIRE(a.dtype == lwit_io::NpyDType::kU8);
  REQUIRE(a.numel() == int64_t(lwit::kH) * lwit::kW * 3);
  return std::vector<uint8_t>(a.u8(), a.u8() + a.numel());
}

constexpr std::size_t kPixels = std::size_t(lwit::kH) * lwit::kW;
constexpr int kMasks = 4;  // lwit.fixtures.int8_detections.MASKS

struct Pass {
  std::unique_ptr<lwit::ViewDetections> detections{new lwit::ViewDetections};
  std::vector<float> masks;  // masks x H x W probabilities
  std::size_t high_water = 0, kept = 0;
  int64_t allocations = 0;
};

// detect(), then mask_for() of the first `masks` detections (on boxes[i] where set[i]).
Pass run_pass(const std::vector<uint8_t>& frame, lwit::Executor& ex, lwit_test::Workspace& ws, int masks,
              const std::vector<bool>* set = nullptr, const float* boxes = nullptr) {
  const lwit::DetectorWeights& w = int8_model().weights;
  Pass p;
  lwit::Arena arena(ws.data, ws.size);
  lwit::DetectorContext context;
  p.masks.assign(std::size_t(masks) * kPixels, 0.0f);
  lwit::Status st;
  {
    lwit_test::AllocationCounter counter;
    st = lwit::detect(w, frame.data(), arena, ex, p.detections.get(), &context);
    p.kept = arena.used() - context.arena_mark;
    for (int i = 0; st.ok() && i < std::min(masks, context.count); ++i) {
      if (set && (*set)[i]) std::memcpy(context.boxes[i], boxes + 4 * i, sizeof context.boxes[i]);
      st = lwit::mask_for(w, context, i, arena, ex, &p.masks[std::size_t(i) * kPixels], nullptr);
    }
    p.allocations = counter.count();
  }
  REQUIRE_MESSAGE(st.ok(), st.message);
  p.high_water = arena.high_water();
  arena.release(context.arena_mark);
  return p;
}

struct Worst {
  double iou = 1.0, score = 0.0, feature = 0.0, mask = 1.0;
  int detections = 0, reordered = 0, regridded = 0, masks = 0;
};

// The pass against the simulation's detections of view v (test_detector_full's rules).
void compare(const RefView& v, const std::vector<uint8_t>& frame, const Pass& p, lwit::Executor& ex,
             lwit_test::Workspace& ws, Worst* worst) {
  const lwit::ViewDetections& d = *p.detections;
  const std::vector<float> boxes = heads_test::load_f32(v.dir + "boxes.npy");
  const std::vector<float> scores = heads_test::load_f32(v.dir + "scores.npy");
  const std::vector<float> features = heads_test::load_f32(v.dir + "features.npy");
  const std::vector<float> masks = heads_test::load_f32(v.dir + "masks.npy");
  const std::vector<int64_t> labels = heads_test::load_int(v.dir + "labels.npy");
  REQUIRE(int(scores.size()) == v.count);
  const std::vector<int> match = heads_test::match_detections(d, boxes, scores, labels);
  const int with_masks = int(masks.size() / kPixels);
  // Masks are made for our first with_masks detections; the simulation's detection i needs
  // ours match[i], on the simulation's box where the paste grids differ.
  std::vector<bool> set(lwit::kN, false);
  std::vector<float> sim_boxes(4 * lwit::kN, 0.0f);
  bool regrid = false;
  for (int i = 0; i < d.count; ++i) {
    INFO("detection " << i);
    const int j = match[i];
    worst->reordered += j != i;
    const double ds = std::fabs(double(d.scores[j]) - scores[i]);
    const double df = heads_test::relative_l2(d.features[j], &features[std::size_t(i) * lwit::kF], lwit::kF);
    CHECK(ds <= 1e-4);
    CHECK(df <= 1e-3);
    worst->iou = std::min(worst->iou, double(heads_test::box_iou(d.boxes[j], &boxes[4 * i])));
    worst->score = std::max(worst->score, ds);
    worst->feature = std::max(worst->feature, df);
    ++worst->detections;
    if (i < with_masks && !heads_test::same_paste_grid(d.boxes[j], &boxes[4 * i])) {
      set[j] = true;
      std::memcpy(&sim_boxes[4 * j], &boxes[4 * i], 4 * sizeof(float));
      regrid = true;
      ++worst->regridded;
    }
  }
  int most = 0;
  for (int i = 0; i < with_masks; ++i) most = std::max(most, match[i] + 1);
  std::unique_ptr<Pass> again;
  if (regrid || most > int(p.masks.size() / kPixels)) {
    again.reset(new Pass(run_pass(frame, ex, ws, most, regrid ? &set : nullptr, sim_boxes.data())));
    CHECK(std::memcmp(again->detections.get(), p.detections.get(), sizeof(lwit::ViewDetections)) == 0);
  }
  const Pass& ours = again ? *again : p;
  for (int i = 0; i < with_masks; ++i) {
    INFO("mask of detection " << i);
    const double iou = heads_test::binary_mask_iou(&ours.masks[std::size_t(match[i]) * kPixels],
                                                   &masks[std::size_t(i) * kPixels], kPixels);
    CHECK(iou >= 0.98);
    worst->mask = std::min(worst->mask, iou);
    ++worst->masks;
  }
}

}  // namespace

TEST_CASE("the int8 detector agrees with lwit.int8_reference's simulation, every body, 1 and 2 threads") {
  const std::vector<RefView> views = ref_views();
  REQUIRE(views.size() >= 4);
  lwit_test::Workspace ws(lwit::kDetectorArenaBytes + lwit::kMaskForArenaBytes);
  static lwit::ThreadPool one(1), two(2);
  lwit::Executor* executors[] = {&one, &two};
  const Int8Isa dispatched = lwit::kernels::active_int8_isa();
  // The other bodies and thread counts on the first view with kN detections and the first
  // with 0 < n < kN.
  const RefView* full = nullptr;
  const RefView* partial = nullptr;
  for (const RefView& v : views) {
    if (!full && v.count == lwit::kN) full = &v;
    if (!partial && v.count > 0 && v.count < lwit::kN) partial = &v;
  }
  REQUIRE(full != nullptr);
  REQUIRE(partial != nullptr);
  bool saw_empty = false, saw_full = false;
  int identical = 0;
  Worst worst;
  for (const RefView& v : views) {
    INFO("view " << v.dir << " (" << v.name << ")");
    const std::vector<uint8_t> frame = load_frame(v);
    REQUIRE(lwit::kernels::set_int8_isa(dispatched));
    Pass compared = run_pass(frame, two, ws, kMasks);
    CHECK(compared.allocations == 0);
    CHECK(compared.high_water <= lwit::kInt8DetectorArenaBytes + lwit::kInt8MaskForArenaBytes);
    CHECK(compared.kept == lwit::kDetectorContextBytes);
    compare(v, frame, compared, two, ws, &worst);
    saw_empty |= compared.detections->count == 0;
    saw_full |= compared.detections->count == lwit::kN;
    if (&v != full && &v != partial) continue;
    for (Int8Isa isa : int8_test::available_int8_isas()) {
      CAPTURE(lwit::kernels::int8_isa_name(isa));
      REQUIRE(lwit::kernels::set_int8_isa(isa));
      for (lwit::Executor* ex : executors) {
        if (isa == dispatched && ex == &two) continue;  // the compared run
        CAPTURE(ex->threads());
        const Pass p = run_pass(frame, *ex, ws, kMasks);
        CHECK(p.allocations == 0);
        CHECK(p.high_water <= lwit::kInt8DetectorArenaBytes + lwit::kInt8MaskForArenaBytes);
        CHECK(p.kept == lwit::kDetectorContextBytes);
        CHECK(std::memcmp(p.detections.get(), compared.detections.get(), sizeof(lwit::ViewDetections)) == 0);
        CHECK(p.masks == compared.masks);
        ++identical;
      }
    }
  }
  REQUIRE(lwit::kernels::set_int8_isa(dispatched));
  MESSAGE(views.size() << " views, " << worst.detections << " detections (" << worst.reordered
                       << " matched at another index), " << worst.masks << " masks (" << worst.regridded
                       << " on the simulation's box): worst box IoU " << worst.iou << ", worst score diff "
                       << worst.score << ", worst feature rel L2 " << worst.feature << ", worst mask IoU "
                       << worst.mask << "; " << identical << " runs of other bodies and thread counts identical");
  CHECK(identical == 2 * (2 * int(int8_test::available_int8_isas().size()) - 1));
  CHECK(saw_empty);
  CHECK(saw_full);
}

TEST_CASE("int8: detect_proposals + detect_boxes in arenas of their int8 plans give detect(); plans exact") {
  const lwit::DetectorWeights& w = int8_model().weights;
  MESSAGE("int8 plans: detect_proposals " << lwit::kInt8DetectorProposalsArenaBytes << " (fp32 "
                                          << lwit::kDetectorProposalsArenaBytes << "), detect_boxes "
                                          << lwit::kInt8DetectorBoxesArenaBytes << " (" << lwit::kDetectorBoxesArenaBytes
                                          << "), detect " << lwit::kInt8DetectorArenaBytes << " ("
                                          << lwit::kDetectorArenaBytes << "), mask_for " << lwit::kInt8MaskForArenaBytes
                                          << " (" << lwit::kMaskForArenaBytes << "), all_masks "
                                          << lwit::kInt8AllMasksArenaBytes << " (" << lwit::kAllMasksArenaBytes << ")");
  const std::vector<RefView> views = ref_views();
  const RefView* full = nullptr;
  for (const RefView& v : views) {
    if (v.count == lwit::kN) full = &v;
  }
  REQUIRE(full != nullptr);
  const std::vector<uint8_t> frame = load_frame(*full);
  lwit::ThreadPool pool(2);
  lwit_test::Workspace ws(lwit::kDetectorArenaBytes + lwit::kMaskForArenaBytes);
  const Pass whole = run_pass(frame, pool, ws, 0);
  lwit_test::Workspace a_ws(lwit::kInt8DetectorProposalsArenaBytes), b_ws(lwit::kInt8DetectorBoxesArenaBytes);
  lwit::Arena a(a_ws.data, a_ws.size), b(b_ws.data, b_ws.size);
  lwit::ViewProposals proposals;
  lwit::Status st = lwit::detect_proposals(w, frame.data(), a, pool, &proposals);
  REQUIRE_MESSAGE(st.ok(), st.message);
  CHECK(a.high_water() == lwit::kInt8DetectorProposalsArenaBytes);
  CHECK(a.used() == lwit::kViewProposalsBytes);
  REQUIRE(proposals.proposals->count >= lwit::int8_detector_plan::kInt8RoiChunk);  // the plan's full pass
  std::unique_ptr<lwit::ViewDetections> d(new lwit::ViewDetections);
  lwit::DetectorContext context;
  st = lwit::detect_boxes(w, proposals, b, pool, d.get(), &context);
  REQUIRE_MESSAGE(st.ok(), st.message);
  CHECK(b.high_water() == lwit::kInt8DetectorBoxesArenaBytes);
  CHECK(b.used() == 0);
  CHECK(std::memcmp(d.get(), whole.detections.get(), sizeof(lwit::ViewDetections)) == 0);
  REQUIRE(context.count == lwit::kN);
  // mask_for and all_masks over exactly their int8 plans: the same probabilities.
  lwit_test::Workspace m_ws(lwit::kInt8AllMasksArenaBytes);
  std::vector<float> one(kPixels), all(std::size_t(lwit::kN) * kPixels);
  lwit::Arena m(m_ws.data, lwit::kInt8MaskForArenaBytes);
  st = lwit::mask_for(w, context, 3, m, pool, one.data(), nullptr);
  REQUIRE_MESSAGE(st.ok(), st.message);
  CHECK(m.high_water() == lwit::kInt8MaskForArenaBytes);
  lwit::Arena am(m_ws.data, lwit::kInt8AllMasksArenaBytes);
  {
    lwit_test::AllocationCounter counter;
    st = lwit::all_masks(w, context, am, pool, all.data(), nullptr);
    CHECK(counter.count() == 0);
  }
  REQUIRE_MESSAGE(st.ok(), st.message);
  CHECK(am.used() == 0);
  CHECK(std::equal(one.begin(), one.end(), all.begin() + 3 * kPixels));
  std::vector<uint8_t> binary(std::size_t(lwit::kN) * kPixels);
  lwit::Arena bm(m_ws.data, lwit::kInt8AllMasksArenaBytes);
  st = lwit::all_masks(w, context, bm, pool, nullptr, binary.data());
  REQUIRE_MESSAGE(st.ok(), st.message);
  CHECK(bm.high_water() == lwit::kInt8AllMasksArenaBytes);
  bool same = true;
  for (std::size_t k = 0; k < all.size(); ++k) same = same && binary[k] == (all[k] > w.mask_thresh ? 1 : 0);
  CHECK(same);
  // One byte short: refused, nothing left allocated.
  lwit::Arena short_arena(a_ws.data, lwit::kInt8DetectorProposalsArenaBytes - 1);
  st = lwit::detect_proposals(w, frame.data(), short_arena, pool, &proposals);
  CHECK(st.code == lwit::StatusCode::kWorkspaceTooSmall);
  CHECK(short_arena.used() == 0);
}

TEST_CASE("bind_detector: an int8 file needs int8 storage; an fp32 file binds fp32") {
  lwit::DetectorWeights w;
  const lwit::Status st = lwit::bind_detector(int8_model().model, &w);
  CHECK(st.code == lwit::StatusCode::kInvalidArgument);
  CHECK(std::string(st.message).find("Int8DetectorWeights") != std::string::npos);
  // A caller that goes on after that refusal gets a Status from every call, not a crash.
  CHECK(w.precision == lwit::DetectorPrecision::kUnbound);
  CHECK(w.int8 == nullptr);
  std::vector<uint8_t> frame(std::size_t(lwit::kH) * lwit::kW * 3, 128);
  lwit_test::TestArena arena(lwit::kDetectorArenaBytes);
  lwit::ViewDetections dets;
  lwit::DetectorContext context;
  const lwit::Status d = lwit::detect(w, frame.data(), arena.arena, lwit::serial_executor(), &dets, &context);
  CHECK(d.code == lwit::StatusCode::kInvalidArgument);
  CHECK(std::string(d.message) == "detect: the detector weights are not bound (bind_detector failed?)");
  CHECK(arena.arena.used() == 0);
  context.count = 1;
  const lwit::Status m = lwit::mask_for(w, context, 0, arena.arena, lwit::serial_executor(), nullptr, nullptr);
  CHECK(m.code == lwit::StatusCode::kInvalidArgument);
  const lwit::Status a = lwit::all_masks(w, context, arena.arena, lwit::serial_executor(), nullptr, nullptr);
  CHECK(a.code == lwit::StatusCode::kInvalidArgument);
  CHECK(arena.arena.used() == 0);
  const heads_test::BoundModel& fp32 = heads_test::bound_model();
  CHECK(fp32.weights.precision == lwit::DetectorPrecision::kFp32);
  CHECK(fp32.weights.int8 == nullptr);
}
