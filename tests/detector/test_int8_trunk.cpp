// The int8 detector's stages in the runtime (detector/int8/) against lwit.int8_reference's
// simulation (fixture int8_trunk_ref, lwit.fixtures.int8_trunk) on the int8 model fixture
// and the detector fixture's normalised inputs: the trunk (int8_trunk.h: the u8 codes of
// conv1's output, C2..C5 and the five FPN levels), the RPN head (int8_rpn.h: its 3x3 conv's
// codes on each level), the box head (int8_box_head.h: fc6 and fc7 on the simulation's
// RoIAlign rows) and the mask head (int8_mask_head.h: the fourth conv and conv5_mask on the
// simulation's mask RoIAlign rows) equal the simulation BIT FOR BIT, on every int8 body this
// build and CPU have, at 1, 2 and 3 threads. No tolerance: integer results. The RPN head's
// fp32 1x1 convs on the dequantised codes are the same bits on every body and thread
// count, and within relative L2 1e-7 of torch's (identical inputs, only the float32
// summation order differs; measured 1.2e-9 .. 2.9e-9). Also: no heap use, each arena's high
// water is its plan, the pyramid stays allocated, and the binder's refusals.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <string>
#include <vector>

#include "alloc_counter.h"
#include "detector/anchors.h"
#include "detector/int8/int8_box_head.h"
#include "detector/int8/int8_mask_head.h"
#include "detector/int8/int8_rpn.h"
#include "detector/int8/int8_trunk.h"
#include "detector/int8/int8_trunk_plan.h"
#include "detector/trunk_plan.h"
#include "../kernels/int8_test_util.h"
#include "kernels/int8/int8_dispatch.h"
#include "lwit/model_file.h"
#include "lwit/thread_pool.h"
#include "mapped_file.h"
#include "npy.h"
#include "test_harness.h"

