#include "policy/action_decoder.h"

#include "kernels/gemv.h"
#include "kernels/lstm_cell.h"
#include "kernels/softmax.h"

namespace lwit {

// W_ih [4d x (2d + N_A + N_O)] is applied by column blocks: [v_t | s_m | q^a q^o].
void action_decoder_instruction(const PolicyWeights& w, const float* s, PolicyEpisodeState& state,
                                Executor& executor) {
  gemv(4 * kD, kD, w.adec_lstm.w_ih + kD, kActionDecoderInput, s, nullptr, state.instr_adec_gates,
       false, executor);
}

void action_decoder_step(const PolicyWeights& w, const float* v_t, const float* q_a,
                         const float* q_o, PolicyEpisodeState& state, float* p_action,
                         ActionDecoderScratch* scratch, Executor& executor) {
  float* gates = scratch->gates;
  const PolicyWeights::Lstm& l = w.adec_lstm;
  const int ld = kActionDecoderInput;
  gemv(4 * kD, kD, l.w_hh, kD, state.adec_h, l.b_hh, gates, false, executor);
  gemv(4 * kD, kD, l.w_ih, ld, v_t, nullptr, gates, true, executor);
  gemv(4 * kD, kNA, l.w_ih + 2 * kD, ld, q_a, nullptr, gates, true, executor);
  gemv(4 * kD, kNO, l.w_ih + 2 * kD + kNA, ld, q_o, nullptr, gates, true, executor);
  for (int j = 0; j < 4 * kD; ++j) gates[j] += state.instr_adec_gates[j];
  lstm_pointwise(gates, l.b_ih, state.adec_c, state.adec_h, state.adec_c, kD);
  gemv(kActions, kD, w.adec_out.weight, kD, state.adec_h, w.adec_out.bias, p_action, false, executor);
  softmax(p_action, kActions, p_action);
}

}  // namespace lwit
