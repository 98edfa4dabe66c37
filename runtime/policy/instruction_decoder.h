// The instruction decoder (SPEC section 4): two LSTM cells that interpret the current
// instruction without vision, and the nav/manip substitution of their outputs.
#pragma once

#include "lwit/executor.h"
#include "lwit/policy.h"

namespace lwit {

// One timestep. On a reset the states become (s, 0) and the inputs zero; otherwise the
// inputs are the embeddings of the previous argmaxes kept in state.
// Writes p_ia (kNA),
// p_io (kNO), and updates the decoder fields of state. gates: 4*kD floats of scratch.
// The W_ih x products come from tables (instruction_decoder_tables()).
void instruction_decoder_step(const PolicyWeights& w, const PolicyTables& tables, const float* s,
                              PolicyEpisodeState& state, float* p_ia, float* p_io, float* gates,
                              Executor& executor);

// p^ia, p^io (softmax of the out layers on the state's float h) and their argmaxes into the
// state's prev_instr_* (the end of either precision's step).
void instruction_decoder_outputs(const PolicyWeights& w, PolicyEpisodeState& state, float* p_ia,
                                 float* p_io, Executor& executor);

// W_ih E_a[a] and W_ih E_o[o] for every action a and object o (PolicyTables).
void instruction_decoder_tables(const PolicyWeights& w, PolicyTables* tables, Executor& executor);

// q^a, q^o: p^ia, p^io when argmax p^ia is a manip action, else the raw p_nav vectors.
void substitute_nav(const PolicyWeights& w, const float* p_ia, const float* p_io,
                    int instr_action, float* q_a, float* q_o);

}  // namespace lwit
