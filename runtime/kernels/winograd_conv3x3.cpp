#include "kernels/winograd_conv3x3.h"

#include "kernels/dispatch.h"

namespace lwit {
namespace {

// Tiles transformed together: the transforms are written lane-wise so that the compiler
// vectorizes them across tiles (whatever vector width the build targets).
constexpr int kLanes = 16;
static_assert(kGemmPanel % kLanes == 0, "a GEMM panel is whole lane groups");
using winograd_detail::block_point_floats;
using winograd_detail::weight_point_floats;

// The 1-D transforms of F(m, 3) (Lavin & Gray 2016), on kLanes tiles at once:
// x[i * xs + l] -> y[i * ys + l]. B^T: alpha -> alpha (input), G: 3 -> alpha (filter),
// A^T: alpha -> m (output). The 2-D transforms apply them to columns, then rows.
template <int M>
struct Transforms;

template <>
struct Transforms<2> {
  static constexpr int kAlpha = 4;
  static void input(const float* __restrict x, long xs, float* __restrict y, long ys) {
    for (int l = 0; l < kLanes; ++l) {
      const float d0 = x[l], d1 = x[xs + l], d2 = x[2 * xs + l], d3 = x[3 * xs + l];
      y[l] = d0 - d2;
      y[ys + l] = d1 + d2;
      y[2 * ys + l] = d2 - d1;
      y[3 * ys + l] = d1 - d3;
    }
  }
  static void filter(const float* __restrict x, long xs, float* __restrict y, long ys) {
    for (int l = 0; l < kLanes; ++l) {
      const float g0 = x[l], g1 = x[xs + l], g2 = x[2 * xs + l];
      y[l] = g0;
      y[ys + l] = 0.5f * ((g0 + g2) + g1);
      y[2 * ys + l] = 0.5f * ((g0 + g2) - g1);
      y[3 * ys + l] = g2;
    }
  }
  static void output(const float* __restrict x, long xs, float* __restrict y, long ys) {
    for (int l = 0; l < kLanes; ++l) {
      const float m0 = x[l], m1 = x[xs + l], m2 = x[2 * xs + l], m3 = x[3 * xs + l];
      y[l] = (m0 + m1) + m2;
      y[ys + l] = (m1 - m2) - m3;
    }
  }
};

template <>
struct Transforms<4> {
  static constexpr int kAlpha = 6;
  static void input(const float* __restrict x, long xs, float* __restrict y, long ys) {
    for (int l = 0; l < kLanes; ++l) {
      const float d0 = x[l], d1 = x[xs + l], d2 = x[2 * xs + l], d3 = x[3 * xs + l],
                  d4 = x[4 * xs + l], d5 = x[5 * xs + l];
      y[l] = (4.0f * d0 - 5.0f * d2) + d4;
      y[ys + l] = (d4 + d3) - 4.0f * (d1 + d2);
      y[2 * ys + l] = (d4 - d3) + 4.0f * (d1 - d2);
      y[3 * ys + l] = (d4 - d2) + 2.0f * (d3 - d1);
      y[4 * ys + l] = (d4 - d2) - 2.0f * (d3 - d1);
      y[5 * ys + l] = (4.0f * d1 - 5.0f * d3) + d5;
    }
  }
  static void filter(const float* __restrict x, long xs, float* __restrict y, long ys) {
    for (int l = 0; l < kLanes; ++l) {
      const float g0 = x[l], g1 = x[xs + l], g2 = x[2 * xs + l];
      y[l] = 0.25f * g0;
      y[ys + l] = (-1.0f / 6.0f) * ((g0 + g2) + g1);
      y[2 * ys + l] = (-1.0f / 6.0f) * ((g0 + g2) - g1);
      y[3 * ys + l] = (1.0f / 24.0f) * g0 + (1.0f / 12.0f) * g1 + (1.0f / 6.0f) * g2;
      y[4 * ys + l] = (1.0f / 24.0f) * g0 - (1.0f / 12.0f) * g1 + (1.0f / 6.0f) * g2;
      y[5 * ys + l] = g2;
    }
  }
  static void output(const float* __restrict x, long xs, float* __restrict y, long ys) {
    for (int l = 0; l < kLanes; ++l) {
      const float m0 = x[l], m1 = x[xs + l], m2 = x[2 * xs + l], m3 = x[3 * xs + l],
                  m4 = x[4 * xs + l], m5 = x[5 * xs + l];
      const float s12 = m1 + m2, d12 = m1 - m2, s34 = m3 + m4, d34 = m3 - m4;
      y[l] = (m0 + s12) + s34;
      y[ys + l] = d12 + 2.0f * d34;
      y[2 * ys + l] = s12 + 4.0f * s34;
      y[3 * ys + l] = (d12 + 8.0f * d34) + m5;
    }
  }
};

// Where tile t of the whole problem (image, tile row, tile column, row-major) lies.
struct TileGrid {
  int tiles_y, tiles_x;
  int count() const { return tiles_y * tiles_x; }
};

struct Problem {
  Conv2dShape s;
  int batch;
  TileGrid grid;
  const float* input;
  const Conv2dEpilogue* epilogue;
  float* output;
  int block;       // tiles per block (winograd_block_tiles)
  float* v;        // alpha^2 planes of block_point_floats(in_c): [block / 32][in_c][32] (panels)
  float* m;        // alpha^2 planes of block_point_floats(out_c): [out_c][block]
  int t0, tiles;   // this block: global tiles [t0, t0 + tiles), whole GEMM panels
  int real_tiles;  // of which the first real_tiles exist
};

// V[xi][c][t - t0] = (B^T d B)[xi] for channel c and every tile of the block.
template <int M>
void input_transform_channel(const Problem& p, int c) {
  using T = Transforms<M>;
  constexpr int A = T::kAlpha;
  const int h = p.s.in_h, w = p.s.in_w;
  const long plane = long(h) * w;
  const long point_stride = long(block_point_floats(p.s.in_c, p.block));
  alignas(64) float d[A * A * kLanes];
  alignas(64) float t[A * A * kLanes];
  for (int g = 0; g < p.tiles; g += kLanes) {
    for (int l = 0; l < kLanes; ++l) {
      const int tile = p.t0 + g + l;
      float* dl = d + l;
      if (g + l >= p.real_tiles) {
        for (int i = 0; i < A * A; ++i) dl[i * kLanes] = 0.0f;
        continue;
      }
      const int image = tile / p.grid.count(), in_image = tile % p.grid.count();
      const int y0 = (in_image / p.grid.tiles_x) * M - 1, x0 = (in_image % p.grid.tiles_x) * M - 1;
      const float* src = p.input + (long(image) * p.s.in_c + c) * plane;
      if (y0 >= 0 && x0 >= 0 && y0 + A <= h && x0 + A <= w) {
        for (int i = 0; i < A; ++i)
          for (int j = 0; j < A; ++j) dl[(i * A + j) * kLanes] = src[long(y0 + i) * w + x0 + j];
      } else {
        for (int i = 0; i < A; ++i)
          for (int j = 0; j < A; ++j) {
            const int y = y0 + i, x = x0 + j;
            dl[(i * A + j) * kLanes] =
                unsigned(y) < unsigned(h) && unsigned(x) < unsigned(w) ? src[long(y) * w + x] : 0.0f;
          }
      }
    }
    // Columns (B^T d), then rows ((B^T d) B).
    for (int j = 0; j < A; ++j) T::input(d + j * kLanes, A * kLanes, t + j * kLanes, A * kLanes);
    float* dst = p.v + (long(g / kGemmPanel) * p.s.in_c + c) * kGemmPanel + g % kGemmPanel;
    for (int i = 0; i < A; ++i) {
      float row[A * kLanes];
      T::input(t + i * A * kLanes, kLanes, row, kLanes);
      for (int j = 0; j < A; ++j) {
        float* out = dst + (i * A + j) * point_stride;
        for (int l = 0; l < kLanes; ++l) out[l] = row[j * kLanes + l];
      }
    }
  }
}

// out[o] of every tile of the block = A^T M A, + bias, + residual, ReLU, clipped to the image.
template <int M>
void output_transform_channel(const Problem& p, int o) {
  using T = Transforms<M>;
  constexpr int A = T::kAlpha;
  const int h = p.s.in_h, w = p.s.in_w;
  const long plane = long(h) * w;
  const long point_stride = long(block_point_floats(p.s.out_c, p.block));
  const Conv2dEpilogue& ep = *p.epilogue;
  const float bias = ep.bias ? ep.bias[o] : 0.0f;
  alignas(64) float mm[A * A * kLanes];
  alignas(64) float t[M * A * kLanes];
  alignas(64) float y[M * M * kLanes];
  for (int g = 0; g < p.tiles; g += kLanes) {
    const float* src = p.m + long(o) * p.block + g;
    for (int xi = 0; xi < A * A; ++xi)
      for (int l = 0; l < kLanes; ++l) mm[xi * kLanes + l] = src[xi * point_stride + l];
    // Columns (A^T M), then rows ((A^T M) A).
    for (int j = 0; j < A; ++j) T::output(mm + j * kLanes, A * kLanes, t + j * kLanes, A * kLanes);
    for (int i = 0; i < M; ++i) T::output(t + i * A * kLanes, kLanes, y + i * M * kLanes, kLanes);
    const int lanes = p.real_tiles - g < kLanes ? p.real_tiles - g : kLanes;
    for (int l = 0; l < lanes; ++l) {
      const int tile = p.t0 + g + l;
      const int image = tile / p.grid.count(), in_image = tile % p.grid.count();
      const int y0 = (in_image / p.grid.tiles_x) * M, x0 = (in_image % p.grid.tiles_x) * M;
      const long base = (long(image) * p.s.out_c + o) * plane;
      const int rows = h - y0 < M ? h - y0 : M, cols = w - x0 < M ? w - x0 : M;
      for (int i = 0; i < rows; ++i) {
        const long at = base + long(y0 + i) * w + x0;
        for (int j = 0; j < cols; ++j) {
          float v = y[(i * M + j) * kLanes + l];
          if (ep.bias) v += bias;
          if (ep.residual) v += ep.residual[at + j];
          if (ep.relu) v = v > 0.0f ? v : 0.0f;
          p.output[at + j] = v;
        }
      }
    }
  }
}

// U = G g G^T of filters [begin, end), kLanes input channels at a time (lane-wise, as the
// tiles).
struct WeightJob {
  int in_c, out_c;
  const float* weight;
  float* u;
};

template <int M>
void weight_filters(const WeightJob& j, int64_t begin, int64_t end) {
  using T = Transforms<M>;
  constexpr int A = T::kAlpha;
  const long point_stride = long(weight_point_floats(j.in_c, j.out_c));
  alignas(64) float g[9 * kLanes], gt[A * 3 * kLanes], r[A * A * kLanes];
  for (int64_t o = begin; o < end; ++o) {
    for (int c0 = 0; c0 < j.in_c; c0 += kLanes) {
      const int lanes = j.in_c - c0 < kLanes ? j.in_c - c0 : kLanes;
      for (int l = 0; l < kLanes; ++l)
        for (int k = 0; k < 9; ++k)
          g[k * kLanes + l] = l < lanes ? j.weight[(o * j.in_c + c0 + l) * 9 + k] : 0.0f;
      // Columns (G g: A x 3), then rows ((G g) G^T: A x A).
      for (int kx = 0; kx < 3; ++kx) T::filter(g + kx * kLanes, 3 * kLanes, gt + kx * kLanes, 3 * kLanes);
      for (int i = 0; i < A; ++i) T::filter(gt + i * 3 * kLanes, kLanes, r + i * A * kLanes, kLanes);
      float* dst = j.u + o * j.in_c + c0;
      for (int xi = 0; xi < A * A; ++xi)
        for (int l = 0; l < lanes; ++l) dst[xi * point_stride + l] = r[xi * kLanes + l];
    }
  }
}

template <int M>
void input_channels(const Problem& p, int64_t begin, int64_t end) {
  for (int64_t c = begin; c < end; ++c) input_transform_channel<M>(p, int(c));
}

template <int M>
void output_channels(const Problem& p, int64_t begin, int64_t end) {
  for (int64_t o = begin; o < end; ++o) output_transform_channel<M>(p, int(o));
}

// The three transform stages as run for the active GEMM body. On x86-64 the AVX2 and
// AVX-512 bodies get copies of the same C++ compiled for their vector width (flatten:
// the transforms are inlined into each copy); the plain body runs the portable build's.
// This file is compiled with -ffp-contract=off (runtime/CMakeLists.txt), so no copy fuses
// a multiply-add and all of them round alike: results stay bit-identical across bodies.
template <int M>
struct Stages {
  void (*weights)(const WeightJob&, int64_t, int64_t);
  void (*input)(const Problem&, int64_t, int64_t);
  void (*output)(const Problem&, int64_t, int64_t);
};

#if defined(__x86_64__) && defined(__GNUC__)
#define LWIT_WINOGRAD_COPIES(isa, target_spec)                                                  \
  template <int M>                                                                            \
  __attribute__((target(target_spec), flatten)) void weight_filters_##isa(                    \
      const WeightJob& j, int64_t begin, int64_t end) {                                       \
    weight_filters<M>(j, begin, end);                                                         \
  }                                                                                           \
  template <int M>                                                                            \
  __attribute__((target(target_spec), flatten)) void input_channels_##isa(                    \
      const Problem& p, int64_t begin, int64_t end) {                                         \
    input_channels<M>(p, begin, end);                                                         \
  }                                                                                           \
  template <int M>                                                                            \
  __attribute__((target(target_spec), flatten)) void output_channels_##isa(                   \
      const Problem& p, int64_t begin, int64_t end) {                                         \
    output_channels<M>(p, begin, end);                                                        \
  }
