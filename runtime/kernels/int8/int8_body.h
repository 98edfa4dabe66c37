// What the int8 GEMM driver (int8_gemm.cpp) hands to a compiled int8 body, and what a body
// tells the driver. One body per instruction-set variant, each its own translation unit
// with its own flags (int8_body_plain.cpp, x86/int8_body_*.cpp, arm/int8_body_*.cpp);
// int8_dispatch.h picks one at run time. Plain data only, as kernels/gemm_body.h, so that
// no code compiled with ISA flags is shared with generic code.
#pragma once

#include "kernels/int8/int8_gemm.h"

namespace lwit {
namespace int8_detail {

constexpr int kNr = kInt8Panel;

// Packed X: panel q of the block at packed + q * panel_bytes; within a panel, the four
// bytes of column j and K group g (k = 4g .. 4g+3) at (g * kNr + j) * 4 + (k - 4g).
// K rounded up to a multiple of 4 is kq * 4; the padding bytes are 0.
struct Int8Block {
  int M, N, kq;
  const int8_t* W;
  long ldw;
  const int32_t* row_sums;
  const Int8Requant* rq;
  const Int8Output* out;
  const uint8_t* packed;
  long panel_bytes;  // kq * 4 * kNr
  int n0, nc;        // the block's columns of X / out
};

struct Int8GemmBody {
  const char* name;
  int mr;  // rows of out per work item (the micro-tile height)
  // out rows [i0, i0 + mr) (clipped to M) x panels [first_panel, end_panel) of the block,
  // the whole K, then the epilogue.
  void (*run)(const Int8Block& block, int i0, int first_panel, int end_panel);
};

// Every body of every build is declared; each exists only where its translation unit is
// compiled (int8_dispatch.cpp refers to those of this build).
extern const Int8GemmBody kInt8BodyPlain;
extern const Int8GemmBody kInt8BodyAvx2;        // AVX2, no VNNI: exact vpmaddwd pairs
extern const Int8GemmBody kInt8BodyAvxVnni;     // AVX-VNNI: vpdpbusd ymm (VEX)
extern const Int8GemmBody kInt8BodyAvx512Bw;    // AVX-512BW, no VNNI: vpmaddwd zmm pairs
extern const Int8GemmBody kInt8BodyAvx512Vnni;  // AVX-512 VNNI: vpdpbusd zmm
extern const Int8GemmBody kInt8BodyNeon;        // NEON: 16-bit products, pairwise adds
extern const Int8GemmBody kInt8BodyNeonDot;     // NEON dotprod: sdot

// The body int8_gemm() runs (int8_dispatch.h chooses it).
const Int8GemmBody& active_int8_body();
// Tests only: makes `body` (any body, also one compiled by a test) the active one;
// nullptr: the kernel table's again.
void set_active_int8_body(const Int8GemmBody* body);

}  // namespace int8_detail
}  // namespace lwit
