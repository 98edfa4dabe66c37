// The LWIT policy (SPEC sections 3-5): language encoders, instruction decoder, hierarchical
// attention over the K views, action decoder, mask decoder, and the episode loop
// (instruction index m, COMPLETE reruns on the same detections, done at m = L).
//
//   static uint8_t tables[lwit::kPolicyTablesBytes];     // kept while the policy is used
//   lwit::Policy policy;
//   policy.bind(model, tables, sizeof(tables));          // pointers into the mapped file
//   policy.begin_episode(goal, instructions, L, ws, kPolicyWorkspaceBytes, ex, &unknown);
//   while (!result.done) {
//     policy.step(views /* kK ViewDetections */, ws, kPolicyWorkspaceBytes, ex, &result);
//     ... send result.action (+ mask of result.mask_det) to the robot ...
//   }
//
// Never allocates, never throws. All memory is the caller's: the workspace of
// begin_episode() and step() (scratch between calls, at least kPolicyWorkspaceBytes, any
// alignment: it is aligned inside) and the tables memory given to bind() (kept: products of
// the weights that bind() computes once, tables(); kPolicyTablesBytes, about 3 MiB, any
// alignment). The episode state lives in the Policy object itself (a plain struct,
// state(); sizeof(Policy) is about 100 KB). Results are bit-identical for any executor / thread
// count. step() with caller-filled ViewDetections is the "bring your own perception" path.
#pragma once

#include <cstddef>
#include <cstdint>

#include "lwit/detections.h"
#include "lwit/executor.h"
#include "lwit/export.h"
#include "lwit/model_file.h"
#include "lwit/sizes.h"
#include "lwit/status.h"

