// The batched mask head (detector/mask_batch.h, kernels/conv_batched.h):
//  - conv2d_batched equals reference::conv2d image by image, exactly, on odd shapes, both
//    input layouts, every GEMM body, 1/2/3 threads and reversed work order;
//  - all_masks() equals mask_for() of each detection bit for bit (so test_detector_full's
//    agreement with torchvision holds for it), on views with 32 and with few detections,
//    for 1, 2 and 3 threads, within kAllMasksArenaBytes, with no heap allocation.
#include <doctest/doctest.h>

#include <cstring>
#include <memory>
#include <vector>

#include "alloc_counter.h"
#include "core/arena.h"
#include "detector/detector.h"
#include "heads_fixture.h"
#include "kernel_test_util.h"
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

std::vector<float> masks_one_by_one(const lwit::DetectorContext& c, lwit::Arena& arena, lwit::Executor& ex) {
  heads_test::BoundModel& m = heads_test::bound_model();
  std::vector<float> out(std::size_t(c.count) * lwit::kH * lwit::kW);
  for (int i = 0; i < c.count; ++i) {
    const lwit::Status st = lwit::mask_for(m.weights, c, i, arena, ex, &out[std::size_t(i) * lwit::kH * lwit::kW], nullptr);
    REQUIRE_MESSAGE(st.ok(), st.message);
  }
  return out;
}

}  // namespace

TEST_CASE("all_masks equals mask_for of every detection, bit for bit, on 1, 2 and 3 threads") {
  heads_test::BoundModel& m = heads_test::bound_model();
  std::vector<heads_test::FixtureView> picked;
  bool full = false, few = false;
  for (const heads_test::FixtureView& v : heads_test::fixture_views()) {
    if (!full && v.count == lwit::kN) {
      full = true;
      picked.push_back(v);
    } else if (!few && v.count > 0 && v.count < lwit::kMaskBatch + 3 && v.count != lwit::kMaskBatch) {
      few = true;
      picked.push_back(v);
    }
  }
  REQUIRE(full);
  REQUIRE(few);
  heads_test::Workspace ws(lwit::kDetectorArenaBytes + lwit::kMaskForArenaBytes);
  heads_test::Workspace masks_ws(lwit::kAllMasksArenaBytes);  // exactly the stated bound
  lwit::ThreadPool two(2), three(3);
  lwit::Executor* executors[3] = {&lwit::serial_executor(), &two, &three};
  for (const heads_test::FixtureView& v : picked) {
    INFO(v.name << " (" << v.count << " detections)");
    lwit_io::NpyArray frame = heads_test::load(v.dir + "frame.npy");
    lwit::Arena arena = ws.arena();
    lwit::ViewDetections d;
    lwit::DetectorContext c;
    REQUIRE(lwit::detect(m.weights, frame.u8(), arena, lwit::serial_executor(), &d, &c).ok());
    REQUIRE(c.count == v.count);
    const std::vector<float> want = masks_one_by_one(c, arena, lwit::serial_executor());
    for (lwit::Executor* ex : executors) {
      INFO(ex->threads() << " threads");
      std::vector<float> got(want.size(), -1.0f);
      std::vector<uint8_t> binary(want.size(), 7), binary_only(want.size(), 7);
      lwit::Arena after = masks_ws.arena();  // the context stays in `arena`
      lwit::Status st, st_binary;
      int64_t allocations = 0;
      {
        lwit_test::AllocationCounter counter;
        st = lwit::all_masks(m.weights, c, after, *ex, got.data(), binary.data());
        st_binary = lwit::all_masks(m.weights, c, after, *ex, nullptr, binary_only.data());
        allocations = counter.count();
      }
      REQUIRE_MESSAGE(st.ok(), st.message);
      REQUIRE_MESSAGE(st_binary.ok(), st_binary.message);
      CHECK(allocations == 0);
      CHECK(after.used() == 0);
      CHECK(after.high_water() <= lwit::kAllMasksArenaBytes);
      CHECK(std::memcmp(got.data(), want.data(), want.size() * sizeof(float)) == 0);
      bool binary_ok = true;
      for (std::size_t k = 0; k < want.size(); ++k)
        binary_ok &= binary[k] == (want[k] > m.weights.mask_thresh ? 1 : 0) && binary_only[k] == binary[k];
      CHECK(binary_ok);
    }
  }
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