namespace {

using lwit::kernels::Int8Isa;

const std::string kRefDir = std::string(LWIT_FIXTURES_DIR) + "/int8_trunk";
const std::string kInt8Model = std::string(LWIT_FIXTURES_DIR) + "/model_int8/model.lwt";
const std::string kFp32Model = std::string(LWIT_FIXTURES_DIR) + "/model/model.lwt";
const char* const kViews[] = {"view12", "view20"};  // lwit.fixtures.int8_trunk.VIEWS

// Under ASan+UBSan one int8 trunk pass costs tens of seconds: there every body runs once, at
// 2 threads, on the first view (the sanitizers look for memory errors, which do not depend on
// the thread count or the view); the plain build runs every combination.
#if defined(__SANITIZE_ADDRESS__)
constexpr std::size_t kViewCount = 1;
constexpr bool kAllThreadCounts = false;
#else
constexpr std::size_t kViewCount = sizeof(kViews) / sizeof(kViews[0]);
constexpr bool kAllThreadCounts = true;
#endif

lwit_io::NpyArray load(const std::string& path) {
  lwit_io::NpyArray a;
  std::string error;
  REQUIRE_MESSAGE(lwit_io::read_npy(path, &a, &error), error);
  return a;
}

// The u8 codes of a saved reference tensor.
std::vector<uint8_t> codes(const lwit_io::NpyArray& a) { return std::vector<uint8_t>(a.u8(), a.u8() + a.numel()); }

struct Model {
  lwit_io::MappedFile file;
  lwit::ModelFile model;
  lwit::Int8TrunkWeights trunk;
  lwit::Int8RpnWeights rpn;
  lwit::Int8BoxHeadWeights box_head;
  lwit::Int8MaskHeadWeights mask_head;
  Model() {
    std::string error;
    REQUIRE_MESSAGE(file.open(kInt8Model, &error), error);
    const lwit::Status st = model.open(file.data(), file.size());
    REQUIRE_MESSAGE(st.ok(), st.message);
    const lwit::Status bound = lwit::bind_int8_trunk(model, &trunk);
    REQUIRE_MESSAGE(bound.ok(), bound.message);
    const lwit::Status head = lwit::bind_int8_rpn(model, trunk, &rpn);
    REQUIRE_MESSAGE(head.ok(), head.message);
    const lwit::Status box = lwit::bind_int8_box_head(model, &box_head);
    REQUIRE_MESSAGE(box.ok(), box.message);
    const lwit::Status mask = lwit::bind_int8_mask_head(model, &mask_head);
    REQUIRE_MESSAGE(mask.ok(), mask.message);
  }
};

Model& model() {
  static Model m;
  return m;
}

// One reference tensor and where the run puts the same codes.
struct Tap {
  std::string name;
  lwit_io::NpyArray want;
  std::vector<uint8_t> got;
};

// The simulation's codes of `view`, in the order stem, c2..c5, p2..p6, rpn_conv0..4.
std::vector<Tap> reference(const std::string& view) {
  std::vector<Tap> taps;
  for (const char* name : {"stem", "c2", "c3", "c4", "c5", "p2", "p3", "p4", "p5", "p6", "rpn_conv0", "rpn_conv1",
                           "rpn_conv2", "rpn_conv3", "rpn_conv4"}) {
    Tap t{name, load(kRefDir + "/" + view + "/" + name + ".npy"), {}};
    REQUIRE(t.want.dtype == lwit_io::NpyDType::kU8);
    t.got.assign(std::size_t(t.want.numel()), 0xA5);
    taps.push_back(std::move(t));
  }
  return taps;
}

// The simulated head's objectness and deltas in anchor order (rpn_head()'s layout).
void reference_head(const std::string& view, std::vector<float>* objectness, std::vector<float>* deltas) {
  objectness->assign(lwit::kTotalAnchors, 0.0f);
  deltas->assign(4 * std::size_t(lwit::kTotalAnchors), 0.0f);
  int offset = 0;
  for (int l = 0; l < lwit::kFpnLevels; ++l) {
    const auto cls = load(kRefDir + "/" + view + "/rpn_objectness" + std::to_string(l) + ".npy");
    const auto box = load(kRefDir + "/" + view + "/rpn_deltas" + std::to_string(l) + ".npy");
    const int cells = lwit::fpn_level_size(l) * lwit::fpn_level_size(l), A = lwit::kAnchorsPerLocation;
    REQUIRE(cls.numel() == A * cells);
    REQUIRE(box.numel() == 4 * A * cells);
    for (int cell = 0; cell < cells; ++cell) {
      for (int a = 0; a < A; ++a) {
        const int anchor = offset + cell * A + a;
        (*objectness)[anchor] = cls.f32()[a * cells + cell];
        for (int c = 0; c < 4; ++c) (*deltas)[4 * anchor + c] = box.f32()[(a * 4 + c) * cells + cell];
      }
    }
    offset += lwit::anchors_in_level(l);
  }
}

double relative_l2(const std::vector<float>& got, const std::vector<float>& want) {
  double diff = 0, norm = 0;
  for (std::size_t i = 0; i < got.size(); ++i) {
    diff += (double(got[i]) - want[i]) * (double(got[i]) - want[i]);
    norm += double(want[i]) * want[i];
  }
  return std::sqrt(diff / (norm > 0 ? norm : 1));
}

struct HeadOutputs {
  std::vector<float> objectness = std::vector<float>(lwit::kTotalAnchors);
  std::vector<float> deltas = std::vector<float>(4 * std::size_t(lwit::kTotalAnchors));
};

// Runs the trunk and the RPN head on `image` into taps[].got and *head; checks the plans,
// the pyramid and the heap.
void run(const float* image, lwit::Executor& ex, std::vector<Tap>& taps, HeadOutputs* head) {
  lwit_test::TestArena arena(lwit::kInt8TrunkArenaBytes);
  lwit::Int8TrunkTaps body;
  body.stem = taps[0].got.data();
  for (int l = 0; l < 4; ++l) body.c[l] = taps[1 + l].got.data();
  lwit::Int8Pyramid p;
  lwit::Status st;
  {
    lwit_test::AllocationCounter counter;
    st = lwit::run_int8_trunk(model().trunk, image, arena.arena, ex, &p, &body);
    CHECK(counter.count() == 0);
  }
  REQUIRE_MESSAGE(st.ok(), st.message);
  CHECK(arena.arena.high_water() == lwit::kInt8TrunkArenaBytes);
  CHECK(arena.arena.used() == lwit::kInt8PyramidBytes);
  CHECK(std::memcmp(&p.quantization.scale, &model().trunk.layer[3].output.scale, 4) == 0);
  CHECK(p.quantization.zero_point == model().trunk.layer[3].output.zero_point);
  for (int l = 0; l < lwit::kFpnLevels; ++l) {
    Tap& t = taps[5 + l];
    REQUIRE(t.want.shape == std::vector<int64_t>{lwit::kFpnChannels, p.height[l], p.width[l]});
    std::memcpy(t.got.data(), p.level[l], t.got.size());
  }
  lwit_test::TestArena head_arena(lwit::kInt8RpnHeadArenaBytes);
  uint8_t* conv_codes[lwit::kFpnLevels];
  for (int l = 0; l < lwit::kFpnLevels; ++l) conv_codes[l] = taps[10 + l].got.data();
  {
    lwit_test::AllocationCounter counter;
    st = lwit::int8_rpn_head(model().rpn, p, head_arena.arena, ex, head->objectness.data(),
                             reinterpret_cast<float(*)[4]>(head->deltas.data()), conv_codes);
    CHECK(counter.count() == 0);
  }
  REQUIRE_MESSAGE(st.ok(), st.message);
  CHECK(head_arena.arena.high_water() == lwit::kInt8RpnHeadArenaBytes);
  CHECK(head_arena.arena.used() == 0);
}

void check_equal(const std::vector<Tap>& taps) {
  for (const Tap& t : taps) {
    CAPTURE(t.name);
    long first = -1, count = 0;
    for (std::size_t i = 0; i < t.got.size(); ++i) {
      if (t.got[i] != t.want.u8()[i]) {
        if (first < 0) first = long(i);
        ++count;
      }
    }
    CAPTURE(first);
    CHECK(count == 0);
  }
}

// Runs check(executor) on every int8 body at 1, 2 and 3 threads, then restores the
// dispatched body.
template <typename F>
void on_every_body(F&& check) {
  static lwit::ThreadPool one(1), two(2), three(3);
  lwit::Executor* executors[] = {&one, &two, &three};
  const Int8Isa dispatched = lwit::kernels::active_int8_isa();
  for (Int8Isa isa : int8_test::available_int8_isas()) {
    CAPTURE(lwit::kernels::int8_isa_name(isa));
    REQUIRE(lwit::kernels::set_int8_isa(isa));
    for (lwit::Executor* ex : executors) {
      if (!kAllThreadCounts && ex != &two) continue;
      CAPTURE(ex->threads());
      check(*ex);
    }
  }
  REQUIRE(lwit::kernels::set_int8_isa(dispatched));
}

}  // namespace

