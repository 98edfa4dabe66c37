// A full converted model (seeded detector + policy through lwit-convert: the model_ref
// fixture of tests/converter) opens with every checksum verified, and opening it and
// binding tensors and words from it performs no heap allocation. Its box-head FC weights
// are in layout 1, and the detector refuses them row-major; its Winograd F(4,3) companions
// (layout 2) are bound when present and of the conv's shape, and may be absent.
#include <doctest/doctest.h>

#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "alloc_counter.h"
#include "detector/detector.h"
#include "lwit/model_file.h"
#include "lwit/sizes.h"
#include "weight_file_buffer.h"

using lwit::DType;

TEST_CASE("the converted full model opens with zero allocations") {
  REQUIRE(lwit_test::allocation_counting_works());
  const std::string dir = std::string(LWIT_FIXTURES_DIR) + "/model/";
  const lwit_test::FileBuffer file = lwit_test::read_file(dir + "model.lwt");
  REQUIRE_MESSAGE(!file.empty(), "missing fixture ", dir, "model.lwt (setup test fixtures_model)");
  std::vector<std::string> words;
  {
    std::ifstream in(dir + "vocab.txt");
    std::string line;
    while (std::getline(in, line)) words.push_back(line);
  }
  REQUIRE(!words.empty());

  lwit::ModelFile model;
  lwit::Status opened, tensors[6];
  int32_t words_found = 0;
  int64_t allocations = -1;
  uint32_t V = 0;
  {
    lwit_test::AllocationCounter counter;
    opened = model.open(file.data(), file.size());
    V = model.meta().V;
    lwit::TensorView t;
    tensors[0] = model.require("detector.backbone.body.conv1.weight", DType::kF32, {64, 3, 7, 7}, &t);
    tensors[1] = model.require("detector.backbone.body.conv1.bias", DType::kF32, {64}, &t);
    tensors[2] = model.require("detector.roi_heads.box_predictor.cls_score.weight", DType::kF32,
                               {lwit::kC, lwit::kF}, &t, lwit::kLayoutFcPanels);
    tensors[3] = model.require("policy.emb_word.weight", DType::kF32, {V, lwit::kE}, &t);
    tensors[4] = model.require("policy.adec.out.weight", DType::kF32, {lwit::kActions, lwit::kD}, &t);
    tensors[5] = model.require("policy.hatt.view_weight", DType::kF32, {lwit::kK, lwit::kD, lwit::kD}, &t);
    for (std::size_t i = 0; i < words.size(); ++i) {
      const int32_t found = model.vocab_index(words[i].data(), static_cast<uint32_t>(words[i].size()));
      if (found == static_cast<int32_t>(i)) ++words_found;
    }
    allocations = counter.count();
  }
  REQUIRE_MESSAGE(opened.ok(), opened.message);
  for (const lwit::Status& s : tensors) CHECK_MESSAGE(s.ok(), s.message);
  CHECK(V == words.size());
  CHECK(words_found == static_cast<int32_t>(words.size()));
  CHECK(model.meta().contents == 3);
  CHECK(model.meta().quantization == 0);
  CHECK(model.class_names().count == lwit::kC);
  // Every tensor is a detector, policy or meta tensor; the policy has the 52 tensors of
  // SPEC section 3, the metadata the 10 of FORMAT.md.
  int detector = 0, policy = 0, meta = 0;
  for (uint32_t i = 0; i < model.tensor_count(); ++i) {
    const std::string name = model.tensor(i).name;
    detector += name.rfind("detector.", 0) == 0;
    policy += name.rfind("policy.", 0) == 0;
    meta += name.rfind("meta.", 0) == 0;
  }
  CHECK(detector > 100);
  CHECK(policy == 52);
  CHECK(meta == 10);
  CHECK(detector + policy + meta == static_cast<int>(model.tensor_count()));
  CHECK(allocations == 0);
  MESSAGE("full model: ", file.size(), " bytes, ", model.tensor_count(), " tensors, V = ", V);
}

