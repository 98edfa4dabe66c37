// int8_gemm(), int8_gemm_xt(), int8_conv2d(): one blocked driver. X is packed a block of
// whole panels at a time (the whole K per panel, int8_body.h's layout) by one of three
// packers, then the active body runs every (row block, panel) item through the executor.
// The K sum of an output is never split, and integer sums are exact, so any body and any
// thread count give the same bits.
#include "kernels/int8/int8_gemm.h"

#include <cstring>

#include "kernels/int8/int8_body.h"

namespace lwit {
namespace {

using int8_detail::kNr;

// Writes panel columns [n0, n0 + cols) (cols <= kNr) over kq groups of K into dst
// (kq * kNr * 4 bytes); columns past cols and K past the end are 0.
struct PackX {
  void (*pack_panel)(const void* ctx, int n0, int cols, int kq, uint8_t* dst) = nullptr;
  const void* ctx = nullptr;
};

// Interleaves four rows of kNr bytes into one K group of a panel.
inline void interleave4(const uint8_t rows[4][kNr], uint8_t* dst) {
  for (int j = 0; j < kNr; ++j) {
    const uint32_t v = uint32_t(rows[0][j]) | uint32_t(rows[1][j]) << 8 |
                       uint32_t(rows[2][j]) << 16 | uint32_t(rows[3][j]) << 24;
    std::memcpy(dst + j * 4, &v, 4);
  }
}

struct Plain {
  const uint8_t* X;
  long ldx;
  int K;
};

void pack_plain(const void* ctx, int n0, int cols, int kq, uint8_t* dst) {
  const Plain& g = *static_cast<const Plain*>(ctx);
  uint8_t rows[4][kNr] = {};
  for (int q = 0; q < kq; ++q) {
    for (int t = 0; t < 4; ++t) {
      const int k = q * 4 + t;
      if (k < g.K) {
        std::memcpy(rows[t], g.X + long(k) * g.ldx + n0, std::size_t(cols));
      } else {
        std::memset(rows[t], 0, kNr);
      }
    }
    interleave4(rows, dst + long(q) * kNr * 4);
  }
}

void pack_transposed(const void* ctx, int n0, int cols, int kq, uint8_t* dst) {
  const Plain& g = *static_cast<const Plain*>(ctx);
  const int full = g.K / 4;
  for (int j = 0; j < kNr; ++j) {
    uint8_t* d = dst + j * 4;
    if (j >= cols) {
      for (int q = 0; q < kq; ++q) std::memset(d + long(q) * kNr * 4, 0, 4);
      continue;
    }
    const uint8_t* src = g.X + long(n0 + j) * g.ldx;
    for (int q = 0; q < full; ++q) std::memcpy(d + long(q) * kNr * 4, src + q * 4, 4);
    if (full < kq) {
      uint8_t tail[4] = {0, 0, 0, 0};
      for (int k = full * 4; k < g.K; ++k) tail[k - full * 4] = src[k];
      std::memcpy(d + long(full) * kNr * 4, tail, 4);
    }
  }
}

// Implicit im2col of a u8 image: X[k, n] with k = (c * kh + ky) * kw + kx is the input pixel
// under tap k of output pixel n, zx in the padding.
struct Im2col {
  const uint8_t* input;
  Conv2dShape s;
  int out_w, K;
  uint8_t zx;
};

// A panel's output pixels as runs along output rows.
struct Run {
  int j, length, oy, ox;
};

// Row k of the panel: runs of pixels, each a zx prefix, a (strided) copy and a zx suffix.
void im2col_row(const Im2col& g, int k, const Run* runs, int run_count, uint8_t* row) {
  const Conv2dShape& s = g.s;
  const int taps = s.kernel_h * s.kernel_w;
  const int c = k / taps, ky = (k % taps) / s.kernel_w, kx = k % s.kernel_w;
  const uint8_t* plane = g.input + long(c) * s.in_h * s.in_w;
  for (int q = 0; q < run_count; ++q) {
    const Run& run = runs[q];
    uint8_t* out = row + run.j;
    const int iy = run.oy * s.stride_h - s.pad_h + ky * s.dilation_h;
    if (unsigned(iy) >= unsigned(s.in_h)) {
      std::memset(out, g.zx, std::size_t(run.length));
      continue;
    }
    const int base = run.ox * s.stride_w - s.pad_w + kx * s.dilation_w;
    const int sw = s.stride_w;
    int t0 = base >= 0 ? 0 : (-base + sw - 1) / sw;
    int t1 = base >= s.in_w ? 0 : (s.in_w - base + sw - 1) / sw;
    t1 = t1 < run.length ? t1 : run.length;
    t0 = t0 < t1 ? t0 : t1;
    const uint8_t* src = plane + long(iy) * s.in_w + base;
    std::memset(out, g.zx, std::size_t(t0));
    if (sw == 1) {
      std::memcpy(out + t0, src + t0, std::size_t(t1 - t0));
    } else {
      for (int t = t0; t < t1; ++t) out[t] = src[long(t) * sw];
    }
    std::memset(out + t1, g.zx, std::size_t(run.length - t1));
  }
}

void pack_im2col(const void* ctx, int n0, int cols, int kq, uint8_t* dst) {
  const Im2col& g = *static_cast<const Im2col*>(ctx);
  Run runs[kNr];
  int run_count = 0;
  for (int j = 0; j < cols;) {
    const int n = n0 + j, oy = n / g.out_w, ox = n % g.out_w;
    const int length = cols - j < g.out_w - ox ? cols - j : g.out_w - ox;
    runs[run_count++] = Run{j, length, oy, ox};
    j += length;
  }
  uint8_t rows[4][kNr] = {};
  for (int q = 0; q < kq; ++q) {
    for (int t = 0; t < 4; ++t) {
      const int k = q * 4 + t;
      if (k < g.K) {
        im2col_row(g, k, runs, run_count, rows[t]);
      } else {
        std::memset(rows[t], 0, kNr);
      }
    }
    interleave4(rows, dst + long(q) * kNr * 4);
  }
}

constexpr int round_up4(int k) { return (k + 3) / 4 * 4; }

Status check(int M, int N, int K, const Int8Weights& W, const void* X, const Int8Requant& rq,
             const Int8Output& out) {
  if (M < 1 || N < 1 || K < 1 || K > kInt8MaxK || !W.data || !W.row_sums || !X ||
      W.ldw < round_up4(K)) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "int8 gemm: bad operands (M=%d N=%d K=%d ldw=%d, K <= %d)", M, N, K,
                         W.ldw, kInt8MaxK);
  }
  if ((!out.u8 && !out.i32) || out.ld < (out.transposed ? M : N)) {
    return Status::Error(StatusCode::kInvalidArgument, "int8 gemm: no output or ld %ld too small",
                         out.ld);
  }
  if (rq.input_zero_point < 0 || rq.input_zero_point > 255 || rq.output_zero_point < 0 ||
      rq.output_zero_point > 255 || rq.out_min < 0 || rq.out_min > rq.out_max ||
      rq.out_max > 255) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "int8 gemm: zero points %d/%d or clamp [%d, %d] outside 0..255",
                         rq.input_zero_point, rq.output_zero_point, rq.out_min, rq.out_max);
  }
  if (out.u8 && (!rq.multiplier || !rq.shift)) {
    return Status::Error(StatusCode::kInvalidArgument, "int8 gemm: u8 output needs multiplier and shift");
  }
  for (int i = 0; i < M; ++i) {
    if (out.u8 && (rq.multiplier[i] < 0 || rq.shift[i] < 1 || rq.shift[i] > 62)) {
      return Status::Error(StatusCode::kInvalidArgument,
                           "int8 gemm: channel %d: multiplier %d or shift %d out of range", i,
                           rq.multiplier[i], rq.shift[i]);
    }
    for (int k = K; k < round_up4(K); ++k) {
      if (W.data[long(i) * W.ldw + k] != 0) {
        return Status::Error(StatusCode::kInvalidArgument,
                             "int8 gemm: weight row %d is not zero-padded to a multiple of 4", i);
      }
    }
  }
  return Status::Ok();
}

