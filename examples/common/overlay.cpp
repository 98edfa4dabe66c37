#include "overlay.h"

#include <algorithm>
#include <cmath>
#include <vector>

// stb_easy_font is header-only static functions; not all of them are used here.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-function"
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"
#include <stb_easy_font.h>
#pragma GCC diagnostic pop

namespace lwit_io {
namespace {

const uint8_t kTint[3] = {255, 40, 200};   // magenta: rare in indoor scenes
const uint8_t kBox[3] = {255, 230, 0};     // yellow box
const uint8_t kText[3] = {255, 255, 255};

void put(Image* img, int x, int y, const uint8_t rgb[3]) {
  if (x < 0 || y < 0 || x >= img->width || y >= img->height) return;
  uint8_t* p = &img->pixels[(static_cast<std::size_t>(y) * img->width + x) * 3];
  p[0] = rgb[0];
  p[1] = rgb[1];
  p[2] = rgb[2];
}

void fill(Image* img, int x0, int y0, int x1, int y1, const uint8_t rgb[3]) {
  for (int y = std::max(0, y0); y < std::min(img->height, y1); ++y) {
    for (int x = std::max(0, x0); x < std::min(img->width, x1); ++x) put(img, x, y, rgb);
  }
}

// v as a pixel coordinate clamped to [-2, size + 2] (any float, NaN and infinities
// included, without an out-of-range conversion).
int pixel(float v, int size) {
  if (!(v > -2.0f)) return -2;
  if (!(v < static_cast<float>(size + 2))) return size + 2;
  return static_cast<int>(v);
}

// Text at 2x scale (1x when that does not fit): stb_easy_font emits axis-aligned quads
// of one font pixel.
void draw_text(Image* img, int x, int y, const std::string& text) {
  std::vector<char> buffer(text.size() * 270 + 64);
  std::string copy = text;
  const int quads = stb_easy_font_print(0, 0, &copy[0], nullptr, buffer.data(),
                                        static_cast<int>(buffer.size()));
  const float* v = reinterpret_cast<const float*>(buffer.data());
  const int scale = 2 * stb_easy_font_width(&copy[0]) <= img->width - 2 * x ? 2 : 1;
  if (scale == 1) y += 3;
  for (int q = 0; q < quads; ++q) {
    const float* quad = v + q * 16;  // 4 vertices of x, y, z, colour
    const float qx0 = std::min(quad[0], quad[8]), qx1 = std::max(quad[0], quad[8]);
    const float qy0 = std::min(quad[1], quad[9]), qy1 = std::max(quad[1], quad[9]);
    fill(img, x + static_cast<int>(scale * qx0), y + static_cast<int>(scale * qy0),
         x + static_cast<int>(scale * qx1), y + static_cast<int>(scale * qy1), kText);
  }
}

}  // namespace

Image mask_picture(const uint8_t* mask, int width, int height) {
  Image img;
  img.width = width;
  img.height = height;
  img.channels = 1;
  img.pixels.resize(static_cast<std::size_t>(width) * height);
  for (std::size_t i = 0; i < img.pixels.size(); ++i) img.pixels[i] = mask[i] ? 255 : 0;
  return img;
}

Image overlay_picture(const Image& center, const uint8_t* mask, const float box[4],
                      const std::string& caption) {
  Image img = center;
  const std::size_t pixels = static_cast<std::size_t>(img.width) * img.height;
  for (std::size_t i = 0; mask && i < pixels; ++i) {
    if (!mask[i]) continue;
    for (int c = 0; c < 3; ++c) {
      uint8_t& p = img.pixels[i * 3 + c];
      p = static_cast<uint8_t>((p * 2 + kTint[c] * 3) / 5);
    }
  }
  // A 2-pixel box (clamped to the frame).
  const int x0 = pixel(std::floor(box[0]), img.width), y0 = pixel(std::floor(box[1]), img.height);
  const int x1 = pixel(std::ceil(box[2]), img.width), y1 = pixel(std::ceil(box[3]), img.height);
  fill(&img, x0 - 1, y0 - 1, x1 + 1, y0 + 1, kBox);
  fill(&img, x0 - 1, y1 - 1, x1 + 1, y1 + 1, kBox);
  fill(&img, x0 - 1, y0 - 1, x0 + 1, y1 + 1, kBox);
  fill(&img, x1 - 1, y0 - 1, x1 + 1, y1 + 1, kBox);
  if (!caption.empty()) {
    const uint8_t band[3] = {0, 0, 0};
    fill(&img, 0, 0, img.width, 18, band);
    draw_text(&img, 4, 2, caption);
  }
  return img;
}

}  // namespace lwit_io
