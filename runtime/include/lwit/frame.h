// Camera frames: a descriptor for the caller's pixels (any size, row stride and one of four
// 8-bit channel orders), and the conversion of any such frame into the kW x kH packed RGB8
// the model takes (SPEC section 9: the step requires 300x300).
//
//   lwit::Frame camera{pixels, 640, 480, 640 * 4, lwit::PixelFormat::kBGRA8};
//   static uint8_t rgb[lwit::kModelFrameBytes];
//   lwit::FrameRect square{80, 0, 480, 480};                  // centre crop (optional)
//   lwit::convert_frame(camera, &square, rgb, lwit::kW, lwit::kH);
//   frames[k] = lwit::model_frame(rgb);                       // what Agent::step takes
//
// Agent::step also takes 300x300 frames in any of the four formats directly: their channels
// are reordered (and alpha ignored) exactly, so an RGB8 frame and the same pixels as BGRA8
// give bit-identical results. Never allocates, never throws.
#pragma once

#include <cstddef>
#include <cstdint>

#include "lwit/export.h"
#include "lwit/sizes.h"
#include "lwit/status.h"

namespace lwit {

// Byte order of one pixel. Alpha (RGBA8, BGRA8) is ignored.
enum class PixelFormat : int32_t { kRGB8 = 0, kBGR8 = 1, kRGBA8 = 2, kBGRA8 = 3 };

// 3 or 4; 0 for a value outside the enum.
LWIT_API int bytes_per_pixel(PixelFormat format);
LWIT_API const char* pixel_format_name(PixelFormat format);  // "RGB8", ...; "?" outside the enum

// The caller's pixels: row y starts at data + y * stride; stride >= width * bytes_per_pixel.
struct Frame {
  const uint8_t* data = nullptr;
  int32_t width = 0;
  int32_t height = 0;
  std::size_t stride = 0;  // bytes from the start of one row to the next
  PixelFormat format = PixelFormat::kRGB8;
};

// Bytes of a model frame: kH x kW x 3, packed RGB8.
constexpr std::size_t kModelFrameBytes = std::size_t(kH) * kW * 3;

// A packed frame (stride = width * bytes_per_pixel).
inline Frame packed_frame(const uint8_t* data, int32_t width, int32_t height,
                          PixelFormat format = PixelFormat::kRGB8) {
  Frame f;
  f.data = data;
  f.width = width;
  f.height = height;
  f.stride = static_cast<std::size_t>(width > 0 ? width : 0) *
             static_cast<std::size_t>(bytes_per_pixel(format));
  f.format = format;
  return f;
}
// A kW x kH packed RGB8 frame: what convert_frame() writes.
inline Frame model_frame(const uint8_t* rgb) { return packed_frame(rgb, kW, kH, PixelFormat::kRGB8); }

// The frame is usable: data not null, a known format, width and height >= 1, stride >=
// width * bytes_per_pixel, and its last byte addressable (height * stride fits a size_t).
// `what` names the frame in the message ("frame 2").
LWIT_API Status check_frame(const Frame& frame, const char* what = "frame");

// A rectangle of a frame, in pixels: columns [x, x + width), rows [y, y + height).
struct FrameRect {
  int32_t x = 0;
  int32_t y = 0;
  int32_t width = 0;
  int32_t height = 0;
};

// Converts `source` (or its `crop` rectangle; null = the whole frame) to packed RGB8 of
// out_width x out_height at `rgb` (out_width * out_height * 3 bytes, not overlapping the
// source), resizing without keeping the aspect ratio (crop to the output's aspect first to
// keep it). For the model: out_width = kW, out_height = kH, rgb of kModelFrameBytes.
//
// Interpolation: bilinear with half-pixel centres, antialiased when downscaling: each
// axis is resampled with the triangle filter 1 - |x|, widened by the scale factor when
// the axis shrinks, its weights normalised over the taps inside the source (edges clamp).
// This is the filter of PIL's Image.resize(BILINEAR) (which rounds in fixed point, so it can
// differ by 1) and torch.nn.functional.interpolate(mode="bilinear",
// align_corners=False, antialias=True); when enlarging (or at the same size) it is plain
// bilinear with half-pixel centres (OpenCV's INTER_LINEAR, torch's antialias=False), and at
// the same size it is the identity. Computed in double precision and rounded to nearest:
// the tests compare it with torch's float64 result, rounded. Cost ~ out pixels x taps (a
// 1920x1080 frame to 300x300: ~13 x 8 taps per output pixel).
// Errors (nothing written): a bad source (check_frame), a crop outside it or empty, a null
// output, an output size outside 1..16384.
LWIT_API Status convert_frame(const Frame& source, const FrameRect* crop, uint8_t* rgb, int32_t out_width,
                     int32_t out_height);

}  // namespace lwit
