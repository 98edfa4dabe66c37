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

// One worker's RoIs [r0, r1) of the group: buffers are RoI-major [roi][c][14][14], so its
// slice of each is contiguous.
struct Slice {
  int r0 = 0, r1 = 0;
  Arena scratch;
  float* tap_logits = nullptr;
  Status status;
};

// Conv i (Winograd weights u) of the slice's RoIs: in -> out.
Status conv_stage(const MaskHeadWeights& w, int i, const float* u, const float* in, float* out, Slice& s) {
  const std::size_t row = std::size_t(kFpnChannels) * kHw;
  Conv2dEpilogue epilogue;
  epilogue.bias = w.fcn[i].bias;
  epilogue.relu = true;
  return winograd_conv3x3_transformed(kMaskWinogradTile, conv_shape(kFpnChannels, kMaskPool, kMaskPool, kFpnChannels,
                                                                    3, 1, 1),
                                      s.r1 - s.r0, in + s.r0 * row, u, epilogue, out + s.r0 * row, s.scratch,
                                      serial_executor());
}

// The deconvolution taps of the slice's RoIs (each tap's output [o][roi][y][x] into the
// slice of `free`) and the labels' logits rows, scattered into probabilities.
Status predictor_stage(const MaskHeadWeights& w, const int32_t* labels, const float* taps, const float* in,
                       float* free, Slice& s, float* probabilities) {
  const std::size_t row = std::size_t(kFpnChannels) * kHw;
  const int rois = s.r1 - s.r0, n = rois * kHw;
  float* tap_out = free + s.r0 * row;
  Status status;
  for (int tap = 0; tap < 4 && status.ok(); ++tap) {
    Conv2dEpilogue deconv;
    deconv.bias = w.deconv_bias;
    deconv.relu = true;
    status = conv2d_batched(conv_shape(kFpnChannels, kMaskPool, kMaskPool, kFpnChannels, 1, 1, 0), rois,
                            in + s.r0 * row, kHw, long(row), taps + std::size_t(tap) * kFpnChannels * kFpnChannels,
                            deconv, tap_out, s.scratch, serial_executor());
    const int ty = tap / 2, tx = tap % 2;
    for (int r = 0; r < rois && status.ok(); ++r) {
      const int label = labels[s.r0 + r];
      GemmEpilogue logit;
      logit.bias = w.logits.bias + label;
      logit.bias_axis = BiasAxis::kPerRow;
      status = gemm(1, kHw, kFpnChannels, w.logits.weight + std::size_t(label) * kFpnChannels, kFpnChannels,
                    tap_out + std::size_t(r) * kHw, n, false, s.tap_logits, kHw, logit, s.scratch,
                    serial_executor());
      float* out = probabilities + std::size_t(s.r0 + r) * kMaskSide * kMaskSide;
      for (int y = 0; y < kMaskPool; ++y) {
        for (int x = 0; x < kMaskPool; ++x) out[(2 * y + ty) * kMaskSide + 2 * x + tx] = s.tap_logits[y * kMaskPool + x];
      }
    }
  }
  if (status.ok()) {
    for (int i = s.r0 * kMaskSide * kMaskSide; i < s.r1 * kMaskSide * kMaskSide; ++i) {
      probabilities[i] = 1.0f / (1.0f + std::exp(-probabilities[i]));  // torch.sigmoid's formula
    }
  }
  return status;
}

Status first_error(const Slice* slices, int count) {
  for (int k = 0; k < count; ++k)
    if (!slices[k].status.ok()) return slices[k].status;
  return Status::Ok();
}

// One group of `rois` detections: RoIAlign into `a` (all threads), then per conv its weight
// transform (all threads) and the slices' Winograd convs a -> b (a slice per thread), then
// the slices' predictors.
Status run_group(const MaskHeadWeights& w, const FpnFeatures& features, const float (*boxes)[4],
                 const int32_t* labels, int rois, const float* taps, float* u, float* a, float* b, Slice* slices,
                 int workers, Arena& arena, Executor& executor, float* probabilities) {
  if (workers > rois) workers = rois;
  for (int k = 0; k < workers; ++k) {
    slices[k].r0 = rois * k / workers;
    slices[k].r1 = rois * (k + 1) / workers;
  }
  Status status = multiscale_roi_align(features, boxes, rois, kMaskPool, a, arena, executor);
  for (int i = 0; i < 4 && status.ok(); ++i) {
    status = winograd_transform_weights(kMaskWinogradTile, kFpnChannels, kFpnChannels, w.fcn[i].weight, u, executor);
    if (!status.ok()) break;
    parallel_for(executor, workers, 1, [&](int64_t begin, int64_t end) {
      for (int64_t k = begin; k < end; ++k) slices[k].status = conv_stage(w, i, u, a, b, slices[k]);
    });
    status = first_error(slices, workers);
    float* t = a;
    a = b;
    b = t;
  }
  if (status.ok()) {
    parallel_for(executor, workers, 1, [&](int64_t begin, int64_t end) {
      for (int64_t k = begin; k < end; ++k)
        slices[k].status = predictor_stage(w, labels, taps, a, b, slices[k], probabilities);
    });
    status = first_error(slices, workers);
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
  float* u = arena.alloc<float>(mask_batch_plan::kWinogradWeightFloats);
  float* a = arena.alloc<float>(mask_batch_plan::kFpnGroupFloats);
  float* b = arena.alloc<float>(mask_batch_plan::kFpnGroupFloats);
  int workers = executor.threads();
  workers = workers < 1 ? 1 : (workers > kMaskWorkers ? kMaskWorkers : workers);
  Slice slices[kMaskWorkers];
  for (int k = 0; k < kMaskWorkers; ++k) {  // every worker's scratch, as the plan has it
    void* base = arena.alloc_bytes(mask_batch_plan::kSliceScratch);
    slices[k].scratch = Arena(base, base != nullptr ? mask_batch_plan::kSliceScratch : 0);
    slices[k].tap_logits = slices[k].scratch.alloc<float>(kHw);
  }
  if (arena.failed()) {
    arena.release(mark);
    return Status::Error(StatusCode::kWorkspaceTooSmall, "masks: workspace too small (needs %zu bytes)",
                         kMaskBatchArenaBytes);
  }
  transpose_deconv_weight(w.deconv_weight, taps, executor);
  Status status = Status::Ok();
  for (int first = 0; first < n && status.ok(); first += kMaskBatch) {
    const int rois = n - first < kMaskBatch ? n - first : kMaskBatch;
    status = run_group(w, features, boxes + first, labels + first, rois, taps, u, a, b, slices, workers, arena,
                       executor, probabilities + std::size_t(first) * kMaskSide * kMaskSide);
  }
  arena.release(mark);
  return status;
}

}  // namespace lwit
