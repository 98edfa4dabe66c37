// The detector heads stage by stage against torchvision's own intermediate tensors
// (fixture detector_ref, staged views): each stage gets torchvision's inputs, so every
// difference is the stage's own. RoIAlign must be bit-identical; the dense layers agree to
// float rounding (another summation order); the selection steps (top-k, NMS,
// postprocessing) must pick the same boxes in the same order.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "core/arena.h"
#include "detector/detector.h"
#include "heads_fixture.h"

using heads_test::FixtureView;

namespace {

struct StagedView {
  FixtureView view;
  std::vector<float> level[lwit::kFpnLevels];
  lwit::FpnFeatures pyramid;

  std::vector<float> stage(const std::string& name) const {
    return heads_test::load_f32(view.dir + "stages/" + name + ".npy");
  }
  std::vector<float> output(const std::string& name) const {
    return heads_test::load_f32(view.dir + name + ".npy");
  }
  std::vector<int64_t> output_int(const std::string& name) const {
    return heads_test::load_int(view.dir + name + ".npy");
  }
};

std::vector<StagedView> staged_views() {
  std::vector<StagedView> out;
  for (const FixtureView& v : heads_test::fixture_views()) {
    if (!v.staged) continue;
    StagedView s;
    s.view = v;
    for (int l = 0; l < lwit::kFpnLevels; ++l) {
      s.level[l] = s.stage(l < 4 ? "fpn." + std::to_string(l) : std::string("fpn.pool"));
      const int side = lwit::fpn_level_size(l);
      REQUIRE(s.level[l].size() == std::size_t(lwit::kFpnChannels) * side * side);
      s.pyramid.level[l] = s.level[l].data();
      s.pyramid.height[l] = s.pyramid.width[l] = side;
    }
    out.push_back(std::move(s));
  }
  REQUIRE(out.size() >= 2);
  return out;
}

const std::vector<StagedView>& views() {
  static const std::vector<StagedView> v = staged_views();
  return v;
}

// torchvision's per-level head outputs ([A, h, w] and [A * 4, h, w]) in anchor order.
void torch_head_outputs(const StagedView& s, std::vector<float>* objectness, std::vector<float>* deltas) {
  objectness->assign(lwit::kTotalAnchors, 0.0f);
  deltas->assign(4 * std::size_t(lwit::kTotalAnchors), 0.0f);
  int offset = 0;
  for (int l = 0; l < lwit::kFpnLevels; ++l) {
    const std::vector<float> cls = s.stage("rpn.objectness." + std::to_string(l));
    const std::vector<float> box = s.stage("rpn.deltas." + std::to_string(l));
    const int cells = lwit::fpn_level_size(l) * lwit::fpn_level_size(l);
    for (int cell = 0; cell < cells; ++cell) {
      for (int a = 0; a < 3; ++a) {
        const int anchor = offset + cell * 3 + a;
        (*objectness)[anchor] = cls[a * cells + cell];
        for (int c = 0; c < 4; ++c) (*deltas)[4 * anchor + c] = box[(a * 4 + c) * cells + cell];
      }
    }
    offset += lwit::anchors_in_level(l);
  }
}

lwit::Proposals torch_proposals(const StagedView& s) {
  const std::vector<float> boxes = s.stage("rpn.proposals");
  const std::vector<float> scores = s.stage("rpn.proposal_scores");
  lwit::Proposals p;
  p.count = int(scores.size());
  REQUIRE(p.count <= lwit::kMaxProposals);
  std::memcpy(p.boxes, boxes.data(), boxes.size() * sizeof(float));
  std::memcpy(p.scores, scores.data(), scores.size() * sizeof(float));
  return p;
}

// Same proposals in the same order: count equal and each row's box within tolerance.
void check_same_proposals(const lwit::Proposals& got, const lwit::Proposals& want, double box_tol,
                          double score_tol, int allowed_different_rows) {
  REQUIRE(got.count == want.count);
  int different = 0;
  double worst_box = 0.0, worst_score = 0.0;
  for (int i = 0; i < got.count; ++i) {
    const double d = heads_test::max_abs_diff(got.boxes[i], want.boxes[i], 4);
    if (d > box_tol) {
      ++different;
      continue;
    }
    worst_box = std::max(worst_box, d);
    worst_score = std::max(worst_score, std::fabs(double(got.scores[i]) - want.scores[i]));
  }
  MESSAGE(got.count << " proposals; rows differing: " << different << "; worst box diff " << worst_box
                    << ", worst score diff " << worst_score);
  CHECK(different <= allowed_different_rows);
  CHECK(worst_score <= score_tol);
}

// Same proposals up to near-ties: every row of one list is a row of the other (box within
// box_tol, score within score_tol) at any index, except at most allowed_unmatched rows, each of
// which overlaps an unmatched row of the other list by IoU >= nms_iou: the two were NMS
// alternatives (each would suppress the other) and rounding in the head decided which one
// survived. On a flat image many anchors tie, and one such decision shifts the rows after it.
void check_proposals_up_to_ties(const lwit::Proposals& got, const lwit::Proposals& want, double box_tol,
                                double score_tol, int allowed_unmatched, double nms_iou) {
  REQUIRE(got.count == want.count);
  std::vector<int> got_in_want(got.count, -1);
  std::vector<bool> want_used(want.count, false);
  int moved = 0, worst_shift = 0;
  double worst_score = 0.0;
  for (int i = 0; i < got.count; ++i) {
    for (int c = 0; c < want.count && got_in_want[i] < 0; ++c) {
      const int k = c == 0 ? i : (c <= i ? c - 1 : c);  // i first, then the others
      if (want_used[k] || heads_test::max_abs_diff(got.boxes[i], want.boxes[k], 4) > box_tol) continue;
      got_in_want[i] = k;
      want_used[k] = true;
    }
    const int k = got_in_want[i];
    if (k < 0) continue;
    moved += k != i;
    worst_shift = std::max(worst_shift, std::abs(k - i));
    worst_score = std::max(worst_score, std::fabs(double(got.scores[i]) - want.scores[k]));
  }
  std::vector<int> unmatched_got, unmatched_want;
  for (int i = 0; i < got.count; ++i) {
    if (got_in_want[i] < 0) unmatched_got.push_back(i);
    if (!want_used[i]) unmatched_want.push_back(i);
  }
  // Each unmatched row must have an NMS alternative among the other list's unmatched rows.
  auto has_alternative = [&](const float* box, const lwit::Proposals& other, const std::vector<int>& rows) {
    for (int r : rows) {
      if (heads_test::box_iou(box, other.boxes[r]) >= nms_iou) return true;
    }
    return false;
  };
  int without_alternative = 0;
  for (int i : unmatched_got) without_alternative += !has_alternative(got.boxes[i], want, unmatched_want);
  for (int k : unmatched_want) without_alternative += !has_alternative(want.boxes[k], got, unmatched_got);
  MESSAGE(got.count << " proposals; " << moved << " at another index (by at most " << worst_shift << "), "
                    << unmatched_got.size() << " replaced by an NMS alternative; worst score diff " << worst_score);
  CHECK(int(unmatched_got.size()) <= allowed_unmatched);
  CHECK(without_alternative == 0);
  CHECK(worst_score <= score_tol);
}

}  // namespace

