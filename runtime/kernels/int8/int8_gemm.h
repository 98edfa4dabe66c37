// The integer GEMM under every int8 convolution and fully-connected layer (SPEC section 8):
//
//   acc[i, j] = sum_k W[i, k] * (X[k, j] - zx) + bias[i]            (int32, see below)
//   out[i, j] = clamp(zo + ((int64(acc) * mult[i] + 2^(shift[i]-1)) >> shift[i]), lo, hi)
//
// W: weights, s8, symmetric, one row per output channel (row-major, row stride ldw bytes).
// X: activations, u8 with one zero point zx per tensor (the real value is scale * (x - zx)).
//    u8 + zero point, not s8, because the dot-product instructions multiply u8 by s8
//    (vpdpbusd) and a post-ReLU tensor then keeps all 256 codes.
// bias: int32 per output channel (the real bias / (input scale * weight scale)), or none.
//
// The one rounding rule (every body, the reference, and the converter's simulation): the
// product acc * mult (exact in int64) is divided by 2^shift rounding half toward +infinity
// (add 2^(shift-1), then an arithmetic shift, i.e. floor) -- TFLite's single-rounding
// MultiplyByQuantizedMultiplier (TFLITE_SINGLE_ROUNDING). mult in [0, 2^31), shift in
// [1, 62]: the real multiplier (input scale * weight scale / output scale) is mult * 2^-shift.
// Then + zo and a clamp to [lo, hi] (0 <= lo <= hi <= 255; a fused ReLU is lo = zo).
//
// Exactness: acc is the sum in two's-complement int32 (wrapping), so every body and any
// thread count gives the same bits for any input. It equals the true sum whenever that fits
// in int32, which K <= kInt8MaxK guarantees for the products (|W| <= 128, X - zx in
// [-255, 255]) and the converter guarantees with the bias. Integer sums are exact in any
// order, so the bodies may order K freely; none saturates (no vpmaddubsw shortcut).
//
// Layout of W: row i at W + i * ldw, ldw >= round_up(K, 4), and the bytes of each row from
// K up to round_up(K, 4) must be 0 (the bodies read K in groups of four). row_sums[i] =
// sum_k W[i, k] (int8_row_sums() computes it; the converter can store it): the bodies apply
// the zero point through it instead of subtracting zx from every activation.
//
// Scratch: kInt8GemmScratchBytes from the arena for the call (one block of packed X; the
// _compact call takes int8_gemm_scratch_bytes(N, K): a block of X's panels only), released
// before return. Never allocates, never throws.
#pragma once

#include <cstddef>
#include <cstdint>

#include "core/arena.h"
#include "kernels/conv2d.h"
#include "lwit/executor.h"
#include "lwit/status.h"

namespace lwit {

constexpr int kInt8MaxK = 65536;
// Packed X: panels of kInt8Panel columns over the whole (rounded-up) K.
constexpr int kInt8Panel = 32;
constexpr std::size_t kInt8GemmBlockBytes = std::size_t(2) << 20;
constexpr std::size_t kInt8GemmScratchBytes = kInt8GemmBlockBytes + 64;
static_assert(kInt8GemmBlockBytes >= std::size_t(kInt8MaxK) * kInt8Panel,
              "a block holds at least one panel of the longest K");

// The packed-X block of an N-column, K-deep product: its whole panels, at most
// kInt8GemmBlockBytes (the block size only changes how the work is scheduled, never the bits).
constexpr std::size_t int8_gemm_block_bytes(long N, long K) {
  const std::size_t all = std::size_t((N + kInt8Panel - 1) / kInt8Panel) * std::size_t((K + 3) / 4 * 4) *
                          std::size_t(kInt8Panel);
  return all < kInt8GemmBlockBytes ? all : kInt8GemmBlockBytes;
}
constexpr std::size_t int8_gemm_scratch_bytes(long N, long K) { return int8_gemm_block_bytes(N, K) + 64; }

struct Int8Weights {
  const int8_t* data = nullptr;      // [M rows, ldw bytes each]
  int ldw = 0;
  const int32_t* row_sums = nullptr;  // [M]
};

// The epilogue: bias, zero points, requantisation (per output channel i).
struct Int8Requant {
  const int32_t* bias = nullptr;        // [M] or null (no bias)
  int32_t input_zero_point = 0;         // zx, 0..255
  const int32_t* multiplier = nullptr;  // [M], 0 <= mult < 2^31
  const int32_t* shift = nullptr;       // [M], 1..62
  int32_t output_zero_point = 0;        // zo, 0..255
  int32_t out_min = 0, out_max = 255;   // clamp in the u8 domain
};

// Where out goes: u8 (requantised) or, when u8 is null, the int32 acc itself (multiplier
// and shift unused then). Element (i, j) is at [i * ld + j], or at [j * ld + i] when
// transposed (an FC's [batch x features] layout).
struct Int8Output {
  uint8_t* u8 = nullptr;
  int32_t* i32 = nullptr;
  long ld = 0;
  bool transposed = false;
};

// sum of each row's first K weights into row_sums[M].
void int8_row_sums(const int8_t* W, int M, int K, int ldw, int32_t* row_sums);

// X [K x N] row-major (ldx >= N): conv as im2col, or any plain matrix.
Status int8_gemm(int M, int N, int K, const Int8Weights& W, const uint8_t* X, int ldx,
                 const Int8Requant& rq, const Int8Output& out, Arena& scratch, Executor& executor);

// X^T: Xt [N x K] row-major (ldxt >= K): a fully-connected layer, N = batch rows of its
// input. out[i, j] is output feature i of batch row j (Int8Output::transposed gives
// [batch x features]).
Status int8_gemm_xt(int M, int N, int K, const Int8Weights& W, const uint8_t* Xt, int ldxt,
                    const Int8Requant& rq, const Int8Output& out, Arena& scratch,
                    Executor& executor);

// int8_gemm_xt with a block of X's panels only (int8_gemm_scratch_bytes(N, K) of scratch,
// at most kInt8GemmScratchBytes): the same bits, for small products in a small workspace (the
// policy's vis_proj and LSTM cells).
Status int8_gemm_xt_compact(int M, int N, int K, const Int8Weights& W, const uint8_t* Xt, int ldxt,
                            const Int8Requant& rq, const Int8Output& out, Arena& scratch,
                            Executor& executor);

// Convolution (conv2d.h's shape and semantics; groups = 1) of a u8 CHW image with zero
// point zx: the padding is zx (real zero). W row o = weights [in_c, kh, kw] of output channel
// o (K = in_c * kh * kw, k = (c * kh + ky) * kw + kx). out [out_c, out_h, out_w]: out.ld is
// ignored (out_h * out_w) and out.transposed must be false.
Status int8_conv2d(const Conv2dShape& shape, const uint8_t* input, const Int8Weights& W,
                   const Int8Requant& rq, const Int8Output& out, Arena& scratch,
                   Executor& executor);

}  // namespace lwit
