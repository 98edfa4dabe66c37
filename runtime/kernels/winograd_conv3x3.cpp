#include "kernels/winograd_conv3x3.h"

namespace lwit {
namespace {

// Tiles transformed together: the transforms are written lane-wise so that the compiler
// vectorizes them across tiles (whatever vector width the build targets).
constexpr int kLanes = 16;
static_assert(kWinogradBlockTiles % kLanes == 0, "a block is whole lane groups");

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
  static void filter(const float* g, long gs, float* u, long us) {
    const float g0 = g[0], g1 = g[gs], g2 = g[2 * gs];
    u[0] = g0;
    u[us] = 0.5f * ((g0 + g2) + g1);
    u[2 * us] = 0.5f * ((g0 + g2) - g1);
    u[3 * us] = g2;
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
  static void filter(const float* g, long gs, float* u, long us) {
    const float g0 = g[0], g1 = g[gs], g2 = g[2 * gs];
    u[0] = 0.25f * g0;
    u[us] = (-1.0f / 6.0f) * ((g0 + g2) + g1);
    u[2 * us] = (-1.0f / 6.0f) * ((g0 + g2) - g1);
    u[3 * us] = (1.0f / 24.0f) * g0 + (1.0f / 12.0f) * g1 + (1.0f / 6.0f) * g2;
    u[4 * us] = (1.0f / 24.0f) * g0 - (1.0f / 12.0f) * g1 + (1.0f / 6.0f) * g2;
    u[5 * us] = g2;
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
  float* v;        // [alpha^2][in_c][kWinogradBlockTiles]
  float* m;        // [alpha^2][out_c][kWinogradBlockTiles]
  int t0, tiles;   // the block: global tiles [t0, t0 + tiles), tiles a multiple of kLanes
  int real_tiles;  // of which the first real_tiles exist
};

// V[xi][c][t - t0] = (B^T d B)[xi] for channel c and every tile of the block.
template <int M>
void input_transform_channel(const Problem& p, int c) {
  using T = Transforms<M>;
  constexpr int A = T::kAlpha;
  const int h = p.s.in_h, w = p.s.in_w;
  const long plane = long(h) * w;
  const long point_stride = long(p.s.in_c) * kWinogradBlockTiles;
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
    float* dst = p.v + long(c) * kWinogradBlockTiles + g;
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
  const long point_stride = long(p.s.out_c) * kWinogradBlockTiles;
  const Conv2dEpilogue& ep = *p.epilogue;
  const float bias = ep.bias ? ep.bias[o] : 0.0f;
  alignas(64) float mm[A * A * kLanes];
  alignas(64) float t[M * A * kLanes];
  alignas(64) float y[M * M * kLanes];
  for (int g = 0; g < p.tiles; g += kLanes) {
    const float* src = p.m + long(o) * kWinogradBlockTiles + g;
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

template <int M>
void transform_weights(int in_c, int out_c, const float* weight, float* u, Executor& ex) {
  using T = Transforms<M>;
  constexpr int A = T::kAlpha;
  const long point_stride = long(out_c) * in_c;
  parallel_for(ex, out_c, 1, [&](int64_t begin, int64_t end) {
    for (int64_t o = begin; o < end; ++o) {
      for (int c = 0; c < in_c; ++c) {
        const float* g = weight + (o * in_c + c) * 9;
        float gt[A * 3], r[A * A];
        for (int kx = 0; kx < 3; ++kx) T::filter(g + kx, 3, gt + kx, 3);    // G g: A x 3
        for (int i = 0; i < A; ++i) T::filter(gt + i * 3, 1, r + i * A, 1);  // (G g) G^T
        float* dst = u + o * in_c + c;
        for (int xi = 0; xi < A * A; ++xi) dst[xi * point_stride] = r[xi];
      }
    }
  });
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
  p.v = static_cast<float*>(scratch.alloc_bytes(
      winograd_detail::rounded(sizeof(float) * P * std::size_t(s.in_c) * kWinogradBlockTiles)));
  p.m = static_cast<float*>(scratch.alloc_bytes(
      winograd_detail::rounded(sizeof(float) * P * std::size_t(s.out_c) * kWinogradBlockTiles)));
  if (!p.v || !p.m) {
    scratch.release(mark);
    return Status::Error(StatusCode::kWorkspaceTooSmall, "winograd_conv3x3: needs %zu scratch bytes",
                         winograd_conv3x3_transformed_scratch_bytes(M, s.in_c, s.out_c));
  }
  // Blocks of equal size (whole lane groups), so the last one is not a sliver.
  const int total = p.grid.count() * batch;
  const int blocks = (total + kWinogradBlockTiles - 1) / kWinogradBlockTiles;
  int per_block = (total + blocks - 1) / blocks;
  per_block = (per_block + kLanes - 1) / kLanes * kLanes;
  const GemmEpilogue none;
  Status st;
  for (p.t0 = 0; p.t0 < total && st.ok(); p.t0 += per_block) {
    p.real_tiles = total - p.t0 < per_block ? total - p.t0 : per_block;
    p.tiles = (p.real_tiles + kLanes - 1) / kLanes * kLanes;
    parallel_for(ex, s.in_c, 1, [&](int64_t begin, int64_t end) {
      for (int64_t c = begin; c < end; ++c) input_transform_channel<M>(p, int(c));
    });
    for (int xi = 0; xi < P && st.ok(); ++xi) {
      st = gemm(s.out_c, p.tiles, s.in_c, u + long(xi) * s.out_c * s.in_c, s.in_c,
                p.v + long(xi) * s.in_c * kWinogradBlockTiles, kWinogradBlockTiles, false,
                p.m + long(xi) * s.out_c * kWinogradBlockTiles, kWinogradBlockTiles, none, scratch,
                ex);
    }
    if (!st.ok()) break;
    parallel_for(ex, s.out_c, 1, [&](int64_t begin, int64_t end) {
      for (int64_t o = begin; o < end; ++o) output_transform_channel<M>(p, int(o));
    });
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
                         winograd_conv3x3_scratch_bytes(tile, s.in_c, s.out_c));
  }
  Status st = winograd_transform_weights(tile, s.in_c, s.out_c, weight, u, executor);
  if (st.ok()) {
    st = winograd_conv3x3_transformed(tile, s, 1, input, u, epilogue, output, scratch, executor);
  }
  scratch.release(mark);
  return st;
}

}  // namespace lwit