TEST_CASE("RPN head outputs match torchvision's") {
  heads_test::BoundModel& m = heads_test::bound_model();
  heads_test::Workspace ws(lwit::kRpnArenaBytes);
  for (const StagedView& s : views()) {
    lwit::Arena arena = ws.arena();
    std::vector<float> objectness(lwit::kTotalAnchors), deltas(4 * std::size_t(lwit::kTotalAnchors));
    const lwit::Status st = lwit::rpn_head(m.weights.rpn, s.pyramid, arena, lwit::serial_executor(),
                                           objectness.data(), reinterpret_cast<float(*)[4]>(deltas.data()));
    REQUIRE_MESSAGE(st.ok(), st.message);
    std::vector<float> want_obj, want_deltas;
    torch_head_outputs(s, &want_obj, &want_deltas);
    const double e_obj = heads_test::relative_l2(objectness.data(), want_obj.data(), objectness.size());
    const double e_del = heads_test::relative_l2(deltas.data(), want_deltas.data(), deltas.size());
    MESSAGE(s.view.name << ": objectness rel L2 " << e_obj << ", deltas rel L2 " << e_del);
    CHECK(e_obj < 1e-5);
    CHECK(e_del < 1e-5);
  }
}

TEST_CASE("proposals from torchvision's head outputs are torchvision's proposals") {
  heads_test::Workspace ws(lwit::kRpnArenaBytes);
  for (const StagedView& s : views()) {
    INFO(s.view.name);
    std::vector<float> objectness, deltas;
    torch_head_outputs(s, &objectness, &deltas);
    lwit::Arena arena = ws.arena();
    lwit::Proposals got;
    const lwit::Status st = lwit::rpn_filter_proposals(objectness.data(), reinterpret_cast<const float(*)[4]>(deltas.data()),
                                                       heads_test::bound_model().weights.rpn_config, arena, &got);
    REQUIRE_MESSAGE(st.ok(), st.message);
    // Same inputs: only exp's last bit may differ (4e-5 px at 300 px).
    check_same_proposals(got, torch_proposals(s), 1e-3, 1e-6, 0);
  }
}

