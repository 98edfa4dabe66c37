#include "detector/conv_weights.h"

#include <cstdio>

#include "kernels/winograd_conv3x3.h"

namespace lwit {

// The file's layout 2 is exactly the kernel's transformed-weight buffer.
static_assert(kWinogradF4Points == winograd_points(kWinogradTileF4), "F(4,3) points");
static_assert(kWinogradF4PointPad == winograd_detail::kPointPad, "layout 2 plane padding");
static_assert(winograd_weight_floats(kWinogradTileF4, 3, 5) == kWinogradF4Points * (3 * 5 + kWinogradF4PointPad),
              "layout 2 size");

Status bind_conv(const ModelFile& model, const char* prefix, int out_c, int in_c, int kernel,
                 ConvWeights* out) {
  char name[128];
  TensorView weight, bias;
  std::snprintf(name, sizeof(name), "%s.weight", prefix);
  LWIT_RETURN_IF_ERROR(model.require(name, DType::kF32,
                                     {uint32_t(out_c), uint32_t(in_c), uint32_t(kernel), uint32_t(kernel)},
                                     &weight));
  if (weight.layout != 0) {
    return Status::Error(StatusCode::kBadModel, "%s: layout %u, expected 0 (row-major)", name,
                         weight.layout);
  }
  std::snprintf(name, sizeof(name), "%s.bias", prefix);
  LWIT_RETURN_IF_ERROR(model.require(name, DType::kF32, {uint32_t(out_c)}, &bias));
  out->weight = weight.f32();
  out->bias = bias.f32();
  out->winograd_f4 = nullptr;
  out->out_c = out_c;
  out->in_c = in_c;
  out->kernel = kernel;
  return Status::Ok();
}

Status bind_conv_winograd_f4(const ModelFile& model, const char* prefix, ConvWeights* out) {
  char name[128];
  std::snprintf(name, sizeof(name), "%s.weight_wf4", prefix);
  out->winograd_f4 = nullptr;
  if (!model.find(name, nullptr)) return Status::Ok();
  if (out->kernel != 3) {
    return Status::Error(StatusCode::kBadModel, "tensor %s: a Winograd F(4,3) companion of a %dx%d conv",
                         name, out->kernel, out->kernel);
  }
  TensorView t;
  LWIT_RETURN_IF_ERROR(model.require(name, DType::kF32, {uint32_t(out->out_c), uint32_t(out->in_c), 3, 3}, &t,
                                     kLayoutWinogradF4));
  out->winograd_f4 = t.f32();
  return Status::Ok();
}

Status conv3x3_winograd_f4(const ConvWeights& w, const Conv2dShape& shape, const float* input,
                           const Conv2dEpilogue& epilogue, float* output, Arena& scratch, Executor& executor) {
  // The planned scratch (the per-call transform's, for kWinogradLanes) is carved whichever
  // weights and thread count run, so the trunk's use is its plan's.
  const ArenaScope scope(scratch);
  Arena planned = scratch.carve(winograd_conv3x3_scratch_bytes(kWinogradTileF4, shape.in_c, shape.out_c, shape.in_h,
                                                               shape.in_w));
  return w.winograd_f4 ? winograd_conv3x3_transformed(kWinogradTileF4, shape, 1, input, w.winograd_f4, epilogue,
                                                      output, planned, executor)
                       : winograd_conv3x3(kWinogradTileF4, shape, input, w.weight, epilogue, output, planned, executor);
}

}  // namespace lwit
