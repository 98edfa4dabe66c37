// The register-blocked inner kernel of gemm and the per-work-item loop around it, as
// compiled into each GEMM body (gemm_body.h). Included only by the body translation
// units, each with its own compiler flags, and everything here has internal linkage
// (anonymous namespace) so that no body's code is shared with another's.
//
// A body defines, before including this file:
//   LWIT_GEMM_MR            rows of the micro-tile
//   LWIT_GEMM_VECTOR_FLOATS floats per hardware vector (omit for the plain-loop body)
//
// An MR x kNr tile of C is accumulated over kc steps, A read in place (row-major, MR
// rows), B from a packed panel (kc x kNr, k-major). Every multiply-add is a fused one
// (rounded once), as std::fma in reference::gemm, so every body agrees with it bit for
// bit. The vector body uses GCC/Clang vector extensions, which the compiler lowers to
// the target's vectors (AVX-512, AVX2, NEON) and, with -ffp-contract=fast and hardware
// FMA, contracts `a * b + acc` into FMA instructions (the tests check it: an unfused
// rounding shows as a mismatch with the reference). The plain body calls std::fma.
#pragma once

#include <cmath>

#include "kernels/gemm_body.h"

#if !defined(LWIT_GEMM_MR)
#error "define LWIT_GEMM_MR (and LWIT_GEMM_VECTOR_FLOATS for a vector body) first"
#endif
#if defined(LWIT_GEMM_VECTOR_FLOATS) && \
    !(defined(__GNUC__) && (defined(__FMA__) || defined(__ARM_FEATURE_FMA)))
#error "a vector GEMM body needs GCC/Clang vector extensions and hardware FMA"
#endif

