// torchvision's mask branch (0.14, eval) for one detection, and paste_masks_in_image:
//   mask_roi_pool: MultiScaleRoIAlign 14x14 of the detection's box (roi_heads.h);
//   mask_head (MaskRCNNHeads): 4 x (3x3 conv 256, pad 1, + ReLU);
//   mask_predictor: ConvTranspose2d(256, 256, 2, stride 2) + ReLU, 1x1 conv to 119 logits,
//     of which only the detection's label channel is computed (the others are unused);
//   maskrcnn_inference: sigmoid -> a 28x28 probability map;
//   paste_masks_in_image: the 28x28 map padded by 1 (30x30), the box scaled by 30/28
//     about its centre and truncated to integers, bilinear resize (align_corners = False)
//     to the box's (w + 1) x (h + 1) pixels, pasted into a zero H x W map.
#pragma once

#include <cstddef>

#include "core/arena.h"
#include "core/stage_plan.h"
#include "detector/conv_weights.h"
#include "detector/fpn.h"
#include "detector/roi_heads.h"
#include "kernels/conv2d.h"
#include "kernels/conv_transpose2d.h"
#include "lwit/executor.h"
#include "lwit/model_file.h"
#include "lwit/status.h"

namespace lwit {

constexpr int kMaskSide = 28;  // mask logits side (2 x kMaskPool)

struct MaskHeadWeights {
  ConvWeights fcn[4];         // detector.roi_heads.mask_head.<i>.0 [256, 256, 3, 3]
  const float* deconv_weight = nullptr;  // mask_predictor.conv5_mask [256, 256, 2, 2] (in, out)
  const float* deconv_bias = nullptr;    // [256]
  ConvWeights logits;         // mask_predictor.mask_fcn_logits [119, 256, 1, 1]
};

Status bind_mask_head(const ModelFile& model, MaskHeadWeights* out);

// The 28x28 mask probabilities of `label` for one box (image coordinates).
// Temporaries from `arena`, released before returning.
Status mask_probabilities(const MaskHeadWeights& weights, const FpnFeatures& features,
                          const float box[4], int label, Arena& arena, Executor& executor,
                          float* probabilities);

// paste_masks_in_image of one 28x28 map into out [image_h][image_w].
void paste_mask(const float* probabilities, const float box[4], int image_h, int image_w, float* out);

// The memory of mask_probabilities (core/stage_plan.h): two activation buffers, the
// deconvolution's output and the logits, then one arena carved for the nested calls'
// scratch (RoIAlign's tables, conv2d's, the deconvolution's, the logits' GEMM).
namespace mask_plan {
using stage_plan::Row;
using stage_plan::max2;
constexpr std::size_t kPooled = std::size_t(kFpnChannels) * kMaskPool * kMaskPool;
enum : int { kA, kB, kUp, kLogits, kScratch, kRows };
constexpr Row kRow[kRows] = {
    {sizeof(float) * kPooled, 0, 0},
    {sizeof(float) * kPooled, 0, 0},
    {sizeof(float) * 4 * kPooled, 0, 0},
    {sizeof(float) * kMaskSide * kMaskSide, 0, 0},
    {max2(roi_heads_plan::roi_align_tables(kMaskPool),
          max2(conv2d_scratch_bytes(),
               conv_transpose2d_k2s2_scratch_bytes(kFpnChannels, kMaskPool, kMaskPool, kFpnChannels))),
     0, 0},
};
static_assert(stage_plan::stacked(kRow), "mask_plan: rows not a stack");
}  // namespace mask_plan

constexpr std::size_t kMaskArenaBytes = stage_plan::peak(mask_plan::kRow);

}  // namespace lwit
