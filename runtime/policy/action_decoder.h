// The action decoder (SPEC section 4): an LSTM cell over [v_t; s_m; q^a; q^o] whose state
// is never reset within an episode, and the 13-way action distribution (COMPLETE last).
#pragma once

#include "lwit/executor.h"
#include "lwit/policy.h"

namespace lwit {

constexpr int kActionDecoderInput = 2 * kD + kNA + kNO;

// action_decoder_step's scratch, carved for it by its caller (Policy::step's plan), so that
// the stage cannot fail.
struct ActionDecoderScratch {
  alignas(kAlignment) float gates[4 * kD];
};

// The s_m columns of W_ih times s_m (into state.instr_adec_gates), once per instruction.
void action_decoder_instruction(const PolicyWeights& w, const float* s, PolicyEpisodeState& state,
                                Executor& executor);

// Updates state.adec_h/adec_c and writes p_action (kActions). The LSTM input is
// [v_t; s_m; q^a; q^o]; its s_m part comes from action_decoder_instruction().
void action_decoder_step(const PolicyWeights& w, const float* v_t, const float* q_a,
                         const float* q_o, PolicyEpisodeState& state, float* p_action,
                         ActionDecoderScratch* scratch, Executor& executor);

}  // namespace lwit
