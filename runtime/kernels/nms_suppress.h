// The one source of nms()'s suppression loop (kernels/nms_body.h), included by nms.cpp (the
// plain body) and by kernels/simd/nms_body.cpp (compiled once per vector ISA), inside each
// one's anonymous namespace so that every copy is its own, compiled with its own flags.
// The loop is branch-free so that the compiler vectorises it for each target.
// No include guard on purpose: one inclusion per translation unit.

// Suppresses every box after `i` (in visiting order) whose IoU with box i is > threshold:
// torchvision's inner loop. An already suppressed box may be tested again; that only sets
// its flag again. The IoU is computed as torchvision does (same float operations, same
// order, no contraction: -ffp-contract=off); `threshold` is the float equivalent of its
// double comparison (nms.cpp's float_threshold).
void suppress_after(const lwit::kernels::NmsBoxes& b, int64_t i, int64_t n, float threshold) {
  const float ix1 = b.x1[i], iy1 = b.y1[i], ix2 = b.x2[i], iy2 = b.y2[i], iarea = b.area[i];
  const float* __restrict x1 = b.x1;
  const float* __restrict y1 = b.y1;
  const float* __restrict x2 = b.x2;
  const float* __restrict y2 = b.y2;
  const float* __restrict area = b.area;
  uint8_t* __restrict suppressed = b.suppressed;
  for (int64_t j = i + 1; j < n; ++j) {
    const float w = std::max(0.0f, std::min(ix2, x2[j]) - std::max(ix1, x1[j]));
    const float h = std::max(0.0f, std::min(iy2, y2[j]) - std::max(iy1, y1[j]));
    const float inter = w * h;
    const float iou = inter / (iarea + area[j] - inter);
    suppressed[j] |= uint8_t(iou > threshold);
  }
}
