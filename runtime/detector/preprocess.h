// GeneralizedRCNNTransform for one frame (SPEC section 2): RGB8 -> float / 255 ->
// (x - mean) / std -> resize (the identity at 300x300: torchvision's bilinear
// interpolate with scale 1.0 returns its input unchanged) -> zero-pad bottom/right to
// kPad x kPad (batch_images, size_divisible 32: 300 -> 320).
#pragma once

#include <cstdint>

#include "lwit/frame.h"
#include "lwit/model_file.h"
#include "lwit/sizes.h"

namespace lwit {

constexpr int kPreprocessedFloats = 3 * kPad * kPad;

// rgb: kH x kW x 3 bytes, row-major, no row padding. out: [3, kPad, kPad] CHW.
// mean/std: ModelMeta::image_mean / image_std.
void preprocess_frame(const uint8_t* rgb, const float mean[3], const float std[3], float* out);
// The same from a kW x kH frame in any format and stride (checked by the caller): each
// channel is read from its place in the pixel, so every format gives the RGB8 result.
void preprocess_frame(const Frame& frame, const float mean[3], const float std[3], float* out);

}  // namespace lwit
