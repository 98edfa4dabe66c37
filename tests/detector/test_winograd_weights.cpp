// The Winograd F(4,3) weights shipped in the model file (layout 2, `<conv>.weight_wf4`,
// written by lwit-convert in numpy): every companion of the fixture model is, bit for bit,
// what the C++ winograd_transform_weights makes of its conv's row-major weight (on every
// compiled body, 1 and 2 threads); bind_detector binds exactly those, for exactly the convs
// that run F(4,3); and without them (an older or --no-winograd-weights file: the pointers
// cleared) the detector transforms per call and gives bit-identical results in the same
// workspace.
#include <doctest/doctest.h>

#include <cstdint>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "core/arena.h"
#include "detector/detector.h"
#include "heads_fixture.h"
#include "kernels/dispatch.h"
#include "kernels/winograd_conv3x3.h"
#include "lwit/thread_pool.h"

namespace {

constexpr const char* kSuffix = "_wf4";

bool is_companion(const std::string& name) {
  return name.size() > std::strlen(kSuffix) &&
         name.compare(name.size() - std::strlen(kSuffix), std::string::npos, kSuffix) == 0;
}

// Every ConvWeights the detector runs as F(4,3) could carry a companion: the backbone's
// conv2s and the FPN's layer blocks (bind only fills those that run it).
std::vector<const lwit::ConvWeights*> candidate_convs(const lwit::DetectorWeights& w) {
  std::vector<const lwit::ConvWeights*> out;
  for (const lwit::BottleneckWeights& b : w.trunk.backbone.blocks) out.push_back(&b.conv2);
  for (const lwit::ConvWeights& c : w.trunk.fpn.layer) out.push_back(&c);
  return out;
}

void clear_companions(lwit::DetectorWeights* w) {
  for (lwit::BottleneckWeights& b : w->trunk.backbone.blocks) b.conv2.winograd_f4 = nullptr;
  for (lwit::ConvWeights& c : w->trunk.fpn.layer) c.winograd_f4 = nullptr;
  // Nothing else holds one (the companions are only for the trunk's F(4,3) convs).
  for (lwit::ConvWeights& c : w->trunk.fpn.inner) REQUIRE(c.winograd_f4 == nullptr);
}

// A zero-filled, 64-byte aligned float buffer (the padding floats stay zero, as in the file).
struct AlignedFloats {
  explicit AlignedFloats(std::size_t n) : storage(n + 16, 0.0f), count(n) {}
  std::vector<float> storage;
  std::size_t count;
  float* data() {
    const std::size_t pad = (64 - reinterpret_cast<std::uintptr_t>(storage.data()) % 64) % 64 / sizeof(float);
    return storage.data() + pad;
  }
};

}  // namespace

TEST_CASE("every Winograd F(4,3) companion is the C++ transform of its conv's weight, bit for bit") {
  heads_test::BoundModel& m = heads_test::bound_model();
  const lwit::kernels::Isa best = lwit::kernels::best_isa();
  lwit::ThreadPool pool(2);
  int companions = 0;
  for (uint32_t i = 0; i < m.model.tensor_count(); ++i) {
    const lwit::TensorView t = m.model.tensor(i);
    const std::string name = t.name;
    if (!is_companion(name)) continue;
    INFO(name);
    ++companions;
    CHECK(t.layout == lwit::kLayoutWinogradF4);
    REQUIRE(t.ndim == 4);
    const int out_c = int(t.shape[0]), in_c = int(t.shape[1]);
    lwit::TensorView raw;
    const std::string raw_name = name.substr(0, name.size() - std::strlen(kSuffix));
    const lwit::Status found = m.model.require(raw_name.c_str(), lwit::DType::kF32,
                                               {uint32_t(out_c), uint32_t(in_c), 3, 3}, &raw);
    REQUIRE_MESSAGE(found.ok(), found.message);
    const std::size_t floats = lwit::winograd_weight_floats(lwit::kWinogradTileF4, in_c, out_c);
    REQUIRE(t.bytes == floats * sizeof(float));
    for (lwit::kernels::Isa isa : {lwit::kernels::Isa::kPlain, lwit::kernels::Isa::kAvx2,
                                   lwit::kernels::Isa::kAvx512, lwit::kernels::Isa::kNeon}) {
      if (!lwit::kernels::set_isa(isa)) continue;
      for (lwit::Executor* ex : {&lwit::serial_executor(), static_cast<lwit::Executor*>(&pool)}) {
        INFO("body " << lwit::kernels::isa_name(isa) << ", " << ex->threads() << " threads");
        AlignedFloats u(floats);
        const lwit::Status st =
            lwit::winograd_transform_weights(lwit::kWinogradTileF4, in_c, out_c, raw.f32(), u.data(), *ex);
        REQUIRE_MESSAGE(st.ok(), st.message);
        // All bytes, the zero padding after each point's plane included.
        CHECK(std::memcmp(u.data(), t.data, t.bytes) == 0);
      }
    }
  }
  lwit::kernels::set_isa(best);
  // The converter writes the 14 convs the runtime runs as F(4,3) (backbone.cpp conv2_winograd,
  // fpn.cpp fpn_layer_winograd): 3 + 3 + 5 conv2s and 3 FPN layer blocks.
  CHECK(companions == 14);

  // bind_detector bound each of them to its conv, and nothing else.
  int bound = 0;
  for (const lwit::ConvWeights* c : candidate_convs(m.weights)) {
    if (!c->winograd_f4) continue;
    ++bound;
    bool in_file = false;
    for (uint32_t i = 0; i < m.model.tensor_count() && !in_file; ++i) {
      const lwit::TensorView t = m.model.tensor(i);
      in_file = is_companion(t.name) && t.f32() == c->winograd_f4;
    }
    CHECK(in_file);
    CHECK(c->kernel == 3);
  }
  CHECK(bound == companions);
}

