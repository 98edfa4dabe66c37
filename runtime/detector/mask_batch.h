// The mask branch (masks.h) for many detections at once: the detections go through the
// head kMaskBatch at a time, every layer over all of the group's RoIs together (GEMMs
// with RoIs x 196 columns instead of 196), so the micro-kernel runs at full width:
//
//   MultiScaleRoIAlign 14x14 of the group's boxes -> [roi][256][14][14]
//   4 x (3x3 conv 256 + ReLU): Winograd F(2,3) over the batch of RoIs (kMaskWinogradTile)
//   ConvTranspose2d k2 s2 + ReLU: per tap (a, b) one GEMM W_ab^T [256 x 256] . x [256 x rois*196]
//     (conv2d_batched 1x1)
//   the label's 1x1 logits row per RoI and tap, scattered to (2y + a, 2x + b), sigmoid.
//
// Numerics: RoIAlign, the deconvolution, the logits and the sigmoid are mask_probabilities()'s
// exactly; the Winograd convs sum in another order (torchvision parity as mask_for's: see
// test_mask_batch). Deterministic: bit-identical for any thread count and whatever else a
// group holds (each RoI's values depend on its own box alone).
#pragma once

#include <cstddef>
#include <cstdint>

#include "core/arena.h"
#include "detector/fpn.h"
#include "detector/masks.h"
#include "detector/roi_heads.h"
#include "detector/trunk_plan.h"
#include "kernels/conv_batched.h"
#include "kernels/winograd_conv3x3.h"
#include "lwit/executor.h"
#include "lwit/sizes.h"
#include "lwit/status.h"

namespace lwit {

// The 3x3 convs of the batched head: Winograd F(2,3) (kernels/winograd_conv3x3.h; 2.25x
// fewer multiplies), or 0: conv2d_batched, one GEMM over all RoIs' im2col columns (then
// bit-identical to mask_for()). Measured on view12's 32 masks, 1 thread, CPU time, loaded
// machine: direct 247 ms, F(2,3) 177 ms, F(4,3) 252 ms (14x14 pads to 16x16 in 4x4 tiles).
// F(2,3) keeps torchvision parity (test_mask_batch: probabilities within 2.5e-6).
constexpr int kMaskWinogradTile = 2;

// Detections per pass through the head: with Winograd, a whole view's (kN), so that each
// conv's weights are transformed once per call; direct, 8 (8 x 196 = 1568 GEMM columns
// already run at the micro-kernel's speed).
constexpr int kMaskBatch = kMaskWinogradTile != 0 ? kN : 8;

// The 28x28 mask probabilities of labels[i] for boxes[i] (image coordinates), i < n, into
// probabilities[i * 784 ...]. Temporaries from `arena` (kMaskBatchArenaBytes), released
// before returning. Errors: kInvalidArgument (n < 0, a label outside 0..118),
// kWorkspaceTooSmall.
Status mask_probabilities_batch(const MaskHeadWeights& weights, const FpnFeatures& features,
                                const float (*boxes)[4], const int32_t* labels, int n, Arena& arena,
                                Executor& executor, float* probabilities);

namespace mask_batch_plan {
using trunk_plan::buffer;
using trunk_plan::max2;
constexpr std::size_t kHw = std::size_t(kMaskPool) * kMaskPool;
constexpr std::size_t kFpnGroupFloats = std::size_t(kFpnChannels) * kMaskBatch * kHw;  // one activation buffer
constexpr std::size_t kWinogradWeightFloats =
    kMaskWinogradTile ? winograd_weight_floats(kMaskWinogradTile, kFpnChannels, kFpnChannels) : 0;
constexpr std::size_t kWinogradScratch =
    kMaskWinogradTile ? winograd_conv3x3_transformed_scratch_bytes(kMaskWinogradTile, kFpnChannels, kFpnChannels) : 0;
// One conv's Winograd weights, the transposed deconvolution weights [4 taps][256 out][256 in],
// two activation buffers of a group (the second one then holds a deconvolution tap's
// output), one RoI-tap's logits; then the scratch of whichever op runs (RoIAlign's sample
// tables, a GEMM's packed block or the Winograd blocks).
constexpr std::size_t kTemps =
    (kMaskWinogradTile ? buffer(kWinogradWeightFloats) : 0) + buffer(4 * std::size_t(kFpnChannels) * kFpnChannels) +
    2 * buffer(kFpnGroupFloats) + buffer(kHw) +
    max2(max2(roi_heads_plan::roi_align_tables(kMaskPool), conv2d_batched_scratch_bytes()), kWinogradScratch);
}  // namespace mask_batch_plan

// Arena bytes mask_probabilities_batch() needs free, for any n.
constexpr std::size_t kMaskBatchArenaBytes = mask_batch_plan::kTemps + kAlignment;

}  // namespace lwit