// The block loop: pack a block of panels (in parallel), then run its (row block, panel)
// items, panel first so that each thread keeps its panels in cache while W streams.
// compact: a block of X's panels only (int8_gemm_scratch_bytes), else kInt8GemmBlockBytes.
Status run(int M, int N, int K, const Int8Weights& W, const PackX& pack, const Int8Requant& rq,
           const Int8Output& out, Arena& scratch, Executor& executor, bool compact = false) {
  const std::size_t mark = scratch.mark();
  const std::size_t block_bytes = compact ? int8_gemm_block_bytes(N, K) : kInt8GemmBlockBytes;
  uint8_t* packed = scratch.alloc<uint8_t>(block_bytes);
  if (!packed) {
    return Status::Error(StatusCode::kWorkspaceTooSmall, "int8 gemm: needs %zu scratch bytes",
                         compact ? int8_gemm_scratch_bytes(N, K) : kInt8GemmScratchBytes);
  }
  const int8_detail::Int8GemmBody& body = int8_detail::active_int8_body();
  const int kq = (K + 3) / 4;
  const long panel_bytes = long(kq) * kNr * 4;
  const int all_panels = (N + kNr - 1) / kNr;
  const long fit = long(block_bytes) / panel_bytes;
  const int block_panels = fit < all_panels ? int(fit) : all_panels;
  const int row_blocks = (M + body.mr - 1) / body.mr;
  int8_detail::Int8Block p{M, N, kq, W.data, W.ldw, W.row_sums, &rq, &out, packed, panel_bytes, 0, 0};
  for (p.n0 = 0; p.n0 < N; p.n0 += block_panels * kNr) {
    p.nc = N - p.n0 < block_panels * kNr ? N - p.n0 : block_panels * kNr;
    const int panels = (p.nc + kNr - 1) / kNr;
    parallel_for(executor, panels, 1, [&](int64_t begin, int64_t end) {
      for (int64_t q = begin; q < end; ++q) {
        const int j0 = p.n0 + int(q) * kNr;
        const int cols = p.n0 + p.nc - j0 < kNr ? p.n0 + p.nc - j0 : kNr;
        pack.pack_panel(pack.ctx, j0, cols, kq, packed + q * panel_bytes);
      }
    });
    parallel_for(executor, int64_t(row_blocks) * panels, 1, [&](int64_t begin, int64_t end) {
      for (int64_t item = begin; item < end; ++item) {
        const int q = int(item / row_blocks);
        body.run(p, int(item % row_blocks) * body.mr, q, q + 1);
      }
    });
  }
  scratch.release(mark);
  return Status::Ok();
}

}  // namespace

