// What winograd_conv3x3() (kernels/winograd_conv3x3.h) hands to a compiled body of its
// transforms: the input transform (V = B^T d B, written into the GEMM panels), the output
// transform (y = A^T M A + epilogue) and the filter transform (U = G g G^T), for F(2,3) and
// F(4,3). One source (kernels/winograd_transforms.h), compiled as the plain body in
// winograd_conv3x3.cpp and once per vector ISA in kernels/simd/winograd_body.cpp, all
// with -ffp-contract=off, so every copy rounds alike; kernel_table() says which runs.
// Plain data only (no inline code shared with an ISA-flagged file).
#pragma once

#include <cstdint>

#include "kernels/conv2d.h"

namespace lwit {
namespace kernels {

// Where tile t of the whole problem (image, tile row, tile column, row-major) lies.
struct WinogradTileGrid {
  int tiles_y, tiles_x;
};

// One conv and the block of tiles being transformed.
struct WinogradProblem {
  Conv2dShape s;
  int batch;
  WinogradTileGrid grid;
  const float* input;
  const Conv2dEpilogue* epilogue;
  float* output;
  int block;       // tiles per block (winograd_block_tiles)
  float* v;        // alpha^2 planes of block_point_floats(in_c): [block / 32][in_c][32] (panels)
  float* m;        // alpha^2 planes of block_point_floats(out_c): [out_c][block]
  int t0, tiles;   // this block: global tiles [t0, t0 + tiles), whole GEMM panels
  int real_tiles;  // of which the first real_tiles exist
};

// Filters to transform: weight [out_c, in_c, 3, 3] -> u (winograd_weight_floats()).
struct WinogradWeightJob {
  int in_c, out_c;
  const float* weight;
  float* u;
};

struct WinogradBody {
  const char* name;
  // [0]: F(2,3), [1]: F(4,3). Items [begin, end): filters, input channels, output channels.
  void (*weights[2])(const WinogradWeightJob& job, int64_t begin, int64_t end);
  void (*input[2])(const WinogradProblem& p, int64_t begin, int64_t end);
  void (*output[2])(const WinogradProblem& p, int64_t begin, int64_t end);
};

extern const WinogradBody kWinogradBodyPlain;

}  // namespace kernels
}  // namespace lwit
