// The int8 policy's stages (int8_policy.h): the encoders, vis_proj, and the two decoders'
// integer cells, each mirroring its fp32 stage around the cells.
#include "policy/int8_policy.h"

#include <cstring>
#include <new>

#include "core/arena.h"
#include "detector/int8/int8_ops.h"
#include "kernels/gemv.h"
#include "kernels/softmax.h"
#include "policy/instruction_decoder.h"

namespace lwit {
namespace {

Int8Activation x_act(const PolicyInt8Weights::Cell& c) { return Int8Activation{c.input_scale, c.input_zero_point}; }
Int8Activation h_act(const PolicyInt8Weights::Cell& c) { return Int8Activation{c.h_scale, c.h_zero_point}; }

Status too_small(const char* what, std::size_t need) {
  return Status::Error(StatusCode::kWorkspaceTooSmall, "int8 policy %s: needs %zu bytes of workspace", what, need);
}

}  // namespace

Status encode_sequences_int8(const PolicyWeights& w, const PolicyInt8Weights::Cell* layers,
                             const int32_t* const* ids, const int* counts, int n, float* out,
                             void* memory, std::size_t bytes, Executor& executor) {
  Arena arena(memory, bytes);
  void* at = arena.alloc_bytes(sizeof(Int8EncoderState));
  if (arena.failed()) return too_small("encoder", kInt8EncoderBytes);
  Int8EncoderState* st = ::new (at) Int8EncoderState;
  const Int8LstmCellWeights l0 = int8_cell(layers[0]), l1 = int8_cell(layers[1]);
  std::memset(st->h0, layers[0].h_zero_point, std::size_t(n) * kD);  // real 0
  std::memset(st->h1, layers[1].h_zero_point, std::size_t(n) * kD);
  std::memset(st->c0, 0, sizeof(int16_t) * n * kD);
  std::memset(st->c1, 0, sizeof(int16_t) * n * kD);

  int order[kMaxSequences];
  longest_first(counts, n, order);
  const int longest = n > 0 ? counts[order[0]] : 0;
  const Int8Activation x0 = x_act(layers[0]);
  for (int t = 0; t < longest; ++t) {
    int active = 0;
    while (active < n && counts[order[active]] > t) ++active;
    for (int i = 0; i < active; ++i) {
      int8_quantize(w.emb_word + static_cast<int64_t>(ids[order[i]][t]) * kE, kE, x0, st->x + i * kE,
                    serial_executor());
    }
    LWIT_RETURN_IF_ERROR(int8_lstm_cells(l0, active, st->x, st->h0, st->c0, st->h0, st->c0, arena, executor));
    LWIT_RETURN_IF_ERROR(int8_lstm_cells(l1, active, st->h0, st->h1, st->c1, st->h1, st->c1, arena, executor));
  }
  for (int i = 0; i < n; ++i) {
    int8_dequantize(st->h1 + i * kD, kD, h_act(layers[1]), out + order[i] * kD, serial_executor());
  }
  return Status::Ok();
}

Status project_views_int8(const PolicyWeights& w, const ViewDetections* views, void* memory,
                          std::size_t bytes, float* projected_t, Executor& executor,
                          ProjectedViews* out) {
  const PolicyInt8Weights::Linear& l = w.int8.vis_proj;
  Arena arena(memory, bytes);
  uint8_t* codes = arena.alloc<uint8_t>(std::size_t(kK) * kN * kF);
  uint8_t* projected = arena.alloc<uint8_t>(std::size_t(kD) * kK * kN);
  if (arena.failed()) return too_small("projection", kInt8ProjectionBytes);
  const Int8Activation in{l.input_scale, l.input_zero_point};
  int total = 0;
  for (int k = 0; k < kK; ++k) {
    out->first[k] = total;
    out->count[k] = views[k].count;
    out->scores[k] = views[k].scores;
    int8_quantize(&views[k].features[0][0], long(kF) * views[k].count, in,
                  codes + static_cast<std::size_t>(total) * kF, executor);
    total += views[k].count;
  }
  out->features_t = projected_t;
  out->columns = total;
  if (total == 0) return Status::Ok();
  Int8Requant rq;
  rq.bias = l.bias;
  rq.input_zero_point = l.input_zero_point;
  rq.multiplier = l.multiplier;
  rq.shift = l.shift;
  rq.output_zero_point = l.output_zero_point;
  rq.out_min = l.output_zero_point;  // ReLU: real 0
  Int8Output o;
  o.u8 = projected;
  o.ld = total;  // [kD x total]: features_t's layout
  LWIT_RETURN_IF_ERROR(int8_gemm_xt_compact(kD, total, kF, Int8Weights{l.weight, l.ld, l.row_sums}, codes, kF, rq, o,
                                    arena, executor));
  int8_dequantize(projected, long(kD) * total, Int8Activation{l.output_scale, l.output_zero_point}, projected_t,
                  executor);
  return Status::Ok();
}

void int8_action_decoder_begin(const PolicyWeights& w, const float* h_g, PolicyEpisodeState& state) {
  const Int8Activation h = h_act(w.int8.adec);
  int8_quantize(h_g, kD, h, state.adec_hq, serial_executor());
  int8_dequantize(state.adec_hq, kD, h, state.adec_h, serial_executor());
  std::memset(state.adec_cq, 0, sizeof(state.adec_cq));
  std::memset(state.adec_c, 0, sizeof(state.adec_c));
}

Status instruction_decoder_step_int8(const PolicyWeights& w, const PolicyTables& tables,
                                     const float* s, PolicyEpisodeState& state, float* p_ia,
                                     float* p_io, Arena& scratch, Executor& executor) {
  const PolicyInt8Weights::Cell& ca = w.int8.idec_action;
  const PolicyInt8Weights::Cell& co = w.int8.idec_object;
  const int32_t* x_a = nullptr;  // W_ih (x - zx): zero inputs on a reset
  const int32_t* x_o = nullptr;
  if (state.reset_pending) {
    int8_quantize(s, kD, h_act(ca), state.idec_hq_action, serial_executor());
    int8_quantize(s, kD, h_act(co), state.idec_hq_object, serial_executor());
    std::memset(state.idec_cq_action, 0, sizeof(state.idec_cq_action));
    std::memset(state.idec_cq_object, 0, sizeof(state.idec_cq_object));
    state.reset_pending = 0;
  } else {
    x_a = tables.idec_action_acc[state.prev_instr_action];
    x_o = tables.idec_object_acc[state.prev_instr_object];
  }
  LWIT_RETURN_IF_ERROR(int8_lstm_cell_input_acc(int8_cell(ca), x_a, state.idec_hq_action, state.idec_cq_action,
                                                state.idec_hq_action, state.idec_cq_action, scratch, executor));
  LWIT_RETURN_IF_ERROR(int8_lstm_cell_input_acc(int8_cell(co), x_o, state.idec_hq_object, state.idec_cq_object,
                                                state.idec_hq_object, state.idec_cq_object, scratch, executor));
  int8_dequantize(state.idec_hq_action, kD, h_act(ca), state.idec_h_action, serial_executor());
  int8_dequantize(state.idec_hq_object, kD, h_act(co), state.idec_h_object, serial_executor());
  instruction_decoder_outputs(w, state, p_ia, p_io, executor);
  return Status::Ok();
}

Status action_decoder_step_int8(const PolicyWeights& w, const float* v_t, const float* s,
                                const float* q_a, const float* q_o, PolicyEpisodeState& state,
                                float* p_action, Arena& scratch, Executor& executor) {
  const PolicyInt8Weights::Cell& c = w.int8.adec;
  ArenaScope scope(scratch);
  float* x = scratch.alloc<float>(kActionDecoderInput);
  uint8_t* xq = scratch.alloc<uint8_t>(kActionDecoderInput);
  if (scratch.failed()) return too_small("action decoder", kInt8TimestepBytes);
  std::memcpy(x, v_t, sizeof(float) * kD);
  std::memcpy(x + kD, s, sizeof(float) * kD);
  std::memcpy(x + 2 * kD, q_a, sizeof(float) * kNA);
  std::memcpy(x + 2 * kD + kNA, q_o, sizeof(float) * kNO);
  int8_quantize(x, kActionDecoderInput, x_act(c), xq, serial_executor());
  LWIT_RETURN_IF_ERROR(int8_lstm_cell(int8_cell(c), xq, state.adec_hq, state.adec_cq, state.adec_hq,
                                      state.adec_cq, scratch, executor));
  int8_dequantize(state.adec_hq, kD, h_act(c), state.adec_h, serial_executor());
  gemv(kActions, kD, w.adec_out.weight, kD, state.adec_h, w.adec_out.bias, p_action, false, executor);
  softmax(p_action, kActions, p_action);
  return Status::Ok();
}

}  // namespace lwit
