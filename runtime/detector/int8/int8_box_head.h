// The box head of the int8 detector (SPEC section 8): TwoMLPHead's fc6 + ReLU and fc7 +
// ReLU in int8 (int8_gemm_xt), on the RoIAlign features quantised with fc6's input
// quantisation; fc7's u8 output dequantised to fp32 for the fp32 box predictor. Exactly as
// lwit.int8_reference simulates it.
#pragma once

#include <cstddef>
#include <cstdint>

#include "core/arena.h"
#include "core/stage_plan.h"
#include "detector/int8/int8_layer.h"
#include "detector/roi_heads.h"
#include "kernels/int8/int8_gemm.h"
#include "lwit/executor.h"
#include "lwit/model_file.h"
#include "lwit/status.h"

namespace lwit {

struct Int8BoxHeadWeights {
  Int8Layer fc6;  // detector.roi_heads.box_head.fc6 [kF, kBoxHeadInputs]
  Int8Layer fc7;  // detector.roi_heads.box_head.fc7 [kF, kF]
};

// Binds fc6 and fc7 of an int8 file; fc7 must read what fc6 writes (check_int8_link).
Status bind_int8_box_head(const ModelFile& model, Int8BoxHeadWeights* out);

// Arena bytes run_int8_box_head() needs for `rois` rows (all released): the features'
// codes, fc6's output codes, the GEMM's scratch.
constexpr std::size_t int8_box_head_arena_bytes(int rois) {
  return stage_plan::round_up(std::size_t(rois) * kBoxHeadInputs) + stage_plan::round_up(std::size_t(rois) * kF) +
         kInt8GemmBlockBytes;
}

// features [rois, kBoxHeadInputs] fp32, each row in torch's flatten order (channel, y, x)
// of a [kFpnChannels, kBoxPool, kBoxPool] RoIAlign output. Writes fc7's codes [rois, kF]
// (fc7's output quantisation) to fc7_codes and, when given, their fp32 dequantisation to
// hidden [rois, kF] (the box predictor's input) and fc6's codes to fc6_codes.
Status run_int8_box_head(const Int8BoxHeadWeights& weights, const float* features, int rois, Arena& arena,
                         Executor& executor, uint8_t* fc7_codes, float* hidden, uint8_t* fc6_codes = nullptr);

}  // namespace lwit