TEST_CASE("the int8 trunk's and RPN conv's codes equal lwit.int8_reference's, every body, 1/2/3 threads") {
  for (std::size_t v = 0; v < kViewCount; ++v) {
    const char* view = kViews[v];
    CAPTURE(view);
    const auto input = load(kRefDir + "/" + view + "/input.npy");
    REQUIRE(input.shape == std::vector<int64_t>{3, lwit::kPad, lwit::kPad});
    std::vector<Tap> taps = reference(view);
    std::vector<float> want_objectness, want_deltas;
    reference_head(view, &want_objectness, &want_deltas);
    HeadOutputs head, first;
    bool have_first = false;
    on_every_body([&](lwit::Executor& ex) {
      for (Tap& t : taps) std::memset(t.got.data(), 0xA5, t.got.size());
      run(input.f32(), ex, taps, &head);
      check_equal(taps);
      // The fp32 1x1 convs: the same bits on every body and thread count (their input
      // codes are), and close to torch's.
      if (!have_first) {
        first = head;
        have_first = true;
        const double e_obj = relative_l2(head.objectness, want_objectness);
        const double e_del = relative_l2(head.deltas, want_deltas);
        MESSAGE(std::string(view) << ": RPN objectness rel L2 " << e_obj << ", deltas rel L2 " << e_del);
        CHECK(e_obj < 1e-7);
        CHECK(e_del < 1e-7);
      }
      CHECK(head.objectness == first.objectness);
      CHECK(head.deltas == first.deltas);
    });
  }
}

