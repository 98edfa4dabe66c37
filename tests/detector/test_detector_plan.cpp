// The detector's memory plan against what its stages really use: every stage run over
// a fresh kAlignment-aligned arena of exactly its plan constant, on 1, 2 and 3 threads;
// the arena's high-water mark must EQUAL the constant (the plan is exact, not a bound),
// and what a stage leaves allocated must equal its "kept" constant.
#include <doctest/doctest.h>

#include <algorithm>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "core/arena.h"
#include "detector/detector.h"
#include "heads_fixture.h"
#include "lwit/thread_pool.h"

namespace {

std::vector<uint8_t> load_frame(const heads_test::FixtureView& v) {
  lwit_io::NpyArray a = heads_test::load(v.dir + "frame.npy");
  REQUIRE(a.numel() == int64_t(lwit::kH) * lwit::kW * 3);
  return std::vector<uint8_t>(a.u8(), a.u8() + a.numel());
}

// The most detections among the fixture views (the masks' plans are for kN of them).
heads_test::FixtureView fullest_view() {
  const std::vector<heads_test::FixtureView> views = heads_test::fixture_views();
  REQUIRE(!views.empty());
  return *std::max_element(views.begin(), views.end(),
                           [](const heads_test::FixtureView& a, const heads_test::FixtureView& b) {
                             return a.count < b.count;
                           });
}

// The most each stage used (over the calls of a stage on one executor).
struct Measured {
  std::size_t trunk = 0, rpn = 0, box_head = 0, postprocess = 0, proposals = 0, proposals_kept = 0, boxes = 0,
              detect = 0, context_kept = 0, mask_head = 0, mask_for = 0, mask_batch = 0, all_masks = 0,
              all_masks_binary = 0;
};

void at_most(std::size_t value, std::size_t* most) { *most = std::max(*most, value); }

// One stage's call over a fresh aligned arena of `bytes`; returns the arena after it.
template <typename Call>
lwit::Arena run_stage(lwit_test::Workspace& ws, std::size_t bytes, Call call) {
  REQUIRE(bytes <= ws.size);
  lwit::Arena arena(ws.data, bytes);
  const lwit::Status st = call(arena);
  REQUIRE_MESSAGE(st.ok(), st.message);
  return arena;
}

void measure(const std::vector<uint8_t>& frame, lwit::Executor& ex, Measured* m) {
  const lwit::DetectorWeights& w = heads_test::bound_model().weights;
  lwit_test::Workspace view_ws(lwit::kDetectorProposalsArenaBytes), ws(lwit::kDetectorArenaBytes);
  // The view's pyramid and proposals, kept in view_ws.
  lwit::ViewProposals view;
  lwit::Arena view_arena = run_stage(view_ws, lwit::kDetectorProposalsArenaBytes, [&](lwit::Arena& a) {
    return lwit::detect_proposals(w, frame.data(), a, ex, &view);
  });
  at_most(view_arena.high_water(), &m->proposals);
  at_most(view_arena.used(), &m->proposals_kept);

  // The trunk over the preprocessed image detect_proposals left, with the file's Winograd
  // weights and without them (transformed per call, as from a --no-winograd-weights file).
  lwit::TrunkWeights per_call = w.trunk;
  for (lwit::BottleneckWeights& b : per_call.backbone.blocks) b.conv2.winograd_f4 = nullptr;
  for (lwit::ConvWeights& c : per_call.fpn.layer) c.winograd_f4 = nullptr;
  for (const lwit::TrunkWeights* trunk : {&w.trunk, static_cast<const lwit::TrunkWeights*>(&per_call)}) {
    at_most(run_stage(ws, lwit::kTrunkArenaBytes, [&](lwit::Arena& a) {
              lwit::FpnFeatures pyramid;
              return lwit::run_trunk(*trunk, static_cast<const float*>(view_ws.data), a, ex, &pyramid);
            }).high_water(),
            &m->trunk);
  }
  at_most(run_stage(ws, lwit::kRpnArenaBytes, [&](lwit::Arena& a) {
            lwit::Proposals p;
            return lwit::run_rpn(w.rpn, w.rpn_config, view.pyramid, a, ex, &p);
          }).high_water(),
          &m->rpn);
  lwit::BoxHeadOutputs head;
  lwit::Arena head_arena = run_stage(ws, lwit::kBoxHeadArenaBytes, [&](lwit::Arena& a) {
    return lwit::run_box_head(w.box_head, view.pyramid, *view.proposals, a, ex, &head);
  });
  at_most(head_arena.high_water(), &m->box_head);
  {
    lwit_test::Workspace post_ws(lwit::kPostprocessArenaBytes);
    std::unique_ptr<lwit::ViewDetections> d(new lwit::ViewDetections);
    at_most(run_stage(post_ws, lwit::kPostprocessArenaBytes, [&](lwit::Arena& a) {
              return lwit::postprocess_detections(head, *view.proposals, w.box_config, a, d.get());
            }).high_water(),
            &m->postprocess);
  }
  std::unique_ptr<lwit::ViewDetections> d(new lwit::ViewDetections);
  lwit::DetectorContext context;
  at_most(run_stage(ws, lwit::kDetectorBoxesArenaBytes, [&](lwit::Arena& a) {
            return lwit::detect_boxes(w, view, a, ex, d.get(), &context);
          }).high_water(),
          &m->boxes);
  lwit::Arena detect_arena = run_stage(ws, lwit::kDetectorArenaBytes, [&](lwit::Arena& a) {
    return lwit::detect(w, frame.data(), a, ex, d.get(), &context);
  });
  at_most(detect_arena.high_water(), &m->detect);
  at_most(detect_arena.used(), &m->context_kept);
  REQUIRE(context.count > 0);

  // The masks over the context detect() left in ws, from an arena after it.
  lwit_test::Workspace mask_ws(lwit::kAllMasksArenaBytes);
  std::vector<float> probabilities(std::size_t(lwit::kN) * lwit::kH * lwit::kW);
  std::vector<uint8_t> binary(std::size_t(lwit::kN) * lwit::kH * lwit::kW);
  at_most(run_stage(mask_ws, lwit::kMaskArenaBytes, [&](lwit::Arena& a) {
            return lwit::mask_probabilities(w.mask_head, context.pyramid, context.boxes[0], context.labels[0], a, ex,
                                            probabilities.data());
          }).high_water(),
          &m->mask_head);
  for (float* full : {probabilities.data(), static_cast<float*>(nullptr)}) {
    at_most(run_stage(mask_ws, lwit::kMaskForArenaBytes, [&](lwit::Arena& a) {
              return lwit::mask_for(w, context, 0, a, ex, full, binary.data());
            }).high_water(),
            &m->mask_for);
  }
  at_most(run_stage(mask_ws, lwit::kMaskBatchArenaBytes, [&](lwit::Arena& a) {
            return lwit::mask_probabilities_batch(w.mask_head, context.pyramid, context.boxes, context.labels,
                                                  context.count, a, ex, probabilities.data());
          }).high_water(),
          &m->mask_batch);
  at_most(run_stage(mask_ws, lwit::kAllMasksArenaBytes, [&](lwit::Arena& a) {
            return lwit::all_masks(w, context, a, ex, probabilities.data(), binary.data());
          }).high_water(),
          &m->all_masks);
  at_most(run_stage(mask_ws, lwit::kAllMasksArenaBytes, [&](lwit::Arena& a) {
            return lwit::all_masks(w, context, a, ex, nullptr, binary.data());
          }).high_water(),
          &m->all_masks_binary);
}

void compare(const char* stage, std::size_t measured, std::size_t planned) {
  MESSAGE(std::string(stage), ": measured ", measured, ", planned ", planned, ", plan minus measured ",
          static_cast<long long>(planned) - static_cast<long long>(measured));
  CHECK(measured == planned);
}

}  // namespace

