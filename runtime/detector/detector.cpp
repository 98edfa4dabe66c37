#include "detector/detector.h"

#include <cstring>
#include <new>

#include "detector/int8/int8_detector.h"

namespace lwit {

Status bind_detector(const ModelFile& model, DetectorWeights* out, Int8DetectorWeights* int8) {
  out->precision = DetectorPrecision::kUnbound;  // until every stage is bound
  out->int8 = nullptr;
  const ModelMeta& meta = model.meta();
  if ((meta.contents & 1u) == 0) {
    return Status::Error(StatusCode::kBadModel, "the model file holds no detector (meta contents bit 0)");
  }
  if (meta.quantization > 1) {
    return Status::Error(StatusCode::kBadModel, "detector: quantization %u is not supported (0 fp32, 1 int8)",
                         meta.quantization);
  }
  if (meta.quantization == 1 && int8 == nullptr) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "detector: an int8 file (quantization 1): pass bind_detector an Int8DetectorWeights "
                         "(detector/int8/int8_detector.h)");
  }
  if (meta.rpn_pre_nms_top_n < 1 || meta.rpn_pre_nms_top_n > uint32_t(kMaxPreNmsTopN)) {
    return Status::Error(StatusCode::kBadModel, "meta rpn_pre_nms_top_n %u outside 1..%d",
                         meta.rpn_pre_nms_top_n, kMaxPreNmsTopN);
  }
  if (meta.rpn_post_nms_top_n < 1 || meta.rpn_post_nms_top_n > uint32_t(kMaxProposals)) {
    return Status::Error(StatusCode::kBadModel, "meta rpn_post_nms_top_n %u outside 1..%d",
                         meta.rpn_post_nms_top_n, kMaxProposals);
  }
  const DetectorPrecision precision = meta.quantization == 1 ? DetectorPrecision::kInt8 : DetectorPrecision::kFp32;
  if (precision == DetectorPrecision::kInt8) {
    LWIT_RETURN_IF_ERROR(bind_int8_detector(model, out, int8));
  } else {
    LWIT_RETURN_IF_ERROR(bind_trunk(model, &out->trunk));
    LWIT_RETURN_IF_ERROR(bind_rpn(model, &out->rpn));
    LWIT_RETURN_IF_ERROR(bind_box_head(model, &out->box_head));
    LWIT_RETURN_IF_ERROR(bind_mask_head(model, &out->mask_head));
  }
  // Every setting is assigned here, those not in the file (min_size) from the configs'
  // defaults, so that binding does not depend on how *out was constructed.
  RpnConfig& rpn = out->rpn_config;
  rpn = RpnConfig();
  rpn.pre_nms_top_n = int(meta.rpn_pre_nms_top_n);
  rpn.post_nms_top_n = int(meta.rpn_post_nms_top_n);
  // The thresholds are stored as f32; for a float IoU, "> double(float(t))" decides as
  // torchvision's "> t" whenever float(t) <= t (0.7 and 0.5 round down or are exact).
  rpn.nms_thresh = double(meta.rpn_nms_thresh);
  rpn.score_thresh = meta.rpn_score_thresh;
  rpn.image_h = float(kH);
  rpn.image_w = float(kW);
  BoxConfig& box = out->box_config;
  box = BoxConfig();
  box.score_thresh = meta.box_score_thresh;
  box.nms_thresh = double(meta.box_nms_thresh);
  box.image_h = float(kH);
  box.image_w = float(kW);
  for (int c = 0; c < 3; ++c) {
    out->image_mean[c] = meta.image_mean[c];
    out->image_std[c] = meta.image_std[c];
  }
  out->mask_thresh = meta.mask_thresh;
  out->precision = precision;
  return Status::Ok();
}