TEST_CASE("proposals from the pyramid (head + filter) match torchvision's") {
  heads_test::BoundModel& m = heads_test::bound_model();
  heads_test::Workspace ws(lwit::kRpnArenaBytes);
  for (const StagedView& s : views()) {
    INFO(s.view.name);
    lwit::Arena arena = ws.arena();
    lwit::Proposals got;
    const lwit::Status st = lwit::run_rpn(m.weights.rpn, m.weights.rpn_config, s.pyramid, arena,
                                          lwit::serial_executor(), &got);
    REQUIRE_MESSAGE(st.ok(), st.message);
    CHECK(arena.high_water() <= lwit::kRpnArenaBytes);
    // The head's rounding may reorder near-equal objectness and flip near-tied NMS decisions.
    check_proposals_up_to_ties(got, torch_proposals(s), 1e-2, 1e-5, got.count / 100,
                               heads_test::bound_model().weights.rpn_config.nms_thresh);
  }
}

TEST_CASE("box RoIAlign over torchvision's proposals is bit-identical to its box_roi_pool") {
  heads_test::Workspace ws(lwit::kBoxHeadArenaBytes);
  for (const StagedView& s : views()) {
    const lwit::Proposals p = torch_proposals(s);
    const std::vector<float> want = s.stage("box_roi_pool");
    const int n = int(want.size() / lwit::kBoxHeadInputs);
    REQUIRE(n <= p.count);
    std::vector<float> got(want.size());
    lwit::Arena arena = ws.arena();
    const lwit::Status st = lwit::multiscale_roi_align(s.pyramid, p.boxes, n, lwit::kBoxPool, got.data(), arena,
                                                       lwit::serial_executor());
    REQUIRE_MESSAGE(st.ok(), st.message);
    int differing = 0;
    for (std::size_t i = 0; i < got.size(); ++i) differing += got[i] != want[i];
    // The box branch's path: the channels-last copy of the pyramid.
    lwit::ChannelsLastPyramid hwc;
    REQUIRE(lwit::make_channels_last_pyramid(s.pyramid, arena, lwit::serial_executor(), &hwc).ok());
    std::vector<float> got_hwc(want.size());
    REQUIRE(lwit::multiscale_roi_align_hwc(s.pyramid, hwc, p.boxes, n, lwit::kBoxPool, got_hwc.data(), arena,
                                           lwit::serial_executor()).ok());
    int differing_hwc = 0;
    for (std::size_t i = 0; i < got.size(); ++i) differing_hwc += got_hwc[i] != want[i];
    INFO(s.view.name);
    CHECK(differing == 0);
    CHECK(differing_hwc == 0);
  }
}

TEST_CASE("box head features, class logits and regressions match torchvision's") {
  heads_test::BoundModel& m = heads_test::bound_model();
  heads_test::Workspace ws(lwit::kBoxHeadArenaBytes);
  for (const StagedView& s : views()) {
    const lwit::Proposals p = torch_proposals(s);
    lwit::Arena arena = ws.arena();
    lwit::BoxHeadOutputs head;
    const lwit::Status st = lwit::run_box_head(m.weights.box_head, s.pyramid, p, arena, lwit::serial_executor(), &head);
    REQUIRE_MESSAGE(st.ok(), st.message);
    CHECK(arena.high_water() <= lwit::kBoxHeadArenaBytes);
    const std::vector<float> f = s.stage("box_head"), logits = s.stage("class_logits"), reg = s.stage("box_regression");
    const double ef = heads_test::relative_l2(head.features, f.data(), f.size());
    const double el = heads_test::relative_l2(head.class_logits, logits.data(), logits.size());
    const double er = heads_test::relative_l2(head.box_regression, reg.data(), reg.size());
    double worst_row = 0.0;
    for (int i = 0; i < p.count; ++i) {
      worst_row = std::max(worst_row, heads_test::relative_l2(head.features + std::size_t(i) * lwit::kF,
                                                              f.data() + std::size_t(i) * lwit::kF, lwit::kF));
    }
    MESSAGE(s.view.name << ": features rel L2 " << ef << " (worst row " << worst_row << "), logits " << el
                        << ", regression " << er);
    CHECK(worst_row < 1e-4);
    CHECK(el < 1e-5);
    CHECK(er < 1e-5);
  }
}

