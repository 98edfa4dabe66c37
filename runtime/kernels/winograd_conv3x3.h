// Winograd F(m x m, 3 x 3) convolution for 3x3, stride 1, pad 1, dilation 1 layers (the
// FPN layer convs, the RPN head conv, the mask head, ResNet bottleneck conv2s), with
// conv2d()'s calling shape and epilogue:
//
//   out[o, y, x] = relu?( sum_{c, ky, kx} W[o, c, ky, kx] * in[c, y - 1 + ky, x - 1 + kx]
//                         + bias[o] + residual[o, y, x] )
//
// The image is cut into m x m output tiles (alpha = m + 2 input tiles, overlapping by 2).
// Per tile and channel, V = B^T d B; per filter, U = G g G^T (alpha x alpha each); then
// for each of the alpha^2 transform points xi one GEMM  M[xi] = U[xi] (O x C) . V[xi]
// (C x tiles) on the project's gemm (gemm_prepacked_b: V is written straight into the
// panels the GEMM bodies read, so nothing is copied; every ISA body); then y = A^T M A per
// tile, + bias, + residual, ReLU. m = 2 (F(2,3): 16 GEMMs, 2.25x fewer multiplies than direct) or
// m = 4 (F(4,3): 36 GEMMs, 4x fewer; larger rounding error: see the tests).
//
// Numerics: not those of conv2d (the sum is reassociated through the transforms), but
// deterministic: every output is computed by the same operations in the same order
// whatever the executor, thread count or GEMM body (the transforms are plain C++, compiled
// once more per x86 body's vector width with FMA contraction off, so every copy rounds
// alike; the GEMMs are bit-identical across bodies), so results are bit-identical for any
// thread count and body.
//
// Tiles are processed at most kWinogradBlockTiles at a time, so the scratch is bounded
// (winograd_*_scratch_bytes(), exact: the worst case over the arena's alignment; at most
// the value for a large image). No scratch for the GEMMs. Never allocates on the heap,
// never throws.
//
// Threads: with an executor of >= 2 threads and >= 2 blocks, up to kWinogradLanes lanes
// each take whole blocks (block b to lane b % lanes: fixed, whatever the timing) through
// the input transform, every point's GEMM and the output transform on the serial
// executor, from the lane's own scratch: one parallel_for per conv instead of 2 + alpha^2
// barriers per block. The blocks are the same for any thread count, and a block's values
// do not depend on who computes it, so results stay bit-identical. Otherwise (1 thread or
// one block) each stage of a block is split over the executor: the transforms by channels,
// the GEMMs by points (a static chunk of the alpha^2 points per thread, one barrier).
#pragma once

#include <cstddef>

#include "core/arena.h"
#include "kernels/conv2d.h"
#include "kernels/gemm.h"
#include "lwit/executor.h"
#include "lwit/sizes.h"
#include "lwit/status.h"

