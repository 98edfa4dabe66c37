#include "policy/instruction_decoder.h"

#include <cstring>

#include "kernels/gemv.h"
#include "kernels/lstm_cell.h"
#include "kernels/softmax.h"

namespace lwit {
namespace {

LstmCellWeights cell(const PolicyWeights::Lstm& l) {
  return LstmCellWeights{l.w_ih, l.w_hh, l.b_ih, l.b_hh, kD, kD};
}

}  // namespace

void instruction_decoder_tables(const PolicyWeights& w, PolicyTables* tables, Executor& executor) {
  for (int a = 0; a < kNA; ++a) {
    gemv(4 * kD, kD, w.idec_lstm_action.w_ih, kD, w.idec_emb_action + static_cast<int64_t>(a) * kD,
         nullptr, tables->idec_action_inputs[a], false, executor);
  }
  for (int o = 0; o < kNO; ++o) {
    gemv(4 * kD, kD, w.idec_lstm_object.w_ih, kD, w.idec_emb_object + static_cast<int64_t>(o) * kD,
         nullptr, tables->idec_object_inputs[o], false, executor);
  }
}

void instruction_decoder_step(const PolicyWeights& w, const PolicyTables& tables, const float* s,
                              PolicyEpisodeState& state, float* p_ia, float* p_io, float* gates,
                              Executor& executor) {
  const float* x_a = nullptr;  // W_ih x: zero inputs on a reset
  const float* x_o = nullptr;
  if (state.reset_pending) {
    std::memcpy(state.idec_h_action, s, kD * sizeof(float));
    std::memcpy(state.idec_h_object, s, kD * sizeof(float));
    std::memset(state.idec_c_action, 0, kD * sizeof(float));
    std::memset(state.idec_c_object, 0, kD * sizeof(float));
    state.reset_pending = 0;
  } else {
    x_a = tables.idec_action_inputs[state.prev_instr_action];
    x_o = tables.idec_object_inputs[state.prev_instr_object];
  }
  lstm_cell_input_gates(cell(w.idec_lstm_action), x_a, state.idec_h_action, state.idec_c_action,
                        state.idec_h_action, state.idec_c_action, gates, executor);
  lstm_cell_input_gates(cell(w.idec_lstm_object), x_o, state.idec_h_object, state.idec_c_object,
                        state.idec_h_object, state.idec_c_object, gates, executor);
  instruction_decoder_outputs(w, state, p_ia, p_io, executor);
}

void instruction_decoder_outputs(const PolicyWeights& w, PolicyEpisodeState& state, float* p_ia,
                                 float* p_io, Executor& executor) {
  gemv(kNA, kD, w.idec_out_action.weight, kD, state.idec_h_action, w.idec_out_action.bias, p_ia,
       false, executor);
  gemv(kNO, kD, w.idec_out_object.weight, kD, state.idec_h_object, w.idec_out_object.bias, p_io,
       false, executor);
  softmax(p_ia, kNA, p_ia);
  softmax(p_io, kNO, p_io);
  state.prev_instr_action = argmax(p_ia, kNA);
  state.prev_instr_object = argmax(p_io, kNO);
}

void substitute_nav(const PolicyWeights& w, const float* p_ia, const float* p_io,
                    int instr_action, float* q_a, float* q_o) {
  const bool manip = w.action_kinds[instr_action] == ActionKind::kManip;
  std::memcpy(q_a, manip ? p_ia : w.p_nav_action, kNA * sizeof(float));
  std::memcpy(q_o, manip ? p_io : w.p_nav_object, kNO * sizeof(float));
}

}  // namespace lwit