namespace {

// Weights whose bind_detector failed (or never ran) are refused by every call.
Status check_bound(const DetectorWeights& weights, const char* what) {
  if (weights.precision != DetectorPrecision::kUnbound) return Status::Ok();
  return Status::Error(StatusCode::kInvalidArgument, "%s: the detector weights are not bound (bind_detector failed?)",
                       what);
}

// The box branch over a pyramid and its proposals: box head, postprocessing; fills the
// context on success. Temporaries from `arena`, released.
Status box_branch(const DetectorWeights& weights, const FpnFeatures& pyramid, const Proposals& proposals,
                  Arena& arena, Executor& executor, ViewDetections* out, DetectorContext* context) {
  const std::size_t mark = arena.mark();
  BoxHeadOutputs head;
  Status status = weights.precision == DetectorPrecision::kInt8
                      ? int8_run_box_head(weights, pyramid, proposals, arena, executor, &head)
                      : run_box_head(weights.box_head, pyramid, proposals, arena, executor, &head);
  if (status.ok()) status = postprocess_detections(head, proposals, weights.box_config, arena, out);
  arena.release(mark);
  if (!status.ok()) {
    out->count = 0;
    context->count = 0;
    return status;
  }
  context->pyramid = pyramid;
  context->count = out->count;
  std::memcpy(context->boxes, out->boxes, sizeof(context->boxes));
  std::memcpy(context->labels, out->labels, sizeof(context->labels));
  return Status::Ok();
}

// Proposals allocated from the arena, then the RPN over the pyramid into them.
Status allocate_and_propose(const DetectorWeights& weights, const FpnFeatures& pyramid, Arena& arena,
                            Executor& executor, Proposals** out) {
  void* memory = arena.alloc_bytes(sizeof(Proposals));
  if (memory == nullptr) {
    return Status::Error(StatusCode::kWorkspaceTooSmall, "detect: workspace too small for proposals");
  }
  *out = new (memory) Proposals;
  return run_rpn(weights.rpn, weights.rpn_config, pyramid, arena, executor, *out);
}

}  // namespace

Status detect_proposals(const DetectorWeights& weights, const Frame& frame, Arena& arena, Executor& executor,
                        ViewProposals* out) {
  LWIT_RETURN_IF_ERROR(check_bound(weights, "detect"));
  if (frame.data == nullptr || out == nullptr) {
    return Status::Error(StatusCode::kInvalidArgument, "detect: null frame or output");
  }
  LWIT_RETURN_IF_ERROR(check_frame(frame, "detect: frame"));
  if (frame.width != kW || frame.height != kH) {
    return Status::Error(StatusCode::kInvalidArgument, "detect: frame is %dx%d, the detector takes %dx%d",
                         frame.width, frame.height, kW, kH);
  }
  const std::size_t start = arena.mark();
  float* image = arena.alloc<float>(kPreprocessedFloats);
  if (image == nullptr) {
    return Status::Error(StatusCode::kWorkspaceTooSmall, "detect: workspace too small for the image");
  }
  preprocess_frame(frame, weights.image_mean, weights.image_std, image);
  FpnFeatures pyramid;
  Proposals* proposals = nullptr;
  std::size_t proposals_mark = 0;
  Status status;
  if (weights.precision == DetectorPrecision::kInt8) {
    status = int8_propose(weights, image, arena, executor, &pyramid, &proposals, &proposals_mark);
  } else {
    status = run_trunk(weights.trunk, image, arena, executor, &pyramid);
    proposals_mark = arena.mark();
    if (status.ok()) status = allocate_and_propose(weights, pyramid, arena, executor, &proposals);
  }
  if (!status.ok()) {
    arena.release(start);
    return status;
  }
  out->pyramid = pyramid;
  out->proposals = proposals;
  out->arena_mark = start;
  out->proposals_mark = proposals_mark;
  return Status::Ok();
}

Status detect_boxes(const DetectorWeights& weights, const ViewProposals& view, Arena& arena, Executor& executor,
                    ViewDetections* out, DetectorContext* context) {
  LWIT_RETURN_IF_ERROR(check_bound(weights, "detect"));
  if (view.proposals == nullptr || out == nullptr || context == nullptr) {
    return Status::Error(StatusCode::kInvalidArgument, "detect: null proposals, output or context");
  }
  LWIT_RETURN_IF_ERROR(box_branch(weights, view.pyramid, *view.proposals, arena, executor, out, context));
  context->arena_mark = view.arena_mark;
  return Status::Ok();
}

