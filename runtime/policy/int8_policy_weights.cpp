// bind_int8_policy: an int8 file's vis_proj and seven integer LSTM cells (weights/FORMAT.md
// "The int8 policy"), found by name and checked, kept as pointers into the mapped file; and
// the instruction decoder's int32 input tables.
#include <cstdio>
#include <cstring>

#include "detector/int8/int8_layer.h"
#include "detector/int8/int8_ops.h"
#include "kernels/int8/int8_lstm_cell.h"
#include "policy/int8_policy.h"

namespace lwit {
namespace {

Status require_i32(const ModelFile& model, const char* name, uint32_t count, const int32_t** out) {
  TensorView v;
  LWIT_RETURN_IF_ERROR(model.require(name, DType::kI32, {count}, &v));
  *out = v.i32();
  return Status::Ok();
}

// One s8 weight of 4d rows (`policy.<key>`, layout 4) and its per-row tensors.
Status bind_gate_weight(const ModelFile& model, const char* key, uint32_t input, const int8_t** w,
                        int32_t* ld, const int32_t** row_sums, const int32_t** mult,
                        const int32_t** shift) {
  char name[96], part[112];
  std::snprintf(name, sizeof(name), "policy.%s", key);
  TensorView v, scale;
  LWIT_RETURN_IF_ERROR(model.require(name, DType::kI8, {4 * kD, input}, &v, kLayoutInt8Rows4));
  std::snprintf(part, sizeof(part), "%s.scale", name);
  LWIT_RETURN_IF_ERROR(model.require(part, DType::kF32, {4 * kD}, &scale));
  std::snprintf(part, sizeof(part), "%s.row_sums", name);
  LWIT_RETURN_IF_ERROR(require_i32(model, part, 4 * kD, row_sums));
  std::snprintf(part, sizeof(part), "%s.multiplier", name);
  LWIT_RETURN_IF_ERROR(require_i32(model, part, 4 * kD, mult));
  std::snprintf(part, sizeof(part), "%s.shift", name);
  LWIT_RETURN_IF_ERROR(require_i32(model, part, 4 * kD, shift));
  *w = v.i8();
  *ld = int32_t((input + 3) / 4 * 4);
  for (uint32_t r = 0; r < 4 * kD; ++r) {
    int32_t sum = 0;
    for (uint32_t k = 0; k < input; ++k) sum += (*w)[std::size_t(r) * uint32_t(*ld) + k];
    if (sum != (*row_sums)[r]) {
      return Status::Error(StatusCode::kBadModel, "tensor %s.row_sums: element %u is %d, the weights sum to %d",
                           name, r, (*row_sums)[r], sum);
    }
  }
  return Status::Ok();
}

Status bind_scalar(const ModelFile& model, const char* cell, const char* suffix, int32_t* out) {
  char name[96];
  std::snprintf(name, sizeof(name), "policy.%s%s", cell, suffix);
  const int32_t* v = nullptr;
  LWIT_RETURN_IF_ERROR(require_i32(model, name, 1, &v));
  *out = v[0];
  return Status::Ok();
}

Status bind_activation(const ModelFile& model, const char* cell, const char* what, float* scale,
                       int32_t* zero_point) {
  char name[96];
  TensorView v;
  std::snprintf(name, sizeof(name), "policy.%s.%s_scale", cell, what);
  LWIT_RETURN_IF_ERROR(model.require(name, DType::kF32, {1}, &v));
  *scale = v.f32()[0];
  std::snprintf(name, sizeof(name), "%s.%s_zero_point", cell, what);
  return bind_scalar(model, name, "", zero_point);
}

// `cell` (e.g. adec.lstm, enc_goal.l0) whose weights are policy.<prefix>.weight_ih<suffix>,
// .weight_hh<suffix> and whose bias is .bias_hh<suffix>.
Status bind_cell(const ModelFile& model, const char* cell, const char* prefix, const char* suffix,
                 uint32_t input, PolicyInt8Weights::Cell* c) {
  char key[80];
  PolicyInt8Weights::Cell out;
  out.input = int32_t(input);
  std::snprintf(key, sizeof(key), "%s.weight_ih%s", prefix, suffix);
  LWIT_RETURN_IF_ERROR(bind_gate_weight(model, key, input, &out.w_ih, &out.ld_ih, &out.ih_row_sums,
                                        &out.ih_multiplier, &out.ih_shift));
  std::snprintf(key, sizeof(key), "%s.weight_hh%s", prefix, suffix);
  LWIT_RETURN_IF_ERROR(bind_gate_weight(model, key, kD, &out.w_hh, &out.ld_hh, &out.hh_row_sums,
                                        &out.hh_multiplier, &out.hh_shift));
  char name[96];
  std::snprintf(name, sizeof(name), "policy.%s.bias_hh%s", prefix, suffix);
  LWIT_RETURN_IF_ERROR(require_i32(model, name, 4 * kD, &out.bias));
  LWIT_RETURN_IF_ERROR(bind_activation(model, cell, "input", &out.input_scale, &out.input_zero_point));
  LWIT_RETURN_IF_ERROR(bind_activation(model, cell, "output", &out.h_scale, &out.h_zero_point));
  LWIT_RETURN_IF_ERROR(bind_scalar(model, cell, ".output.multiplier", &out.h_multiplier));
  LWIT_RETURN_IF_ERROR(bind_scalar(model, cell, ".output.shift", &out.h_shift));
  LWIT_RETURN_IF_ERROR(bind_scalar(model, cell, ".cell.shift", &out.cell_shift));
  if (out.cell_shift < kInt8LstmMinCellShift || out.cell_shift > kInt8LstmMaxCellShift) {
    return Status::Error(StatusCode::kBadModel, "tensor policy.%s.cell.shift: %d, must be in [%d, %d]", cell,
                         out.cell_shift, kInt8LstmMinCellShift, kInt8LstmMaxCellShift);
  }
  *c = out;
  return Status::Ok();
}

// An encoder's layer 1 reads its layer 0's h codes unchanged: one quantisation.
Status check_layers(const char* enc, const PolicyInt8Weights::Cell* l) {
  if (std::memcmp(&l[1].input_scale, &l[0].h_scale, sizeof(float)) == 0 &&
      l[1].input_zero_point == l[0].h_zero_point) {
    return Status::Ok();
  }
  return Status::Error(StatusCode::kBadModel,
                       "policy.%s.l1: input (scale %.9g, zero point %d) differs from policy.%s.l0's output "
                       "(scale %.9g, zero point %d)", enc, double(l[1].input_scale), l[1].input_zero_point, enc,
                       double(l[0].h_scale), l[0].h_zero_point);
}

Status bind_encoder(const ModelFile& model, const char* enc, PolicyInt8Weights::Cell* l) {
  char cell[32];
  std::snprintf(cell, sizeof(cell), "%s.l0", enc);
  LWIT_RETURN_IF_ERROR(bind_cell(model, cell, enc, "_l0", kE, &l[0]));
  std::snprintf(cell, sizeof(cell), "%s.l1", enc);
  LWIT_RETURN_IF_ERROR(bind_cell(model, cell, enc, "_l1", kD, &l[1]));
  return check_layers(enc, l);
}

}  // namespace

Status bind_int8_policy(const ModelFile& model, PolicyInt8Weights* out) {
  PolicyInt8Weights w;
  LWIT_RETURN_IF_ERROR(bind_encoder(model, "enc_goal", w.enc_goal));
  LWIT_RETURN_IF_ERROR(bind_encoder(model, "enc_instr", w.enc_instr));
  LWIT_RETURN_IF_ERROR(bind_cell(model, "idec.lstm_action", "idec.lstm_action", "", kD, &w.idec_action));
  LWIT_RETURN_IF_ERROR(bind_cell(model, "idec.lstm_object", "idec.lstm_object", "", kD, &w.idec_object));
  LWIT_RETURN_IF_ERROR(bind_cell(model, "adec.lstm", "adec.lstm", "", 2 * kD + kNA + kNO, &w.adec));
  Int8Layer vis;
  LWIT_RETURN_IF_ERROR(bind_int8_linear(model, "policy.vis_proj", kD, kF, &vis));
  w.vis_proj.weight = vis.weights.data;
  w.vis_proj.ld = vis.weights.ldw;
  w.vis_proj.row_sums = vis.weights.row_sums;
  w.vis_proj.bias = vis.bias;
  w.vis_proj.multiplier = vis.multiplier;
  w.vis_proj.shift = vis.shift;
  w.vis_proj.input_scale = vis.input.scale;
  w.vis_proj.input_zero_point = vis.input.zero_point;
  w.vis_proj.output_scale = vis.output.scale;
  w.vis_proj.output_zero_point = vis.output.zero_point;
  *out = w;
  return Status::Ok();
}

Int8LstmCellWeights int8_cell(const PolicyInt8Weights::Cell& c) {
  Int8LstmCellWeights w;
  w.input = c.input;
  w.hidden = kD;
  w.w_ih = Int8Weights{c.w_ih, c.ld_ih, c.ih_row_sums};
  w.w_hh = Int8Weights{c.w_hh, c.ld_hh, c.hh_row_sums};
  w.bias = c.bias;
  w.ih_multiplier = c.ih_multiplier;
  w.ih_shift = c.ih_shift;
  w.hh_multiplier = c.hh_multiplier;
  w.hh_shift = c.hh_shift;
  w.input_zero_point = c.input_zero_point;
  w.h_zero_point = c.h_zero_point;
  w.h_multiplier = c.h_multiplier;
  w.h_shift = c.h_shift;
  w.cell_shift = c.cell_shift;
  return w;
}

namespace {

// acc[4d] = W_ih (x - zx) for x = the codes of `row` (kD floats) in the cell's input
// quantisation: plain integer sums, equal to the GEMM's (integer sums are exact).
void input_acc(const PolicyInt8Weights::Cell& c, const float* row, int32_t* acc) {
  uint8_t x[kD];
  int8_quantize(row, kD, Int8Activation{c.input_scale, c.input_zero_point}, x, serial_executor());
  for (int r = 0; r < 4 * kD; ++r) {
    const int8_t* w = c.w_ih + std::size_t(r) * uint32_t(c.ld_ih);
    int32_t sum = 0;
    for (int k = 0; k < kD; ++k) sum += int32_t(w[k]) * (int32_t(x[k]) - c.input_zero_point);
    acc[r] = sum;
  }
}

}  // namespace

void int8_instruction_decoder_tables(const PolicyWeights& w, PolicyTables* tables) {
  for (int a = 0; a < kNA; ++a) {
    input_acc(w.int8.idec_action, w.idec_emb_action + std::size_t(a) * kD, tables->idec_action_acc[a]);
  }
  for (int o = 0; o < kNO; ++o) {
    input_acc(w.int8.idec_object, w.idec_emb_object + std::size_t(o) * kD, tables->idec_object_acc[o]);
  }
}

}  // namespace lwit
