// Hierarchical attention (SPEC section 4): attention over each view's valid detections,
// then a sigmoid gate per view, fused into one visual feature v_t.
#pragma once

#include "lwit/detections.h"
#include "lwit/executor.h"
#include "lwit/policy.h"

namespace lwit {

// Object features of one step, v^k_n = ReLU(vis_proj(f^k_n)) for the valid detections,
// stored feature-major: one kD x columns matrix whose column first[k] + n is v^k_n (the
// views back to back). That is the layout the weight-major products write (W . F^T: the
// weight matrix is the GEMM's streamed operand, the few detections its packed one) and
// read (the mask decoder's W . X).
struct ProjectedViews {
  const float* features_t;   // kD x columns, row-major (row c holds feature c of every detection)
  int columns;               // sum of count[]
  int first[kK];             // column of v^k_0
  int count[kK];
  const float* scores[kK];   // rho^k_n (the caller's detections)
};

// hier_attention's scratch, carved for it by its caller (Policy::step's plan), so that the
// stage cannot fail.
struct HierAttentionScratch {
  float alpha[kN];          // one view's attention weights
  float per_view[kK][kD];   // v^k
};

// W_s^k s (into state.instr_view_keys) and W_g s (state.instr_gate_key), once per instruction.
void hier_attention_keys(const PolicyWeights& w, const float* s, PolicyEpisodeState& state,
                         Executor& executor);

// v_t (kD) and the view gates g^k (kK) from the keys of the current instruction.
void hier_attention(const ProjectedViews& views, const PolicyEpisodeState& state, float* v_t,
                    float* view_gate, HierAttentionScratch* scratch);

}  // namespace lwit
