// The arena of the int8 trunk (fp32 image -> u8 pyramid), as a stage_plan table in the
// order run_int8_trunk takes the buffers: step 0 the pyramid (kept) and C2..C5 (u8 codes,
// until the FPN has run); step 1 the stem; step 2 the bottlenecks; step 3 the FPN. A layer
// that adds a residual writes its int32 accumulators to `acc` first (int8_ops.h); every
// int8 convolution takes kInt8GemmBlockBytes of scratch.
#pragma once

#include <cstddef>
#include <cstdint>

#include "core/stage_plan.h"
#include "detector/trunk_plan.h"
#include "kernels/int8/int8_gemm.h"

namespace lwit {
namespace int8_trunk_plan {

using stage_plan::kKept;
using stage_plan::Row;
using trunk_plan::kS16;
using trunk_plan::kS32;
using trunk_plan::kS4;
using trunk_plan::kS64;
using trunk_plan::kS8;
using trunk_plan::kStem;

constexpr std::size_t kScratch = kInt8GemmBlockBytes;
constexpr std::size_t kAccBytes = 256 * kS4 * kS4 * sizeof(int32_t);  // the largest: layer1's conv3, FPN inner 0

constexpr Row kRows[] = {
    // step 0: the pyramid (P2..P6, kept), C2..C5
    {256 * kS4 * kS4, 0, kKept}, {256 * kS8 * kS8, 0, kKept}, {256 * kS16 * kS16, 0, kKept},
    {256 * kS32 * kS32, 0, kKept}, {256 * kS64 * kS64, 0, kKept},
    {256 * kS4 * kS4, 0, 3}, {512 * kS8 * kS8, 0, 3}, {1024 * kS16 * kS16, 0, 3}, {2048 * kS32 * kS32, 0, 3},
    // step 1, the stem: pooled (read by layer1.0), conv1 out, the image's codes, conv1's scratch
    {64 * kS4 * kS4, 1, 2}, {64 * kStem * kStem, 1, 1}, {3 * kPad * kPad, 1, 1}, {kScratch, 1, 1},
    // step 2, the bottlenecks: two block outputs (the second also block 0's downsample),
    // conv1 out (largest: layer2.0, 128 x S4^2 before its stride), conv2 out, acc, scratch
    {256 * kS4 * kS4, 2, 2}, {256 * kS4 * kS4, 2, 2}, {128 * kS4 * kS4, 2, 2}, {64 * kS4 * kS4, 2, 2},
    {kAccBytes, 2, 2}, {kScratch, 2, 2},
    // step 3, the FPN: the four merged maps (laterals), acc, scratch
    {256 * kS4 * kS4, 3, 3}, {256 * kS8 * kS8, 3, 3}, {256 * kS16 * kS16, 3, 3}, {256 * kS32 * kS32, 3, 3},
    {kAccBytes, 3, 3}, {kScratch, 3, 3},
};
static_assert(stage_plan::stacked(kRows), "the int8 trunk takes its buffers as a stack");

}  // namespace int8_trunk_plan

// Bytes of the arena run_int8_trunk() needs free (from a kAlignment-aligned position), and
// the pyramid's, which stay allocated.
constexpr std::size_t kInt8TrunkArenaBytes = stage_plan::peak(int8_trunk_plan::kRows);
constexpr std::size_t kInt8PyramidBytes = stage_plan::kept(int8_trunk_plan::kRows);
static_assert(kInt8TrunkArenaBytes <= kTrunkArenaBytes, "the int8 trunk fits in the fp32 trunk's workspace");

}  // namespace lwit
