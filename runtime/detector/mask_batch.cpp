#include "detector/mask_batch.h"

#include <cmath>

#include "kernels/gemm.h"
#include "kernels/winograd_conv3x3.h"

namespace lwit {
namespace {

constexpr int kHw = kMaskPool * kMaskPool;

// ConvTranspose2d weight [in c][out o][a][b] -> per tap t = 2a + b: [o][c], the GEMM's A.
void transpose_deconv_weight(const float* weight, float* taps, Executor& executor) {
  parallel_for(executor, 4 * kFpnChannels, 16, [&](int64_t begin, int64_t end) {
    for (int64_t row = begin; row < end; ++row) {
      const int tap = int(row / kFpnChannels), o = int(row % kFpnChannels);
      float* dst = taps + row * kFpnChannels;
      for (int c = 0; c < kFpnChannels; ++c) dst[c] = weight[(long(c) * kFpnChannels + o) * 4 + tap];
    }
  });
}

// One group of `rois` detections: RoIAlign into `a`, the four convs ping-ponging a <-> b
// (u: one conv's Winograd-transformed weights), then per deconvolution tap its GEMM into
// the free buffer and each RoI's label row.
Status run_group(const MaskHeadWeights& w, const FpnFeatures& features, const float (*boxes)[4],
                 const int32_t* labels, int rois, const float* taps, float* u, float* a, float* b,
                 float* tap_logits, Arena& arena, Executor& executor, float* probabilities) {
  Status status = multiscale_roi_align(features, boxes, rois, kMaskPool, a, arena, executor);
  const Conv2dShape conv = conv_shape(kFpnChannels, kMaskPool, kMaskPool, kFpnChannels, 3, 1, 1);
  // RoIAlign and Winograd write [roi][c][14][14], conv2d_batched [c][roi][14][14].
  long channel_stride = kHw, image_stride = long(kFpnChannels) * kHw;
  for (int i = 0; i < 4 && status.ok(); ++i) {
    Conv2dEpilogue epilogue;
    epilogue.bias = w.fcn[i].bias;
    epilogue.relu = true;
    if (kMaskWinogradTile != 0) {
      status = winograd_transform_weights(kMaskWinogradTile, kFpnChannels, kFpnChannels, w.fcn[i].weight, u,
                                          executor);
      if (status.ok()) {
        status = winograd_conv3x3_transformed(kMaskWinogradTile, conv, rois, a, u, epilogue, b, arena, executor);
      }
    } else {
      status = conv2d_batched(conv, rois, a, channel_stride, image_stride, w.fcn[i].weight, epilogue, b, arena,
                              executor);
      channel_stride = long(rois) * kHw;
      image_stride = kHw;
    }
    float* t = a;
    a = b;
    b = t;
  }
  const int n = rois * kHw;
  for (int tap = 0; tap < 4 && status.ok(); ++tap) {
    // relu(bias + W_tap^T . x) for the whole group: the deconvolution's output pixels
    // (2y + a, 2x + b) of every RoI, [o][roi][y][x].
    Conv2dEpilogue deconv;
    deconv.bias = w.deconv_bias;
    deconv.relu = true;
    status = conv2d_batched(conv_shape(kFpnChannels, kMaskPool, kMaskPool, kFpnChannels, 1, 1, 0), rois, a,
                            channel_stride, image_stride, taps + std::size_t(tap) * kFpnChannels * kFpnChannels, deconv,
                            b, arena, executor);
    const int ty = tap / 2, tx = tap % 2;
    for (int r = 0; r < rois && status.ok(); ++r) {
      // The label's 1x1 conv row over this tap's pixels of RoI r.
      GemmEpilogue logit;
      logit.bias = w.logits.bias + labels[r];
      logit.bias_axis = BiasAxis::kPerRow;
      status = gemm(1, kHw, kFpnChannels, w.logits.weight + std::size_t(labels[r]) * kFpnChannels, kFpnChannels,
                    b + std::size_t(r) * kHw, n, false, tap_logits, kHw, logit, arena, executor);
      float* out = probabilities + std::size_t(r) * kMaskSide * kMaskSide;
      for (int y = 0; y < kMaskPool; ++y) {
        for (int x = 0; x < kMaskPool; ++x) out[(2 * y + ty) * kMaskSide + 2 * x + tx] = tap_logits[y * kMaskPool + x];
      }
    }
  }
  if (status.ok()) {
    for (int i = 0; i < rois * kMaskSide * kMaskSide; ++i) {
      probabilities[i] = 1.0f / (1.0f + std::exp(-probabilities[i]));  // torch.sigmoid's formula
    }
  }
  return status;
}

}  // namespace

Status mask_probabilities_batch(const MaskHeadWeights& w, const FpnFeatures& features, const float (*boxes)[4],
                                const int32_t* labels, int n, Arena& arena, Executor& executor,
                                float* probabilities) {
  if (n < 0 || (n > 0 && (boxes == nullptr || labels == nullptr || probabilities == nullptr))) {
    return Status::Error(StatusCode::kInvalidArgument, "masks: %d boxes, or a null pointer", n);
  }
  for (int i = 0; i < n; ++i) {
    if (labels[i] < 0 || labels[i] >= kC) {
      return Status::Error(StatusCode::kInvalidArgument, "masks: label %d of detection %d outside 0..%d",
                           int(labels[i]), i, kC - 1);
    }
  }
  if (n == 0) return Status::Ok();
  const std::size_t mark = arena.mark();
  float* taps = arena.alloc<float>(4 * std::size_t(kFpnChannels) * kFpnChannels);
  float* u = kMaskWinogradTile != 0 ? arena.alloc<float>(mask_batch_plan::kWinogradWeightFloats) : nullptr;
  float* a = arena.alloc<float>(mask_batch_plan::kFpnGroupFloats);
  float* b = arena.alloc<float>(mask_batch_plan::kFpnGroupFloats);
  float* tap_logits = arena.alloc<float>(kHw);
  if (arena.failed()) {
    arena.release(mark);
    return Status::Error(StatusCode::kWorkspaceTooSmall, "masks: workspace too small (needs %zu bytes)",
                         kMaskBatchArenaBytes);
  }
  transpose_deconv_weight(w.deconv_weight, taps, executor);
  Status status = Status::Ok();
  for (int first = 0; first < n && status.ok(); first += kMaskBatch) {
    const int rois = n - first < kMaskBatch ? n - first : kMaskBatch;
    status = run_group(w, features, boxes + first, labels + first, rois, taps, u, a, b, tap_logits, arena, executor,
                       probabilities + std::size_t(first) * kMaskSide * kMaskSide);
  }
  arena.release(mark);
  return status;
}

}  // namespace lwit
