// The mask branch (masks.h) for many detections at once: the detections go through the
// head kMaskBatch at a time, every layer as ONE GEMM over all of the group's RoIs
// (N = RoIs x 196 columns instead of 196), so the micro-kernel runs at full width:
//
//   MultiScaleRoIAlign 14x14 of the group's boxes    -> [rois][256][14][14]
//   4 x (3x3 conv 256 + ReLU), conv2d_batched         -> [256][rois][14][14]
//   ConvTranspose2d k2 s2 + ReLU: per tap (a, b) one GEMM W_ab^T [256 x 256] . x [256 x rois*196]
//   the label's 1x1 logits row per RoI and tap, scattered to (2y + a, 2x + b), sigmoid.
//
// Numerics: every value is computed by the same GEMM contract (gemm.h) over the same
// operands as mask_probabilities() for one box, so the result is bit-identical to it for
// each detection, and for any thread count and group split.
#pragma once

#include <cstddef>
#include <cstdint>

#include "core/arena.h"
#include "detector/fpn.h"
#include "detector/masks.h"
#include "detector/roi_heads.h"
#include "detector/trunk_plan.h"
#include "kernels/conv_batched.h"
#include "lwit/executor.h"
#include "lwit/status.h"

namespace lwit {

// Detections per pass through the mask head: 8 x 196 = 1568 GEMM columns (the head's
// GEMMs run at the micro-kernel's speed from ~4 RoIs on) for ~6 MiB of arena.
constexpr int kMaskBatch = 8;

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
// Transposed deconvolution weights [4 taps][256 out][256 in], two activation buffers of a
// group (the second one then holds a deconvolution tap's output), one RoI-tap's logits;
// then the scratch of whichever op runs (RoIAlign's sample tables or a GEMM's packed block).
constexpr std::size_t kTemps =
    buffer(4 * std::size_t(kFpnChannels) * kFpnChannels) + 2 * buffer(kFpnGroupFloats) +
    buffer(kHw) +
    max2(roi_heads_plan::roi_align_tables(kMaskPool), conv2d_batched_scratch_bytes());
}  // namespace mask_batch_plan

// Arena bytes mask_probabilities_batch() needs free, for any n.
constexpr std::size_t kMaskBatchArenaBytes = mask_batch_plan::kTemps + kAlignment;

}  // namespace lwit
