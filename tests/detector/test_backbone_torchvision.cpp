// The trunk against torchvision 0.14 actually run (fixtures detector_ref + model_ref):
// preprocessing exactly, C2..C5 and the FPN levels within relative L2 1e-4 on every
// staged view; identical bits for 1, 2, 3 threads; no heap use; the arena plan holds.
//
// Why 1e-4: the converter folds BatchNorm into the convolutions (one extra rounding per
// weight) and our sums run in another order than torch's; both are float32 rounding, which
// this seeded network amplifies with depth. Measured: torchvision's own float32 pyramid is
// 2e-5 .. 3.5e-5 (relative L2) away from the same model run in float64 on view06, so two
// float32 evaluations may differ by about twice that; ours differ from torchvision's by
// 1.2e-6 (C2) .. 5.5e-5 (C5, 'pool') (printed below). 1e-4 keeps a 2x margin; a wrong
// layer, stride, padding, bias or tensor name gives errors of 1e-2 or more.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "alloc_counter.h"
#include "detector/backbone.h"
#include "detector/fpn.h"
#include "detector/preprocess.h"
#include "detector/trunk.h"
#include "detector/trunk_plan.h"
#include "test_harness.h"
#include "lwit/model_file.h"
#include "lwit/thread_pool.h"
#include "mapped_file.h"
#include "npy.h"

namespace {

const std::string kDetectorDir = std::string(LWIT_FIXTURES_DIR) + "/detector";
const std::string kModelPath = std::string(LWIT_FIXTURES_DIR) + "/model/model.lwt";
constexpr double kRelativeL2 = 1e-4;

lwit_io::NpyArray load(const std::string& path) {
  lwit_io::NpyArray a;
  std::string error;
  REQUIRE_MESSAGE(lwit_io::read_npy(path, &a, &error), error);
  return a;
}

// The staged views of views.txt ("viewNN name n staged").
std::vector<std::string> staged_views() {
  std::ifstream in(kDetectorDir + "/views.txt");
  REQUIRE_MESSAGE(in.good(), "missing " << kDetectorDir << "/views.txt");
  std::vector<std::string> dirs;
  std::string line;
  while (std::getline(in, line)) {
    if (line.find(" staged") != std::string::npos) dirs.push_back(line.substr(0, line.find(' ')));
  }
  return dirs;
}

double relative_l2(const float* got, const lwit_io::NpyArray& want, std::size_t n) {
  REQUIRE(std::size_t(want.numel()) == n);
  double diff = 0, norm = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double d = double(got[i]) - want.f32()[i];
    diff += d * d;
    norm += double(want.f32()[i]) * want.f32()[i];
  }
  return std::sqrt(diff / (norm > 0 ? norm : 1));
}

struct Model {
  lwit_io::MappedFile file;
  lwit::ModelFile model;
  lwit::TrunkWeights trunk;
  Model() {
    std::string error;
    REQUIRE_MESSAGE(file.open(kModelPath, &error), error);
    const lwit::Status st = model.open(file.data(), file.size());
    REQUIRE_MESSAGE(st.ok(), st.message);
    const lwit::Status bound = lwit::bind_trunk(model, &trunk);
    REQUIRE_MESSAGE(bound.ok(), bound.message);
  }
};

Model& model() {
  static Model m;
  return m;
}

std::vector<float> preprocessed(const std::string& view) {
  const auto frame = load(kDetectorDir + "/" + view + "/frame.npy");
  REQUIRE(frame.dtype == lwit_io::NpyDType::kU8);
  REQUIRE(frame.shape == std::vector<int64_t>{lwit::kH, lwit::kW, 3});
  const lwit::ModelMeta& meta = model().model.meta();
  std::vector<float> image(lwit::kPreprocessedFloats);
  lwit::preprocess_frame(frame.u8(), meta.image_mean, meta.image_std, image.data());
  return image;
}

// The pyramid of one view, flattened level after level.
std::vector<float> pyramid(const std::vector<float>& image, lwit::Executor& ex) {
  lwit_test::TestArena arena(lwit::kTrunkArenaBytes);
  lwit::FpnFeatures f;
  const lwit::Status st = lwit::run_trunk(model().trunk, image.data(), arena.arena, ex, &f);
  REQUIRE_MESSAGE(st.ok(), st.message);
  std::vector<float> all;
  for (int l = 0; l < lwit::kFpnLevels; ++l)
    all.insert(all.end(), f.level[l], f.level[l] + std::size_t(lwit::kFpnChannels) * f.height[l] * f.width[l]);
  return all;
}

}  // namespace

TEST_CASE("preprocess_frame equals torchvision's transform (normalise, identity resize, pad)") {
  for (const std::string& view : staged_views()) {
    CAPTURE(view);
    const auto image = preprocessed(view);
    const auto want = load(kDetectorDir + "/" + view + "/stages/input.npy");
    REQUIRE(want.shape == std::vector<int64_t>{3, lwit::kPad, lwit::kPad});
    CHECK(lwit_test::first_difference(image.data(), want.f32(), image.size()) == -1);
  }
}

