#include "image_io.h"

#include <stb_image.h>
#include <stb_image_write.h>

#include <cstdio>
#include <cstring>

#include "lwit/sizes.h"

namespace lwit_io {

namespace {

// True when f starts with the PNG or the JPEG signature (f is rewound). Frames are PNG or
// JPEG (SPEC section 6): stb_image's other decoders (PNM, PSD, GIF, HDR, ...) are never run.
bool is_png_or_jpeg(FILE* f) {
  static const unsigned char kPng[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  static const unsigned char kJpeg[3] = {0xFF, 0xD8, 0xFF};
  unsigned char head[8] = {};
  const std::size_t n = std::fread(head, 1, sizeof(head), f);
  std::rewind(f);
  return (n >= sizeof(kPng) && std::memcmp(head, kPng, sizeof(kPng)) == 0) ||
         (n >= sizeof(kJpeg) && std::memcmp(head, kJpeg, sizeof(kJpeg)) == 0);
}

// False when a JPEG's DHT segment declares more than 256 Huffman codes in one table (f is
// rewound). Debian's stb_image (git 2022-09-08) then writes past its 257-entry size list
// (found by fuzz/fuzz_image.cpp), before SOF as well as between scans, so every marker
// segment of the file is walked the way stb_image finds them.
bool jpeg_huffman_tables_fit(FILE* f) {
  bool fit = true;
  int c = 0;
  while (fit && (c = std::fgetc(f)) != EOF) {
    if (c != 0xFF) continue;  // entropy-coded data between markers
    int m = 0;
    do m = std::fgetc(f); while (m == 0xFF);
    if (m == EOF) break;
    // No length: stuffed 0x00, TEM, RSTn, SOI, EOI.
    if (m == 0x00 || m == 0x01 || (m >= 0xD0 && m <= 0xD9)) continue;
    const int hi = std::fgetc(f), lo = std::fgetc(f);
    if (lo == EOF) break;
    long left = (hi << 8 | lo) - 2;
    if (m != 0xC4) {
      if (left > 0 && std::fseek(f, left, SEEK_CUR) != 0) break;
      continue;
    }
    while (fit && left > 0) {  // one table: class/id, 16 counts, their values
      int codes = 0;
      for (int i = 0; i <= 16 && (c = std::fgetc(f)) != EOF; ++i) codes += i > 0 ? c : 0;
      if (c == EOF) break;
      fit = codes <= 256;
      if (fit && std::fseek(f, codes, SEEK_CUR) != 0) break;
      left -= 17 + codes;
    }
  }
  std::rewind(f);
  return fit;
}

// stb_image's failure reason, printable ASCII only: some reasons hold bytes of the file
// (an unknown PNG chunk's type), which must not break the one-line message.
std::string stb_reason() {
  const char* why = stbi_failure_reason();
  std::string r = why ? why : "unknown reason";
  for (char& c : r) {
    if (c < 0x20 || c > 0x7E) c = '?';
  }
  return r;
}

std::string size_error(const std::string& path, int w, int h, int want_w, int want_h) {
  return path + ": image is " + std::to_string(w) + "x" + std::to_string(h) + ", expected " +
         std::to_string(want_w) + "x" + std::to_string(want_h);
}

// load_rgb_image; with want_w > 0, the size the header declares must be want_w x want_h,
// checked before anything is decoded (a small file may declare a huge image).
bool load_rgb(const std::string& path, int want_w, int want_h, Image* out, std::string* error) {
  FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) {
    *error = path + ": cannot open image";
    return false;
  }
  int w = 0, h = 0, channels = 0;
  if (!is_png_or_jpeg(f)) {
    std::fclose(f);
    *error = path + ": not a readable image (not PNG or JPEG)";
    return false;
  }
  if (!jpeg_huffman_tables_fit(f)) {
    std::fclose(f);
    *error = path + ": not a readable image (a JPEG Huffman table has more than 256 codes)";
    return false;
  }
  if (!stbi_info_from_file(f, &w, &h, &channels)) {
    std::fclose(f);
    *error = path + ": not a readable image (" + stb_reason() + ")";
    return false;
  }
  if (want_w > 0 && (w != want_w || h != want_h)) {
    std::fclose(f);
    *error = size_error(path, w, h, want_w, want_h);
    return false;
  }
  if (channels != 3) {
    std::fclose(f);
    const char* what = channels == 1 ? "grayscale" : channels == 2 ? "grayscale+alpha"
                                                                   : "RGBA";
    *error = path + ": image is " + what + " (" + std::to_string(channels) +
             " channels), expected RGB (3 channels)";
    return false;
  }
  uint8_t* data = stbi_load_from_file(f, &w, &h, &channels, 3);
  std::fclose(f);
  if (!data) {
    *error = path + ": cannot decode image (" + stb_reason() + ")";
    return false;
  }
  out->width = w;
  out->height = h;
  out->channels = 3;
  out->pixels.assign(data, data + static_cast<std::size_t>(w) * h * 3);
  stbi_image_free(data);
  if (want_w > 0 && (w != want_w || h != want_h)) {  // the decoder disagrees with the header
    *error = size_error(path, w, h, want_w, want_h);
    return false;
  }
  return true;
}

}  // namespace

bool load_rgb_image(const std::string& path, Image* out, std::string* error) {
  return load_rgb(path, 0, 0, out, error);
}

bool load_frame_image(const std::string& path, Image* out, std::string* error) {
  return load_rgb(path, lwit::kW, lwit::kH, out, error);
}

bool write_png(const std::string& path, const Image& image, std::string* error) {
  if (image.channels < 1 || image.channels > 4 || image.width <= 0 || image.height <= 0 ||
      image.pixels.size() != static_cast<std::size_t>(image.width) * image.height * image.channels) {
    *error = path + ": invalid image to write";
    return false;
  }
  if (!stbi_write_png(path.c_str(), image.width, image.height, image.channels, image.pixels.data(),
                      image.width * image.channels)) {
    *error = path + ": cannot write PNG";
    return false;
  }
  return true;
}

}  // namespace lwit_io
