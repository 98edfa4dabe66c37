// The batched mask head (detector/mask_batch.h, kernels/conv_batched.h):
//  - conv2d_batched equals reference::conv2d image by image, exactly, on odd shapes, both
//    input layouts, every GEMM body, 1/2/3 threads and reversed work order;
//  - the batched head (Winograd F(2,3) convs: not mask_for()'s summation order) agrees with
//    torchvision with test_heads_stages' tolerances on torchvision's detections (mask
//    logits, pasted masks); test_mask_batch_views: after detect() on every view;
//  - all_masks() is bit-identical on 1, 2, 3 threads and whatever else its batch holds,
//    within kAllMasksArenaBytes, with no heap allocation.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>
#include <memory>
#include <vector>

#include "alloc_counter.h"
#include "core/arena.h"
#include "detector/detector.h"
#include "heads_fixture.h"
#include "test_harness.h"
#include "kernels/conv_batched.h"
#include "kernels/dispatch.h"
#include "kernels/reference/conv2d.h"
#include "lwit/thread_pool.h"

namespace {

using lwit::kernels::Isa;

struct Case {
  lwit::Conv2dShape shape;
  int images;
  bool channel_major;  // input [c][image][h][w] (the convs' output) instead of [image][c][h][w]
  bool residual;
};

void check_batched(const Case& t, lwit::Executor& executor) {
  const lwit::Conv2dShape& s = t.shape;
  const std::size_t in_hw = std::size_t(s.in_h) * s.in_w, out_hw = std::size_t(s.out_h()) * s.out_w();
  const std::vector<float> input = lwit_test::random_floats(in_hw * s.in_c * t.images, 1);
  const std::vector<float> weight = lwit_test::random_floats(std::size_t(s.out_c) * s.k_size(), 2);
  const std::vector<float> bias = lwit_test::random_floats(s.out_c, 3);
  const std::vector<float> residual = lwit_test::random_floats(out_hw * s.out_c * t.images, 4);
  const long channel_stride = t.channel_major ? long(t.images * in_hw) : long(in_hw);
  const long image_stride = t.channel_major ? long(in_hw) : long(s.in_c * in_hw);
  lwit::Conv2dEpilogue ep;
  ep.bias = bias.data();
  ep.relu = true;
  ep.residual = t.residual ? residual.data() : nullptr;
  std::vector<float> got(out_hw * s.out_c * t.images, -7.0f);
  lwit_test::TestArena scratch(lwit::conv2d_batched_scratch_bytes());
  const lwit::Status st = lwit::conv2d_batched(s, t.images, input.data(), channel_stride, image_stride, weight.data(),
                                               ep, got.data(), scratch.arena, executor);
  REQUIRE_MESSAGE(st.ok(), st.message);
  CHECK(scratch.arena.high_water() <= lwit::conv2d_batched_scratch_bytes());
  // Image by image: gather its planes, run the naive conv, compare with its columns.
  std::vector<float> image(in_hw * s.in_c), res(out_hw * s.out_c), want(out_hw * s.out_c);
  for (int r = 0; r < t.images; ++r) {
    for (int c = 0; c < s.in_c; ++c)
      std::memcpy(&image[c * in_hw], &input[c * channel_stride + r * image_stride], in_hw * sizeof(float));
    for (int o = 0; o < s.out_c; ++o)
      std::memcpy(&res[o * out_hw], &residual[(std::size_t(o) * t.images + r) * out_hw], out_hw * sizeof(float));
    lwit::Conv2dEpilogue ref = ep;
    ref.residual = t.residual ? res.data() : nullptr;
    lwit::reference::conv2d(s, image.data(), weight.data(), ref, want.data());
    for (int o = 0; o < s.out_c; ++o) {
      INFO("image " << r << " channel " << o);
      CHECK(lwit_test::first_difference(&got[(std::size_t(o) * t.images + r) * out_hw], &want[o * out_hw], out_hw) == -1);
    }
  }
}

std::vector<Isa> bodies() {
  std::vector<Isa> v;
  for (Isa isa : {Isa::kPlain, Isa::kAvx2, Isa::kAvx512, Isa::kNeon})
    if (lwit::kernels::isa_available(isa)) v.push_back(isa);
  return v;
}

}  // namespace

