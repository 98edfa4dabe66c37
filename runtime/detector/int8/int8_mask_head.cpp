#include "detector/int8/int8_mask_head.h"

#include <cstdio>
#include <cstring>

#include "detector/int8/int8_ops.h"

namespace lwit {
namespace {

constexpr int kPixels = kMaskPool * kMaskPool;

// Row (o, dy, dx), pixel (y, x) of the taps -> output (o, 2y + dy, 2x + dx).
void scatter_taps(const uint8_t* taps, uint8_t* deconv, Executor& ex) {
  parallel_for(ex, kFpnChannels, 8, [&](int64_t begin, int64_t end) {
    for (int64_t o = begin; o < end; ++o) {
      uint8_t* plane = deconv + o * kMaskSide * kMaskSide;
      for (int t = 0; t < 4; ++t) {
        const uint8_t* src = taps + (o * 4 + t) * kPixels;
        const int dy = t >> 1, dx = t & 1;
        for (int y = 0; y < kMaskPool; ++y) {
          for (int x = 0; x < kMaskPool; ++x) plane[(2 * y + dy) * kMaskSide + 2 * x + dx] = src[y * kMaskPool + x];
        }
      }
    }
  });
}

}  // namespace

Status int8_mask_head_taps(const Int8MaskHeadWeights& w, uint8_t* a, uint8_t* b, uint8_t* taps, Arena& arena,
                           Executor& ex, uint8_t* fcn_tap) {
  const Conv2dShape s = conv_shape(kFpnChannels, kMaskPool, kMaskPool, kFpnChannels, 3, 1, 1);
  for (int i = 0; i < 4; ++i) {
    LWIT_RETURN_IF_ERROR(int8_conv_layer(w.fcn[i], s, a, true, nullptr, nullptr, b, arena, ex));
    uint8_t* t = a;
    a = b;
    b = t;
  }
  if (fcn_tap) std::memcpy(fcn_tap, a, std::size_t(kFpnChannels) * kPixels);
  const Int8Layer& d = w.deconv;
  Int8Requant rq;
  rq.bias = w.tap_bias;
  rq.input_zero_point = d.input.zero_point;
  rq.multiplier = w.tap_multiplier;
  rq.shift = w.tap_shift;
  rq.output_zero_point = rq.out_min = d.output.zero_point;  // + ReLU
  Int8Output out;
  out.u8 = taps;
  out.ld = kPixels;
  const Int8Weights rows{d.weights.data, kFpnChannels, w.tap_row_sums};
  return int8_gemm(4 * kFpnChannels, kPixels, kFpnChannels, rows, a, kPixels, rq, out, arena, ex);
}

Status bind_int8_mask_head(const ModelFile& model, Int8MaskHeadWeights* out) {
  char name[96];
  for (int i = 0; i < 4; ++i) {
    std::snprintf(name, sizeof(name), "detector.roi_heads.mask_head.%d.0", i);
    LWIT_RETURN_IF_ERROR(bind_int8_layer(model, name, kFpnChannels, kFpnChannels, 3, false, &out->fcn[i]));
    if (i > 0) LWIT_RETURN_IF_ERROR(check_int8_link(out->fcn[i - 1], out->fcn[i], Int8Link::kInput));
  }
  const char* deconv = "detector.roi_heads.mask_predictor.conv5_mask";
  LWIT_RETURN_IF_ERROR(bind_int8_deconv2x2(model, deconv, kFpnChannels, kFpnChannels, &out->deconv));
  LWIT_RETURN_IF_ERROR(check_int8_link(out->fcn[3], out->deconv, Int8Link::kInput));
  const Int8Layer& d = out->deconv;
  for (int o = 0; o < kFpnChannels; ++o) {
    for (int t = 0; t < 4; ++t) {
      const int r = o * 4 + t;
      int32_t sum = 0;
      for (int k = 0; k < kFpnChannels; ++k) sum += d.weights.data[long(r) * kFpnChannels + k];
      out->tap_row_sums[r] = sum;
      out->tap_bias[r] = d.bias[o];
      out->tap_multiplier[r] = d.multiplier[o];
      out->tap_shift[r] = d.shift[o];
    }
  }
  return Status::Ok();
}

Status run_int8_mask_head(const Int8MaskHeadWeights& w, const float* features, int rois, Arena& arena, Executor& ex,
                          uint8_t* deconv_codes, uint8_t* fcn_codes) {
  if (!features || !deconv_codes || rois < 0) {
    return Status::Error(StatusCode::kInvalidArgument, "int8 mask head: null argument or %d rois", rois);
  }
  const ArenaScope scope(arena);
  uint8_t* a = arena.alloc<uint8_t>(std::size_t(kFpnChannels) * kPixels);
  uint8_t* b = arena.alloc<uint8_t>(std::size_t(kFpnChannels) * kPixels);
  uint8_t* taps = arena.alloc<uint8_t>(std::size_t(4) * kFpnChannels * kPixels);
  if (arena.failed()) {
    return Status::Error(StatusCode::kWorkspaceTooSmall, "int8 mask head: arena too small (needs %zu bytes)",
                         kInt8MaskHeadArenaBytes);
  }
  const long in = long(kFpnChannels) * kPixels, out = long(kFpnChannels) * kMaskSide * kMaskSide;
  for (int r = 0; r < rois; ++r) {
    int8_quantize(features + r * in, in, w.fcn[0].input, a, ex);
    uint8_t* fcn_tap = fcn_codes ? fcn_codes + r * in : nullptr;
    LWIT_RETURN_IF_ERROR(int8_mask_head_taps(w, a, b, taps, arena, ex, fcn_tap));
    scatter_taps(taps, deconv_codes + r * out, ex);
  }
  return Status::Ok();
}

}  // namespace lwit