TEST_CASE("the int8 box head's fc6 and fc7 codes equal lwit.int8_reference's, every body, 1/2/3 threads") {
  for (std::size_t v = 0; v < kViewCount; ++v) {
    const char* view = kViews[v];
    CAPTURE(view);
    const auto features = load(kRefDir + "/" + view + "/box_features.npy");
    const auto want6 = load(kRefDir + "/" + view + "/box_fc6.npy");
    const auto want7 = load(kRefDir + "/" + view + "/box_fc7.npy");
    REQUIRE(features.shape.size() == 2);
    const int rois = int(features.shape[0]);
    REQUIRE(features.shape[1] == lwit::kBoxHeadInputs);
    REQUIRE(want6.numel() == int64_t(rois) * lwit::kF);
    REQUIRE(want7.numel() == int64_t(rois) * lwit::kF);
    const std::vector<uint8_t> expect6 = codes(want6);
    const std::vector<uint8_t> expect7 = codes(want7);
    std::vector<uint8_t> fc6(expect6.size()), fc7(expect7.size());
    std::vector<float> hidden(expect7.size());
    on_every_body([&](lwit::Executor& ex) {
      std::fill(fc6.begin(), fc6.end(), 0xA5);
      std::fill(fc7.begin(), fc7.end(), 0xA5);
      lwit_test::TestArena arena(lwit::int8_box_head_arena_bytes(rois));
      lwit::Status st;
      {
        lwit_test::AllocationCounter counter;
        st = lwit::run_int8_box_head(model().box_head, features.f32(), rois, arena.arena, ex, fc7.data(),
                                     hidden.data(), fc6.data());
        CHECK(counter.count() == 0);
      }
      REQUIRE_MESSAGE(st.ok(), st.message);
      CHECK(arena.arena.high_water() == lwit::int8_box_head_arena_bytes(rois));
      CHECK(fc6 == expect6);
      CHECK(fc7 == expect7);
      const lwit::Int8Activation& q = model().box_head.fc7.output;
      bool dequantised = true;
      for (std::size_t i = 0; i < fc7.size(); ++i) {
        dequantised = dequantised && hidden[i] == (float(fc7[i]) - float(q.zero_point)) * q.scale;
      }
      CHECK(dequantised);
    });
  }
}

TEST_CASE("the int8 mask head's fourth conv and conv5_mask codes equal lwit.int8_reference's, every body") {
  for (std::size_t v = 0; v < kViewCount; ++v) {
    const char* view = kViews[v];
    CAPTURE(view);
    const auto features = load(kRefDir + "/" + view + "/mask_features.npy");
    const auto want_fcn = load(kRefDir + "/" + view + "/mask_fcn.npy");
    const auto want_deconv = load(kRefDir + "/" + view + "/mask_deconv.npy");
    REQUIRE(features.shape.size() == 4);
    const int rois = int(features.shape[0]);
    REQUIRE(features.shape == std::vector<int64_t>{rois, lwit::kFpnChannels, lwit::kMaskPool, lwit::kMaskPool});
    REQUIRE(want_deconv.shape == std::vector<int64_t>{rois, lwit::kFpnChannels, lwit::kMaskSide, lwit::kMaskSide});
    const std::vector<uint8_t> expect_fcn = codes(want_fcn);
    const std::vector<uint8_t> expect_deconv = codes(want_deconv);
    std::vector<uint8_t> fcn(expect_fcn.size()), deconv(expect_deconv.size());
    on_every_body([&](lwit::Executor& ex) {
      std::fill(fcn.begin(), fcn.end(), 0xA5);
      std::fill(deconv.begin(), deconv.end(), 0xA5);
      lwit_test::TestArena arena(lwit::kInt8MaskHeadArenaBytes);
      lwit::Status st;
      {
        lwit_test::AllocationCounter counter;
        st = lwit::run_int8_mask_head(model().mask_head, features.f32(), rois, arena.arena, ex, deconv.data(),
                                      fcn.data());
        CHECK(counter.count() == 0);
      }
      REQUIRE_MESSAGE(st.ok(), st.message);
      CHECK(arena.arena.high_water() == lwit::kInt8MaskHeadArenaBytes);
      CHECK(fcn == expect_fcn);
      CHECK(deconv == expect_deconv);
    });
  }
}