TEST_CASE("the box head's FC weights are bound from layout 1 only; a row-major one is refused by name") {
  const std::string dir = std::string(LWIT_FIXTURES_DIR) + "/model/";
  lwit_test::FileBuffer file = lwit_test::read_file(dir + "model.lwt");
  REQUIRE_MESSAGE(!file.empty(), "missing fixture ", dir, "model.lwt (setup test fixtures_model)");
  lwit::OpenOptions fast;
  fast.verify_data_checksums = false;
  auto bind = [&](lwit_test::FileBuffer& f) {
    lwit::ModelFile model;
    const lwit::Status opened = model.open(f.data(), f.size(), fast);
    REQUIRE_MESSAGE(opened.ok(), opened.message);
    std::unique_ptr<lwit::DetectorWeights> weights(new lwit::DetectorWeights);
    return lwit::bind_detector(model, weights.get());
  };
  const lwit::Status good = bind(file);
  CHECK_MESSAGE(good.ok(), good.message);
  // fc6 [1024, 12544]: 1024 rows are whole panels, so as layout 0 the same bytes still open
  // (a file converted before layout 1 looks like this); binding must refuse it.
  const char* const kFc6 = "detector.roi_heads.box_head.fc6.weight";
  const std::size_t e = file.entry_of(kFc6);
  REQUIRE(file.u32(e + 108) == lwit::kLayoutFcPanels);
  file.put_u32(e + 108, lwit::kLayoutRowMajor);
  file.fix_table_crc();
  const lwit::Status refused = bind(file);
  CHECK_FALSE(refused.ok());
  CHECK(refused.code == lwit::StatusCode::kBadModel);
  CHECK(std::string(refused.message) == std::string("tensor ") + kFc6 +
                                            ": layout 1 (fc-panels-32) expected, file has 0 (row-major)");
}

TEST_CASE("the Winograd F(4,3) companions: bound when present, absent is fine, mis-shaped refused by name") {
  const std::string dir = std::string(LWIT_FIXTURES_DIR) + "/model/";
  lwit_test::FileBuffer file = lwit_test::read_file(dir + "model.lwt");
  REQUIRE_MESSAGE(!file.empty(), "missing fixture ", dir, "model.lwt (setup test fixtures_model)");
  lwit::OpenOptions fast;
  fast.verify_data_checksums = false;
  std::unique_ptr<lwit::DetectorWeights> weights(new lwit::DetectorWeights);
  auto bind = [&](lwit_test::FileBuffer& f) {
    lwit::ModelFile model;
    const lwit::Status opened = model.open(f.data(), f.size(), fast);
    REQUIRE_MESSAGE(opened.ok(), opened.message);
    return lwit::bind_detector(model, weights.get());
  };
  const char* const kConv = "detector.backbone.body.layer3.2.conv2";
  const char* const kWf4 = "detector.backbone.body.layer3.2.conv2.weight_wf4";
  const lwit::Status good = bind(file);
  REQUIRE_MESSAGE(good.ok(), good.message);
  const lwit::ConvWeights& conv2 = weights->trunk.backbone.blocks[3 + 4 + 2].conv2;
  const std::size_t e = file.entry_of(kWf4);
  REQUIRE(file.u32(e + 108) == lwit::kLayoutWinogradF4);
  CHECK(conv2.winograd_f4 == reinterpret_cast<const float*>(file.data() + file.u64(e + 88)));
  CHECK(weights->trunk.fpn.layer[2].winograd_f4 != nullptr);
  CHECK(weights->trunk.fpn.layer[3].winograd_f4 == nullptr);  // the 10x10 level runs conv2d

  // [128, 512, 3, 3] stores the same bytes as [256, 256, 3, 3]: it opens, binding refuses it.
  file.put_u32(e + 72, 128);
  file.put_u32(e + 76, 512);
  file.fix_table_crc();
  const lwit::Status refused = bind(file);
  CHECK(refused.code == lwit::StatusCode::kBadModel);
  CHECK(std::string(refused.message) ==
        std::string("tensor ") + kWf4 + ": shape [256,256,3,3] expected, file has [128,512,3,3]");

  // Renamed out of the way (a name the detector does not look up, still sorted: '5' < '_'),
  // the companion is absent: the conv binds without it (per-call transform).
  file.put_u32(e + 72, 256);
  file.put_u32(e + 76, 256);
  file.data()[e + std::string(kConv).size() + 7] = '5';  // ".weight_wf4" -> ".weight5wf4"
  file.fix_table_crc();
  const lwit::Status without = bind(file);
  REQUIRE_MESSAGE(without.ok(), without.message);
  CHECK(weights->trunk.backbone.blocks[3 + 4 + 2].conv2.winograd_f4 == nullptr);
  CHECK(weights->trunk.backbone.blocks[3 + 4 + 1].conv2.winograd_f4 != nullptr);
}
