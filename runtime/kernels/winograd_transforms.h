// The one source of the Winograd transforms (kernels/winograd_body.h): included by
// winograd_conv3x3.cpp (the plain body) and by kernels/simd/winograd_body.cpp (compiled once
// per vector ISA), inside each one's anonymous namespace so that every copy is its own,
// compiled with its own flags; all with -ffp-contract=off, so every copy rounds alike.
// Written lane-wise over kLanes tiles (or filters) so that the compiler vectorises them for
// each target. Needs kernels/winograd_body.h, kernels/winograd_conv3x3.h, kernels/gemm.h.
// No include guard on purpose: one inclusion per translation unit.

using Problem = lwit::kernels::WinogradProblem;
using WeightJob = lwit::kernels::WinogradWeightJob;

// Tiles transformed together: the transforms are written lane-wise so that the compiler
// vectorizes them across tiles (whatever vector width the build targets).
constexpr int kLanes = 16;
static_assert(kGemmPanel % kLanes == 0, "a GEMM panel is whole lane groups");
using lwit::winograd_detail::block_point_floats;
using lwit::winograd_detail::weight_point_floats;
using lwit::kGemmPanel;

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

// Tiles of one image.
inline int grid_count(const lwit::kernels::WinogradTileGrid& g) { return g.tiles_y * g.tiles_x; }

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
      const int image = tile / grid_count(p.grid), in_image = tile % grid_count(p.grid);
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
      const int image = tile / grid_count(p.grid), in_image = tile % grid_count(p.grid);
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

// The body of this unit (F(2,3), F(4,3)).
constexpr lwit::kernels::WinogradBody winograd_body(const char* name) {
  return lwit::kernels::WinogradBody{
      name, {&weight_filters<2>, &weight_filters<4>}, {&input_channels<2>, &input_channels<4>},
      {&output_channels<2>, &output_channels<4>}};
}
