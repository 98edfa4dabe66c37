// The int8 policy (SPEC section 8; weights/FORMAT.md "The int8 policy"; its reference is
// converters/lwit/int8_policy.py, equal bit for bit in every integer part): vis_proj as an
// int8 GEMM (u8 features in, ReLU'd u8 codes out, dequantised for the fp32 attention), and
// the seven LSTM cells as integer cells (int8_lstm_cell.h) whose states are u8 h codes and
// int16 c in the episode state. Embeddings, attention, out layers, softmax and the mask
// decoder stay fp32 (the fp32 policy's code).
#pragma once

#include <cstddef>
#include <cstdint>

#include "kernels/int8/int8_lstm_cell.h"
#include "lwit/detections.h"
#include "lwit/executor.h"
#include "lwit/model_file.h"
#include "lwit/policy.h"
#include "policy/action_decoder.h"
#include "policy/hier_attention.h"
#include "policy/language_encoder.h"

namespace lwit {

// Binds vis_proj and the seven cells (the error names the missing, mis-shaped or
// inconsistent tensor); `out` is written on success only.
Status bind_int8_policy(const ModelFile& model, PolicyInt8Weights* out);

// The kernel's view of a bound cell.
Int8LstmCellWeights int8_cell(const PolicyInt8Weights::Cell& c);

// tables->idec_*_acc: the int32 W_ih (x - zx) of every action and object embedding row.
void int8_instruction_decoder_tables(const PolicyWeights& w, PolicyTables* tables);

// The language encoders' memory (within begin_episode's encoder row, the fp32
// LanguageEncoderScratch): both layers' h codes and c of up to kMaxSequences texts, one
// position's x codes, and the cells' scratch.
struct Int8EncoderState {
  alignas(kAlignment) uint8_t h0[kMaxSequences * kD];
  alignas(kAlignment) uint8_t h1[kMaxSequences * kD];
  alignas(kAlignment) int16_t c0[kMaxSequences * kD];
  alignas(kAlignment) int16_t c1[kMaxSequences * kD];
  alignas(kAlignment) uint8_t x[kMaxSequences * kE];
};
constexpr std::size_t kInt8EncoderBytes =
    sizeof(Int8EncoderState) + kAlignment + int8_lstm_cell_scratch_bytes(kD, kMaxSequences, kD);
static_assert(kInt8EncoderBytes <= sizeof(LanguageEncoderScratch),
              "the int8 encoders must fit in the fp32 encoder's row (kPolicyWorkspaceBytes)");

// encode_sequences for an int8 file: out[i * kD ..] = the last layer's h codes dequantised.
// memory: kInt8EncoderBytes (any alignment).
Status encode_sequences_int8(const PolicyWeights& w, const PolicyInt8Weights::Cell* layers,
                             const int32_t* const* ids, const int* counts, int n, float* out,
                             void* memory, std::size_t bytes, Executor& executor);

// The step's int8 memory, within its fp32 features row (kK x kN x kF floats): the
// projection's feature and output codes and its GEMM scratch; after the projection, each
// timestep's action decoder input and the cells' scratch.
constexpr std::size_t kInt8ProjectionBytes = std::size_t(kK) * kN * kF + std::size_t(kD) * kK * kN +
                                             2 * kAlignment + int8_gemm_scratch_bytes(kK * kN, kF);
constexpr std::size_t kInt8TimestepBytes = (sizeof(float) + 1) * kActionDecoderInput + 2 * kAlignment +
                                           int8_lstm_cell_scratch_bytes(kD, 1, kActionDecoderInput);
static_assert(kInt8ProjectionBytes <= sizeof(float) * kK * kN * kF &&
                  kInt8TimestepBytes <= sizeof(float) * kK * kN * kF,
              "the int8 step must fit in the fp32 features row (kPolicyWorkspaceBytes)");

// project_views for an int8 file: the features quantised to vis_proj's input codes, the int8
// GEMM (+ bias, ReLU, requantised), the codes dequantised into projected_t (kD x columns).
Status project_views_int8(const PolicyWeights& w, const ViewDetections* views, void* memory,
                          std::size_t bytes, float* projected_t, Executor& executor,
                          ProjectedViews* out);

// The action decoder's start state: h = h_G quantised to its h codes, c = 0.
void int8_action_decoder_begin(const PolicyWeights& w, const float* h_g, PolicyEpisodeState& state);

// instruction_decoder_step for an int8 file (the same contract; its scratch from `scratch`).
Status instruction_decoder_step_int8(const PolicyWeights& w, const PolicyTables& tables,
                                     const float* s, PolicyEpisodeState& state, float* p_ia,
                                     float* p_io, Arena& scratch, Executor& executor);

// action_decoder_step for an int8 file: x = [v_t; s_m; q^a; q^o] quantised to the cell's x
// codes (no per-instruction product: the whole W_ih x is one integer product).
Status action_decoder_step_int8(const PolicyWeights& w, const float* v_t, const float* s,
                                const float* q_a, const float* q_o, PolicyEpisodeState& state,
                                float* p_action, Arena& scratch, Executor& executor);

}  // namespace lwit
