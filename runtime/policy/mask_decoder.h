// The mask decoder (SPEC section 4): single-head self-attention over the center view's
// valid detections, a residual block, and a bilinear score against [s_m; q^a; q^o].
#pragma once

#include "core/arena.h"
#include "lwit/executor.h"
#include "lwit/policy.h"

namespace lwit {

constexpr int kMaskGuide = kD + kNA + kNO;  // g^m
constexpr std::size_t kMaskDecoderScratchBytes =
    (5 * kN * kD + kN * kN + kMaskGuide + kD) * sizeof(float) + 9 * kAlignment;

// p_mask[0..n) for the n >= 1 detections whose features are the columns of x_t (feature-
// major: kD rows, ld floats apart; see ProjectedViews). Every intermediate is feature-major
// too, so that each linear layer is one weight-major product W . X (the weight streamed,
// the few detections packed). Returns false when the arena is too small.
// Takes kMaskDecoderScratchBytes + gemm_scratch_bytes() from the arena.
bool mask_decoder(const PolicyWeights& w, const float* x_t, int ld, int n, const float* s,
                  const float* q_a, const float* q_o, float* p_mask, Arena& scratch,
                  Executor& executor);

}  // namespace lwit
