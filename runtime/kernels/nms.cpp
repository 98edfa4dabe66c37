#include "kernels/nms.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "kernels/kernel_table.h"
#include "kernels/nms_body.h"

// torchvision's kernels are built without FMA contraction; so is this, to round alike.
// (Built with -ffp-contract=off: runtime/CMakeLists.txt.)

namespace lwit {
namespace {

// torch's KeyValueCompDesc / topk comparator: NaN sorts first, then larger scores.
bool score_before(const ScoredIndex& a, const ScoredIndex& b) {
  return (std::isnan(a.score) && !std::isnan(b.score)) || (a.score > b.score);
}

// Up to this many boxes batched_nms uses the coordinate trick (torchvision: numel <= 4000).
constexpr int64_t kCoordinateTrickMaxBoxes = 1000;

}  // namespace

void make_scored_indices(const float* scores, int64_t n, ScoredIndex* items) {
  for (int64_t i = 0; i < n; ++i) items[i] = ScoredIndex{scores[i], i};
}

void sort_by_score_descending(ScoredIndex* items, int64_t n) {
  std::sort(items, items + n, score_before);
}

void stable_sort_by_score_descending(ScoredIndex* items, int64_t n) {
  std::sort(items, items + n, [](const ScoredIndex& a, const ScoredIndex& b) {
    if (score_before(a, b)) return true;
    if (score_before(b, a)) return false;
    return a.index < b.index;
  });
}

void top_k_by_score(ScoredIndex* items, int64_t n, int64_t k) {
  // TopKImpl.h (torch 1.13): partial_sort when k * 64 <= n, else nth_element and a sort of
  // the first k - 1 (the k-th is already in place).
  if (k * 64 <= n) {
    std::partial_sort(items, items + k, items + n, score_before);
  } else {
    std::nth_element(items, items + k - 1, items + n, score_before);
    std::sort(items, items + k - 1, score_before);
  }
}

namespace {

#include "kernels/nms_suppress.h"

// The largest float t with double(t) <= threshold: for every float x, x > t exactly when
// double(x) > threshold (torchvision's comparison), NaN threshold included (both false).
float float_threshold(double threshold) {
  float t = float(threshold);
  if (double(t) > threshold) t = std::nextafter(t, -std::numeric_limits<float>::infinity());
  return t;
}

}  // namespace

namespace kernels {
const NmsBody kNmsBodyPlain = {"plain", &suppress_after};
}  // namespace kernels

int64_t nms(const float (*boxes)[4], const float* scores, int64_t n, double iou_threshold,
            Arena& scratch, int64_t* keep) {
  if (n <= 0) return 0;
  const std::size_t mark = scratch.mark();
  ScoredIndex* order = scratch.alloc<ScoredIndex>(n);
  kernels::NmsBoxes sorted;
  sorted.x1 = scratch.alloc<float>(n);
  sorted.y1 = scratch.alloc<float>(n);
  sorted.x2 = scratch.alloc<float>(n);
  sorted.y2 = scratch.alloc<float>(n);
  sorted.area = scratch.alloc<float>(n);
  sorted.suppressed = scratch.alloc<uint8_t>(n);
  if (scratch.failed()) {
    scratch.release(mark);
    return -1;
  }
  make_scored_indices(scores, n, order);
  stable_sort_by_score_descending(order, n);
  for (int64_t o = 0; o < n; ++o) {
    const float* box = boxes[order[o].index];
    sorted.x1[o] = box[0];
    sorted.y1[o] = box[1];
    sorted.x2[o] = box[2];
    sorted.y2[o] = box[3];
    sorted.area[o] = (box[2] - box[0]) * (box[3] - box[1]);
    sorted.suppressed[o] = 0;
  }
  const auto suppress = kernels::kernel_table().nms->suppress_after;
  const float threshold = float_threshold(iou_threshold);
  int64_t kept = 0;
  for (int64_t o = 0; o < n; ++o) {
    if (sorted.suppressed[o]) continue;
    keep[kept++] = order[o].index;
    suppress(sorted, o, n, threshold);
  }
  scratch.release(mark);
  return kept;
}

namespace {

int64_t batched_nms_coordinate_trick(const float (*boxes)[4], const float* scores,
                                     const int32_t* groups, int64_t n, double iou_threshold,
                                     Arena& scratch, int64_t* keep) {
  float max_coordinate = boxes[0][0];
  for (int64_t i = 0; i < n; ++i) {
    for (int c = 0; c < 4; ++c) max_coordinate = std::max(max_coordinate, boxes[i][c]);
  }
  const std::size_t mark = scratch.mark();
  float(*shifted)[4] = reinterpret_cast<float(*)[4]>(scratch.alloc<float>(4 * n));
  if (shifted == nullptr) return -1;
  for (int64_t i = 0; i < n; ++i) {
    const float offset = float(groups[i]) * (max_coordinate + 1.0f);
    for (int c = 0; c < 4; ++c) shifted[i][c] = boxes[i][c] + offset;
  }
  const int64_t kept = nms(shifted, scores, n, iou_threshold, scratch, keep);
  scratch.release(mark);
  return kept;
}

int64_t batched_nms_per_group(const float (*boxes)[4], const float* scores,
                              const int32_t* groups, int64_t n, double iou_threshold,
                              Arena& scratch, int64_t* keep) {
  const std::size_t mark = scratch.mark();
  int32_t max_group = 0;
  for (int64_t i = 0; i < n; ++i) max_group = std::max(max_group, groups[i]);
  const int64_t group_count = int64_t(max_group) + 1;
  // Boxes bucketed by group, each bucket in increasing index order (torch.where order).
  int64_t* bucket_start = scratch.alloc<int64_t>(group_count + 1);
  int64_t* fill = scratch.alloc<int64_t>(group_count + 1);
  int64_t* members = scratch.alloc<int64_t>(n);
  float(*group_boxes)[4] = reinterpret_cast<float(*)[4]>(scratch.alloc<float>(4 * n));
  float* group_scores = scratch.alloc<float>(n);
  int64_t* group_keep = scratch.alloc<int64_t>(n);
  uint8_t* kept_flag = scratch.alloc<uint8_t>(n);
  ScoredIndex* by_score = scratch.alloc<ScoredIndex>(n);
  if (scratch.failed()) {
    scratch.release(mark);
    return -1;
  }
  for (int64_t g = 0; g <= group_count; ++g) bucket_start[g] = 0;
  for (int64_t i = 0; i < n; ++i) ++bucket_start[groups[i] + 1];
  for (int64_t g = 0; g < group_count; ++g) bucket_start[g + 1] += bucket_start[g];
  for (int64_t g = 0; g <= group_count; ++g) fill[g] = bucket_start[g];
  for (int64_t i = 0; i < n; ++i) members[fill[groups[i]]++] = i;
  for (int64_t i = 0; i < n; ++i) kept_flag[i] = 0;

  for (int64_t g = 0; g < group_count; ++g) {
    const int64_t begin = bucket_start[g], count = bucket_start[g + 1] - begin;
    if (count == 0) continue;
    for (int64_t m = 0; m < count; ++m) {
      const int64_t i = members[begin + m];
      for (int c = 0; c < 4; ++c) group_boxes[m][c] = boxes[i][c];
      group_scores[m] = scores[i];
    }
    const int64_t kept = nms(group_boxes, group_scores, count, iou_threshold, scratch, group_keep);
    if (kept < 0) {
      scratch.release(mark);
      return -1;
    }
    for (int64_t k = 0; k < kept; ++k) kept_flag[members[begin + group_keep[k]]] = 1;
  }
  // keep_indices = where(keep_mask); then sorted by score (torch.sort, descending).
  int64_t kept_total = 0;
  for (int64_t i = 0; i < n; ++i) {
    if (kept_flag[i]) by_score[kept_total++] = ScoredIndex{scores[i], i};
  }
  // torch sorts scores[keep_indices] and maps positions back; sorting the pairs
  // (score, original index) in that same sequence permutes identically.
  sort_by_score_descending(by_score, kept_total);
  for (int64_t k = 0; k < kept_total; ++k) keep[k] = by_score[k].index;
  scratch.release(mark);
  return kept_total;
}

}  // namespace

int64_t batched_nms(const float (*boxes)[4], const float* scores, const int32_t* groups,
                    int64_t n, double iou_threshold, Arena& scratch, int64_t* keep) {
  if (n <= 0) return 0;
  for (int64_t i = 0; i < n; ++i) {
    if (groups[i] < 0) return -1;
  }
  if (n <= kCoordinateTrickMaxBoxes) {
    return batched_nms_coordinate_trick(boxes, scores, groups, n, iou_threshold, scratch, keep);
  }
  return batched_nms_per_group(boxes, scores, groups, n, iou_threshold, scratch, keep);
}

}  // namespace lwit