namespace lwit {

// Workspace of begin_episode() and step() (any alignment): the memory plan's high-water mark
// of the larger call (runtime/policy/policy_plan.h, the same whatever the texts and the
// detections) + kAlignment for an unaligned start, rounded up to a multiple of kAlignment,
// static_asserted equal to it in policy.cpp (test_policy_plan measures it).
constexpr std::size_t kPolicyWorkspaceBytes = 1789312;  // 1.71 MiB

// Which words of an episode's text are not in the vocabulary (SPEC section 5): spans into
// the caller's goal and instruction strings, nothing copied. count is every unknown token;
// the first kMaxUnknownWords of them (goal first, then instructions in order) are listed.
constexpr int kMaxUnknownWords = 64;
struct UnknownWord {
  int32_t text = -1;    // -1: the goal; i >= 0: instructions[i]
  uint32_t offset = 0;  // first byte of the word in that text
  uint32_t length = 0;  // its bytes (printf("%.*s", (int)length, text + offset))
};
struct UnknownWords {
  int32_t count = 0;
  UnknownWord words[kMaxUnknownWords];
  int32_t listed() const { return count < kMaxUnknownWords ? count : kMaxUnknownWords; }
};

// The action kinds of the weight file's meta.action_kinds.
enum class ActionKind : uint8_t { kNav = 0, kManip = 1, kVirtual = 2 };

// One policy timestep: the fields of a trace.jsonl record (SPEC section 6).
struct PolicyTimestep {
  int32_t t = 0;               // timestep of the episode (0, 1, ...)
  int32_t instr = 0;           // m at this timestep
  int32_t action = 0;          // argmax p_action, 0..kComplete
  int32_t object = 0;          // argmax p_instr_object
  int32_t mask_det = -1;       // selected center detection, -1 when the mask decoder did not run
  int32_t p_mask_count = 0;    // valid center detections scored (0 when not run)
  float p_action[kActions];
  float p_instr_action[kNA];
  float p_instr_object[kNO];
  float view_gate[kK];
  float p_mask[kN];            // first p_mask_count entries
};

// What one step() returns: one robot action (or done) and every policy timestep run for it
// (the COMPLETE timesteps first, in order).
struct PolicyStepResult {
  bool done = false;           // the episode finished in this step (no robot action)
  int32_t action = -1;         // robot action 0..kNA-1, -1 when done
  int32_t object = 0;          // its object class: argmax p^io of the last timestep
  bool has_mask_det = false;   // a manip action with a selected center detection
  int32_t mask_det = -1;       // index into the center view's detections, or -1
  int32_t timestep_count = 0;  // records used
  PolicyTimestep timesteps[kLMax];  // at most L timesteps per step (L-1 COMPLETEs + 1)
};

// The persistent episode state: plain data, no pointers (it can be copied or moved, and
// compared byte for byte). Trivial, so that it can be cleared with memset; the Policy
// value-initialises its copy (all zero).
struct PolicyEpisodeState {
  int32_t active;             // an episode was begun
  int32_t done;               // m reached L
  int32_t instruction_count;  // L
  int32_t instr;              // m
  int32_t t;                  // next timestep
  int32_t reset_pending;      // the instruction decoder resets on the next timestep
  int32_t prev_instr_action;  // argmax p^ia of the previous timestep
  int32_t prev_instr_object;  // argmax p^io of the previous timestep
  float instructions[kLMax][kD];  // s_i
  float idec_h_action[kD], idec_c_action[kD];
  float idec_h_object[kD], idec_c_object[kD];
  float adec_h[kD], adec_c[kD];   // the action decoder's state (starts at (h_G, 0))
  // Products of s_m alone, computed when instruction m starts (they are the same for every
  // timestep of the instruction): W_s^k s_m, W_g s_m, and the s_m columns of the action
  // decoder's W_ih times s_m.
  float instr_view_keys[kK][kD];
  float instr_gate_key[kD];
  float instr_adec_gates[4 * kD];  // fp32 files only
  // An int8 file's decoder states (weights/FORMAT.md "The int8 policy"): h as u8 codes of
  // each cell's h quantisation, c as int16 (2^-cell_shift). The float h fields above then
  // hold these h codes dequantised (what the out layers read); the float c fields stay 0.
  uint8_t idec_hq_action[kD], idec_hq_object[kD], adec_hq[kD];
  int16_t idec_cq_action[kD], idec_cq_object[kD], adec_cq[kD];
};

// Products of the weights alone that a timestep would otherwise recompute from whole weight
// matrices, computed once by bind() (a cache of the model, not episode state). The
// instruction decoder's LSTM inputs are embedding rows (E_a[a], E_o[o]), so W_ih x is one
// of N_A (N_O) vectors: a timestep reads 8 KiB here instead of W_ih (4 MiB per cell).
// Each entry is the dot product gemv() would compute, so these gates do not change.
//
// The mask decoder's linear layers fold pairwise (real-arithmetic identities; the float
// results differ from the layer-by-layer products in the last bits only): with q_i, k_j
// the query and key of detections i, j, softmax_j(q_i . k_j) = softmax_j(x_i . (W_q^T W_k
// x_j) + (W_k^T b_q) . x_j) (terms of i alone cancel in the softmax), and, the attention
// weights of a row summing to 1, W (sum_j a_ij (W_v x_j + b_v)) + b = (W W_v) (sum_j a_ij
// x_j) + (W b_v + b). Two d x d products per call instead of four.
struct PolicyTables {
  // fp32: W_ih^ia E_a[a] and W_ih^io E_o[o]. int8: the int32 accumulators W_ih (x - zx) of
  // the rows' x codes, the exact integer products the cell would compute from them.
  union {
    float idec_action_inputs[kNA][4 * kD];
    int32_t idec_action_acc[kNA][4 * kD];
  };
  union {
    float idec_object_inputs[kNO][4 * kD];
    int32_t idec_object_acc[kNO][4 * kD];
  };
  float mdec_query_key[kD][kD];           // W_q^T W_k
  float mdec_key_bias[kD];                // W_k^T b_q
  float mdec_fc_value[kD][kD];            // W W_v
  float mdec_fc_bias[kD];                 // W b_v + b
};

// Bytes of the tables memory Policy::bind() needs: the PolicyTables (3.03 MiB) and the
// slack to align them to kAlignment inside memory of any alignment.
constexpr std::size_t kPolicyTablesBytes = sizeof(PolicyTables) + kAlignment;

// The precision of a file's policy (meta.quantization): fp32, or int8 with vis_proj and
// the seven LSTM cells quantised (SPEC section 8; the rest stays fp32).
enum class PolicyPrecision : uint8_t { kFp32 = 0, kInt8 = 1 };

// An int8 file's quantised policy layers (weights/FORMAT.md "Integer LSTM", "The int8
// policy"), pointers into the mapped file: s8 weights in layout 4 (rows of ld bytes) with
// their row sums, per-row requantisation, the int32 bias; u8 activations (real = scale *
// (code - zero_point)).
struct PolicyInt8Weights {
  struct Cell {
    int32_t input = 0, ld_ih = 0, ld_hh = 0;
    const int8_t *w_ih = nullptr, *w_hh = nullptr;
    const int32_t *ih_row_sums = nullptr, *hh_row_sums = nullptr, *bias = nullptr;
    const int32_t *ih_multiplier = nullptr, *ih_shift = nullptr;
    const int32_t *hh_multiplier = nullptr, *hh_shift = nullptr;
    float input_scale = 1.0f, h_scale = 1.0f;
    int32_t input_zero_point = 0, h_zero_point = 0, h_multiplier = 0, h_shift = 1, cell_shift = 15;
  };
  struct Linear {
    const int8_t* weight = nullptr;  // [out rows of ld bytes]
    int32_t ld = 0;
    const int32_t *row_sums = nullptr, *bias = nullptr, *multiplier = nullptr, *shift = nullptr;
    float input_scale = 1.0f, output_scale = 1.0f;
    int32_t input_zero_point = 0, output_zero_point = 0;
  };
  Cell enc_goal[2], enc_instr[2];  // layers 0, 1
  Cell idec_action, idec_object, adec;
  Linear vis_proj;  // d x F, ReLU
};

// Pointers to the policy tensors inside the mapped weight file (PyTorch layouts). In an int8
// file the quantised layers' fp32 pointers are null and `int8` holds them.
struct PolicyWeights {
  PolicyPrecision precision;
  struct Lstm { const float *w_ih, *w_hh, *b_ih, *b_hh; };
  struct Linear { const float *weight, *bias; };
  uint32_t vocab_size;
  const float* emb_word;           // V x E
  Lstm enc_goal[2], enc_instr[2];  // layers 0, 1
  Linear vis_proj;                 // d x F
  const float* idec_emb_action;    // N_A x d
  const float* idec_emb_object;    // N_O x d
  Lstm idec_lstm_action, idec_lstm_object;
  Linear idec_out_action, idec_out_object;
  const float* p_nav_action;       // N_A
  const float* p_nav_object;       // N_O
  const float* view_weight;        // K x d x d
  const float* gate_weight;        // d x d
  Lstm adec_lstm;                  // input 2d + N_A + N_O
  Linear adec_out;                 // (N_A + 1) x d
  Linear mdec_query, mdec_key, mdec_value, mdec_fc;
  const float* mdec_bilinear;      // (d + N_A + N_O) x d
  ActionKind action_kinds[kActions];
  PolicyInt8Weights int8;
};

class LWIT_API Policy {
 public:
  // Binds every policy tensor of model and computes the tables into tables_memory (at
  // least kPolicyTablesBytes, any alignment). Both must stay alive and unchanged while this
  // Policy is used (a copy of the Policy shares them). The error names the null or too
  // small tables memory, or the missing or mis-shaped tensor; on any error nothing changes
  // (the Policy and the tables memory are untouched). On success any episode ends.
  Status bind(const ModelFile& model, void* tables_memory, std::size_t tables_bytes);
  bool bound() const { return model_ != nullptr; }

