// Score ordering and non-maximum suppression with torchvision 0.14's CPU semantics
// (torch 1.13): the detector's RPN and box post-processing depend on the exact order
// these produce, ties included.
//
// Ties: torch sorts/top-ks (score, index) pairs with std::sort / std::nth_element and a
// comparator that looks at the score only (not stable). Doing the same here with the
// same standard library (libstdc++) reproduces torch's order exactly, ties included;
// another standard library still gives a valid descending order, with ties in its own
// order. Never allocates (std::sort/nth_element work in place), never throws.
#pragma once

#include <cstddef>
#include <cstdint>

#include "core/arena.h"
#include "lwit/status.h"

namespace lwit {

// The element torch sorts: a score and the position it came from.
struct ScoredIndex {
  float score;
  int64_t index;
};

// torch.sort(scores, descending=True) (not stable): sorts items in place, NaN first.
void sort_by_score_descending(ScoredIndex* items, int64_t n);

// torch.sort(scores, stable=True, descending=True): ties keep increasing index order.
// (A total order on (score, index), so no merge buffer is needed.)
void stable_sort_by_score_descending(ScoredIndex* items, int64_t n);

// torch.topk(scores, k, largest=True, sorted=True): the k best in items[0..k), sorted.
// 1 <= k <= n. items[k..n) are left in an unspecified order.
void top_k_by_score(ScoredIndex* items, int64_t n, int64_t k);

// Fills items[i] = {scores[i], i}.
void make_scored_indices(const float* scores, int64_t n, ScoredIndex* items);

// Scratch bytes nms() takes from the arena for n boxes (released before it returns).
constexpr std::size_t nms_scratch_bytes(int64_t n) {
  return (sizeof(ScoredIndex) + 5 * sizeof(float) + 1) * std::size_t(n) + 7 * kAlignment;
}

// torchvision.ops.nms: boxes [n][4] (x1, y1, x2, y2), scores [n]. Visits the boxes by
// decreasing score, ties by increasing index (its CPU kernel sorts stably). Writes the kept
// indices in that order to keep[0..count) and returns count (0 when n == 0).
// A box is dropped when its IoU (float, no +1) with a kept higher-scoring box is
// > iou_threshold (compared in double, as torchvision). -1 if the arena is too small.
int64_t nms(const float (*boxes)[4], const float* scores, int64_t n, double iou_threshold,
            Arena& scratch, int64_t* keep);

// Scratch bytes batched_nms() takes for n boxes in groups 0..group_count-1. The per-group
// path needs the most: bucket tables, per-group copies, kept flags, the final sort and
// one nms(); the coordinate trick needs offset boxes and one nms().
constexpr std::size_t batched_nms_scratch_bytes(int64_t n, int32_t group_count) {
  return 2 * sizeof(int64_t) * (std::size_t(group_count) + 1) +
         (sizeof(int64_t) + 4 * sizeof(float) + sizeof(float) + sizeof(int64_t) + 1 +
          sizeof(ScoredIndex)) * std::size_t(n) +
         8 * kAlignment + nms_scratch_bytes(n);
}

// torchvision.ops.batched_nms: NMS independently per group (groups[i] >= 0), result by
// decreasing score. Like torchvision on CPU it takes one of two paths, which round
// differently: up to 1000 boxes, one nms() over boxes offset by group * (max + 1)
// ("coordinate trick"); above, one nms() per group and a final sort by score.
// Returns the count, or -1 if the arena is too small or a group is negative.
int64_t batched_nms(const float (*boxes)[4], const float* scores, const int32_t* groups,
                    int64_t n, double iou_threshold, Arena& scratch, int64_t* keep);

}  // namespace lwit