TEST_CASE("conv2d_batched matches reference::conv2d per image exactly") {
  std::vector<Case> cases = {
      {lwit::conv_shape(5, 7, 6, 9, 3, 1, 1), 3, false, false},
      {lwit::conv_shape(5, 7, 6, 9, 3, 1, 1), 3, true, true},
      {lwit::conv_shape(3, 9, 11, 4, 3, 2, 0, 2), 2, false, true},   // stride 2, dilation 2
      {lwit::conv_shape(17, 5, 5, 33, 1, 1, 0), 4, true, false},     // 1x1 (the deconvolution taps' shape)
      {lwit::conv_shape(40, 14, 14, 37, 3, 1, 1), 5, false, false},  // the mask head's, narrower
      {lwit::conv_shape(2, 1, 1, 3, 1, 1, 0), 70, true, false},      // 1-pixel images: runs of length 1
  };
  const Isa before = lwit::kernels::active_isa();
  for (Isa isa : bodies()) {
    REQUIRE(lwit::kernels::set_isa(isa));
    for (int threads = 1; threads <= 3; ++threads) {
      lwit_test::ThreadedExecutor ex(threads);
      for (std::size_t i = 0; i < cases.size(); ++i) {
        INFO(lwit::kernels::isa_name(isa) << ", " << threads << " threads, case " << i);
        check_batched(cases[i], ex);
      }
    }
    lwit_test::ReverseExecutor reverse;
    for (const Case& c : cases) check_batched(c, reverse);
  }
  lwit::kernels::set_isa(before);
}

TEST_CASE("conv2d_batched refuses bad arguments and a small workspace") {
  const lwit::Conv2dShape s = lwit::conv_shape(4, 5, 5, 4, 3, 1, 1);
  std::vector<float> in(4 * 25 * 2), w(4 * 36), out(4 * 25 * 2);
  lwit_test::TestArena scratch(lwit::conv2d_batched_scratch_bytes());
  lwit::Executor& ex = lwit::serial_executor();
  CHECK(lwit::conv2d_batched(s, 0, in.data(), 25, 100, w.data(), {}, out.data(), scratch.arena, ex).code ==
        lwit::StatusCode::kInvalidArgument);
  CHECK(lwit::conv2d_batched(s, 2, in.data(), -1, 100, w.data(), {}, out.data(), scratch.arena, ex).code ==
        lwit::StatusCode::kInvalidArgument);
  CHECK(lwit::conv2d_batched(s, 2, nullptr, 25, 100, w.data(), {}, out.data(), scratch.arena, ex).code ==
        lwit::StatusCode::kInvalidArgument);
  lwit_test::TestArena small(lwit::conv2d_batched_scratch_bytes() / 2);
  CHECK(lwit::conv2d_batched(s, 2, in.data(), 25, 100, w.data(), {}, out.data(), small.arena, ex).code ==
        lwit::StatusCode::kWorkspaceTooSmall);
}

namespace {

double binary_iou(const float* a, const float* b, std::size_t n) {
  int inter = 0, uni = 0;
  for (std::size_t k = 0; k < n; ++k) {
    inter += (a[k] > 0.5f) && (b[k] > 0.5f);
    uni += (a[k] > 0.5f) || (b[k] > 0.5f);
  }
  return uni ? double(inter) / uni : 1.0;
}

lwit::FpnFeatures reference_pyramid(const heads_test::FixtureView& v, std::vector<float> (&levels)[lwit::kFpnLevels]) {
  lwit::FpnFeatures p;
  for (int l = 0; l < lwit::kFpnLevels; ++l) {
    levels[l] = heads_test::load_f32(v.dir + "stages/" + (l < 4 ? "fpn." + std::to_string(l) : std::string("fpn.pool")) +
                                     ".npy");
    const int side = lwit::fpn_level_size(l);
    REQUIRE(levels[l].size() == std::size_t(lwit::kFpnChannels) * side * side);
    p.level[l] = levels[l].data();
    p.height[l] = p.width[l] = side;
  }
  return p;
}

}  // namespace

