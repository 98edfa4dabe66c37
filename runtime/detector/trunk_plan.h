// The exact arena bytes of the trunk (preprocessed image -> pyramid), for the detector's
// workspace constant. Derived from the shapes of resnet50 + FPN at kPad x kPad; every
// buffer is rounded up to kAlignment as Arena::alloc does.
#pragma once

#include <cstddef>

#include "kernels/conv2d.h"
#include "kernels/winograd_conv3x3.h"
#include "lwit/sizes.h"

namespace lwit {
namespace trunk_plan {

constexpr std::size_t buffer(std::size_t floats) {
  return (floats * sizeof(float) + kAlignment - 1) / kAlignment * kAlignment;
}
constexpr std::size_t max2(std::size_t a, std::size_t b) { return a > b ? a : b; }

constexpr std::size_t kStem = kPad / 2;    // conv1 output side (160)
constexpr std::size_t kS4 = kPad / 4;      // C2 side (80)
constexpr std::size_t kS8 = kPad / 8;      // 40
constexpr std::size_t kS16 = kPad / 16;    // 20
constexpr std::size_t kS32 = kPad / 32;    // 10
constexpr std::size_t kS64 = (kS32 - 1) / 2 + 1;  // 'pool' level (5)

// C2..C5: kept until the FPN has run.
constexpr std::size_t kBackboneOutputs = buffer(256 * kS4 * kS4) + buffer(512 * kS8 * kS8) +
                                         buffer(1024 * kS16 * kS16) + buffer(2048 * kS32 * kS32);
// Stem: pooled [64, S4, S4] + conv1 output [64, S2, S2] (released after the pool).
constexpr std::size_t kStemTemps = buffer(64 * kS4 * kS4) + buffer(64 * kStem * kStem);
// Bottlenecks: pooled stem, two block outputs (ping-pong, largest = layer1's 256 x S4^2; the
// second also holds block 0's downsample output), conv1 out (largest: layer2 block 0,
// 128 x S4^2 before the stride), conv2 out (64 x S4^2).
constexpr std::size_t kBlockTemps = buffer(64 * kS4 * kS4) + 2 * buffer(256 * kS4 * kS4) +
                                    buffer(128 * kS4 * kS4) + buffer(64 * kS4 * kS4);
// Conv scratch: im2col's, or Winograd F(4,3)'s for the stride-1 conv2s at most
// kBackboneWinogradMaxWidth wide (backbone.cpp): layer1 (64 at S4), layer2 (128 at S8),
// layer3 (256 at S16).
constexpr int kBackboneWinogradMaxWidth = 256;
constexpr std::size_t conv2_winograd_scratch(int width, std::size_t side) {
  return width <= kBackboneWinogradMaxWidth
             ? winograd_conv3x3_scratch_bytes(kWinogradTileF4, width, width, int(side), int(side))
             : 0;
}
constexpr std::size_t kBackboneConvScratch =
    max2(conv2d_scratch_bytes(), max2(conv2_winograd_scratch(64, kS4),
                                      max2(conv2_winograd_scratch(128, kS8), conv2_winograd_scratch(256, kS16))));
constexpr std::size_t kBackboneTemps = max2(kStemTemps, kBlockTemps) + kBackboneConvScratch;
constexpr std::size_t kBackboneArenaBytes = kBackboneOutputs + kBackboneTemps;

// FPN: the pyramid itself (kept), and one lateral buffer per level (released).
constexpr std::size_t kFpnOutputBytes = buffer(256 * kS4 * kS4) + buffer(256 * kS8 * kS8) +
                                        buffer(256 * kS16 * kS16) + buffer(256 * kS32 * kS32) +
                                        buffer(256 * kS64 * kS64);
// The layer blocks of the kFpnWinogradLevels finest levels run Winograd F(4,3) (fpn.cpp).
constexpr int kFpnWinogradLevels = 3;
constexpr std::size_t fpn_winograd_scratch(int level, std::size_t side) {
  return level < kFpnWinogradLevels
             ? winograd_conv3x3_scratch_bytes(kWinogradTileF4, 256, 256, int(side), int(side))
             : 0;
}
constexpr std::size_t kFpnConvScratch =
    max2(max2(conv2d_scratch_bytes(), fpn_winograd_scratch(0, kS4)),
         max2(max2(fpn_winograd_scratch(1, kS8), fpn_winograd_scratch(2, kS16)), fpn_winograd_scratch(3, kS32)));
constexpr std::size_t kFpnTemps = buffer(256 * kS4 * kS4) + buffer(256 * kS8 * kS8) +
                                  buffer(256 * kS16 * kS16) + buffer(256 * kS32 * kS32) +
                                  kFpnConvScratch;

// run_trunk from a kAlignment-aligned position: pyramid, then C2..C5, then max(backbone
// temporaries, FPN temporaries).
constexpr std::size_t kTrunkArenaBytes = kFpnOutputBytes + kBackboneOutputs + max2(kBackboneTemps, kFpnTemps);

}  // namespace trunk_plan

// Bytes of the arena run_trunk() needs free; kFpnOutputBytes of them stay allocated.
constexpr std::size_t kTrunkArenaBytes = trunk_plan::kTrunkArenaBytes;
constexpr std::size_t kFpnOutputBytes = trunk_plan::kFpnOutputBytes;
constexpr std::size_t kBackboneArenaBytes = trunk_plan::kBackboneArenaBytes;

}  // namespace lwit
