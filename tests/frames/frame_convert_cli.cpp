// convert_frame() on raw bytes, for check_convert_frame.py (which compares it with torch):
//   frame_convert_cli IN.raw WIDTH HEIGHT STRIDE FORMAT CX CY CW CH OUT_W OUT_H OUT.raw
// FORMAT: 0 RGB8, 1 BGR8, 2 RGBA8, 3 BGRA8; CW = 0: no crop. Exit 1 with the Status
// message on stderr when convert_frame refuses.
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "lwit/frame.h"

int main(int argc, char** argv) {
  if (argc != 13) {
    std::fprintf(stderr, "usage: frame_convert_cli IN W H STRIDE FORMAT CX CY CW CH OW OH OUT\n");
    return 2;
  }
  std::FILE* in = std::fopen(argv[1], "rb");
  if (!in) return 2;
  std::vector<uint8_t> bytes;
  for (int c; (c = std::fgetc(in)) != EOF;) bytes.push_back(static_cast<uint8_t>(c));
  std::fclose(in);
  lwit::Frame f;
  f.data = bytes.data();
  f.width = std::atoi(argv[2]);
  f.height = std::atoi(argv[3]);
  f.stride = static_cast<std::size_t>(std::atol(argv[4]));
  f.format = static_cast<lwit::PixelFormat>(std::atoi(argv[5]));
  if (f.stride * static_cast<std::size_t>(f.height) > bytes.size()) {
    std::fprintf(stderr, "input too short\n");
    return 2;
  }
  lwit::FrameRect crop{std::atoi(argv[6]), std::atoi(argv[7]), std::atoi(argv[8]), std::atoi(argv[9])};
  const int ow = std::atoi(argv[10]), oh = std::atoi(argv[11]);
  std::vector<uint8_t> out(static_cast<std::size_t>(ow > 0 ? ow : 1) * static_cast<std::size_t>(oh > 0 ? oh : 1) * 3);
  const lwit::Status s = lwit::convert_frame(f, crop.width ? &crop : nullptr, out.data(), ow, oh);
  if (!s.ok()) {
    std::fprintf(stderr, "%s\n", s.message);
    return 1;
  }
  std::FILE* o = std::fopen(argv[12], "wb");
  if (!o || std::fwrite(out.data(), 1, out.size(), o) != out.size() || std::fclose(o) != 0) return 2;
  return 0;
}
