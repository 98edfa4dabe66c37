#include "detector/int8/int8_layer.h"

#include <cstdio>
#include <cstring>
#include <initializer_list>

namespace lwit {
namespace {

// `<prefix><suffix>` of `dtype` and shape [count].
Status require_vector(const ModelFile& model, const char* prefix, const char* suffix, DType dtype,
                      int count, TensorView* out) {
  char name[160];
  if (std::snprintf(name, sizeof(name), "%s%s", prefix, suffix) >= int(sizeof(name))) {
    return Status::Error(StatusCode::kBadModel, "tensor name %s%s too long", prefix, suffix);
  }
  return model.require(name, dtype, {uint32_t(count)}, out);
}

// `<prefix>_scale` f32 [1] and `<prefix>_zero_point` i32 [1] (the reader has checked their
// values: scale finite and > 0, zero point in 0..255).
Status bind_activation(const ModelFile& model, const char* prefix, Int8Activation* out) {
  TensorView scale, zero_point;
  LWIT_RETURN_IF_ERROR(require_vector(model, prefix, "_scale", DType::kF32, 1, &scale));
  LWIT_RETURN_IF_ERROR(require_vector(model, prefix, "_zero_point", DType::kI32, 1, &zero_point));
  out->scale = scale.f32()[0];
  out->zero_point = zero_point.i32()[0];
  return Status::Ok();
}

Status check_row_sums(const Int8Layer& l, int K) {
  for (int o = 0; o < l.out_c; ++o) {
    int32_t sum = 0;
    const int8_t* row = l.weights.data + long(o) * l.weights.ldw;
    for (int k = 0; k < K; ++k) sum += row[k];
    if (sum != l.weights.row_sums[o]) {
      return Status::Error(StatusCode::kBadModel, "tensor %s.row_sums: element %d is %d, the weights sum to %d",
                           l.name, o, l.weights.row_sums[o], sum);
    }
  }
  return Status::Ok();
}

Status bind_residual(const ModelFile& model, const char* prefix, bool residual, Int8Layer* out) {
  char name[128];
  std::snprintf(name, sizeof(name), "%s.res.multiplier", prefix);
  out->has_residual = false;
  out->res_multiplier = out->res_shift = nullptr;
  if (!residual) {
    if (model.find(name, nullptr)) {
      return Status::Error(StatusCode::kBadModel, "tensor %s: layer %s adds no residual", name, prefix);
    }
    return Status::Ok();
  }
  TensorView mult, shift;
  LWIT_RETURN_IF_ERROR(require_vector(model, prefix, ".res.multiplier", DType::kI32, out->out_c, &mult));
  LWIT_RETURN_IF_ERROR(require_vector(model, prefix, ".res.shift", DType::kI32, out->out_c, &shift));
  std::snprintf(name, sizeof(name), "%s.res.input", prefix);
  LWIT_RETURN_IF_ERROR(bind_activation(model, name, &out->res_input));
  out->has_residual = true;
  out->res_multiplier = mult.i32();
  out->res_shift = shift.i32();
  return Status::Ok();
}

}  // namespace

Int8Requant Int8Layer::requant(bool relu) const {
  Int8Requant rq;
  rq.bias = bias;
  rq.input_zero_point = input.zero_point;
  rq.multiplier = multiplier;
  rq.shift = shift;
  rq.output_zero_point = output.zero_point;
  rq.out_min = relu ? output.zero_point : 0;
  rq.out_max = 255;
  return rq;
}

namespace {

// A layer whose weight has logical shape `shape` (out_c rows of K); kernel 0: linear.
Status bind_layer(const ModelFile& model, const char* prefix, std::initializer_list<uint32_t> shape, int out_c,
                  int in_c, int kernel, bool residual, Int8Layer* out) {
  char name[128];
  TensorView weight, scale, mult, shift, row_sums, bias;
  std::snprintf(name, sizeof(name), "%s.weight", prefix);
  LWIT_RETURN_IF_ERROR(model.require(name, DType::kI8, shape, &weight, kLayoutInt8Rows4));
  LWIT_RETURN_IF_ERROR(require_vector(model, name, ".scale", DType::kF32, out_c, &scale));
  LWIT_RETURN_IF_ERROR(require_vector(model, name, ".multiplier", DType::kI32, out_c, &mult));
  LWIT_RETURN_IF_ERROR(require_vector(model, name, ".shift", DType::kI32, out_c, &shift));
  LWIT_RETURN_IF_ERROR(require_vector(model, name, ".row_sums", DType::kI32, out_c, &row_sums));
  LWIT_RETURN_IF_ERROR(require_vector(model, prefix, ".bias", DType::kI32, out_c, &bias));
  *out = Int8Layer();
  const int K = kernel > 0 ? in_c * kernel * kernel : in_c;
  out->name = weight.name;
  out->weights = Int8Weights{weight.i8(), (K + 3) / 4 * 4, row_sums.i32()};
  out->weight_scale = scale.f32();
  out->bias = bias.i32();
  out->multiplier = mult.i32();
  out->shift = shift.i32();
  out->out_c = out_c;
  out->in_c = in_c;
  out->kernel_h = out->kernel_w = kernel;
  std::snprintf(name, sizeof(name), "%s.input", prefix);
  LWIT_RETURN_IF_ERROR(bind_activation(model, name, &out->input));
  std::snprintf(name, sizeof(name), "%s.output", prefix);
  LWIT_RETURN_IF_ERROR(bind_activation(model, name, &out->output));
  LWIT_RETURN_IF_ERROR(bind_residual(model, prefix, residual, out));
  return check_row_sums(*out, K);
}

}  // namespace

Status bind_int8_layer(const ModelFile& model, const char* prefix, int out_c, int in_c, int kernel,
                       bool residual, Int8Layer* out) {
  return bind_layer(model, prefix, {uint32_t(out_c), uint32_t(in_c), uint32_t(kernel), uint32_t(kernel)}, out_c,
                    in_c, kernel, residual, out);
}

Status bind_int8_deconv2x2(const ModelFile& model, const char* prefix, int out_c, int in_c, Int8Layer* out) {
  return bind_layer(model, prefix, {uint32_t(out_c), 2, 2, uint32_t(in_c)}, out_c, in_c, 2, false, out);
}

Status bind_int8_linear(const ModelFile& model, const char* prefix, int out_features, int in_features,
                        Int8Layer* out) {
  return bind_layer(model, prefix, {uint32_t(out_features), uint32_t(in_features)}, out_features, in_features, 0,
                    false, out);
}

Status check_int8_link(const Int8Layer& a, const Int8Layer& b, Int8Link link) {
  const Int8Activation& got = link == Int8Link::kInput ? b.input : link == Int8Link::kResidual ? b.res_input : b.output;
  if (std::memcmp(&got.scale, &a.output.scale, sizeof(float)) == 0 && got.zero_point == a.output.zero_point) {
    return Status::Ok();
  }
  const char* what = link == Int8Link::kInput ? "input" : link == Int8Link::kResidual ? "residual" : "output";
  // Layer names without the weight's ".weight".
  const int na = int(std::strlen(a.name)) - 7, nb = int(std::strlen(b.name)) - 7;
  return Status::Error(StatusCode::kBadModel,
                       "%.*s: %s (scale %.9g, zero point %d) differs from %.*s's output (scale %.9g, zero point %d)",
                       nb, b.name, what, double(got.scale), got.zero_point, na, a.name, double(a.output.scale),
                       a.output.zero_point);
}

}  // namespace lwit
