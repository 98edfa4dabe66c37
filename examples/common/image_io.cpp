#include "image_io.h"

#include <stb_image.h>
#include <stb_image_write.h>

#include <cstring>

#include "file_util.h"
#include "lwit/sizes.h"

namespace lwit_io {
namespace {

bool is_png(const std::vector<uint8_t>& d) {
  static const uint8_t kSig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  return d.size() >= 8 && std::memcmp(d.data(), kSig, 8) == 0;
}

bool is_jpeg(const std::vector<uint8_t>& d) {
  return d.size() >= 3 && d[0] == 0xFF && d[1] == 0xD8 && d[2] == 0xFF;
}

uint32_t be32(const uint8_t* p) {
  return (uint32_t{p[0]} << 24) | (uint32_t{p[1]} << 16) | (uint32_t{p[2]} << 8) | p[3];
}

// Bounds what stb_image's PNG decoder may allocate: it inflates all IDAT data into a buffer
// that grows without limit, so a small file can inflate to gigabytes. The chunks are walked
// (nothing may follow IEND), and the IDAT stream is inflated once into a fixed buffer of the
// most a width x height PNG can need (16-bit RGBA, interlaced: 8 bytes per pixel plus the
// filter bytes of 7 passes); more is refused.
bool check_png_bounds(const std::vector<uint8_t>& d, int width, int height, std::string* why) {
  std::vector<uint8_t> idat;
  std::size_t pos = 8;
  bool ended = false;
  while (!ended) {
    if (d.size() - pos < 12) {
      *why = "truncated PNG chunk";
      return false;
    }
    const uint32_t len = be32(&d[pos]);
    if (len > d.size() - pos - 12) {
      *why = "truncated PNG chunk";
      return false;
    }
    const uint8_t* type = &d[pos + 4];
    if (std::memcmp(type, "IDAT", 4) == 0) idat.insert(idat.end(), &d[pos + 8], &d[pos + 8] + len);
    ended = std::memcmp(type, "IEND", 4) == 0;
    pos += 12 + std::size_t{len};
  }
  if (pos != d.size()) {
    *why = std::to_string(d.size() - pos) + " bytes after the PNG's end (IEND)";
    return false;
  }
  const std::size_t most = static_cast<std::size_t>(height) * (7 + std::size_t(width) * 8) + 64;
  std::vector<char> out(most + 1);
  const int got = stbi_zlib_decode_buffer(out.data(), static_cast<int>(out.size()),
                                          reinterpret_cast<const char*>(idat.data()),
                                          static_cast<int>(idat.size()));
  if (got < 0 || static_cast<std::size_t>(got) > most) {
    *why = "PNG image data is corrupt or inflates beyond " + std::to_string(width) + "x" +
           std::to_string(height) + " pixels";
    return false;
  }
  return true;
}

const char* channels_name(int channels) {
  return channels == 1 ? "grayscale" : channels == 2 ? "grayscale+alpha" : "RGBA";
}

// Why Debian's stb_image (git 2022-09-08) would read outside its Huffman tables on this
// JPEG, or nullptr. Both found by fuzz/fuzz_image.cpp: (1) a DHT table of more than 256
// codes writes past its 257-entry size list, before SOF (in stbi_info already) as well as
// between scans; (2) a scan whose table selector names a table no earlier DHT defined
// decodes with an uninitialised table (stb_image mallocs its decoder state). Every marker
// segment is walked the way stb_image finds them, in file order.
const char* jpeg_huffman_problem(const std::vector<uint8_t>& d) {
  bool defined[2][4] = {};  // [DC, AC][table id]: stb_image refuses ids above 3 itself
  bool progressive = false;
  std::size_t i = 0;
  const std::size_t n = d.size();
  const auto at = [&](std::size_t k) -> int { return k < n ? d[k] : 0; };  // stb reads 0 past the end
  while (i < n) {
    if (d[i++] != 0xFF) continue;  // entropy-coded data between markers
    while (i < n && d[i] == 0xFF) ++i;
    if (i >= n) break;
    const uint8_t m = d[i++];
    // No length: stuffed 0x00, TEM, RSTn, SOI, EOI.
    if (m == 0x00 || m == 0x01 || (m >= 0xD0 && m <= 0xD9)) continue;
    if (i + 2 > n) break;
    long left = (long(d[i]) << 8 | d[i + 1]) - 2;
    i += 2;
    if (m == 0xC2) progressive = true;
    if (m == 0xDA) {
      // SOS: count, (component, DC << 4 | AC) per component, Ss, Se, Ah << 4 | Al. A
      // progressive DC scan uses the DC tables (its refinement none), an AC scan the AC
      // tables; a sequential scan both.
      const int count = at(i), ss = at(i + 1 + 2 * count), ah = at(i + 3 + 2 * count) >> 4;
      const bool dc = !progressive || (ss == 0 && ah == 0), ac = !progressive || ss > 0;
      for (int c = 0; c < count && c < 4; ++c) {
        const int q = at(i + 2 + 2 * c), td = q >> 4, ta = q & 15;
        if ((dc && td < 4 && !defined[0][td]) || (ac && ta < 4 && !defined[1][ta])) {
          return "a JPEG scan uses a Huffman table the file does not define";
        }
      }
    }
    if (m != 0xC4) {
      if (left > 0) i += std::size_t(left);
      continue;
    }
    // One table: class/id, 16 counts, their values. stb_image reads bytes past the end of
    // the file as 0, so a table cut short by the end still counts what is there.
    while (left > 0 && i < n) {
      int codes = 0;
      for (int k = 1; k <= 16 && i + k < n; ++k) codes += d[i + k];
      if (codes > 256) return "a JPEG Huffman table has more than 256 codes";
      const int tc = d[i] >> 4, th = d[i] & 15;
      if (tc <= 1 && th <= 3) defined[tc][th] = true;
      i += 17 + std::size_t(codes);
      left -= 17 + codes;
    }
  }
  return nullptr;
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

}  // namespace

bool decode_rgb_image(const std::vector<uint8_t>& data, const std::string& path, int want_width,
                      int want_height, Image* out, std::string* error) {
  const bool png = is_png(data);
  if (!png && !is_jpeg(data)) {
    *error = path + ": not a readable image (not a PNG or JPEG file)";
    return false;
  }
  // Before stb_image reads anything: its header scan (stbi_info) already builds the Huffman
  // tables that come before SOF.
  const char* huffman = png ? nullptr : jpeg_huffman_problem(data);
  if (huffman != nullptr) {
    *error = path + ": not a readable image (" + huffman + ")";
    return false;
  }
  // The header first: the size and channels are checked before anything is decoded.
  const int bytes = static_cast<int>(data.size());
  int w = 0, h = 0, channels = 0;
  if (!stbi_info_from_memory(data.data(), bytes, &w, &h, &channels)) {
    *error = path + ": not a readable image (" + stb_reason() + ")";
    return false;
  }
  if ((want_width > 0 && w != want_width) || (want_height > 0 && h != want_height)) {
    *error = path + ": image is " + std::to_string(w) + "x" + std::to_string(h) + ", expected " +
             std::to_string(want_width) + "x" + std::to_string(want_height);
    return false;
  }
  if (channels != 3) {
    *error = path + ": image is " + channels_name(channels) + " (" + std::to_string(channels) +
             " channels), expected RGB (3 channels)";
    return false;
  }
  std::string why;
  if (png && !check_png_bounds(data, w, h, &why)) {
    *error = path + ": " + why;
    return false;
  }
  int dw = 0, dh = 0, dc = 0;
  uint8_t* pixels = stbi_load_from_memory(data.data(), bytes, &dw, &dh, &dc, 3);
  if (!pixels) {
    *error = path + ": cannot decode image (" + stb_reason() + ")";
    return false;
  }
  if (dw != w || dh != h) {  // the header and the decoder disagree
    stbi_image_free(pixels);
    *error = path + ": cannot decode image (inconsistent size)";
    return false;
  }
  out->width = w;
  out->height = h;
  out->channels = 3;
  out->pixels.assign(pixels, pixels + static_cast<std::size_t>(w) * h * 3);
  stbi_image_free(pixels);
  return true;
}

bool load_rgb_image(const std::string& path, int want_width, int want_height, Image* out,
                    std::string* error) {
  std::vector<uint8_t> data;
  return read_file(path, &data, error, kImageLimit) &&
         decode_rgb_image(data, path, want_width, want_height, out, error);
}

bool load_frame_image(const std::string& path, Image* out, std::string* error) {
  return load_rgb_image(path, lwit::kW, lwit::kH, out, error);
}

namespace {

void append_bytes(void* context, void* data, int size) {
  auto* out = static_cast<std::vector<uint8_t>*>(context);
  const uint8_t* p = static_cast<const uint8_t*>(data);
  out->insert(out->end(), p, p + size);
}

}  // namespace

bool write_png(const std::string& path, const Image& image, std::string* error) {
  if (image.channels < 1 || image.channels > 4 || image.width <= 0 || image.height <= 0 ||
      image.pixels.size() != static_cast<std::size_t>(image.width) * image.height * image.channels) {
    *error = path + ": invalid image to write";
    return false;
  }
  std::vector<uint8_t> png;
  if (!stbi_write_png_to_func(append_bytes, &png, image.width, image.height, image.channels,
                              image.pixels.data(), image.width * image.channels)) {
    *error = path + ": cannot encode PNG";
    return false;
  }
  return write_file(path, png.data(), png.size(), error);
}

}  // namespace lwit_io