LWIT_WINOGRAD_COPIES(avx512, "avx512f")
LWIT_WINOGRAD_COPIES(avx2, "avx2")
#undef LWIT_WINOGRAD_COPIES
#endif

template <int M>
Stages<M> stages() {
  switch (kernels::active_isa()) {
#if defined(__x86_64__) && defined(__GNUC__)
    case kernels::Isa::kAvx512:
      return {&weight_filters_avx512<M>, &input_channels_avx512<M>, &output_channels_avx512<M>};
    case kernels::Isa::kAvx2:
      return {&weight_filters_avx2<M>, &input_channels_avx2<M>, &output_channels_avx2<M>};
#endif
    default:
      return {&weight_filters<M>, &input_channels<M>, &output_channels<M>};
  }
}

template <int M>
void transform_weights(int in_c, int out_c, const float* weight, float* u, Executor& ex) {
  const WeightJob job{in_c, out_c, weight, u};
  const Stages<M> st = stages<M>();
  parallel_for(ex, out_c, 1, [&](int64_t begin, int64_t end) { st.weights(job, begin, end); });
}

// M[xi] = U[xi] . V[xi] for the points [begin, end) of a block, each GEMM split over `ex`.
template <int M>
Status point_gemms(const Problem& p, const float* u, int begin, int end, Executor& ex) {
  const Conv2dShape& s = p.s;
  const long v_stride = long(block_point_floats(s.in_c, p.block));
  const long m_stride = long(block_point_floats(s.out_c, p.block));
  const GemmEpilogue none;
  for (int xi = begin; xi < end; ++xi) {
    const Status st = gemm_prepacked_b(s.out_c, p.tiles, s.in_c, u + xi * long(weight_point_floats(s.in_c, s.out_c)),
                                       s.in_c, p.v + xi * v_stride, p.m + xi * m_stride, p.block, none, ex);
    if (!st.ok()) return st;
  }
  return Status::Ok();
}

