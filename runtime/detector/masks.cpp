#include "detector/masks.h"

#include <cmath>
#include <cstdint>
#include <cstdio>

#include "kernels/gemm.h"

// Box expansion and interpolation weights must round as torch's float32 ops do.
// (Built with -ffp-contract=off: runtime/CMakeLists.txt.)

namespace lwit {

Status bind_mask_head(const ModelFile& model, MaskHeadWeights* out) {
  char name[96];
  for (int i = 0; i < 4; ++i) {
    std::snprintf(name, sizeof(name), "detector.roi_heads.mask_head.%d.0", i);
    LWIT_RETURN_IF_ERROR(bind_conv(model, name, kFpnChannels, kFpnChannels, 3, &out->fcn[i]));
  }
  TensorView view;
  LWIT_RETURN_IF_ERROR(model.require("detector.roi_heads.mask_predictor.conv5_mask.weight", DType::kF32,
                                     {kFpnChannels, kFpnChannels, 2, 2}, &view));
  out->deconv_weight = view.f32();
  LWIT_RETURN_IF_ERROR(model.require("detector.roi_heads.mask_predictor.conv5_mask.bias", DType::kF32,
                                     {kFpnChannels}, &view));
  out->deconv_bias = view.f32();
  return bind_conv(model, "detector.roi_heads.mask_predictor.mask_fcn_logits", kC, kFpnChannels, 1,
                   &out->logits);
}

Status mask_probabilities(const MaskHeadWeights& w, const FpnFeatures& features, const float box[4],
                          int label, Arena& arena, Executor& executor, float* probabilities) {
  if (label < 0 || label >= kC) {
    return Status::Error(StatusCode::kInvalidArgument, "mask: label %d outside 0..%d", label, kC - 1);
  }
  const ArenaScope scope(arena);
  float* a = arena.alloc<float>(mask_plan::kPooled);
  float* b = arena.alloc<float>(mask_plan::kPooled);
  float* up = arena.alloc<float>(4 * mask_plan::kPooled);
  float* logits = arena.alloc<float>(kMaskSide * kMaskSide);
  Arena scratch = arena.carve(mask_plan::kRow[mask_plan::kScratch].bytes);
  if (arena.failed()) {
    return Status::Error(StatusCode::kWorkspaceTooSmall, "mask: workspace too small");
  }
  const float(*one_box)[4] = reinterpret_cast<const float(*)[4]>(box);
  Status status = multiscale_roi_align(features, one_box, 1, kMaskPool, a, scratch, executor);
  for (int i = 0; i < 4 && status.ok(); ++i) {
    Conv2dEpilogue epilogue;
    epilogue.bias = w.fcn[i].bias;
    epilogue.relu = true;
    status = conv2d(conv_shape(kFpnChannels, kMaskPool, kMaskPool, kFpnChannels, 3, 1, 1), a,
                    w.fcn[i].weight, epilogue, b, scratch, executor);
    float* t = a;
    a = b;
    b = t;
  }
  if (status.ok()) {
    status = conv_transpose2d_k2s2(kFpnChannels, kMaskPool, kMaskPool, kFpnChannels, a,
                                   w.deconv_weight, w.deconv_bias, true, up, scratch, executor);
  }
  if (status.ok()) {
    // The label's 1x1 conv row: logits[784] = W[label] . up[256 x 784] + b[label].
    GemmEpilogue epilogue;
    epilogue.bias = w.logits.bias + label;
    epilogue.bias_axis = BiasAxis::kPerRow;
    status = gemm(1, kMaskSide * kMaskSide, kFpnChannels, w.logits.weight + std::size_t(label) * kFpnChannels,
                  kFpnChannels, up, kMaskSide * kMaskSide, false, logits, kMaskSide * kMaskSide,
                  epilogue, scratch, executor);
  }
  if (status.ok()) {
    for (int i = 0; i < kMaskSide * kMaskSide; ++i) {
      probabilities[i] = 1.0f / (1.0f + std::exp(-logits[i]));  // torch.sigmoid's formula
    }
  }
  return status;
}

namespace {

constexpr int kPadded = kMaskSide + 2;  // expand_masks(padding = 1)

// upsample_bilinear2d (align_corners = False, output size given) source index and weights
// of output index `dst` when resizing kPadded -> out_size.
struct Tap {
  int i0, i1;
  float l0, l1;
};

Tap bilinear_tap(int dst, int out_size) {
  if (out_size == kPadded) return Tap{dst, dst, 1.0f, 0.0f};
  const float scale = float(kPadded) / float(out_size);
  float src = float(double(scale) * (dst + 0.5) - 0.5);
  if (src < 0) src = 0.0f;
  Tap t;
  t.i0 = int(src);
  t.i1 = t.i0 + (t.i0 < kPadded - 1 ? 1 : 0);
  float l1 = src - float(t.i0);
  l1 = l1 < 0.0f ? 0.0f : (l1 > 1.0f ? 1.0f : l1);
  t.l1 = l1;
  t.l0 = 1.0f - l1;
  return t;
}

}  // namespace

void paste_mask(const float* probabilities, const float box[4], int image_h, int image_w, float* out) {
  // expand_masks + expand_boxes, then .to(int64) (truncation toward zero).
  float padded[kPadded * kPadded];
  for (int y = 0; y < kPadded; ++y) {
    for (int x = 0; x < kPadded; ++x) {
      const bool inside = y >= 1 && y <= kMaskSide && x >= 1 && x <= kMaskSide;
      padded[y * kPadded + x] = inside ? probabilities[(y - 1) * kMaskSide + (x - 1)] : 0.0f;
    }
  }
  const float scale = float(double(kPadded) / kMaskSide);
  const float w_half = ((box[2] - box[0]) * 0.5f) * scale;
  const float h_half = ((box[3] - box[1]) * 0.5f) * scale;
  const float x_c = (box[2] + box[0]) * 0.5f;
  const float y_c = (box[3] + box[1]) * 0.5f;
  const int64_t bx0 = int64_t(x_c - w_half), bx1 = int64_t(x_c + w_half);
  const int64_t by0 = int64_t(y_c - h_half), by1 = int64_t(y_c + h_half);
  // paste_mask_in_image: resize to (h, w) = box size + 1, paste the part inside the image,
  // zeros elsewhere: rows [y_0, y_end) x columns [x_0, x_end) are the pasted part.
  const int64_t w = bx1 - bx0 + 1 > 1 ? bx1 - bx0 + 1 : 1;
  const int64_t h = by1 - by0 + 1 > 1 ? by1 - by0 + 1 : 1;
  const int64_t x_0 = bx0 > 0 ? bx0 : 0, x_1 = bx1 + 1 < image_w ? bx1 + 1 : image_w;
  const int64_t y_0 = by0 > 0 ? by0 : 0, y_1 = by1 + 1 < image_h ? by1 + 1 : image_h;
  const int64_t x_end = x_1 < bx0 + w ? x_1 : bx0 + w, y_end = y_1 < by0 + h ? y_1 : by0 + h;
  for (int64_t y = 0; y < image_h; ++y) {
    float* row_out = out + y * image_w;
    if (y < y_0 || y >= y_end || x_0 >= x_end) {
      for (int64_t x = 0; x < image_w; ++x) row_out[x] = 0.0f;
      continue;
    }
    for (int64_t x = 0; x < x_0; ++x) row_out[x] = 0.0f;
    const Tap ty = bilinear_tap(int(y - by0), int(h));
    for (int64_t x = x_0; x < x_end; ++x) {
      const Tap tx = bilinear_tap(int(x - bx0), int(w));
      // As the channels-last CPU kernel: four products with the combined weights.
      const float w00 = ty.l0 * tx.l0, w01 = ty.l0 * tx.l1, w10 = ty.l1 * tx.l0, w11 = ty.l1 * tx.l1;
      row_out[x] = padded[ty.i0 * kPadded + tx.i0] * w00 + padded[ty.i0 * kPadded + tx.i1] * w01 +
                   padded[ty.i1 * kPadded + tx.i0] * w10 + padded[ty.i1 * kPadded + tx.i1] * w11;
    }
    for (int64_t x = x_end; x < image_w; ++x) row_out[x] = 0.0f;
  }
}

}  // namespace lwit
