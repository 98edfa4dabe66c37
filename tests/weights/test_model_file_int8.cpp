// The int8 model (lwit-convert --quantize int8 of the model fixture's checkpoints: fixture
// model_int8_ref, converters/lwit/fixtures/model_int8.py) opens with every checksum and
// quantisation parameter verified, and holds each quantised layer in the layout and with
// the parameter tensors of FORMAT.md "Quantisation", with no fp32 copy.
#include <doctest/doctest.h>

#include <cstring>
#include <string>

#include "lwit/model_file.h"
#include "weight_file_buffer.h"

using lwit::DType;
using lwit::TensorView;

namespace {

bool ends_with(const std::string& s, const char* suffix) {
  const std::size_t n = std::strlen(suffix);
  return s.size() > n && s.compare(s.size() - n, n, suffix) == 0;
}

float scalar_f32(const lwit::ModelFile& m, const std::string& name) {
  TensorView t;
  REQUIRE_MESSAGE(m.require(name.c_str(), DType::kF32, {1}, &t).ok(), name);
  return t.f32()[0];
}

int32_t scalar_i32(const lwit::ModelFile& m, const std::string& name) {
  TensorView t;
  REQUIRE_MESSAGE(m.require(name.c_str(), DType::kI32, {1}, &t).ok(), name);
  return t.i32()[0];
}

// A quantised weight (FORMAT.md "Quantisation"): s8 rows in layout 4, zero-padded to a
// multiple of 4, no -128 code, with its per-row scale, multiplier, shift and row sums.
void check_quantised_weight(const lwit::ModelFile& m, const TensorView& w) {
  const std::string name = w.name;
  CHECK_MESSAGE(w.layout == lwit::kLayoutInt8Rows4, name);
  const uint32_t out = w.shape[0];
  uint64_t k = 1;
  for (uint32_t d = 1; d < w.ndim; ++d) k *= w.shape[d];
  const uint64_t row = (k + 3) / 4 * 4;
  REQUIRE(w.bytes == out * row);
  TensorView scale, mult, shift, sums;
  REQUIRE_MESSAGE(m.require((name + ".scale").c_str(), DType::kF32, {out}, &scale).ok(), name);
  REQUIRE_MESSAGE(m.require((name + ".multiplier").c_str(), DType::kI32, {out}, &mult).ok(), name);
  REQUIRE_MESSAGE(m.require((name + ".shift").c_str(), DType::kI32, {out}, &shift).ok(), name);
  REQUIRE_MESSAGE(m.require((name + ".row_sums").c_str(), DType::kI32, {out}, &sums).ok(), name);
  bool sums_ok = true, padding_zero = true, in_range = true;
  for (uint32_t o = 0; o < out; ++o) {
    int64_t sum = 0;
    for (uint64_t j = 0; j < row; ++j) {
      const int8_t v = w.i8()[o * row + j];
      if (j < k) sum += v; else padding_zero &= v == 0;
      in_range &= v != -128;  // symmetric weights: [-127, 127]
    }
    sums_ok &= sum == sums.i32()[o];
  }
  CHECK_MESSAGE(sums_ok, name, ": row_sums");
  CHECK_MESSAGE(padding_zero, name, ": row padding");
  CHECK_MESSAGE(in_range, name, ": a -128 code");
}

// The activation read by `reader` is the one written by `writer`.
void same_activation(const lwit::ModelFile& m, const std::string& writer, const std::string& reader) {
  CHECK_MESSAGE(scalar_f32(m, writer + "_scale") == scalar_f32(m, reader + "_scale"), writer, " vs ", reader);
  CHECK_MESSAGE(scalar_i32(m, writer + "_zero_point") == scalar_i32(m, reader + "_zero_point"), writer);
}

}  // namespace