  // Tokenises and encodes goal and instructions[0..count) (NUL-terminated UTF-8) and starts
  // an episode. unknown_words (optional) receives how many tokens were not in the
  // vocabulary; the UnknownWords overload also which (written on success only). On any
  // error the previous episode state is untouched.
  Status begin_episode(const char* goal, const char* const* instructions, int count,
                       void* workspace, std::size_t workspace_bytes, Executor& executor,
                       int* unknown_words = nullptr);
  Status begin_episode(const char* goal, const char* const* instructions, int count,
                       void* workspace, std::size_t workspace_bytes, Executor& executor,
                       UnknownWords* unknown_words);

  // Runs policy timesteps on the K views' detections (views[0..kK), in SPEC view order)
  // until a robot action is predicted or the episode is done. Errors (no episode, episode
  // done, bad detection counts) leave the state untouched.
  Status step(const ViewDetections* views, void* workspace, std::size_t workspace_bytes,
              Executor& executor, PolicyStepResult* result);

  const PolicyEpisodeState& state() const { return state_; }
  const PolicyWeights& weights() const { return weights_; }
  const PolicyTables* tables() const { return tables_; }  // in the tables memory; null before bind

 private:
  const ModelFile* model_ = nullptr;
  PolicyWeights weights_{};
  uint32_t longest_word_ = 0;  // bytes of the longest vocabulary word
  PolicyEpisodeState state_{};
  const PolicyTables* tables_ = nullptr;  // in the caller's tables memory
};

}  // namespace lwit