TEST_CASE("the int8 trunk's workspace is within the fp32 trunk's") {
  MESSAGE("kInt8TrunkArenaBytes " << lwit::kInt8TrunkArenaBytes << " (fp32 kTrunkArenaBytes "
                                  << lwit::kTrunkArenaBytes << "), pyramid " << lwit::kInt8PyramidBytes
                                  << "; kInt8RpnHeadArenaBytes " << lwit::kInt8RpnHeadArenaBytes);
  CHECK(lwit::kInt8TrunkArenaBytes <= lwit::kTrunkArenaBytes);
  lwit_test::TestArena small(lwit::kInt8TrunkArenaBytes - 1);
  const auto input = load(kRefDir + "/" + kViews[0] + "/input.npy");
  lwit::Int8Pyramid p;
  const lwit::Status st = lwit::run_int8_trunk(model().trunk, input.f32(), small.arena, lwit::serial_executor(), &p);
  CHECK(st.code == lwit::StatusCode::kWorkspaceTooSmall);
  CHECK(small.arena.used() == 0);
}

TEST_CASE("bind_int8_trunk refuses an fp32 file, naming why") {
  lwit_io::MappedFile file;
  std::string error;
  REQUIRE_MESSAGE(file.open(kFp32Model, &error), error);
  lwit::ModelFile fp32;
  lwit::OpenOptions options;
  options.verify_data_checksums = false;
  REQUIRE(fp32.open(file.data(), file.size(), options).ok());
  lwit::Int8TrunkWeights w;
  const lwit::Status st = lwit::bind_int8_trunk(fp32, &w);
  CHECK(st.code == lwit::StatusCode::kBadModel);
  CHECK(std::string(st.message).find("quantization is 0") != std::string::npos);
}

namespace {

// A private copy of the int8 file with one tensor's element changed (the data checksums are
// then not verified; the reader's value checks still run).
struct PatchedModel {
  lwit_test::Workspace bytes{model().file.size()};
  lwit::ModelFile file;
  PatchedModel() { std::memcpy(bytes.data, model().file.data(), model().file.size()); }
  // The element `index` of tensor `name`, in the copy.
  void* element(const char* name, std::size_t index, std::size_t item) {
    lwit::TensorView t;
    REQUIRE_MESSAGE(model().model.find(name, &t), name);
    const auto* base = static_cast<const uint8_t*>(model().file.data());
    const std::size_t at = std::size_t(static_cast<const uint8_t*>(t.data) - base);
    return static_cast<uint8_t*>(bytes.data) + at + index * item;
  }
  std::string bind_error() {
    lwit::OpenOptions options;
    options.verify_data_checksums = false;
    const lwit::Status opened = file.open(bytes.data, bytes.size, options);
    REQUIRE_MESSAGE(opened.ok(), opened.message);
    lwit::Int8TrunkWeights w;
    const lwit::Status st = lwit::bind_int8_trunk(file, &w);
    CHECK(st.code == lwit::StatusCode::kBadModel);
    return st.message;
  }
};

}  // namespace

TEST_CASE("bind_int8_trunk names a reader whose quantisation is not its writer's, and wrong row sums") {
  {
    PatchedModel m;
    float* scale = static_cast<float*>(m.element("detector.backbone.body.layer2.0.conv1.input_scale", 0, 4));
    *scale *= 2.0f;
    const std::string e = m.bind_error();
    MESSAGE(e);
    CHECK(e.find("detector.backbone.body.layer2.0.conv1: input (scale ") == 0);
    CHECK(e.find(") differs from detector.backbone.body.layer1.2.conv3's output (scale ") != std::string::npos);
    CHECK(e.back() == ')');  // not cut short
  }
  {
    PatchedModel m;
    int32_t* zp = static_cast<int32_t*>(m.element("detector.backbone.fpn.inner_blocks.1.0.res.input_zero_point", 0, 4));
    *zp = (*zp + 1) % 256;
    const std::string e = m.bind_error();
    MESSAGE(e);
    CHECK(e.find("detector.backbone.fpn.inner_blocks.1.0: residual (scale ") == 0);
    CHECK(e.find("differs from detector.backbone.fpn.inner_blocks.2.0's output") != std::string::npos);
    CHECK(e.back() == ')');
  }
  {
    PatchedModel m;
    int32_t* sum = static_cast<int32_t*>(m.element("detector.backbone.body.layer3.1.conv2.weight.row_sums", 5, 4));
    *sum += 1;
    const std::string e = m.bind_error();
    MESSAGE(e);
    CHECK(e.find("tensor detector.backbone.body.layer3.1.conv2.weight.row_sums: element 5 is") == 0);
  }
}
