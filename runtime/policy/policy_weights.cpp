// Policy::bind: every SPEC section 3 tensor, found by name and checked for dtype, shape
// and layout, then kept as a pointer into the mapped file.
#include <cstdint>
#include <cstdio>
#include <new>

#include "lwit/policy.h"
#include "policy/instruction_decoder.h"
#include "policy/int8_policy.h"
#include "policy/mask_decoder.h"
#include "policy/tokenizer.h"

namespace lwit {
namespace {

class Binder {
 public:
  explicit Binder(const ModelFile& model) : model_(model) {}

  // First error wins; later calls are no-ops.
  const float* f32(const char* key, std::initializer_list<uint32_t> shape) {
    if (!status_.ok()) return nullptr;
    char name[80];  // longer than any table name: require() then reports it missing
    std::snprintf(name, sizeof(name), "policy.%s", key);
    TensorView view;
    status_ = model_.require(name, DType::kF32, shape, &view);  // also requires layout 0
    return status_.ok() ? view.f32() : nullptr;
  }

  PolicyWeights::Lstm lstm(const char* prefix, const char* suffix, uint32_t input) {
    char key[72];
    PolicyWeights::Lstm l{};
    std::snprintf(key, sizeof(key), "%s.weight_ih%s", prefix, suffix);
    l.w_ih = f32(key, {4 * kD, input});
    std::snprintf(key, sizeof(key), "%s.weight_hh%s", prefix, suffix);
    l.w_hh = f32(key, {4 * kD, kD});
    std::snprintf(key, sizeof(key), "%s.bias_ih%s", prefix, suffix);
    l.b_ih = f32(key, {4 * kD});
    std::snprintf(key, sizeof(key), "%s.bias_hh%s", prefix, suffix);
    l.b_hh = f32(key, {4 * kD});
    return l;
  }

  PolicyWeights::Linear linear(const char* prefix, uint32_t out, uint32_t in) {
    char key[72];
    PolicyWeights::Linear l{};
    std::snprintf(key, sizeof(key), "%s.weight", prefix);
    l.weight = f32(key, {out, in});
    std::snprintf(key, sizeof(key), "%s.bias", prefix);
    l.bias = f32(key, {out});
    return l;
  }

  Status& status() { return status_; }