TEST_CASE("postprocessing torchvision's head outputs gives torchvision's detections") {
  heads_test::Workspace ws(lwit::kPostprocessArenaBytes);
  for (const StagedView& s : views()) {
    INFO(s.view.name);
    const lwit::Proposals p = torch_proposals(s);
    std::vector<float> f = s.stage("box_head"), logits = s.stage("class_logits"), reg = s.stage("box_regression");
    lwit::BoxHeadOutputs head;
    head.count = p.count;
    head.features = f.data();
    head.class_logits = logits.data();
    head.box_regression = reg.data();
    lwit::Arena arena = ws.arena();
    lwit::ViewDetections got;
    const lwit::Status st = lwit::postprocess_detections(head, p, heads_test::bound_model().weights.box_config, arena, &got);
    REQUIRE_MESSAGE(st.ok(), st.message);
    const std::vector<float> boxes = s.output("boxes"), scores = s.output("scores"), feats = s.output("features");
    const std::vector<int64_t> labels = s.output_int("labels"), source = s.output_int("source");
    REQUIRE(got.count == int(scores.size()));
    REQUIRE(got.count == s.view.count);
    double worst_box = 0.0, worst_score = 0.0;
    for (int i = 0; i < got.count; ++i) {
      CHECK(got.labels[i] == labels[i]);
      CHECK(got.proposal[i] == source[i]);
      worst_box = std::max(worst_box, heads_test::max_abs_diff(got.boxes[i], &boxes[4 * i], 4));
      worst_score = std::max(worst_score, std::fabs(double(got.scores[i]) - scores[i]));
      CHECK(std::memcmp(got.features[i], &feats[std::size_t(i) * lwit::kF], sizeof(got.features[i])) == 0);
    }
    MESSAGE(s.view.name << ": " << got.count << " detections, worst box diff " << worst_box << ", worst score diff "
                        << worst_score);
    CHECK(worst_box < 1e-3);
    CHECK(worst_score < 1e-6);
  }
}