// One block (p.t0, p.tiles, p.real_tiles set): input transform, the alpha^2 point GEMMs,
// output transform, each split over `ex` (the GEMMs by points when it has threads: one
// barrier, not alpha^2).
template <int M>
Status run_block(const Problem& p, const Stages<M>& stage, const float* u, Executor& ex) {
  constexpr int P = Transforms<M>::kAlpha * Transforms<M>::kAlpha;
  parallel_for(ex, p.s.in_c, 1, [&](int64_t begin, int64_t end) { stage.input(p, begin, end); });
  Status st;
  if (ex.threads() < 2) {
    st = point_gemms<M>(p, u, 0, P, ex);
  } else {
    // A static chunk of points per thread (at most kMaxChunks: 16 or 36 GEMMs are not
    // worth more), each chunk's status kept apart.
    constexpr int kMaxChunks = 8;
    Status chunk_status[kMaxChunks];
    const int chunks = ex.threads() < kMaxChunks ? ex.threads() : kMaxChunks;
    parallel_for(ex, chunks, 1, [&](int64_t begin, int64_t end) {
      for (int64_t c = begin; c < end; ++c)
        chunk_status[c] = point_gemms<M>(p, u, int(c * P / chunks), int((c + 1) * P / chunks), serial_executor());
    });
    for (int c = 0; c < chunks && st.ok(); ++c) st = chunk_status[c];
  }
  if (!st.ok()) return st;
  parallel_for(ex, p.s.out_c, 1, [&](int64_t begin, int64_t end) { stage.output(p, begin, end); });
  return Status::Ok();
}