namespace lwit {
namespace gemm_detail {
namespace {

constexpr int kMr = LWIT_GEMM_MR;

// What the last block of K applies to a full tile, in reference::gemm's order:
// + bias (per row or per column), + residual, ReLU. Pointers are already offset to the
// tile's first row / column.
struct TileEpilogue {
  bool apply = false;
  const float* row_bias = nullptr;  // [MR]
  const float* col_bias = nullptr;  // [columns of the tile]
  const float* residual = nullptr;  // MR rows, leading dimension ldr
  long ldr = 0;
  bool relu = false;
};

#if defined(LWIT_GEMM_VECTOR_FLOATS)
constexpr int kVecFloats = LWIT_GEMM_VECTOR_FLOATS;
constexpr int kVecs = 2;                       // vectors per row of the micro-tile
constexpr int kChunk = kVecs * kVecFloats;     // columns of the micro-tile
static_assert(kNr % kChunk == 0, "a panel is a whole number of micro-tile chunks");

typedef float Vec __attribute__((vector_size(kVecFloats * 4)));
typedef float VecUnaligned __attribute__((vector_size(kVecFloats * 4), aligned(4)));

inline Vec load(const float* p) { return *reinterpret_cast<const VecUnaligned*>(p); }
inline void store(float* p, Vec v) { *reinterpret_cast<VecUnaligned*>(p) = v; }

// c[i * ldc + j] (+)= sum_k a[i * lda + k] * b[k * kNr + j] for an MR x kChunk tile;
// `accumulate` false starts from 0. Then the epilogue, when ep.apply. b is aligned to a
// vector (the packed block is 64-byte aligned, chunks start at multiples of kChunk).
template <int MR>
inline void micro_tile(int kc, const float* __restrict a, long lda, const float* __restrict b,
                       float* __restrict c, long ldc, bool accumulate, const TileEpilogue& ep) {
  Vec acc[MR][kVecs];
#pragma GCC unroll 16
  for (int i = 0; i < MR; ++i) {
#pragma GCC unroll 4
    for (int v = 0; v < kVecs; ++v) acc[i][v] = accumulate ? load(c + i * ldc + v * kVecFloats) : Vec{};
  }
  for (int k = 0; k < kc; ++k) {
    Vec bv[kVecs];
#pragma GCC unroll 4
    for (int v = 0; v < kVecs; ++v) bv[v] = *reinterpret_cast<const Vec*>(b + k * kNr + v * kVecFloats);
#pragma GCC unroll 16
    for (int i = 0; i < MR; ++i) {
      const float av = a[i * lda + k];
#pragma GCC unroll 4
      for (int v = 0; v < kVecs; ++v) acc[i][v] = av * bv[v] + acc[i][v];
    }
  }
  if (ep.apply) {
    const Vec zero = Vec{};
#pragma GCC unroll 16
    for (int i = 0; i < MR; ++i) {
#pragma GCC unroll 4
      for (int v = 0; v < kVecs; ++v) {
        Vec x = acc[i][v];
        if (ep.row_bias) x += ep.row_bias[i];
        if (ep.col_bias) x += load(ep.col_bias + v * kVecFloats);
        if (ep.residual) x += load(ep.residual + i * ep.ldr + v * kVecFloats);
        if (ep.relu) x = x > zero ? x : zero;
        acc[i][v] = x;
      }
    }
  }
#pragma GCC unroll 16
  for (int i = 0; i < MR; ++i) {
#pragma GCC unroll 4
    for (int v = 0; v < kVecs; ++v) store(c + i * ldc + v * kVecFloats, acc[i][v]);
  }
}
#else
constexpr int kChunk = kNr;

template <int MR>
inline void micro_tile(int kc, const float* a, long lda, const float* b, float* c, long ldc,
                       bool accumulate, const TileEpilogue& ep) {
  float acc[MR][kChunk];
  for (int i = 0; i < MR; ++i)
    for (int j = 0; j < kChunk; ++j) acc[i][j] = accumulate ? c[i * ldc + j] : 0.0f;
  for (int k = 0; k < kc; ++k)
    for (int i = 0; i < MR; ++i) {
      const float av = a[i * lda + k];
      for (int j = 0; j < kChunk; ++j) acc[i][j] = std::fma(av, b[k * kNr + j], acc[i][j]);
    }
  for (int i = 0; i < MR; ++i)
    for (int j = 0; j < kChunk; ++j) {
      float x = acc[i][j];
      if (ep.apply) {
        if (ep.row_bias) x += ep.row_bias[i];
        if (ep.col_bias) x += ep.col_bias[j];
        if (ep.residual) x += ep.residual[i * ep.ldr + j];
        if (ep.relu) x = x > 0.0f ? x : 0.0f;
      }
      c[i * ldc + j] = x;
    }
}
#endif

// An MR x kNr tile: the micro-tile once per column chunk of the panel.
template <int MR>
inline void panel_tile(int kc, const float* a, long lda, const float* b, float* c, long ldc,
                       bool accumulate, const TileEpilogue& ep) {
#pragma GCC unroll 8
  for (int j = 0; j < kNr; j += kChunk) {
    TileEpilogue e = ep;
    if (e.col_bias) e.col_bias += j;
    if (e.residual) e.residual += j;
    micro_tile<MR>(kc, a, lda, b + j, c + j, ldc, accumulate, e);
  }
}

// panel_tile<mr> for a runtime mr in 1..kMr (the last row block of C may be short).
template <int MR>
void run_tile(int mr, int kc, const float* a, long lda, const float* b, float* c, long ldc,
              bool acc, const TileEpilogue& ep) {
  if (mr == MR) {
    panel_tile<MR>(kc, a, lda, b, c, ldc, acc, ep);
  } else if constexpr (MR > 1) {
    run_tile<MR - 1>(mr, kc, a, lda, b, c, ldc, acc, ep);
  }
}

void apply_epilogue(const GemmEpilogue& ep, int i0, int rows, int j0, int cols, float* C,
                    int ldc) {
  for (int i = i0; i < i0 + rows; ++i) {
    float* c = C + long(i) * ldc;
    const float* r = ep.residual ? ep.residual + long(i) * ep.ldr : nullptr;
    const float row_bias = ep.bias_axis == BiasAxis::kPerRow ? ep.bias[i] : 0.0f;
    for (int j = j0; j < j0 + cols; ++j) {
      float v = c[j];
      if (ep.bias_axis == BiasAxis::kPerRow) v += row_bias;
      if (ep.bias_axis == BiasAxis::kPerCol) v += ep.bias[j];
      if (r) v += r[j];
      if (ep.relu) v = v > 0.0f ? v : 0.0f;
      c[j] = v;
    }
  }
}

// One row block x one panel: C tile (+)= A rows . panel. Full tiles are computed in C
// with the epilogue fused; edge tiles go through a local tile and the scalar epilogue.
void compute_tile(const GemmBlock& p, int i0, int panel) {
  const int rows = p.M - i0 < kMr ? p.M - i0 : kMr;
  const int j0 = p.n0 + panel * kNr;
  const int cols = p.n0 + p.nc - j0 < kNr ? p.n0 + p.nc - j0 : kNr;
  float* c = p.C + long(i0) * p.ldc + j0;
  const float* a = p.A + long(i0) * p.lda + p.k0;
  const float* b = p.packed + long(panel) * p.panel_stride;
  const bool accumulate = p.k0 > 0;
  const bool last = p.k0 + p.kc == p.K;
  if (cols == kNr) {
    const GemmEpilogue& e = *p.epilogue;
    TileEpilogue ep;
    ep.apply = last;
    ep.row_bias = e.bias_axis == BiasAxis::kPerRow ? e.bias + i0 : nullptr;
    ep.col_bias = e.bias_axis == BiasAxis::kPerCol ? e.bias + j0 : nullptr;
    ep.residual = e.residual ? e.residual + long(i0) * e.ldr + j0 : nullptr;
    ep.ldr = e.ldr;
    ep.relu = e.relu;
    run_tile<kMr>(rows, p.kc, a, p.lda, b, c, p.ldc, accumulate, ep);
    return;
  }
  alignas(64) float tile[kMr * kNr];
  if (accumulate) {
    for (int i = 0; i < rows; ++i)
      for (int j = 0; j < cols; ++j) tile[i * kNr + j] = c[long(i) * p.ldc + j];
  }
  run_tile<kMr>(rows, p.kc, a, p.lda, b, tile, kNr, accumulate, TileEpilogue());
  for (int i = 0; i < rows; ++i)
    for (int j = 0; j < cols; ++j) c[long(i) * p.ldc + j] = tile[i * kNr + j];
  if (last) apply_epilogue(*p.epilogue, i0, rows, j0, cols, p.C, p.ldc);
}

// GemmBody::run of this body.
void run_panels(const GemmBlock& block, int i0, int first_panel, int end_panel) {
  for (int q = first_panel; q < end_panel; ++q) compute_tile(block, i0, q);
}

}  // namespace
}  // namespace gemm_detail
}  // namespace lwit
