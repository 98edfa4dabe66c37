// The RPN head of the int8 detector (SPEC section 8): its 3x3 conv (`rpn.head.conv.0.0`) +
// ReLU in int8 on the int8 pyramid's codes (all five levels, one quantisation), its u8
// output dequantised to fp32 for the fp32 1x1 objectness and box convs (rpn_predict_level),
// exactly as lwit.int8_reference simulates it. The outputs are rpn_head()'s, so
// rpn_filter_proposals() follows unchanged.
#pragma once

#include <cstddef>
#include <cstdint>

#include "core/arena.h"
#include "core/stage_plan.h"
#include "detector/conv_weights.h"
#include "detector/int8/int8_layer.h"
#include "detector/int8/int8_trunk.h"
#include "detector/rpn.h"
#include "kernels/conv2d.h"
#include "kernels/int8/int8_gemm.h"
#include "lwit/executor.h"
#include "lwit/model_file.h"
#include "lwit/status.h"

namespace lwit {

struct Int8RpnWeights {
  Int8Layer conv;          // detector.rpn.head.conv.0.0, int8
  ConvWeights cls_logits;  // detector.rpn.head.cls_logits, fp32
  ConvWeights bbox_pred;   // detector.rpn.head.bbox_pred, fp32
};

// Binds the head of an int8 file; the conv must read the quantisation the trunk's FPN
// writes (check_int8_link).
Status bind_int8_rpn(const ModelFile& model, const Int8TrunkWeights& trunk, Int8RpnWeights* out);

// objectness[kTotalAnchors] and deltas[kTotalAnchors][4] in anchor order (rpn_head()'s).
// conv_codes, when given: the conv's u8 output of level l is copied to conv_codes[l]
// (kFpnChannels x the level's pixels), for tests. Temporaries from `arena`, released; it
// needs kInt8RpnHeadArenaBytes free.
Status int8_rpn_head(const Int8RpnWeights& weights, const Int8Pyramid& pyramid, Arena& arena, Executor& executor,
                     float* objectness, float (*deltas)[4], uint8_t* const* conv_codes = nullptr);

namespace int8_rpn_plan {
constexpr std::size_t kLevel0 = std::size_t(fpn_level_size(0)) * fpn_level_size(0);
constexpr std::size_t kScratch = stage_plan::max2(conv2d_scratch_bytes(), kInt8GemmScratchBytes);
// One level at a time (the finest is the largest): the conv's codes, their dequantised
// floats, logits, deltas, and the convs' scratch, carved.
constexpr stage_plan::Row kRows[] = {
    {kFpnChannels * kLevel0, 0, 0},
    {sizeof(float) * kFpnChannels * kLevel0, 0, 0},
    {sizeof(float) * kAnchorsPerLocation * kLevel0, 0, 0},
    {sizeof(float) * 4 * kAnchorsPerLocation * kLevel0, 0, 0},
    {kScratch, 0, 0},
};
static_assert(stage_plan::stacked(kRows), "int8_rpn_plan: rows not a stack");
}  // namespace int8_rpn_plan

constexpr std::size_t kInt8RpnHeadArenaBytes = stage_plan::peak(int8_rpn_plan::kRows);
static_assert(kInt8RpnHeadArenaBytes <= stage_plan::peak(rpn_plan::kHeadRow),
              "the int8 RPN head fits in the fp32 head's workspace");

}  // namespace lwit