// Blocks b = first, first + step, ... of the `total` tiles, in p's scratch.
template <int M>
Status run_blocks(Problem p, int total, int first, int step, const Stages<M>& stage, const float* u,
                  Executor& ex) {
  for (p.t0 = first * p.block; p.t0 < total; p.t0 += step * p.block) {
    p.real_tiles = total - p.t0 < p.block ? total - p.t0 : p.block;
    p.tiles = (p.real_tiles + kGemmPanel - 1) / kGemmPanel * kGemmPanel;
    const Status st = run_block<M>(p, stage, u, ex);
    if (!st.ok()) return st;
  }
  return Status::Ok();
}

template <int M>
Status run(const Conv2dShape& s, int batch, const float* input, const float* u,
           const Conv2dEpilogue& ep, float* output, Arena& scratch, Executor& ex) {
  constexpr int P = Transforms<M>::kAlpha * Transforms<M>::kAlpha;
  const std::size_t mark = scratch.mark();
  Problem p;
  p.s = s;
  p.batch = batch;
  p.grid = TileGrid{(s.in_h + M - 1) / M, (s.in_w + M - 1) / M};
  p.input = input;
  p.epilogue = &ep;
  p.output = output;
  p.block = winograd_block_tiles(M, s.in_h, s.in_w, batch);
  const int lanes = winograd_lanes(winograd_blocks(M, s.in_h, s.in_w, batch), ex.threads());
  const std::size_t v_bytes = winograd_detail::rounded(sizeof(float) * P * block_point_floats(s.in_c, p.block));
  const std::size_t m_bytes = winograd_detail::rounded(sizeof(float) * P * block_point_floats(s.out_c, p.block));
  Problem lane[kWinogradLanes];
  for (int l = 0; l < lanes; ++l) {
    lane[l] = p;
    lane[l].v = static_cast<float*>(scratch.alloc_bytes(v_bytes));
    lane[l].m = static_cast<float*>(scratch.alloc_bytes(m_bytes));
    if (!lane[l].v || !lane[l].m) {
      scratch.release(mark);
      return Status::Error(StatusCode::kWorkspaceTooSmall,
                           "winograd_conv3x3: needs %zu scratch bytes (%d lanes)",
                           winograd_conv3x3_transformed_scratch_bytes(M, s.in_c, s.out_c, s.in_h, s.in_w,
                                                                      batch, ex.threads()),
                           lanes);
    }
  }
  const int total = p.grid.count() * batch;
  const Stages<M> stage = stages<M>();
  Status st;
  if (lanes == 1) {
    st = run_blocks<M>(lane[0], total, 0, 1, stage, u, ex);
  } else {
    // Lane l: blocks l, l + lanes, ... on this thread alone.
    Status lane_status[kWinogradLanes];
    parallel_for(ex, lanes, 1, [&](int64_t begin, int64_t end) {
      for (int64_t l = begin; l < end; ++l)
        lane_status[l] = run_blocks<M>(lane[l], total, int(l), lanes, stage, u, serial_executor());
    });
    for (int l = 0; l < lanes && st.ok(); ++l) st = lane_status[l];
  }
  scratch.release(mark);
  return st;
}