TEST_CASE("the int8 model holds its quantised layers as FORMAT.md says") {
  const std::string path = std::string(LWIT_FIXTURES_DIR) + "/model_int8/model.lwt";
  const lwit_test::FileBuffer file = lwit_test::read_file(path);
  REQUIRE_MESSAGE(!file.empty(), "missing fixture ", path, " (setup test fixtures_model_int8)");
  lwit::ModelFile m;
  const lwit::Status s = m.open(file.data(), file.size());
  REQUIRE_MESSAGE(s.ok(), s.message);
  CHECK(m.meta().quantization == 1);

  int layers = 0, residuals = 0;
  for (uint32_t i = 0; i < m.tensor_count(); ++i) {
    const TensorView w = m.tensor(i);
    const std::string name = w.name;
    CHECK_MESSAGE(!ends_with(name, ".weight_wf4"), name, ": no Winograd companion in an int8 file");
    if (w.dtype != DType::kI8) continue;
    check_quantised_weight(m, w);
    if (name.compare(0, 7, "policy.") == 0) continue;  // the policy's: the next test case
    REQUIRE_MESSAGE(ends_with(name, ".weight"), name);
    ++layers;
    const std::string layer = name.substr(0, name.size() - std::strlen(".weight"));
    REQUIRE_MESSAGE(m.require((layer + ".bias").c_str(), DType::kI32, {w.shape[0]}, nullptr).ok(), layer);
    scalar_f32(m, layer + ".input_scale");
    scalar_f32(m, layer + ".output_scale");
    scalar_i32(m, layer + ".input_zero_point");
    scalar_i32(m, layer + ".output_zero_point");
    TensorView r;
    if (m.find((layer + ".res.multiplier").c_str(), &r)) {
      ++residuals;
      REQUIRE(m.require((layer + ".res.shift").c_str(), DType::kI32, {w.shape[0]}, nullptr).ok());
      scalar_f32(m, layer + ".res.input_scale");
    }
  }
  // SPEC section 8's detector layers: conv1, 16 bottlenecks x 3 + 4 downsamples, the FPN's
  // 4 + 4, the RPN 3x3, fc6, fc7, the mask head's 4 convs and its deconvolution.
  CHECK(layers == 1 + 48 + 4 + 8 + 1 + 2 + 4 + 1);
  CHECK(residuals == 16 + 3);  // every conv3, and the three FPN laterals under the top one

  const std::string d = "detector.";
  CHECK(m.require((d + "backbone.body.conv1.weight").c_str(), DType::kI8, {64, 3, 7, 7}, nullptr,
                  lwit::kLayoutInt8Rows4).ok());
  CHECK(m.require((d + "roi_heads.box_head.fc6.weight").c_str(), DType::kI8, {1024, 12544}, nullptr,
                  lwit::kLayoutInt8Rows4).ok());
  // The deconvolution's [in, out, 2, 2] stored as [out, 2, 2, in].
  CHECK(m.require((d + "roi_heads.mask_predictor.conv5_mask.weight").c_str(), DType::kI8, {256, 2, 2, 256},
                  nullptr, lwit::kLayoutInt8Rows4).ok());
  // What stays fp32 (SPEC section 8).
  CHECK(m.require((d + "rpn.head.cls_logits.weight").c_str(), DType::kF32, {3, 256, 1, 1}, nullptr).ok());
  CHECK(m.require((d + "roi_heads.box_predictor.cls_score.weight").c_str(), DType::kF32, {119, 1024}, nullptr,
                  lwit::kLayoutFcPanels).ok());
  CHECK(m.require((d + "roi_heads.mask_predictor.mask_fcn_logits.weight").c_str(), DType::kF32,
                  {119, 256, 1, 1}, nullptr).ok());

  // One quantisation per tensor: what a layer writes is what the next reads.
  const std::string b = d + "backbone.body.";
  same_activation(m, b + "conv1.output", b + "layer1.0.conv1.input");
  same_activation(m, b + "conv1.output", b + "layer1.0.downsample.0.input");
  same_activation(m, b + "layer1.0.downsample.0.output", b + "layer1.0.conv3.res.input");
  same_activation(m, b + "layer1.0.conv3.output", b + "layer1.1.conv3.res.input");
  same_activation(m, b + "layer2.3.conv3.output", d + "backbone.fpn.inner_blocks.1.0.input");
  same_activation(m, d + "backbone.fpn.inner_blocks.2.0.output", d + "backbone.fpn.inner_blocks.1.0.res.input");
  same_activation(m, d + "backbone.fpn.layer_blocks.0.0.output", d + "backbone.fpn.layer_blocks.3.0.output");
  same_activation(m, d + "backbone.fpn.layer_blocks.0.0.output", d + "rpn.head.conv.0.0.input");
  same_activation(m, d + "roi_heads.box_head.fc6.output", d + "roi_heads.box_head.fc7.input");
  same_activation(m, d + "roi_heads.mask_head.3.0.output", d + "roi_heads.mask_predictor.conv5_mask.input");
  CHECK(scalar_i32(m, b + "conv1.output_zero_point") == 0);  // after a ReLU: real 0 is code 0
}

