// The mask branch (masks.h) for many detections at once: the detections go through the
// head kMaskBatch at a time, every layer over many RoIs together (GEMMs with RoIs x 196
// columns, or RoIs x 49 Winograd tiles, instead of one RoI's), so the micro-kernel runs
// at full width:
//
//   MultiScaleRoIAlign 14x14 of the group's boxes -> [roi][256][14][14]   (all threads)
//   per conv: its Winograd weight transform                                (all threads)
//             3x3 conv 256 + ReLU, Winograd F(2,3) over a slice of RoIs    (a slice per thread)
//   ConvTranspose2d k2 s2 + ReLU: per tap (a, b) one GEMM W_ab^T [256 x 256] . x [256 x rois*196]
//     (conv2d_batched 1x1), the label's 1x1 logits row per RoI and tap, scattered to
//     (2y + a, 2x + b), sigmoid                                            (a slice per thread)
//
// The slices (kMaskWorkers at most, contiguous RoIs) run whole layers alone on their own
// scratch, so a pass has a handful of barriers instead of one per GEMM.
//
// Numerics: RoIAlign, the deconvolution, the logits and the sigmoid are mask_probabilities()'s
// exactly; the Winograd convs sum in another order (torchvision parity as mask_for's: see
// test_mask_batch). Deterministic: bit-identical for any thread count and whatever else a
// group holds (each RoI's values depend on its own box alone).
#pragma once

#include <cstddef>
#include <cstdint>

#include "core/arena.h"
#include "core/stage_plan.h"
#include "detector/fpn.h"
#include "detector/masks.h"
#include "detector/roi_heads.h"
#include "kernels/conv_batched.h"
#include "kernels/winograd_conv3x3.h"
#include "lwit/executor.h"
#include "lwit/sizes.h"
#include "lwit/status.h"

namespace lwit {

// The 3x3 convs of the batched head run as Winograd F(2,3) (kernels/winograd_conv3x3.h):
// 2.25x fewer multiplies than direct, and on 14x14 maps faster than F(4,3), whose 4x4
// tiles pad to 16x16 and need more arena. F(2,3) stays within test_mask_batch's torchvision
// tolerance.
constexpr int kMaskWinogradTile = 2;

// Detections per pass through the head: a whole view's (kN), so that each conv's weights
// are transformed once per call.
constexpr int kMaskBatch = kN;

// Threads that run a pass: each takes a contiguous share of the RoIs through every layer
// alone (no barrier per GEMM), with its own scratch; more threads than this help only the
// RoIAlign and the weight transforms.
constexpr int kMaskWorkers = 2;

// The 28x28 mask probabilities of labels[i] for boxes[i] (image coordinates), i < n, into
// probabilities[i * 784 ...]. Temporaries from `arena` (kMaskBatchArenaBytes), released
// before returning. Errors: kInvalidArgument (n < 0, a label outside 0..118),
// kWorkspaceTooSmall.
Status mask_probabilities_batch(const MaskHeadWeights& weights, const FpnFeatures& features,
                                const float (*boxes)[4], const int32_t* labels, int n, Arena& arena,
                                Executor& executor, float* probabilities);

namespace mask_batch_plan {
using stage_plan::Row;
using stage_plan::max2;
using stage_plan::round_up;
constexpr std::size_t kHw = std::size_t(kMaskPool) * kMaskPool;
constexpr std::size_t kFpnGroupFloats = std::size_t(kFpnChannels) * kMaskBatch * kHw;  // one activation buffer
constexpr std::size_t kWinogradWeightFloats = winograd_weight_floats(kMaskWinogradTile, kFpnChannels, kFpnChannels);
// A worker's scratch: its Winograd blocks, or a GEMM's packed block and one RoI-tap's logits.
constexpr std::size_t kSliceScratch = round_up(
    round_up(sizeof(float) * kHw) +
    max2(winograd_conv3x3_any_transformed_scratch_bytes(kMaskWinogradTile, kFpnChannels, kFpnChannels, 1),
         conv2d_batched_scratch_bytes()));
// The memory (core/stage_plan.h): the transposed deconvolution weights [4 taps][256 out]
// [256 in], one conv's Winograd weights, two activation buffers of a group (the second one
// then holds the deconvolution taps' outputs), the kMaskWorkers workers' scratch (all of
// them, whatever the thread count); then RoIAlign's sample tables.
enum : int { kTaps, kWinogradWeights, kA, kB, kSlice0, kSlice1, kRoiAlign, kRows };
static_assert(kMaskWorkers == 2, "mask_batch_plan: one row per worker's scratch");
constexpr Row kRow[kRows] = {
    {sizeof(float) * 4 * kFpnChannels * kFpnChannels, 0, 0},
    {sizeof(float) * kWinogradWeightFloats, 0, 0},
    {sizeof(float) * kFpnGroupFloats, 0, 0},
    {sizeof(float) * kFpnGroupFloats, 0, 0},
    {kSliceScratch, 0, 0},
    {kSliceScratch, 0, 0},
    {roi_heads_plan::roi_align_tables(kMaskPool), 0, 0},
};
static_assert(stage_plan::stacked(kRow), "mask_batch_plan: rows not a stack");
}  // namespace mask_batch_plan

// Arena bytes mask_probabilities_batch() needs free, for any n.
constexpr std::size_t kMaskBatchArenaBytes = stage_plan::peak(mask_batch_plan::kRow);

}  // namespace lwit
