// A convolution's weights bound in place from the model file, and the binder that
// checks them by name and shape. Shared by every conv layer of the detector.
#pragma once

#include "core/arena.h"
#include "kernels/conv2d.h"
#include "lwit/executor.h"
#include "lwit/model_file.h"
#include "lwit/status.h"

namespace lwit {

struct ConvWeights {
  const float* weight = nullptr;  // [out_c, in_c, kernel, kernel], in the mapped file
  const float* bias = nullptr;    // [out_c] (BatchNorm folded in by the converter)
  // The weight's Winograd F(4,3) transform, as winograd_transform_weights(kWinogradTileF4,
  // ...) writes it (the file's companion `<prefix>.weight_wf4`, layout 2), or null: bound
  // only for the convs the detector runs as F(4,3), and only when the file holds it
  // (lwit-convert --no-winograd-weights leaves it out; the conv then transforms `weight`
  // per call, with the same result bit for bit).
  const float* winograd_f4 = nullptr;
  int out_c = 0, in_c = 0, kernel = 0;
};

// Binds `<prefix>.weight` [out_c, in_c, kernel, kernel] and `<prefix>.bias` [out_c], f32,
// row-major layout; winograd_f4 = null. The error names the missing or mis-shaped tensor.
// Sets every field (*out may be raw memory).
Status bind_conv(const ModelFile& model, const char* prefix, int out_c, int in_c, int kernel,
                 ConvWeights* out);

// After bind_conv of a 3x3 conv: binds `<prefix>.weight_wf4` (f32 [out_c, in_c, 3, 3], layout
// 2) into out->winograd_f4 when the file has it; absent leaves it null (not an error); a
// companion of another shape, dtype or layout is refused by name.
Status bind_conv_winograd_f4(const ModelFile& model, const char* prefix, ConvWeights* out);

// A 3x3 stride-1 conv as Winograd F(4,3): from the file's transformed weights when bound,
// else transformed on this call (same results; the caller's scratch plan covers both).
Status conv3x3_winograd_f4(const ConvWeights& w, const Conv2dShape& shape, const float* input,
                           const Conv2dEpilogue& epilogue, float* output, Arena& scratch, Executor& executor);

}  // namespace lwit