Status detect(const DetectorWeights& weights, const Frame& frame, Arena& arena, Executor& executor,
              ViewDetections* out, DetectorContext* context) {
  if (frame.data == nullptr || out == nullptr || context == nullptr) {
    return Status::Error(StatusCode::kInvalidArgument, "detect: null frame, output or context");
  }
  ViewProposals view;
  LWIT_RETURN_IF_ERROR(detect_proposals(weights, frame, arena, executor, &view));
  // The proposals are released after the box branch, leaving the image and the pyramid
  // (the context).
  const Status status = detect_boxes(weights, view, arena, executor, out, context);
  arena.release(status.ok() ? view.proposals_mark : view.arena_mark);
  return status;
}

Status mask_for(const DetectorWeights& weights, const DetectorContext& context, int index, Arena& arena,
                Executor& executor, float* probabilities, uint8_t* binary) {
  LWIT_RETURN_IF_ERROR(check_bound(weights, "mask"));
  if (index < 0 || index >= context.count) {
    return Status::Error(StatusCode::kInvalidArgument, "mask: detection %d outside 0..%d", index,
                         context.count - 1);
  }
  if (weights.precision == DetectorPrecision::kInt8) {
    return int8_mask_for(weights, context, index, arena, executor, probabilities, binary);
  }
  const std::size_t mark = arena.mark();
  float* small = arena.alloc<float>(kMaskSide * kMaskSide);
  float* image = arena.alloc<float>(std::size_t(kH) * kW);  // taken either way: the plan's use
  float* full = probabilities != nullptr ? probabilities : image;
  if (arena.failed()) {
    arena.release(mark);
    return Status::Error(StatusCode::kWorkspaceTooSmall, "mask: workspace too small");
  }
  Status status = mask_probabilities(weights.mask_head, context.pyramid, context.boxes[index],
                                     context.labels[index], arena, executor, small);
  if (status.ok()) {
    paste_mask(small, context.boxes[index], kH, kW, full);
    if (binary != nullptr) {
      for (int i = 0; i < kH * kW; ++i) binary[i] = full[i] > weights.mask_thresh ? 1 : 0;
    }
  }
  arena.release(mark);
  return status;
}

Status all_masks(const DetectorWeights& weights, const DetectorContext& context, Arena& arena,
                 Executor& executor, float* probabilities, uint8_t* binary) {
  LWIT_RETURN_IF_ERROR(check_bound(weights, "masks"));
  const ArenaScope scope(arena);
  const std::size_t pixels = std::size_t(kH) * kW;
  float* small = arena.alloc<float>(std::size_t(kN) * kMaskSide * kMaskSide);
  if (small == nullptr) {
    return Status::Error(StatusCode::kWorkspaceTooSmall, "masks: workspace too small (needs %zu bytes)",
                         kAllMasksArenaBytes);
  }
  Status status = weights.precision == DetectorPrecision::kInt8
                      ? int8_all_mask_probabilities(weights, context, arena, executor, small)
                      : mask_probabilities_batch(weights.mask_head, context.pyramid, context.boxes,
                                                 context.labels, context.count, arena, executor, small);
  // Binary masks alone: each detection's probabilities pasted into its own scratch image
  // in turn (one per thread would take threads x 360 KB more).
  const bool scratch_only = probabilities == nullptr;
  float* scratch = nullptr;
  if (status.ok() && scratch_only && binary != nullptr) {
    scratch = arena.alloc<float>(pixels);
    if (scratch == nullptr) {
      status = Status::Error(StatusCode::kWorkspaceTooSmall, "masks: workspace too small (needs %zu bytes)",
                             kAllMasksArenaBytes);
    }
  }
  const auto paste = [&](int64_t begin, int64_t end) {
    for (int64_t i = begin; i < end; ++i) {
      float* full = scratch_only ? scratch : probabilities + i * pixels;
      paste_mask(small + std::size_t(i) * kMaskSide * kMaskSide, context.boxes[i], kH, kW, full);
      if (binary != nullptr) {
        for (std::size_t k = 0; k < pixels; ++k) binary[i * pixels + k] = full[k] > weights.mask_thresh ? 1 : 0;
      }
    }
  };
  if (status.ok() && !scratch_only) {
    parallel_for(executor, context.count, 1, paste);  // each detection's own image: any split
  } else if (status.ok() && binary != nullptr) {
    paste(0, context.count);
  }
  return status;
}

}  // namespace lwit
