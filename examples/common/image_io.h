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

// Loads a PNG or JPEG file as 8-bit RGB. The file is read whole (a regular file of at most
// 8 MiB: see file_util.h) and decoded once, after its header has been checked: its size
// (want_width x want_height; 0 = any) and its channels (grayscale and RGBA are refused: a
// frame must be RGB). A PNG is refused when anything follows its end or when its image data
// would inflate beyond what its size needs (a decompression bomb). Errors name the file
// and what is wrong.
bool load_rgb_image(const std::string& path, int want_width, int want_height, Image* out,
                    std::string* error);
// The same checks and decoding of a file already in memory (path names it in messages).
bool decode_rgb_image(const std::vector<uint8_t>& data, const std::string& path, int want_width,
                      int want_height, Image* out, std::string* error);

// A frame image: load_rgb_image of exactly 300 x 300 (kW x kH).
bool load_frame_image(const std::string& path, Image* out, std::string* error);

// Writes image (1-4 channels: gray, gray+alpha, RGB, RGBA) as PNG, checked, through a
// temporary file renamed into place (write_file).
bool write_png(const std::string& path, const Image& image, std::string* error);

}  // namespace lwit_io