 private:
  const ModelFile& model_;
  Status status_;
};

Status bind_action_kinds(const ModelFile& model, ActionKind* kinds) {
  TensorView view;
  LWIT_RETURN_IF_ERROR(model.require("meta.action_kinds", DType::kU8, {kActions}, &view));
  const uint8_t* k = static_cast<const uint8_t*>(view.data);
  for (int a = 0; a < kActions; ++a) {
    const bool ok = a == kComplete ? k[a] == 2 : k[a] <= 1;
    if (!ok) {
      return Status::Error(StatusCode::kBadModel,
                           "meta.action_kinds[%d] = %u: robot actions are nav (0) or manip (1), "
                           "COMPLETE (%d) is virtual (2)", a, k[a], kComplete);
    }
    kinds[a] = static_cast<ActionKind>(k[a]);
  }
  return Status::Ok();
}

}  // namespace

Status Policy::bind(const ModelFile& model, void* tables_memory, std::size_t tables_bytes) {
  // The tables memory first: nothing is written before every check has passed.
  if (!tables_memory) return Status::Error(StatusCode::kInvalidArgument, "policy: the tables memory is null");
  if (tables_bytes < kPolicyTablesBytes) {
    return Status::Error(StatusCode::kWorkspaceTooSmall,
                         "policy: tables memory of %zu bytes is too small (kPolicyTablesBytes = %zu)",
                         tables_bytes, kPolicyTablesBytes);
  }
  if (!model.is_open()) return Status::Error(StatusCode::kInvalidArgument, "the model file is not open");
  if ((model.meta().contents & 2u) == 0) {
    return Status::Error(StatusCode::kBadModel, "the model file holds no policy (meta.contents bit 1)");
  }
  const uint32_t V = model.meta().V;
  StringList vocab;
  LWIT_RETURN_IF_ERROR(model.strings("vocab", &vocab));
  if (vocab.count != V) {
    return Status::Error(StatusCode::kBadModel, "meta.vocab has %u words, meta.V is %u", vocab.count, V);
  }
  if (model.meta().quantization > 1) {
    return Status::Error(StatusCode::kBadModel, "policy: quantization %u is not supported (0 fp32, 1 int8)",
                         model.meta().quantization);
  }
  PolicyWeights w{};
  w.vocab_size = V;
  w.precision = model.meta().quantization == 1 ? PolicyPrecision::kInt8 : PolicyPrecision::kFp32;
  const bool fp32 = w.precision == PolicyPrecision::kFp32;  // else these layers are int8
  Binder b(model);
  w.emb_word = b.f32("emb_word.weight", {V, kE});
  if (fp32) {
    w.enc_goal[0] = b.lstm("enc_goal", "_l0", kE);
    w.enc_goal[1] = b.lstm("enc_goal", "_l1", kD);
    w.enc_instr[0] = b.lstm("enc_instr", "_l0", kE);
    w.enc_instr[1] = b.lstm("enc_instr", "_l1", kD);
    w.vis_proj = b.linear("vis_proj", kD, kF);
  }
  w.idec_emb_action = b.f32("idec.emb_action.weight", {kNA, kD});
  w.idec_emb_object = b.f32("idec.emb_object.weight", {kNO, kD});
  if (fp32) {
    w.idec_lstm_action = b.lstm("idec.lstm_action", "", kD);
    w.idec_lstm_object = b.lstm("idec.lstm_object", "", kD);
  }
  w.idec_out_action = b.linear("idec.out_action", kNA, kD);
  w.idec_out_object = b.linear("idec.out_object", kNO, kD);
  w.p_nav_action = b.f32("idec.p_nav_action", {kNA});
  w.p_nav_object = b.f32("idec.p_nav_object", {kNO});
  w.view_weight = b.f32("hatt.view_weight", {kK, kD, kD});
  w.gate_weight = b.f32("hatt.gate_weight", {kD, kD});
  if (fp32) w.adec_lstm = b.lstm("adec.lstm", "", 2 * kD + kNA + kNO);
  w.adec_out = b.linear("adec.out", kActions, kD);
  w.mdec_query = b.linear("mdec.query", kD, kD);
  w.mdec_key = b.linear("mdec.key", kD, kD);
  w.mdec_value = b.linear("mdec.value", kD, kD);
  w.mdec_fc = b.linear("mdec.fc", kD, kD);
  w.mdec_bilinear = b.f32("mdec.bilinear", {kD + kNA + kNO, kD});
  LWIT_RETURN_IF_ERROR(b.status());
  if (!fp32) LWIT_RETURN_IF_ERROR(bind_int8_policy(model, &w.int8));
  LWIT_RETURN_IF_ERROR(bind_action_kinds(model, w.action_kinds));

  uint32_t longest = 0;
  for (uint32_t i = 0; i < vocab.count; ++i) {
    if (vocab.len(i) > kMaxWordBytes) {
      return Status::Error(StatusCode::kBadModel, "meta.vocab word %u is %u bytes long, at most %u",
                           i, vocab.len(i), kMaxWordBytes);
    }
    longest = vocab.len(i) > longest ? vocab.len(i) : longest;
  }
  model_ = &model;
  weights_ = w;
  // The tables are some tens of ms of gemv on one thread, once per model (bind has no
  // executor). Placement new starts their lifetime without writing (PolicyTables is trivial).
  const std::uintptr_t at = reinterpret_cast<std::uintptr_t>(tables_memory);
  void* aligned = static_cast<uint8_t*>(tables_memory) + ((kAlignment - at % kAlignment) % kAlignment);
  PolicyTables* tables = ::new (aligned) PolicyTables;
  if (fp32) {
    instruction_decoder_tables(weights_, tables, serial_executor());
  } else {
    int8_instruction_decoder_tables(weights_, tables);
  }
  mask_decoder_tables(weights_, tables, serial_executor());
  tables_ = tables;
  longest_word_ = longest;
  state_ = PolicyEpisodeState();
  return Status::Ok();
}

}  // namespace lwit
