// One quantised layer of the int8 detector (weights/FORMAT.md "Quantisation"), bound in
// place from the model file: the i8 weight in layout 4 with its row sums, the per-channel
// requantisation, the i32 bias, the input and output activations and, for a layer that adds
// a tensor into its accumulator (a bottleneck's conv3, an FPN lateral conv), that tensor's
// quantisation and rescaling (`.res.*`). Everything points into the mapped file.
#pragma once

#include <cstdint>

#include "kernels/int8/int8_gemm.h"
#include "lwit/model_file.h"
#include "lwit/status.h"

namespace lwit {

// A u8 activation tensor: real = scale * (code - zero_point).
struct Int8Activation {
  float scale = 1.0f;
  int32_t zero_point = 0;
};

struct Int8Layer {
  const char* name = nullptr;  // the weight tensor's name, in the file
  Int8Weights weights;         // data [out_c, ldw = round_up(K, 4)], row_sums [out_c]
  const float* weight_scale = nullptr;  // [out_c]
  const int32_t* bias = nullptr;        // [out_c]
  const int32_t* multiplier = nullptr;  // [out_c]
  const int32_t* shift = nullptr;       // [out_c]
  Int8Activation input, output;
  // The residual tensor R (has_residual): r = ((x_R - z_R) * res_multiplier[o] +
  // 2^(res_shift[o] - 1)) >> res_shift[o] is added to accumulator o before requantising.
  bool has_residual = false;
  Int8Activation res_input;
  const int32_t* res_multiplier = nullptr;  // [out_c]
  const int32_t* res_shift = nullptr;       // [out_c]
  int out_c = 0, in_c = 0, kernel_h = 0, kernel_w = 0;  // kernel 0: a linear layer (in_c = K)

  // The kernels' epilogue: bias, zero points, requantisation; relu clamps at the output
  // zero point (real 0).
  Int8Requant requant(bool relu) const;
};

// Binds `<prefix>.weight` (i8 [out_c, in_c, kernel, kernel], layout 4) and its `.scale`,
// `.multiplier`, `.shift`, `.row_sums`, `<prefix>.bias` (i32), `<prefix>.input_*`,
// `<prefix>.output_*` and, when `residual`, `<prefix>.res.*` (refused when present on a
// layer that adds none, or absent on one that does). The row sums are checked against the
// weights. The error names the missing, mis-shaped or inconsistent tensor.
Status bind_int8_layer(const ModelFile& model, const char* prefix, int out_c, int in_c, int kernel,
                       bool residual, Int8Layer* out);

// A fully-connected layer: `<prefix>.weight` i8 [out_features, in_features] in layout 4 and
// the same tensors as bind_int8_layer (no residual).
Status bind_int8_linear(const ModelFile& model, const char* prefix, int out_features, int in_features,
                        Int8Layer* out);

// A 2x2 stride-2 deconvolution: `<prefix>.weight` i8 [out_c, 2, 2, in_c] in layout 4 (row o
// holds the taps (dy, dx) of in_c weights each, FORMAT.md) and the same tensors as
// bind_int8_layer (no residual).
Status bind_int8_deconv2x2(const ModelFile& model, const char* prefix, int out_c, int in_c, Int8Layer* out);

// Which activation of `b` must be the one `a` writes: b's input, b's residual, or b's own
// output (layers that write one shared tensor, the FPN's four layer convs).
enum class Int8Link { kInput, kResidual, kOutput };

// OK when `b` has exactly the quantisation that `a` writes, as `link` says: the int8 path
// passes codes between layers unchanged, so it needs one quantisation per activation tensor
// (the converter writes it so). The error is one line naming b's tensor, both layers and the
// two scales and zero points ("<b>: input (scale S, zero point Z) differs from <a>'s output
// (scale S', zero point Z')").
Status check_int8_link(const Int8Layer& a, const Int8Layer& b, Int8Link link);

}  // namespace lwit
