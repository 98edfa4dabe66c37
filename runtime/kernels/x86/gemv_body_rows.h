// The rows() loop shared by the x86 gemv bodies (gemv_body_avx2.cpp, gemv_body_avx512.cpp):
// four weight rows per group through the including file's dots<R>(), then single rows.
// Included inside each body's anonymous namespace after its dots<R>(), so every body gets its
// own internal copy compiled with its own flags (as gemm_microkernel.h is for the GEMM).
// No include guard on purpose: one inclusion per translation unit.

void rows(const float* W, int64_t ldw, const float* x, int cols, const float* bias, float* y,
          bool accumulate, int64_t r0, int64_t r1) {
  int64_t r = r0;
  auto store = [&](int64_t row, float v) {
    if (bias) v += bias[row];
    y[row] = accumulate ? y[row] + v : v;
  };
  for (; r + 4 <= r1; r += 4) {
    const float* w[4] = {W + r * ldw, W + (r + 1) * ldw, W + (r + 2) * ldw, W + (r + 3) * ldw};
    float out[4];
    dots<4>(w, x, cols, out);
    for (int q = 0; q < 4; ++q) store(r + q, out[q]);
  }
  for (; r < r1; ++r) {
    const float* w[1] = {W + r * ldw};
    float out[1];
    dots<1>(w, x, cols, out);
    store(r, out[0]);
  }
}
