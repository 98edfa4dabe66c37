#include "detector/int8/int8_box_head.h"

#include <cstring>

#include "detector/int8/int8_ops.h"

namespace lwit {

Status bind_int8_box_head(const ModelFile& model, Int8BoxHeadWeights* out) {
  LWIT_RETURN_IF_ERROR(bind_int8_linear(model, "detector.roi_heads.box_head.fc6", kF, kBoxHeadInputs, &out->fc6));
  LWIT_RETURN_IF_ERROR(bind_int8_linear(model, "detector.roi_heads.box_head.fc7", kF, kF, &out->fc7));
  return check_int8_link(out->fc6, out->fc7, Int8Link::kInput);
}

Status run_int8_box_head(const Int8BoxHeadWeights& w, const float* features, int rois, Arena& arena, Executor& ex,
                         uint8_t* fc7_codes, float* hidden, uint8_t* fc6_codes) {
  if (!features || !fc7_codes || rois < 1) {
    return Status::Error(StatusCode::kInvalidArgument, "int8 box head: null argument or %d rois", rois);
  }
  const ArenaScope scope(arena);
  uint8_t* codes = arena.alloc<uint8_t>(std::size_t(rois) * kBoxHeadInputs);
  uint8_t* fc6 = arena.alloc<uint8_t>(std::size_t(rois) * kF);
  if (arena.failed()) {
    return Status::Error(StatusCode::kWorkspaceTooSmall, "int8 box head: arena too small (needs %zu bytes)",
                         int8_box_head_arena_bytes(rois));
  }
  int8_quantize(features, long(rois) * kBoxHeadInputs, w.fc6.input, codes, ex);
  Int8Output out;
  out.u8 = fc6;
  out.ld = kF;
  out.transposed = true;  // [rois x features]
  LWIT_RETURN_IF_ERROR(int8_gemm_xt(kF, rois, kBoxHeadInputs, w.fc6.weights, codes, kBoxHeadInputs,
                                    w.fc6.requant(true), out, arena, ex));
  if (fc6_codes) std::memcpy(fc6_codes, fc6, std::size_t(rois) * kF);
  out.u8 = fc7_codes;
  LWIT_RETURN_IF_ERROR(int8_gemm_xt(kF, rois, kF, w.fc7.weights, fc6, kF, w.fc7.requant(true), out, arena, ex));
  if (hidden) int8_dequantize(fc7_codes, long(rois) * kF, w.fc7.output, hidden, ex);
  return Status::Ok();
}

}  // namespace lwit
