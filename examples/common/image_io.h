// PNG/JPEG frames in, PNG out (Debian's libstb: stb_image + stb_image_write).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace lwit_io {

struct Image {
  int width = 0;
  int height = 0;
  int channels = 0;             // 3 (RGB) for frames; 1-4 when writing
  std::vector<uint8_t> pixels;  // row-major, interleaved
};

// Loads a PNG or JPEG file as 8-bit RGB (other formats are refused by their signature, before
// any decoder runs). Grayscale and RGBA files are refused (a frame must be RGB): the error
// names the file and what is wrong.
bool load_rgb_image(const std::string& path, Image* out, std::string* error);

// load_rgb_image + the frame size check: width x height must be exactly 300 x 300 (kW x kH),
// as the file's header declares it, checked before decoding (no image bomb is decoded).
bool load_frame_image(const std::string& path, Image* out, std::string* error);

// Writes image (1-4 channels: gray, gray+alpha, RGB, RGBA) as PNG.
bool write_png(const std::string& path, const Image& image, std::string* error);

}  // namespace lwit_io