void int8_row_sums(const int8_t* W, int M, int K, int ldw, int32_t* row_sums) {
  for (int i = 0; i < M; ++i) {
    int32_t s = 0;
    for (int k = 0; k < K; ++k) s += W[long(i) * ldw + k];
    row_sums[i] = s;
  }
}

namespace {

// int8_gemm / int8_gemm_xt: X (ld >= ld_min) packed by `packer`.
Status plain_gemm(void (*packer)(const void*, int, int, int, uint8_t*), const char* ld_name,
                  int ld_min, int M, int N, int K, const Int8Weights& W, const uint8_t* X, int ld,
                  const Int8Requant& rq, const Int8Output& out, Arena& scratch, Executor& executor,
                  bool compact = false) {
  LWIT_RETURN_IF_ERROR(check(M, N, K, W, X, rq, out));
  if (ld < ld_min) {
    return Status::Error(StatusCode::kInvalidArgument, "int8 gemm: %s %d < %d", ld_name, ld, ld_min);
  }
  const Plain g{X, ld, K};
  PackX pack;
  pack.pack_panel = packer;
  pack.ctx = &g;
  return run(M, N, K, W, pack, rq, out, scratch, executor, compact);
}

}  // namespace

Status int8_gemm(int M, int N, int K, const Int8Weights& W, const uint8_t* X, int ldx,
                 const Int8Requant& rq, const Int8Output& out, Arena& scratch, Executor& executor) {
  return plain_gemm(&pack_plain, "ldx", N, M, N, K, W, X, ldx, rq, out, scratch, executor);
}

Status int8_gemm_xt(int M, int N, int K, const Int8Weights& W, const uint8_t* Xt, int ldxt,
                    const Int8Requant& rq, const Int8Output& out, Arena& scratch,
                    Executor& executor) {
  return plain_gemm(&pack_transposed, "ldxt", K, M, N, K, W, Xt, ldxt, rq, out, scratch, executor);
}

Status int8_gemm_xt_compact(int M, int N, int K, const Int8Weights& W, const uint8_t* Xt, int ldxt,
                            const Int8Requant& rq, const Int8Output& out, Arena& scratch,
                            Executor& executor) {
  return plain_gemm(&pack_transposed, "ldxt", K, M, N, K, W, Xt, ldxt, rq, out, scratch, executor, true);
}

Status int8_conv2d(const Conv2dShape& s, const uint8_t* input, const Int8Weights& W,
                   const Int8Requant& rq, const Int8Output& out, Arena& scratch,
                   Executor& executor) {
  const bool shape_ok =
      s.in_c >= 1 && s.in_h >= 1 && s.in_w >= 1 && s.out_c >= 1 && s.kernel_h >= 1 &&
      s.kernel_w >= 1 && s.stride_h >= 1 && s.stride_w >= 1 && s.pad_h >= 0 && s.pad_w >= 0 &&
      s.dilation_h >= 1 && s.dilation_w >= 1 &&
      s.in_h + 2 * s.pad_h >= s.dilation_h * (s.kernel_h - 1) + 1 &&
      s.in_w + 2 * s.pad_w >= s.dilation_w * (s.kernel_w - 1) + 1 &&
      long(s.out_h()) * s.out_w() <= 0x7fffffffL;
  if (!shape_ok || !input || out.transposed) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "int8 conv2d: bad shape, null input or transposed output (in %dx%dx%d, "
                         "out_c %d, kernel %dx%d)",
                         s.in_c, s.in_h, s.in_w, s.out_c, s.kernel_h, s.kernel_w);
  }
  const int n = s.out_h() * s.out_w();
  Int8Output o = out;
  o.ld = n;
  LWIT_RETURN_IF_ERROR(check(s.out_c, n, s.k_size(), W, input, rq, o));
  const bool pointwise = s.kernel_h == 1 && s.kernel_w == 1 && s.stride_h == 1 &&
                         s.stride_w == 1 && s.pad_h == 0 && s.pad_w == 0;
  const Plain plain{input, long(n), s.k_size()};
  const Im2col im{input, s, s.out_w(), s.k_size(), uint8_t(rq.input_zero_point)};
  PackX pack;
  pack.pack_panel = pointwise ? &pack_plain : &pack_im2col;
  pack.ctx = pointwise ? static_cast<const void*>(&plain) : static_cast<const void*>(&im);
  return run(s.out_c, n, s.k_size(), W, pack, rq, o, scratch, executor);
}

}  // namespace lwit