namespace lwit {

// Output tile side m: 2 or 4.
constexpr int kWinogradTileF2 = 2;
constexpr int kWinogradTileF4 = 4;
// Most tiles per block of the transform-domain GEMMs.
constexpr int kWinogradBlockTiles = 64;
// Most lanes (threads taking whole blocks, each with its own block scratch).
constexpr int kWinogradLanes = 2;

constexpr int winograd_points(int tile) { return (tile + 2) * (tile + 2); }

// Tiles per block for `batch` images of h x w: the tiles split into equal blocks of at most
// kWinogradBlockTiles, each rounded up to whole GEMM panels (so a small image takes a
// small block).
constexpr int winograd_block_tiles(int tile, int h, int w, int batch) {
  const long total = long((h + tile - 1) / tile) * ((w + tile - 1) / tile) * batch;
  const long blocks = (total + kWinogradBlockTiles - 1) / kWinogradBlockTiles;
  const long per_block = blocks > 0 ? (total + blocks - 1) / blocks : 1;
  return int((per_block + kGemmPanel - 1) / kGemmPanel * kGemmPanel);
}

// Blocks of winograd_block_tiles() tiles covering the tiles of `batch` images of h x w.
constexpr int winograd_blocks(int tile, int h, int w, int batch) {
  const long total = long((h + tile - 1) / tile) * ((w + tile - 1) / tile) * batch;
  const long per_block = winograd_block_tiles(tile, h, w, batch);
  return int((total + per_block - 1) / per_block);
}

// Lanes a conv of `blocks` blocks runs in on an executor of `threads` threads.
constexpr int winograd_lanes(int blocks, int threads) {
  return threads < 2 || blocks < 2 ? 1 : blocks < kWinogradLanes ? blocks : kWinogradLanes;
}

namespace winograd_detail {
constexpr std::size_t rounded(std::size_t bytes) {
  return (bytes + kAlignment - 1) / kAlignment * kAlignment;
}
// Floats between the planes of consecutive transform points beyond their size: the planes
// are otherwise a power of two apart (for power-of-two channel counts), and the transforms, which
// touch every point of a tile at once, would map them all to one cache set.
constexpr std::size_t kPointPad = 16;
constexpr std::size_t weight_point_floats(int in_c, int out_c) {
  return std::size_t(in_c) * out_c + kPointPad;
}
constexpr std::size_t block_point_floats(int channels, int block_tiles) {
  return std::size_t(channels) * block_tiles + kPointPad;
}
// The transform-domain input and output of one block of tiles.
constexpr std::size_t block_bytes(int tile, int in_c, int out_c, int block_tiles) {
  return rounded(sizeof(float) * winograd_points(tile) * block_point_floats(in_c, block_tiles)) +
         rounded(sizeof(float) * winograd_points(tile) * block_point_floats(out_c, block_tiles));
}
}  // namespace winograd_detail

// True for the layers this kernel computes: 3x3, stride 1, pad 1, dilation 1.
bool winograd_conv3x3_applies(const Conv2dShape& shape);

// Floats of transformed weights: alpha^2 planes [out_c][in_c], each followed by
// winograd_detail::kPointPad unused floats.
constexpr std::size_t winograd_weight_floats(int tile, int in_c, int out_c) {
  return std::size_t(winograd_points(tile)) * winograd_detail::weight_point_floats(in_c, out_c);
}

// U = G g G^T of every filter: weight [out_c, in_c, 3, 3] -> transformed
// [winograd_weight_floats()]. Deterministic (one filter per work item).
Status winograd_transform_weights(int tile, int in_c, int out_c, const float* weight,
                                  float* transformed, Executor& executor);

// Scratch bytes of winograd_conv3x3_transformed() for `batch` images of in_h x in_w on an
// executor of at most `threads` threads: one block's transform-domain input and output per
// lane.
constexpr std::size_t winograd_conv3x3_transformed_scratch_bytes(int tile, int in_c, int out_c,
                                                                 int in_h, int in_w, int batch = 1,
                                                                 int threads = kWinogradLanes) {
  return (kAlignment - 1) +
         std::size_t(winograd_lanes(winograd_blocks(tile, in_h, in_w, batch), threads)) *
             winograd_detail::block_bytes(tile, in_c, out_c, winograd_block_tiles(tile, in_h, in_w, batch));
}

// The same for any image size and batch (the most a block takes, per lane).
constexpr std::size_t winograd_conv3x3_any_transformed_scratch_bytes(int tile, int in_c, int out_c,
                                                                     int threads = kWinogradLanes) {
  return (kAlignment - 1) + std::size_t(winograd_lanes(kWinogradLanes, threads)) *
                                winograd_detail::block_bytes(tile, in_c, out_c, kWinogradBlockTiles);
}
constexpr std::size_t winograd_conv3x3_transformed_scratch_bytes(int tile, int in_c, int out_c) {
  return winograd_conv3x3_any_transformed_scratch_bytes(tile, in_c, out_c);
}

// Scratch bytes of winograd_conv3x3() (transformed weights + the above) for an in_h x in_w
// image on an executor of at most `threads` threads.
constexpr std::size_t winograd_conv3x3_scratch_bytes(int tile, int in_c, int out_c, int in_h,
                                                     int in_w, int threads = kWinogradLanes) {
  return winograd_detail::rounded(sizeof(float) * winograd_weight_floats(tile, in_c, out_c)) +
         winograd_conv3x3_transformed_scratch_bytes(tile, in_c, out_c, in_h, in_w, 1, threads);
}

// The same for any image size.
constexpr std::size_t winograd_conv3x3_scratch_bytes(int tile, int in_c, int out_c) {
  return winograd_detail::rounded(sizeof(float) * winograd_weight_floats(tile, in_c, out_c)) +
         winograd_conv3x3_any_transformed_scratch_bytes(tile, in_c, out_c);
}

// With weights already transformed (winograd_transform_weights): `batch` images of the same
// shape, input [batch][in_c][H][W], residual/output [batch][out_c][H][W] (contiguous), so
// that small images (the mask head's 14x14 RoIs) share the GEMMs' columns.
// output must not alias input, weights, bias or residual.
// Errors: kInvalidArgument (not 3x3/s1/p1/d1, bad tile, null pointer), kWorkspaceTooSmall.
Status winograd_conv3x3_transformed(int tile, const Conv2dShape& shape, int batch,
                                    const float* input, const float* transformed,
                                    const Conv2dEpilogue& epilogue, float* output, Arena& scratch,
                                    Executor& executor);

// conv2d()'s interface: weight [out_c, in_c, 3, 3] as PyTorch stores it, transformed into
// the scratch on every call.
Status winograd_conv3x3(int tile, const Conv2dShape& shape, const float* input,
                        const float* weight, const Conv2dEpilogue& epilogue, float* output,
                        Arena& scratch, Executor& executor);

}  // namespace lwit
