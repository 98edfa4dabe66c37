// The image loader of lwit_io (examples/common/image_io.*): load_frame_image on an
// arbitrary file (PNG, JPEG or anything stb_image reads). An accepted frame is exactly
// 300 x 300 RGB with all its pixels.
#include <string>

#include "fuzz_util.h"
#include "image_io.h"
#include "lwit/sizes.h"
#include "status_check.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  const std::string path = lwit_fuzz::scratch_dir() + "/frame.img";
  lwit_fuzz::write_whole(path, data, size);
  lwit_io::Image image;
  std::string error;
  if (!lwit_io::load_frame_image(path, &image, &error)) {
    lwit_fuzz::check(!error.empty() && error.find('\n') == std::string::npos,
                     "load_frame_image: a refusal's message is empty or not one line");
    return 0;
  }
  lwit_fuzz::check(image.width == lwit::kW && image.height == lwit::kH && image.channels == 3 &&
                       image.pixels.size() == static_cast<std::size_t>(lwit::kW) * lwit::kH * 3,
                   "load_frame_image accepted something that is not a 300 x 300 RGB frame");
  return 0;
}