TEST_CASE("the int8 model holds the policy's vis_proj and seven LSTM cells as FORMAT.md says") {
  const std::string path = std::string(LWIT_FIXTURES_DIR) + "/model_int8/model.lwt";
  const lwit_test::FileBuffer file = lwit_test::read_file(path);
  REQUIRE_MESSAGE(!file.empty(), "missing fixture ", path, " (setup test fixtures_model_int8)");
  lwit::ModelFile m;
  REQUIRE(m.open(file.data(), file.size()).ok());
  int policy_weights = 0;
  for (uint32_t i = 0; i < m.tensor_count(); ++i) {
    const TensorView w = m.tensor(i);
    if (w.dtype == DType::kI8 && std::strncmp(w.name, "policy.", 7) == 0) ++policy_weights;
  }
  CHECK(policy_weights == 1 + 7 * 2);  // vis_proj, then W_ih and W_hh of each cell

  const std::string p = "policy.";
  CHECK(m.require((p + "vis_proj.weight").c_str(), DType::kI8, {512, 1024}, nullptr, lwit::kLayoutInt8Rows4).ok());
  CHECK(m.require((p + "vis_proj.bias").c_str(), DType::kI32, {512}, nullptr).ok());
  scalar_f32(m, p + "vis_proj.input_scale");
  scalar_i32(m, p + "vis_proj.output_zero_point");

  // {cell, its weights' prefix, their suffix, W_ih's inputs}
  struct Cell { const char* cell; const char* weights; const char* suffix; uint32_t input; };
  const Cell cells[] = {
      {"enc_goal.l0", "enc_goal", "_l0", 300}, {"enc_goal.l1", "enc_goal", "_l1", 512},
      {"enc_instr.l0", "enc_instr", "_l0", 300}, {"enc_instr.l1", "enc_instr", "_l1", 512},
      {"idec.lstm_action", "idec.lstm_action", "", 512}, {"idec.lstm_object", "idec.lstm_object", "", 512},
      {"adec.lstm", "adec.lstm", "", 2 * 512 + 12 + 119}};
  for (const Cell& c : cells) {
    const std::string cell = p + c.cell, w = p + c.weights;
    CAPTURE(cell);
    CHECK(m.require((w + ".weight_ih" + c.suffix).c_str(), DType::kI8, {2048, c.input}, nullptr,
                    lwit::kLayoutInt8Rows4).ok());
    CHECK(m.require((w + ".weight_hh" + c.suffix).c_str(), DType::kI8, {2048, 512}, nullptr,
                    lwit::kLayoutInt8Rows4).ok());
    CHECK(m.require((w + ".bias_hh" + c.suffix).c_str(), DType::kI32, {2048}, nullptr).ok());
    CHECK_FALSE(m.find((w + ".bias_ih" + c.suffix).c_str(), nullptr));  // folded into bias_hh
    scalar_f32(m, cell + ".input_scale");
    scalar_i32(m, cell + ".input_zero_point");
    scalar_f32(m, cell + ".output_scale");
    scalar_i32(m, cell + ".output_zero_point");
    scalar_i32(m, cell + ".output.multiplier");
    const int32_t shift = scalar_i32(m, cell + ".cell.shift");
    CHECK((shift >= 8 && shift <= 15));
  }
  // A layer 1 cell reads its layer 0's h codes.
  same_activation(m, p + "enc_goal.l0.output", p + "enc_goal.l1.input");
  same_activation(m, p + "enc_instr.l0.output", p + "enc_instr.l1.input");
}
