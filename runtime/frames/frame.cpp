// Frame descriptors and convert_frame() (lwit/frame.h).
#include "lwit/frame.h"

#include <cstdint>

namespace lwit {

int bytes_per_pixel(PixelFormat format) {
  switch (format) {
    case PixelFormat::kRGB8:
    case PixelFormat::kBGR8:
      return 3;
    case PixelFormat::kRGBA8:
    case PixelFormat::kBGRA8:
      return 4;
  }
  return 0;
}

const char* pixel_format_name(PixelFormat format) {
  switch (format) {
    case PixelFormat::kRGB8: return "RGB8";
    case PixelFormat::kBGR8: return "BGR8";
    case PixelFormat::kRGBA8: return "RGBA8";
    case PixelFormat::kBGRA8: return "BGRA8";
  }
  return "?";
}

Status check_frame(const Frame& frame, const char* what) {
  const int bpp = bytes_per_pixel(frame.format);
  if (bpp == 0) {
    return Status::Error(StatusCode::kInvalidArgument, "%s: unknown pixel format %d", what,
                         static_cast<int>(frame.format));
  }
  if (!frame.data) return Status::Error(StatusCode::kInvalidArgument, "%s: data is null", what);
  if (frame.width < 1 || frame.height < 1) {
    return Status::Error(StatusCode::kInvalidArgument, "%s: size %dx%d (width and height must be >= 1)", what,
                         frame.width, frame.height);
  }
  const std::size_t row = static_cast<std::size_t>(frame.width) * static_cast<std::size_t>(bpp);
  if (frame.stride < row) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "%s: row stride %zu bytes is less than width x %d bytes (%zu) for %s", what,
                         frame.stride, bpp, row, pixel_format_name(frame.format));
  }
  if (frame.stride > SIZE_MAX / static_cast<std::size_t>(frame.height)) {
    return Status::Error(StatusCode::kInvalidArgument, "%s: %d rows of %zu bytes overflow the address space",
                         what, frame.height, frame.stride);
  }
  return Status::Ok();
}

namespace {

// One axis of the resampling (torch's _compute_indices_weights_aa for the bilinear
// filter, in double): output position i covers source taps [first, end) with weights
// triangle((j - centre + 0.5) * inv_scale), to be divided by their sum.
struct Axis {
  double scale, support, inv_scale;

  Axis(int32_t in, int32_t out) {
    scale = double(in) / double(out);
    support = scale >= 1.0 ? scale : 1.0;
    inv_scale = scale >= 1.0 ? 1.0 / scale : 1.0;
  }
  void taps(int32_t i, int32_t in, double* centre, int32_t* first, int32_t* end) const {
    *centre = scale * (i + 0.5);
    const int64_t lo = static_cast<int64_t>(*centre - support + 0.5);  // truncation, as torch
    const int64_t hi = static_cast<int64_t>(*centre + support + 0.5);
    *first = static_cast<int32_t>(lo > 0 ? lo : 0);
    *end = static_cast<int32_t>(hi < in ? hi : in);
  }
  double weight(int32_t j, double centre) const {
    const double x = (j - centre + 0.5) * inv_scale;
    const double a = x < 0 ? -x : x;
    return a < 1.0 ? 1.0 - a : 0.0;
  }
};

}  // namespace

Status convert_frame(const Frame& source, const FrameRect* crop, uint8_t* rgb, int32_t out_width,
                     int32_t out_height) {
  LWIT_RETURN_IF_ERROR(check_frame(source, "convert_frame: source"));
  FrameRect r{0, 0, source.width, source.height};
  if (crop) {
    r = *crop;
    if (r.x < 0 || r.y < 0 || r.width < 1 || r.height < 1 || r.width > source.width - r.x ||
        r.height > source.height - r.y) {
      return Status::Error(StatusCode::kInvalidArgument,
                           "convert_frame: crop %dx%d at (%d, %d) is empty or outside the %dx%d source",
                           r.width, r.height, r.x, r.y, source.width, source.height);
    }
  }
  if (!rgb) return Status::Error(StatusCode::kInvalidArgument, "convert_frame: output is null");
  constexpr int32_t kMaxSide = 16384;
  if (out_width < 1 || out_height < 1 || out_width > kMaxSide || out_height > kMaxSide) {
    return Status::Error(StatusCode::kInvalidArgument, "convert_frame: output size %dx%d (1..%d per side)",
                         out_width, out_height, kMaxSide);
  }
  const int bpp = bytes_per_pixel(source.format);
  const bool bgr = source.format == PixelFormat::kBGR8 || source.format == PixelFormat::kBGRA8;
  const int red = bgr ? 2 : 0, blue = bgr ? 0 : 2;
  const uint8_t* base = source.data + static_cast<std::size_t>(r.y) * source.stride +
                        static_cast<std::size_t>(r.x) * static_cast<std::size_t>(bpp);
  const Axis ax(r.width, out_width), ay(r.height, out_height);
  // Each output pixel's weights, computed once per row (y) and column (x) rather than per
  // tap: up to kTapCache taps (a shrink by up to ~127x); further taps are computed where used.
  constexpr int32_t kTapCache = 256;
  double wy_cache[kTapCache], wx_cache[kTapCache];
  for (int32_t oy = 0; oy < out_height; ++oy) {
    double cy;
    int32_t y0, y1;
    ay.taps(oy, r.height, &cy, &y0, &y1);
    double wy_total = 0;
    for (int32_t y = y0; y < y1; ++y) {
      const double w = ay.weight(y, cy);
      if (y - y0 < kTapCache) wy_cache[y - y0] = w;
      wy_total += w;
    }
    uint8_t* out = rgb + static_cast<std::size_t>(oy) * static_cast<std::size_t>(out_width) * 3;
    for (int32_t ox = 0; ox < out_width; ++ox) {
      double cx;
      int32_t x0, x1;
      ax.taps(ox, r.width, &cx, &x0, &x1);
      double wx_total = 0;
      for (int32_t x = x0; x < x1; ++x) {
        const double w = ax.weight(x, cx);
        if (x - x0 < kTapCache) wx_cache[x - x0] = w;
        wx_total += w;
      }
      double sum[3] = {0, 0, 0};
      for (int32_t y = y0; y < y1; ++y) {
        const double wy = y - y0 < kTapCache ? wy_cache[y - y0] : ay.weight(y, cy);
        if (wy == 0) continue;
        const uint8_t* p = base + static_cast<std::size_t>(y) * source.stride;
        double row[3] = {0, 0, 0};
        for (int32_t x = x0; x < x1; ++x) {
          const double wx = x - x0 < kTapCache ? wx_cache[x - x0] : ax.weight(x, cx);
          const uint8_t* px = p + static_cast<std::size_t>(x) * static_cast<std::size_t>(bpp);
          row[0] += wx * px[red];
          row[1] += wx * px[1];
          row[2] += wx * px[blue];
        }
        for (int c = 0; c < 3; ++c) sum[c] += wy * row[c];
      }
      const double norm = 1.0 / (wx_total * wy_total);
      for (int c = 0; c < 3; ++c) {
        const double v = sum[c] * norm + 0.5;
        out[3 * ox + c] = static_cast<uint8_t>(v <= 0 ? 0 : v >= 255 ? 255 : static_cast<int>(v));
      }
    }
  }
  return Status::Ok();
}

}  // namespace lwit