Status bad_tile(int tile) {
  return Status::Error(StatusCode::kInvalidArgument, "winograd_conv3x3: tile %d is not 2 or 4", tile);
}

}  // namespace

bool winograd_conv3x3_applies(const Conv2dShape& s) {
  return s.kernel_h == 3 && s.kernel_w == 3 && s.stride_h == 1 && s.stride_w == 1 &&
         s.pad_h == 1 && s.pad_w == 1 && s.dilation_h == 1 && s.dilation_w == 1;
}

Status winograd_transform_weights(int tile, int in_c, int out_c, const float* weight,
                                  float* transformed, Executor& executor) {
  if (in_c < 1 || out_c < 1 || !weight || !transformed) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "winograd_transform_weights: bad channels %d -> %d or null pointer", in_c,
                         out_c);
  }
  if (tile == 2) {
    transform_weights<2>(in_c, out_c, weight, transformed, executor);
  } else if (tile == 4) {
    transform_weights<4>(in_c, out_c, weight, transformed, executor);
  } else {
    return bad_tile(tile);
  }
  return Status::Ok();
}

Status winograd_conv3x3_transformed(int tile, const Conv2dShape& s, int batch,
                                    const float* input, const float* transformed,
                                    const Conv2dEpilogue& epilogue, float* output, Arena& scratch,
                                    Executor& executor) {
  if (!winograd_conv3x3_applies(s) || s.in_c < 1 || s.out_c < 1 || s.in_h < 1 || s.in_w < 1 ||
      batch < 1 || !input || !transformed || !output) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "winograd_conv3x3: not a 3x3/s1/p1/d1 conv, bad shape or null pointer "
                         "(in %dx%dx%d, out_c %d, kernel %dx%d, stride %d, batch %d)",
                         s.in_c, s.in_h, s.in_w, s.out_c, s.kernel_h, s.kernel_w, s.stride_h, batch);
  }
  if (tile == 2) return run<2>(s, batch, input, transformed, epilogue, output, scratch, executor);
  if (tile == 4) return run<4>(s, batch, input, transformed, epilogue, output, scratch, executor);
  return bad_tile(tile);
}