// As test_heads_stages' mask test (same tolerances), for the batched head: torchvision's
// pyramid and detections in, its mask logits and pasted masks to compare with.
TEST_CASE("batched mask head on torchvision's detections matches its mask logits and pasted masks") {
  heads_test::BoundModel& m = heads_test::bound_model();
  heads_test::Workspace ws(lwit::kMaskBatchArenaBytes);
  int checked = 0;
  for (const heads_test::FixtureView& v : heads_test::fixture_views()) {
    if (!v.staged || v.count == 0) continue;
    std::vector<float> levels[lwit::kFpnLevels];
    const lwit::FpnFeatures pyramid = reference_pyramid(v, levels);
    const std::vector<float> boxes = heads_test::load_f32(v.dir + "boxes.npy");
    const std::vector<float> masks = heads_test::load_f32(v.dir + "masks.npy");
    const std::vector<float> logits = heads_test::load_f32(v.dir + "stages/mask_logits.npy");
    const std::vector<int64_t> labels64 = heads_test::load_int(v.dir + "labels.npy");
    const std::vector<int32_t> labels(labels64.begin(), labels64.end());
    std::vector<float> prob(std::size_t(v.count) * 28 * 28), full(300 * 300);
    lwit::Arena arena = ws.arena();
    const lwit::Status st = lwit::mask_probabilities_batch(m.weights.mask_head, pyramid,
                                                           reinterpret_cast<const float(*)[4]>(boxes.data()),
                                                           labels.data(), v.count, arena, lwit::serial_executor(),
                                                           prob.data());
    REQUIRE_MESSAGE(st.ok(), st.message);
    CHECK(arena.high_water() <= lwit::kMaskBatchArenaBytes);
    const bool all_classes = logits.size() == std::size_t(v.count) * lwit::kC * 28 * 28;
    REQUIRE((all_classes || logits.size() == std::size_t(v.count) * 28 * 28));
    double worst_prob = 0.0, worst_pasted = 0.0, worst_iou = 1.0;
    for (int i = 0; i < v.count; ++i) {
      const float* l = &logits[(all_classes ? std::size_t(i) * lwit::kC + labels[i] : std::size_t(i)) * 28 * 28];
      for (int k = 0; k < 28 * 28; ++k) {
        worst_prob = std::max(worst_prob, std::fabs(double(prob[i * 784 + k]) - 1.0 / (1.0 + std::exp(-double(l[k])))));
      }
      lwit::paste_mask(&prob[i * 784], &boxes[4 * i], 300, 300, full.data());
      const float* want = &masks[std::size_t(i) * 300 * 300];
      worst_pasted = std::max(worst_pasted, heads_test::max_abs_diff(full.data(), want, full.size()));
      worst_iou = std::min(worst_iou, binary_iou(full.data(), want, full.size()));
      ++checked;
    }
    MESSAGE(v.name << ": batched mask probabilities worst diff " << worst_prob << ", pasted worst diff "
                   << worst_pasted << ", worst binary IoU " << worst_iou);
    CHECK(worst_prob < 1e-4);
    CHECK(worst_pasted < 1e-4);
    CHECK(worst_iou >= 0.98);
  }
  CHECK(checked > 0);
}