TEST_CASE("C2..C5 and the FPN levels match torchvision on every staged view") {
  const char* level_names[lwit::kFpnLevels] = {"0", "1", "2", "3", "pool"};
  for (const std::string& view : staged_views()) {
    CAPTURE(view);
    const std::string stages = kDetectorDir + "/" + view + "/stages/";
    const auto image = preprocessed(view);
    lwit_test::TestArena arena(lwit::kTrunkArenaBytes);
    lwit::FpnFeatures f;
    for (int l = 0; l < lwit::kFpnLevels; ++l) {
      f.height[l] = f.width[l] = lwit::fpn_level_size(l);
      f.level[l] = arena.arena.alloc<float>(std::size_t(lwit::kFpnChannels) * f.height[l] * f.width[l]);
    }
    lwit::BackboneOutputs c;
    lwit::Status st;
    {
      lwit_test::AllocationCounter counter;
      st = lwit::run_backbone(model().trunk.backbone, image.data(), arena.arena,
                              lwit::serial_executor(), &c);
      REQUIRE_MESSAGE(st.ok(), st.message);
      st = lwit::run_fpn(model().trunk.fpn, c, arena.arena, lwit::serial_executor(), f);
      REQUIRE_MESSAGE(st.ok(), st.message);
      CHECK(counter.count() == 0);
    }
    for (int l = 0; l < 4; ++l) {
      const auto want = load(stages + "body." + std::to_string(l) + ".npy");
      REQUIRE(want.shape == std::vector<int64_t>{c.channels[l], c.height[l], c.width[l]});
      const double err = relative_l2(c.c[l], want, std::size_t(want.numel()));
      MESSAGE(view << " C" << l + 2 << " relative L2 " << err);
      CHECK(err <= kRelativeL2);
    }
    for (int l = 0; l < lwit::kFpnLevels; ++l) {
      const auto want = load(stages + "fpn." + level_names[l] + ".npy");
      REQUIRE(want.shape == std::vector<int64_t>{lwit::kFpnChannels, f.height[l], f.width[l]});
      const double err = relative_l2(f.level[l], want, std::size_t(want.numel()));
      MESSAGE(view << " fpn." << std::string(level_names[l]) << " relative L2 " << err);
      CHECK(err <= kRelativeL2);
    }
  }
}

TEST_CASE("run_trunk: identical bits for 1, 2 and 3 threads; the arena plan holds") {
  const auto image = preprocessed(staged_views().front());
  const auto serial = pyramid(image, lwit::serial_executor());
  lwit::ThreadPool two(2);
  lwit_test::ThreadedExecutor three(3);
  CHECK(lwit_test::first_difference(pyramid(image, two).data(), serial.data(), serial.size()) == -1);
  CHECK(lwit_test::first_difference(pyramid(image, three).data(), serial.data(), serial.size()) == -1);

  // Exactly kTrunkArenaBytes suffice, kFpnOutputBytes stay allocated, and no allocation.
  // The plan covers a file without the Winograd F(4,3) weights (conv_weights.h: transformed
  // per call, in the arena): measured on that path (the file's are cleared), the file's
  // path needs less.
  lwit::TrunkWeights per_call = model().trunk;
  for (lwit::BottleneckWeights& b : per_call.backbone.blocks) b.conv2.winograd_f4 = nullptr;
  for (lwit::ConvWeights& c : per_call.fpn.layer) c.winograd_f4 = nullptr;
  {
    lwit_test::TestArena with_file_weights(lwit::kTrunkArenaBytes);
    lwit::FpnFeatures g;
    REQUIRE(lwit::run_trunk(model().trunk, image.data(), with_file_weights.arena, two, &g).ok());
    CHECK(with_file_weights.arena.high_water() <= lwit::kTrunkArenaBytes);
  }
  lwit_test::TestArena arena(lwit::kTrunkArenaBytes);
  lwit::FpnFeatures f;
  {
    lwit_test::AllocationCounter counter;
    const lwit::Status st = lwit::run_trunk(per_call, image.data(), arena.arena, two, &f);
    REQUIRE_MESSAGE(st.ok(), st.message);
    CHECK(counter.count() == 0);
  }
  CHECK(arena.arena.used() <= lwit::kFpnOutputBytes + lwit::kAlignment);
  CHECK(arena.arena.high_water() <= lwit::kTrunkArenaBytes);
  MESSAGE("trunk arena high water " << arena.arena.high_water() << " of plan " << lwit::kTrunkArenaBytes);
  // The plan is not loose (within 4 KiB of what is used), and less than needed fails cleanly.
  CHECK(lwit::kTrunkArenaBytes - arena.arena.high_water() <= 4096);
  lwit_test::TestArena small(arena.arena.high_water() - 4096);
  const lwit::Status st = lwit::run_trunk(per_call, image.data(), small.arena, two, &f);
  CHECK(st.code == lwit::StatusCode::kWorkspaceTooSmall);
}

TEST_CASE("bind_trunk names a missing tensor") {
  // A policy-only file has no detector tensors: the first one the trunk needs is named.
  lwit_io::MappedFile file;
  std::string error;
  REQUIRE_MESSAGE(file.open(std::string(LWIT_FIXTURES_DIR) + "/policy/policy.lwt", &error), error);
  lwit::ModelFile policy_only;
  const lwit::Status opened = policy_only.open(file.data(), file.size());
  REQUIRE_MESSAGE(opened.ok(), opened.message);
  lwit::TrunkWeights trunk;
  const lwit::Status st = lwit::bind_trunk(policy_only, &trunk);
  CHECK_FALSE(st.ok());
  CHECK(std::string(st.message).find("detector.backbone.body.conv1.weight") != std::string::npos);
}