TEST_CASE("every detector stage uses exactly its planned arena bytes, on any thread count") {
  const std::vector<uint8_t> frame = load_frame(fullest_view());
  lwit::ThreadPool two(2), three(3);
  for (lwit::Executor* ex : {&lwit::serial_executor(), static_cast<lwit::Executor*>(&two),
                             static_cast<lwit::Executor*>(&three)}) {
    CAPTURE(ex->threads());
    Measured m;
    measure(frame, *ex, &m);
    compare("run_trunk", m.trunk, lwit::kTrunkArenaBytes);
    compare("run_rpn", m.rpn, lwit::kRpnArenaBytes);
    compare("run_box_head", m.box_head, lwit::kBoxHeadArenaBytes);
    compare("postprocess_detections", m.postprocess, lwit::kPostprocessArenaBytes);
    compare("detect_proposals", m.proposals, lwit::kDetectorProposalsArenaBytes);
    compare("detect_proposals kept", m.proposals_kept, lwit::kViewProposalsBytes);
    compare("detect_boxes", m.boxes, lwit::kDetectorBoxesArenaBytes);
    compare("detect", m.detect, lwit::kDetectorArenaBytes);
    compare("detect kept", m.context_kept, lwit::kDetectorContextBytes);
    compare("mask_probabilities", m.mask_head, lwit::kMaskArenaBytes);
    compare("mask_for", m.mask_for, lwit::kMaskForArenaBytes);
    compare("mask_probabilities_batch", m.mask_batch, lwit::kMaskBatchArenaBytes);
    compare("all_masks", m.all_masks, lwit::kAllMasksArenaBytes);
    compare("all_masks, binary only", m.all_masks_binary, lwit::kAllMasksArenaBytes);
  }
}
