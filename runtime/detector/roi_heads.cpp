#include "detector/roi_heads.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>

// The level mapping must round as torch's float32 ops do (no FMA contraction).
// (Built with -ffp-contract=off: runtime/CMakeLists.txt.)

namespace lwit {

Status bind_linear(const ModelFile& model, const char* prefix, int out, int in, LinearWeights* w) {
  char name[96];
  TensorView view;
  std::snprintf(name, sizeof(name), "%s.weight", prefix);
  LWIT_RETURN_IF_ERROR(
      model.require(name, DType::kF32, {uint32_t(out), uint32_t(in)}, &view, kLayoutFcPanels));
  w->weight = view.f32();
  std::snprintf(name, sizeof(name), "%s.bias", prefix);
  LWIT_RETURN_IF_ERROR(model.require(name, DType::kF32, {uint32_t(out)}, &view));
  w->bias = view.f32();
  w->out = out;
  w->in = in;
  return Status::Ok();
}

Status bind_box_head(const ModelFile& model, BoxHeadWeights* out) {
  LWIT_RETURN_IF_ERROR(
      bind_linear(model, "detector.roi_heads.box_head.fc6", kF, kBoxHeadInputs, &out->fc6));
  LWIT_RETURN_IF_ERROR(bind_linear(model, "detector.roi_heads.box_head.fc7", kF, kF, &out->fc7));
  LWIT_RETURN_IF_ERROR(
      bind_linear(model, "detector.roi_heads.box_predictor.cls_score", kC, kF, &out->cls_score));
  return bind_linear(model, "detector.roi_heads.box_predictor.bbox_pred", 4 * kC, kF,
                     &out->bbox_pred);
}

int roi_pyramid_level(const float box[4]) {
  // floor(4 + log2(sqrt(area) / 224) + 1e-6), clamped to 2..5, minus 2; float32 throughout.
  const float area = (box[2] - box[0]) * (box[3] - box[1]);
  const float s = std::sqrt(area);
  const float level = std::floor((4.0f + std::log2(s / 224.0f)) + 1e-6f);
  // torch.clamp then .to(int64): NaN (a degenerate box) has no defined level; use the lowest.
  if (!(level >= 2.0f)) return 0;
  if (level >= 5.0f) return 3;
  return int(level) - 2;
}

namespace {

// Spatial scale of level l: 2^-round(log2(size / 300)), i.e. 1/4, 1/8, 1/16, 1/32.
float level_scale(int level) { return 1.0f / float(4 << level); }

}  // namespace

namespace {

// A box of a block and where it comes in the block's visiting order.
struct RoiVisit {
  uint32_t key;
  int index;
};
constexpr int kRoiVisitBlock = 512;

// Key: the level, then the Z-order (Morton) code of the box centre's cell of 8 x 8 feature
// pixels at that level (4095 cells a side at most; NaN or negative -> cell 0).
uint32_t visit_key(const float box[4]) {
  const int level = roi_pyramid_level(box);
  const float cell = 8.0f * float(4 << level);
  uint32_t code = 0;
  for (int axis = 0; axis < 2; ++axis) {
    const float v = (box[axis] + box[axis + 2]) * 0.5f / cell;
    const uint32_t c = v >= 4095.0f ? 4095u : v >= 0.0f ? uint32_t(v) : 0u;
    for (int bit = 0; bit < 12; ++bit) code |= ((c >> bit) & 1u) << (2 * bit + axis);
  }
  return uint32_t(level) << 24 | code;
}

void visiting_order(const float (*boxes)[4], int n, RoiVisit* order) {
  for (int i = 0; i < n; ++i) order[i] = RoiVisit{visit_key(boxes[i]), i};
  std::sort(order, order + n, [](const RoiVisit& a, const RoiVisit& b) {
    return a.key != b.key ? a.key < b.key : a.index < b.index;
  });
}

// RoIAlign of boxes[0..n) over levels given CHW (hwc == nullptr) or channels-last.
Status roi_align_boxes(const FpnFeatures& features, const ChannelsLastPyramid* hwc, const float (*boxes)[4],
                       int n, int pooled, float* out, Arena& arena, Executor& executor) {
  if (n <= 0) return Status::Ok();
  for (int l = 0; l < kRoiLevels; ++l) {
    if (features.level[l] == nullptr || features.height[l] != fpn_level_size(l) ||
        features.width[l] != fpn_level_size(l) || (hwc != nullptr && hwc->level[l] == nullptr)) {
      return Status::Error(StatusCode::kInvalidArgument, "roi_align: pyramid level %d missing or mis-sized", l);
    }
  }
  // One sample table per range of boxes; the ranges are fixed by the table count, not the
  // thread count's scheduling, and each box is computed alone: results do not depend on it.
  int tables = executor.threads();
  if (tables > int(roi_heads_plan::kSampleTables)) tables = int(roi_heads_plan::kSampleTables);
  if (tables > n) tables = n;
  if (tables < 1) tables = 1;
  const ArenaScope scope(arena);
  const int samples = pooled * pooled * kRoiSamplingRatio * kRoiSamplingRatio;
  // All kSampleTables are taken whatever the thread count, so that the use is the plan's.
  RoiAlignSample* table[roi_heads_plan::kSampleTables];
  for (std::size_t t = 0; t < roi_heads_plan::kSampleTables; ++t) table[t] = arena.alloc<RoiAlignSample>(samples);
  if (arena.failed()) {
    return Status::Error(StatusCode::kWorkspaceTooSmall, "roi_align: workspace too small");
  }
  const std::size_t row = std::size_t(kFpnChannels) * pooled * pooled;
  // Boxes are visited by level, then near ones one after another (their feature pixels
  // are still in cache); every box still writes its own row.
  RoiVisit order[kRoiVisitBlock];
  for (int block = 0; block < n; block += kRoiVisitBlock) {
    const int count = n - block < kRoiVisitBlock ? n - block : kRoiVisitBlock;
    visiting_order(boxes + block, count, order);
    parallel_for(executor, tables, 1, [&](int64_t begin, int64_t end) {
      for (int64_t t = begin; t < end; ++t) {
        const int first = int(int64_t(count) * t / tables), last = int(int64_t(count) * (t + 1) / tables);
        for (int j = first; j < last; ++j) {
          const int i = block + order[j].index;
          const int level = roi_pyramid_level(boxes[i]);
          RoiAlignShape shape;
          shape.channels = kFpnChannels;
          shape.height = features.height[level];
          shape.width = features.width[level];
          shape.pooled_h = shape.pooled_w = pooled;
          shape.sampling_ratio = kRoiSamplingRatio;
          shape.spatial_scale = level_scale(level);
          if (hwc != nullptr) {
            roi_align_hwc(shape, hwc->level[level], boxes[i], table[t], out + row * i);
          } else {
            roi_align(shape, features.level[level], boxes[i], table[t], out + row * i);
          }
        }
      }
    });
  }
  return Status::Ok();
}

}  // namespace

Status multiscale_roi_align(const FpnFeatures& features, const float (*boxes)[4], int n, int pooled,
                            float* out, Arena& arena, Executor& executor) {
  return roi_align_boxes(features, nullptr, boxes, n, pooled, out, arena, executor);
}

Status multiscale_roi_align_hwc(const FpnFeatures& features, const ChannelsLastPyramid& hwc,
                                const float (*boxes)[4], int n, int pooled, float* out, Arena& arena,
                                Executor& executor) {
  return roi_align_boxes(features, &hwc, boxes, n, pooled, out, arena, executor);
}

Status make_channels_last_pyramid(const FpnFeatures& features, Arena& arena, Executor& executor,
                                  ChannelsLastPyramid* out) {
  float* base = arena.alloc<float>(channels_last_pyramid_floats());
  if (base == nullptr) {
    return Status::Error(StatusCode::kWorkspaceTooSmall, "roi_align: workspace too small for the channels-last pyramid");
  }
  for (int l = 0; l < kRoiLevels; ++l) {
    if (features.level[l] == nullptr || features.height[l] != fpn_level_size(l) ||
        features.width[l] != fpn_level_size(l)) {
      return Status::Error(StatusCode::kInvalidArgument, "roi_align: pyramid level %d missing or mis-sized", l);
    }
    out->level[l] = base;
    base += std::size_t(kFpnChannels) * features.height[l] * features.width[l];
  }
  // The levels' pixels end to end, cut into equal parts (level 0 is 75% of them): the
  // executor's contiguous chunks of parts then carry equal work.
  long first_pixel[kRoiLevels + 1] = {0};
  for (int l = 0; l < kRoiLevels; ++l) {
    first_pixel[l + 1] = first_pixel[l] + long(features.height[l]) * features.width[l];
  }
  constexpr int kParts = 16;
  parallel_for(executor, kParts, 1, [&](int64_t begin, int64_t end) {
    for (int64_t part = begin; part < end; ++part) {
      const long g0 = first_pixel[kRoiLevels] * part / kParts;
      const long g1 = first_pixel[kRoiLevels] * (part + 1) / kParts;
      for (int l = 0; l < kRoiLevels; ++l) {
        const long p0 = std::max(g0, first_pixel[l]) - first_pixel[l];
        const long p1 = std::min(g1, first_pixel[l + 1]) - first_pixel[l];
        if (p0 < p1) {
          roi_align_channels_last(features.level[l], kFpnChannels, first_pixel[l + 1] - first_pixel[l],
                                  p0, p1, out->level[l]);
        }
      }
    }
  });
  return Status::Ok();
}

namespace {

static_assert(kFcPanelRows == uint32_t(kGemmPanel), "layout 1 panels are the GEMM's B panels");

// y[rows x out] = relu?(x[rows x in] . W^T + b), W read in place from its layout 1 panels.
Status linear(const LinearWeights& w, int rows, const float* x, bool relu, float* y,
              Executor& executor) {
  GemmEpilogue epilogue;
  epilogue.bias = w.bias;
  epilogue.bias_axis = BiasAxis::kPerCol;
  epilogue.relu = relu;
  return gemm_prepacked_b(rows, w.out, w.in, x, w.in, w.weight, y, w.out, epilogue, executor);
}

}  // namespace

void allocate_box_head_outputs(int count, Arena& arena, BoxHeadOutputs* out) {
  out->count = count;
  out->features = arena.alloc<float>(std::size_t(kMaxProposals) * kF);
  out->class_logits = arena.alloc<float>(std::size_t(kMaxProposals) * kC);
  out->box_regression = arena.alloc<float>(std::size_t(kMaxProposals) * kC * 4);
}

Status run_box_head(const BoxHeadWeights& w, const FpnFeatures& features, const Proposals& proposals,
                    Arena& arena, Executor& executor, BoxHeadOutputs* out) {
  const int n = proposals.count;
  allocate_box_head_outputs(n, arena, out);
  const ArenaScope temporaries(arena);  // the outputs above stay allocated
  ChannelsLastPyramid hwc;
  LWIT_RETURN_IF_ERROR(make_channels_last_pyramid(features, arena, executor, &hwc));
  float* pooled = arena.alloc<float>(std::size_t(kRoiChunk) * kBoxHeadInputs);
  float* hidden = arena.alloc<float>(std::size_t(kRoiChunk) * kF);
  if (arena.failed()) {
    return Status::Error(StatusCode::kWorkspaceTooSmall, "box head: workspace too small");
  }
  for (int first = 0; first < n; first += kRoiChunk) {
    const int rows = n - first < kRoiChunk ? n - first : kRoiChunk;
    LWIT_RETURN_IF_ERROR(multiscale_roi_align_hwc(features, hwc, proposals.boxes + first, rows, kBoxPool,
                                                  pooled, arena, executor));
    float* f = out->features + std::size_t(first) * kF;
    LWIT_RETURN_IF_ERROR(linear(w.fc6, rows, pooled, true, hidden, executor));
    LWIT_RETURN_IF_ERROR(linear(w.fc7, rows, hidden, true, f, executor));
    LWIT_RETURN_IF_ERROR(run_box_predictor(w, rows, f, out->class_logits + std::size_t(first) * kC,
                                           out->box_regression + std::size_t(first) * kC * 4, executor));
  }
  return Status::Ok();
}

Status run_box_predictor(const BoxHeadWeights& w, int rows, const float* features, float* class_logits,
                         float* box_regression, Executor& executor) {
  LWIT_RETURN_IF_ERROR(linear(w.cls_score, rows, features, false, class_logits, executor));
  return linear(w.bbox_pred, rows, features, false, box_regression, executor);
}

}  // namespace lwit
