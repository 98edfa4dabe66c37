#include "detector/preprocess.h"

namespace lwit {

void preprocess_frame(const uint8_t* rgb, const float mean[3], const float std[3], float* out) {
  preprocess_frame(model_frame(rgb), mean, std, out);
}

void preprocess_frame(const Frame& frame, const float mean[3], const float std[3], float* out) {
  const std::size_t bpp = static_cast<std::size_t>(bytes_per_pixel(frame.format));
  const bool bgr = frame.format == PixelFormat::kBGR8 || frame.format == PixelFormat::kBGRA8;
  for (int c = 0; c < 3; ++c) {
    float* plane = out + std::size_t(c) * kPad * kPad;
    for (int y = 0; y < kPad; ++y) {
      float* row = plane + std::size_t(y) * kPad;
      if (y >= kH) {
        for (int x = 0; x < kPad; ++x) row[x] = 0.0f;
        continue;
      }
      const uint8_t* src = frame.data + std::size_t(y) * frame.stride + (bgr ? 2 - c : c);
      // As torchvision: image.float() / 255, then (x - mean) / std, all in float32.
      for (int x = 0; x < kW; ++x) row[x] = (float(src[bpp * std::size_t(x)]) / 255.0f - mean[c]) / std[c];
      for (int x = kW; x < kPad; ++x) row[x] = 0.0f;
    }
  }
}

}  // namespace lwit