TEST_CASE("mask branch on torchvision's detections matches its mask logits and pasted masks") {
  heads_test::BoundModel& m = heads_test::bound_model();
  heads_test::Workspace ws(lwit::kMaskArenaBytes);
  int checked = 0;
  for (const StagedView& s : views()) {
    if (s.view.count == 0) continue;
    const std::vector<float> boxes = s.output("boxes"), masks = s.output("masks");
    const std::vector<float> logits = s.stage("mask_logits"), pooled = s.stage("mask_roi_pool");
    const std::vector<int64_t> labels = s.output_int("labels");
    double worst_prob = 0.0, worst_pasted = 0.0, worst_iou = 1.0;
    std::vector<float> pooled_got(std::size_t(lwit::kFpnChannels) * 14 * 14), prob(28 * 28), full(300 * 300);
    for (int i = 0; i < s.view.count; ++i) {
      lwit::Arena arena = ws.arena();
      const float(*box)[4] = reinterpret_cast<const float(*)[4]>(&boxes[4 * i]);
      REQUIRE(lwit::multiscale_roi_align(s.pyramid, box, 1, lwit::kMaskPool, pooled_got.data(), arena,
                                         lwit::serial_executor()).ok());
      CHECK(std::memcmp(pooled_got.data(), &pooled[pooled_got.size() * i], pooled_got.size() * sizeof(float)) == 0);
      const lwit::Status st = lwit::mask_probabilities(m.weights.mask_head, s.pyramid, &boxes[4 * i], int(labels[i]),
                                                       arena, lwit::serial_executor(), prob.data());
      REQUIRE_MESSAGE(st.ok(), st.message);
      CHECK(arena.high_water() <= lwit::kMaskArenaBytes);
      // mask_logits holds either all classes (D x 119 x 28 x 28) or the label's (D x 28 x 28).
      const bool all_classes = logits.size() == std::size_t(s.view.count) * lwit::kC * 28 * 28;
      REQUIRE((all_classes || logits.size() == std::size_t(s.view.count) * 28 * 28));
      const float* l = &logits[(all_classes ? std::size_t(i) * lwit::kC + labels[i] : std::size_t(i)) * 28 * 28];
      for (int k = 0; k < 28 * 28; ++k) {
        worst_prob = std::max(worst_prob, std::fabs(double(prob[k]) - 1.0 / (1.0 + std::exp(-double(l[k])))));
      }
      lwit::paste_mask(prob.data(), &boxes[4 * i], 300, 300, full.data());
      const float* want = &masks[std::size_t(i) * 300 * 300];
      worst_pasted = std::max(worst_pasted, heads_test::max_abs_diff(full.data(), want, full.size()));
      int inter = 0, uni = 0;
      for (int k = 0; k < 300 * 300; ++k) {
        inter += (full[k] > 0.5f) && (want[k] > 0.5f);
        uni += (full[k] > 0.5f) || (want[k] > 0.5f);
      }
      worst_iou = std::min(worst_iou, uni ? double(inter) / uni : 1.0);
      ++checked;
    }
    MESSAGE(s.view.name << ": mask probabilities worst diff " << worst_prob << ", pasted worst diff " << worst_pasted
                        << ", worst binary IoU " << worst_iou);
    CHECK(worst_prob < 1e-4);
    CHECK(worst_pasted < 1e-4);
    CHECK(worst_iou >= 0.98);
  }
  CHECK(checked > 0);
}

// The agent binds into its workspace after zeroing it, where DetectorWeights' member
// initialisers never ran: bind_detector itself must set every setting, also those the file
// does not hold (torchvision's fixed min_size of the RPN, 1e-3, and of the box stage, 1e-2).
// Before it did, the agent's RPN kept zero-width proposals (boxes clipped at the image
// edge) and lost the last ones of torchvision's 1000 (test_pipeline, heat_potato frame 0 up).
TEST_CASE("bind_detector sets every setting whatever memory it binds into") {
  heads_test::BoundModel& m = heads_test::bound_model();
  const lwit::DetectorWeights& fresh = m.weights;
  CHECK(fresh.rpn_config.min_size == 1e-3f);
  CHECK(fresh.box_config.min_size == 1e-2f);
  for (const int fill : {0x00, 0xA5}) {
    INFO("DetectorWeights bytes filled with " << fill << " before binding");
    std::unique_ptr<lwit::DetectorWeights> w(new lwit::DetectorWeights);
    std::memset(static_cast<void*>(w.get()), fill, sizeof(lwit::DetectorWeights));
    const lwit::Status st = lwit::bind_detector(m.model, w.get());
    REQUIRE_MESSAGE(st.ok(), st.message);
    const lwit::RpnConfig &r = w->rpn_config, &rf = fresh.rpn_config;
    CHECK(r.pre_nms_top_n == rf.pre_nms_top_n);
    CHECK(r.post_nms_top_n == rf.post_nms_top_n);
    CHECK(r.nms_thresh == rf.nms_thresh);
    CHECK(r.score_thresh == rf.score_thresh);
    CHECK(r.min_size == rf.min_size);
    CHECK(r.image_h == rf.image_h);
    CHECK(r.image_w == rf.image_w);
    const lwit::BoxConfig &b = w->box_config, &bf = fresh.box_config;
    CHECK(b.score_thresh == bf.score_thresh);
    CHECK(b.nms_thresh == bf.nms_thresh);
    CHECK(b.min_size == bf.min_size);
    CHECK(b.image_h == bf.image_h);
    CHECK(b.image_w == bf.image_w);
    CHECK(std::memcmp(w->image_mean, fresh.image_mean, sizeof(fresh.image_mean)) == 0);
    CHECK(std::memcmp(w->image_std, fresh.image_std, sizeof(fresh.image_std)) == 0);
    CHECK(w->mask_thresh == fresh.mask_thresh);
  }
}
