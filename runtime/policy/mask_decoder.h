// The mask decoder (SPEC section 4): single-head self-attention over the center view's
// valid detections, a residual block, and a bilinear score against [s_m; q^a; q^o].
#pragma once

#include "core/arena.h"
#include "core/stage_plan.h"
#include "kernels/gemm.h"
#include "lwit/executor.h"
#include "lwit/policy.h"

namespace lwit {

constexpr int kMaskGuide = kD + kNA + kNO;  // g^m

// Its memory (core/stage_plan.h): the four kN x kD intermediates, the attention weights,
// the key biases, the guide and W_m^T g, then the scratch of the gemm calls.
namespace mask_decoder_plan {
using stage_plan::Row;
enum : int { kKeys, kXRows, kAttended, kXHat, kWeights, kKeyBias, kGuide, kU, kGemm, kRows };
constexpr Row kRow[kRows] = {
    {sizeof(float) * kN * kD, 0, 0},  {sizeof(float) * kN * kD, 0, 0},
    {sizeof(float) * kN * kD, 0, 0},  {sizeof(float) * kN * kD, 0, 0},
    {sizeof(float) * kN * kN, 0, 0},  {sizeof(float) * kN, 0, 0},
    {sizeof(float) * kMaskGuide, 0, 0}, {sizeof(float) * kD, 0, 0},
    {gemm_scratch_bytes(), 0, 0},
};
static_assert(stage_plan::stacked(kRow), "mask_decoder_plan: rows not a stack");
}  // namespace mask_decoder_plan

// Arena bytes mask_decoder() needs, from a kAlignment-aligned start.
constexpr std::size_t kMaskDecoderArenaBytes = stage_plan::peak(mask_decoder_plan::kRow);

// p_mask[0..n) for the n >= 1 detections whose features are the columns of x_t (feature-
// major: kD rows, ld floats apart; see ProjectedViews). The four linear layers run as two
// folded products (tables: PolicyTables, mask_decoder_tables()), each one weight-major
// gemm T . X (the d x d table streamed, the few detections packed), with the intermediates
// feature-major too. Takes kMaskDecoderArenaBytes from the arena (released before it
// returns); kWorkspaceTooSmall when the arena has less. It returns a Status because its
// gemm calls do (their operand checks).
Status mask_decoder(const PolicyWeights& w, const PolicyTables& tables, const float* x_t, int ld,
                    int n, const float* s, const float* q_a, const float* q_o, float* p_mask,
                    Arena& scratch, Executor& executor);

// W_q^T W_k, W_k^T b_q, W W_v and W b_v + b (PolicyTables), row by row with gemv_t / gemv.
void mask_decoder_tables(const PolicyWeights& w, PolicyTables* tables, Executor& executor);

}  // namespace lwit