TEST_CASE("without the companions the detector transforms per call: bit-identical pyramid, detections, masks") {
  heads_test::BoundModel& m = heads_test::bound_model();
  std::unique_ptr<lwit::DetectorWeights> plain(new lwit::DetectorWeights(m.weights));
  clear_companions(plain.get());
  const std::vector<heads_test::FixtureView> views = heads_test::fixture_views();
  // A view with the full kN detections, and the first two others.
  std::vector<heads_test::FixtureView> picked;
  for (const heads_test::FixtureView& v : views)
    if (v.count == lwit::kN && picked.empty()) picked.push_back(v);
  for (const heads_test::FixtureView& v : views)
    if (v.count != lwit::kN && picked.size() < 3) picked.push_back(v);
  REQUIRE(picked.size() == 3);

  const std::size_t bytes = lwit::kDetectorArenaBytes + lwit::kMaskForArenaBytes;
  heads_test::Workspace ws_file(bytes), ws_plain(bytes);
  lwit::ThreadPool pool(2);
  int view_index = 0;
  for (const heads_test::FixtureView& v : picked) {
    INFO("view " << v.dir << " (" << v.name << ")");
    // One thread for the first view, two for the others.
    lwit::Executor& ex = view_index++ == 0 ? lwit::serial_executor() : static_cast<lwit::Executor&>(pool);
    lwit_io::NpyArray frame = heads_test::load(v.dir + "frame.npy");
    std::unique_ptr<lwit::ViewDetections> d_file(new lwit::ViewDetections), d_plain(new lwit::ViewDetections);
    std::unique_ptr<lwit::DetectorContext> c_file(new lwit::DetectorContext), c_plain(new lwit::DetectorContext);
    lwit::Arena a_file = ws_file.arena(), a_plain = ws_plain.arena();
    lwit::Status st = lwit::detect(m.weights, frame.u8(), a_file, ex, d_file.get(), c_file.get());
    REQUIRE_MESSAGE(st.ok(), st.message);
    st = lwit::detect(*plain, frame.u8(), a_plain, ex, d_plain.get(), c_plain.get());
    REQUIRE_MESSAGE(st.ok(), st.message);  // the per-call transform fits the same workspace
    CHECK(a_plain.high_water() <= bytes);
    // The pyramid (the output of every changed conv), then everything after it.
    for (int l = 0; l < lwit::kFpnLevels; ++l) {
      const lwit::FpnFeatures& p = c_file->pyramid;
      CHECK(std::memcmp(p.level[l], c_plain->pyramid.level[l],
                        sizeof(float) * lwit::kFpnChannels * p.height[l] * p.width[l]) == 0);
    }
    REQUIRE(d_file->count == d_plain->count);
    const int n = d_file->count;
    CHECK(std::memcmp(d_file->boxes, d_plain->boxes, sizeof(float) * 4 * n) == 0);
    CHECK(std::memcmp(d_file->labels, d_plain->labels, sizeof(int32_t) * n) == 0);
    CHECK(std::memcmp(d_file->scores, d_plain->scores, sizeof(float) * n) == 0);
    CHECK(std::memcmp(d_file->features, d_plain->features, sizeof(float) * lwit::kF * n) == 0);
    if (n > 0) {
      std::vector<float> mask_file(std::size_t(lwit::kH) * lwit::kW), mask_plain(mask_file.size());
      REQUIRE(lwit::mask_for(m.weights, *c_file, n - 1, a_file, ex, mask_file.data(), nullptr).ok());
      REQUIRE(lwit::mask_for(*plain, *c_plain, n - 1, a_plain, ex, mask_plain.data(), nullptr).ok());
      CHECK(std::memcmp(mask_file.data(), mask_plain.data(), sizeof(float) * mask_file.size()) == 0);
    }
  }
}
