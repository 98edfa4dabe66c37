// The reader's checks of quantisation parameters (FORMAT.md "Quantisation"): a zero,
// negative or non-finite scale, a negative multiplier, a shift outside the rounding rule's
// range or a zero point outside u8 is refused, naming the tensor and the element.
#include <cmath>
#include <cstring>

#include "model_file_internal.h"

namespace lwit {
namespace weights_internal {
namespace {

enum class Kind { kNone, kScale, kMultiplier, kShift, kZeroPoint };

bool ends_with(const char* name, const char* suffix) {
  const std::size_t n = std::strlen(name), s = std::strlen(suffix);
  return n > s && std::strcmp(name + n - s, suffix) == 0;
}

Kind kind_of(const char* name) {
  if (ends_with(name, ".scale") || ends_with(name, ".input_scale") ||
      ends_with(name, ".output_scale"))
    return Kind::kScale;
  if (ends_with(name, ".multiplier")) return Kind::kMultiplier;
  if (ends_with(name, ".shift")) return Kind::kShift;
  if (ends_with(name, ".input_zero_point") || ends_with(name, ".output_zero_point"))
    return Kind::kZeroPoint;
  return Kind::kNone;
}

Status check_scales(const char* name, const uint8_t* data, uint64_t count) {
  for (uint64_t i = 0; i < count; ++i) {
    float v;
    std::memcpy(&v, data + 4 * i, 4);
    if (!std::isfinite(v) || !(v > 0.0f)) {
      return Status::Error(StatusCode::kBadModel,
                           "tensor %s: element %llu is %g; a scale must be finite and > 0", name,
                           static_cast<unsigned long long>(i), static_cast<double>(v));
    }
  }
  return Status::Ok();
}

Status check_ints(const char* name, const uint8_t* data, uint64_t count, int64_t lo, int64_t hi,
                  const char* what) {
  for (uint64_t i = 0; i < count; ++i) {
    const int32_t v = static_cast<int32_t>(load_u32(data + 4 * i));
    if (v < lo || v > hi) {
      return Status::Error(StatusCode::kBadModel, "tensor %s: element %llu is %d; %s must be in [%lld, %lld]",
                           name, static_cast<unsigned long long>(i), v, what,
                           static_cast<long long>(lo), static_cast<long long>(hi));
    }
  }
  return Status::Ok();
}

}  // namespace

Status check_quantization_values(const char* name, DType dtype, const uint8_t* data,
                                 uint64_t bytes) {
  const Kind kind = kind_of(name);
  if (kind == Kind::kNone) return Status::Ok();
  const DType want = kind == Kind::kScale ? DType::kF32 : DType::kI32;
  if (dtype != want) {
    return Status::Error(StatusCode::kBadModel, "tensor %s: a quantisation %s must be %s, file has %s",
                         name, kind == Kind::kScale ? "scale" : "parameter", dtype_name(want),
                         dtype_name(dtype));
  }
  const uint64_t count = bytes / 4;
  switch (kind) {
    case Kind::kScale: return check_scales(name, data, count);
    case Kind::kMultiplier: return check_ints(name, data, count, 0, INT32_MAX, "a multiplier");
    case Kind::kShift: return check_ints(name, data, count, 1, 62, "a shift");
    case Kind::kZeroPoint: return check_ints(name, data, count, 0, 255, "a zero point");
    case Kind::kNone: break;
  }
  return Status::Ok();
}

}  // namespace weights_internal
}  // namespace lwit