Status winograd_conv3x3(int tile, const Conv2dShape& s, const float* input, const float* weight,
                        const Conv2dEpilogue& epilogue, float* output, Arena& scratch,
                        Executor& executor) {
  if (tile != 2 && tile != 4) return bad_tile(tile);
  if (!winograd_conv3x3_applies(s) || s.in_c < 1 || s.out_c < 1 || !weight) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "winograd_conv3x3: not a 3x3/s1/p1/d1 conv or null weight");
  }
  const std::size_t mark = scratch.mark();
  float* u = static_cast<float*>(scratch.alloc_bytes(
      winograd_detail::rounded(sizeof(float) * winograd_weight_floats(tile, s.in_c, s.out_c))));
  if (!u) {
    return Status::Error(StatusCode::kWorkspaceTooSmall, "winograd_conv3x3: needs %zu scratch bytes",
                         winograd_conv3x3_scratch_bytes(tile, s.in_c, s.out_c, s.in_h, s.in_w,
                                                        executor.threads()));
  }
  Status st = winograd_transform_weights(tile, s.in_c, s.out_c, weight, u, executor);
  if (st.ok()) {
    st = winograd_conv3x3_transformed(tile, s, 1, input, u, epilogue, output, scratch, executor);
  }
  scratch.release(mark);
  return st;
}

}  // namespace lwit
