// The per-work-item loop of an int8 body around its micro-tile, and the epilogue (zero
// point, bias, requantisation, store), as compiled into each int8 body (int8_body.h).
// Included only by the body translation units; everything here has internal linkage.
//
// A body defines, before including this file, in namespace lwit::int8_detail::{anonymous}:
//   constexpr int kMr;       rows of the micro-tile
//   constexpr int32_t kFlip; 0, or 128 when the body sums W * (x - 128) (s8 x s8 dot
//                            products): the epilogue adds 128 * row_sum back
//   template <int MR> void micro_tile(int kq, const int8_t* w, long ldw,
//                                     const uint8_t* panel, int32_t* tile);
//     tile[r * kNr + j] = sum over the panel's K of w[r * ldw + k] * X'[k, j] (wrapping
//     int32), for r < MR and all kNr columns of the panel.
// and, if it names itself (LWIT_INT8_BODY_NAME, LWIT_INT8_BODY_LABEL), gets its Int8GemmBody
// defined here.
#pragma once

#include "kernels/int8/int8_body.h"
#include "kernels/int8/int8_requant.h"

namespace lwit {
namespace int8_detail {
namespace {

// micro_tile<mr> for a runtime mr in 1..MR (the last row block may be short).
template <int MR>
void run_tile(int mr, int kq, const int8_t* w, long ldw, const uint8_t* panel, int32_t* tile) {
  if (mr == MR) {
    micro_tile<MR>(kq, w, ldw, panel, tile);
  } else if constexpr (MR > 1) {
    run_tile<MR - 1>(mr, kq, w, ldw, panel, tile);
  }
}

// Rows [i0, i0 + rows) x columns [j0, j0 + cols) of out from the raw tile.
void store_tile(const Int8Block& p, int i0, int rows, int j0, int cols, const int32_t* tile) {
  const Int8Requant& rq = *p.rq;
  const Int8Output& out = *p.out;
  for (int r = 0; r < rows; ++r) {
    const int i = i0 + r;
    const uint32_t off = row_offset(rq.bias, i, rq.input_zero_point, kFlip, p.row_sums);
    const int32_t* t = tile + r * kNr;
    if (!out.u8) {
      for (int j = 0; j < cols; ++j) {
        const long at = out.transposed ? long(j0 + j) * out.ld + i : long(i) * out.ld + j0 + j;
        out.i32[at] = wrap_add(t[j], off);
      }
      continue;
    }
    const int32_t mult = rq.multiplier[i], shift = rq.shift[i];
    if (out.transposed) {
      for (int j = 0; j < cols; ++j)
        out.u8[long(j0 + j) * out.ld + i] = requantize(wrap_add(t[j], off), mult, shift,
                                                       rq.output_zero_point, rq.out_min, rq.out_max);
    } else {
      uint8_t* o = out.u8 + long(i) * out.ld + j0;
      for (int j = 0; j < cols; ++j)
        o[j] = requantize(wrap_add(t[j], off), mult, shift, rq.output_zero_point, rq.out_min,
                          rq.out_max);
    }
  }
}

// Int8GemmBody::run of this body.
void run_panels(const Int8Block& p, int i0, int first_panel, int end_panel) {
  const int rows = p.M - i0 < kMr ? p.M - i0 : kMr;
  alignas(64) int32_t tile[kMr * kNr];
  for (int q = first_panel; q < end_panel; ++q) {
    const int j0 = p.n0 + q * kNr;
    const int cols = p.n0 + p.nc - j0 < kNr ? p.n0 + p.nc - j0 : kNr;
    run_tile<kMr>(rows, p.kq, p.W + long(i0) * p.ldw, p.ldw, p.packed + q * p.panel_bytes, tile);
    store_tile(p, i0, rows, j0, cols, tile);
  }
}

}  // namespace
}  // namespace int8_detail
}  // namespace lwit

#if defined(LWIT_INT8_BODY_NAME)
namespace lwit {
namespace int8_detail {

const Int8GemmBody LWIT_INT8_BODY_NAME = {LWIT_INT8_BODY_LABEL, kMr, &run_panels};

}  // namespace int8_detail
}  // namespace lwit
#endif
