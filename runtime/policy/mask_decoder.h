// The mask decoder (SPEC section 4): single-head self-attention over the center view's
// valid detections, a residual block, and a bilinear score against [s_m; q^a; q^o].
#pragma once

#include "core/arena.h"
#include "lwit/executor.h"
#include "lwit/policy.h"

namespace lwit {

constexpr int kMaskGuide = kD + kNA + kNO;  // g^m
constexpr std::size_t kMaskDecoderScratchBytes =
    (5 * kN * kD + kN * kN + kMaskGuide + kD + kN) * sizeof(float) + 9 * kAlignment;

// p_mask[0..n) for the n >= 1 detections whose features are the columns of x_t (feature-
// major: kD rows, ld floats apart; see ProjectedViews). The four linear layers run as two
// folded products (tables: PolicyTables, mask_decoder_tables()), each one weight-major
// gemm T . X (the d x d table streamed, the few detections packed), with the intermediates
// feature-major too. Takes kMaskDecoderScratchBytes + gemm_scratch_bytes() from the arena
// (released before it returns); kWorkspaceTooSmall when the arena has less.
Status mask_decoder(const PolicyWeights& w, const PolicyTables& tables, const float* x_t, int ld,
                    int n, const float* s, const float* q_a, const float* q_o, float* p_mask,
                    Arena& scratch, Executor& executor);

// W_q^T W_k, W_k^T b_q, W W_v and W b_v + b (PolicyTables), row by row with gemv_t / gemv.
void mask_decoder_tables(const PolicyWeights& w, PolicyTables* tables, Executor& executor);

}  // namespace lwit