TEST_CASE("all_masks is bit-identical on 1, 2 and 3 threads and whatever the batch holds") {
  heads_test::BoundModel& m = heads_test::bound_model();
  const heads_test::FixtureView* full = nullptr;
  const std::vector<heads_test::FixtureView> views = heads_test::fixture_views();
  for (const heads_test::FixtureView& v : views)
    if (!full && v.count == lwit::kN) full = &v;
  REQUIRE(full != nullptr);
  heads_test::Workspace ws(lwit::kDetectorArenaBytes);
  heads_test::Workspace masks_ws(lwit::kAllMasksArenaBytes);
  lwit_io::NpyArray frame = heads_test::load(full->dir + "frame.npy");
  lwit::Arena arena = ws.arena();
  lwit::ViewDetections d;
  lwit::DetectorContext c;
  REQUIRE(lwit::detect(m.weights, frame.u8(), arena, lwit::serial_executor(), &d, &c).ok());
  const std::size_t pixels = std::size_t(lwit::kH) * lwit::kW;
  std::vector<float> want(lwit::kN * pixels);
  lwit::Arena a0 = masks_ws.arena();
  REQUIRE(lwit::all_masks(m.weights, c, a0, lwit::serial_executor(), want.data(), nullptr).ok());
  lwit::ThreadPool two(2), three(3);
  lwit_test::ReverseExecutor reverse;
  lwit_test::ThreadedExecutor split(2);  // contiguous chunks on fresh std::threads
  lwit::Executor* executors[4] = {&two, &three, &reverse, &split};
  for (lwit::Executor* ex : executors) {
    INFO(ex->threads() << " threads");
    std::vector<float> got(want.size(), -1.0f);
    std::vector<uint8_t> binary(want.size(), 7), binary_only(want.size(), 7);
    lwit::Arena a = masks_ws.arena();
    lwit::Status st, st_binary;
    int64_t allocations = 0;
    {
      lwit_test::AllocationCounter counter;
      st = lwit::all_masks(m.weights, c, a, *ex, got.data(), binary.data());
      st_binary = lwit::all_masks(m.weights, c, a, *ex, nullptr, binary_only.data());
      allocations = counter.count();
    }
    REQUIRE_MESSAGE(st.ok(), st.message);
    REQUIRE_MESSAGE(st_binary.ok(), st_binary.message);
    if (ex != &split) CHECK(allocations == 0);  // (split starts std::threads: they allocate)
    CHECK(a.used() == 0);
    CHECK(a.high_water() <= lwit::kAllMasksArenaBytes);
    CHECK(std::memcmp(got.data(), want.data(), want.size() * sizeof(float)) == 0);
    bool binary_ok = true;
    for (std::size_t k = 0; k < want.size(); ++k)
      binary_ok &= binary[k] == (want[k] > m.weights.mask_thresh ? 1 : 0) && binary_only[k] == binary[k];
    CHECK(binary_ok);
  }
  // A detection's mask does not depend on the others in its batch: the last 5 alone.
  lwit::DetectorContext tail = c;
  tail.count = 5;
  for (int i = 0; i < 5; ++i) {
    for (int k = 0; k < 4; ++k) tail.boxes[i][k] = c.boxes[lwit::kN - 5 + i][k];
    tail.labels[i] = c.labels[lwit::kN - 5 + i];
  }
  std::vector<float> got(5 * pixels);
  lwit::Arena a = masks_ws.arena();
  REQUIRE(lwit::all_masks(m.weights, tail, a, two, got.data(), nullptr).ok());
  CHECK(std::memcmp(got.data(), &want[(lwit::kN - 5) * pixels], got.size() * sizeof(float)) == 0);
}

TEST_CASE("all_masks reports a too small workspace and a bad label") {
  heads_test::BoundModel& m = heads_test::bound_model();
  const heads_test::FixtureView* view = nullptr;
  const std::vector<heads_test::FixtureView> views = heads_test::fixture_views();
  for (const heads_test::FixtureView& v : views)
    if (v.count > 0 && !view) view = &v;
  REQUIRE(view != nullptr);
  heads_test::Workspace ws(lwit::kDetectorArenaBytes);
  lwit::Arena arena = ws.arena();
  lwit_io::NpyArray frame = heads_test::load(view->dir + "frame.npy");
  lwit::ViewDetections d;
  lwit::DetectorContext c;
  REQUIRE(lwit::detect(m.weights, frame.u8(), arena, lwit::serial_executor(), &d, &c).ok());
  std::vector<float> prob(std::size_t(c.count) * lwit::kH * lwit::kW);
  const std::size_t used = arena.used();
  std::vector<uint8_t> small_storage(lwit::kAllMasksArenaBytes / 2 + 64);
  lwit::Arena small(small_storage.data(), lwit::kAllMasksArenaBytes / 2);
  lwit::Status st = lwit::all_masks(m.weights, c, small, lwit::serial_executor(), prob.data(), nullptr);
  CHECK(st.code == lwit::StatusCode::kWorkspaceTooSmall);
  MESSAGE(st.message);
  CHECK(small.used() == 0);
  c.labels[0] = lwit::kC;
  st = lwit::all_masks(m.weights, c, arena, lwit::serial_executor(), prob.data(), nullptr);
  CHECK(st.code == lwit::StatusCode::kInvalidArgument);
  CHECK(arena.used() == used);
}
