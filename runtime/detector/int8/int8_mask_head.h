// The mask head of the int8 detector (SPEC section 8): MaskRCNNHeads' four 3x3 convs + ReLU
// and the predictor's 2x2 stride-2 deconvolution conv5_mask + ReLU in int8, on the mask
// RoIAlign output quantised with the first conv's input quantisation; the deconvolution's
// u8 output is what the fp32 mask logits conv reads dequantised. Exactly as
// lwit.int8_reference simulates it.
#pragma once

#include <cstddef>
#include <cstdint>

#include "core/arena.h"
#include "core/stage_plan.h"
#include "detector/int8/int8_layer.h"
#include "detector/masks.h"
#include "kernels/int8/int8_gemm.h"
#include "lwit/executor.h"
#include "lwit/model_file.h"
#include "lwit/status.h"

namespace lwit {

struct Int8MaskHeadWeights {
  Int8Layer fcn[4];  // detector.roi_heads.mask_head.<i>.0 [256, 256, 3, 3]
  Int8Layer deconv;  // detector.roi_heads.mask_predictor.conv5_mask, stored [256, 2, 2, 256]
  // The deconvolution as one GEMM of 4 x 256 rows (o, dy, dx), each K = 256 input channels
  // (the stored rows split into their four taps): per-row sums and channel o's bias,
  // multiplier and shift repeated for its four rows. Computed by bind_int8_mask_head.
  int32_t tap_row_sums[4 * kFpnChannels];
  int32_t tap_bias[4 * kFpnChannels];
  int32_t tap_multiplier[4 * kFpnChannels];
  int32_t tap_shift[4 * kFpnChannels];
};

// Binds the four convs and conv5_mask of an int8 file, checking each reads what the
// previous writes.
Status bind_int8_mask_head(const ModelFile& model, Int8MaskHeadWeights* out);

// Arena bytes run_int8_mask_head() needs (all released): two activation buffers, the
// deconvolution's GEMM output, the GEMM scratch.
constexpr std::size_t kInt8MaskHeadArenaBytes =
    2 * stage_plan::round_up(std::size_t(kFpnChannels) * kMaskPool * kMaskPool) +
    stage_plan::round_up(std::size_t(4) * kFpnChannels * kMaskPool * kMaskPool) + kInt8GemmBlockBytes;

// features [rois, kFpnChannels, kMaskPool, kMaskPool] fp32 (the mask RoIAlign output).
// Writes conv5_mask's codes [rois, kFpnChannels, kMaskSide, kMaskSide] (its output
// quantisation) and, when given, the fourth conv's codes [rois, kFpnChannels, kMaskPool,
// kMaskPool] to fcn_codes.
Status run_int8_mask_head(const Int8MaskHeadWeights& weights, const float* features, int rois, Arena& arena,
                          Executor& executor, uint8_t* deconv_codes, uint8_t* fcn_codes = nullptr);

// One RoI's head on codes a [kFpnChannels, kMaskPool, kMaskPool] (fcn[0]'s input
// quantisation; overwritten, as is b, of the same size): the four convs, then
// conv5_mask's codes as its GEMM writes them, taps [4 * kFpnChannels rows (o, dy, dx)]
// [kMaskPool * kMaskPool pixels (y, x)]: row (o, dy, dx) pixel (y, x) is output (o, 2y + dy,
// 2x + dx). fcn_tap, when given, gets the fourth conv's codes. Scratch: kInt8GemmBlockBytes
// from `arena`, released.
Status int8_mask_head_taps(const Int8MaskHeadWeights& weights, uint8_t* a, uint8_t* b, uint8_t* taps, Arena& arena,
                           Executor& executor, uint8_t* fcn_tap = nullptr);

}  // namespace lwit
