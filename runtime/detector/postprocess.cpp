#include "detector/postprocess.h"

#include <cstring>

#include "detector/box_coder.h"
#include "kernels/softmax.h"

namespace lwit {

Status postprocess_detections(const BoxHeadOutputs& head, const Proposals& proposals,
                              const BoxConfig& config, Arena& arena, ViewDetections* out) {
  out->count = 0;
  const ArenaScope scope(arena);
  const std::size_t most = postprocess_plan::kCandidates;
  float* probabilities = arena.alloc<float>(kC);
  float(*boxes)[4] = reinterpret_cast<float(*)[4]>(arena.alloc<float>(4 * most));
  float* scores = arena.alloc<float>(most);
  int32_t* labels = arena.alloc<int32_t>(most);
  int32_t* source = arena.alloc<int32_t>(most);
  int64_t* keep = arena.alloc<int64_t>(most);
  Arena nms_scratch = arena.carve(postprocess_plan::kRow[postprocess_plan::kNms].bytes);
  if (arena.failed()) {
    return Status::Error(StatusCode::kWorkspaceTooSmall, "postprocess: workspace too small");
  }
  // Candidates in torchvision's order: proposal-major, class 1..C-1 minor.
  int count = 0;
  for (int p = 0; p < head.count; ++p) {
    softmax(head.class_logits + std::size_t(p) * kC, kC, probabilities);
    int taken = 0;
    for (int c = 1; c < kC; ++c) {
      const float score = probabilities[c];
      if (!(score > config.score_thresh)) continue;
      float box[4];
      decode_box(proposals.boxes[p], head.box_regression + (std::size_t(p) * kC + c) * 4,
                 kRoiBoxCoder, box);
      clip_box(box, config.image_h, config.image_w);
      if (!box_has_min_size(box, config.min_size)) continue;
      if (++taken > kMaxCandidatesPerProposal) {
        return Status::Error(StatusCode::kInternal,
                             "postprocess: proposal %d has more than %d classes above %g", p,
                             kMaxCandidatesPerProposal, double(config.score_thresh));
      }
      std::memcpy(boxes[count], box, sizeof(box));
      scores[count] = score;
      labels[count] = c;
      source[count] = p;
      ++count;
    }
  }
  const int64_t kept = batched_nms(boxes, scores, labels, count, config.nms_thresh, nms_scratch, keep);
  if (kept < 0) {
    return Status::Error(StatusCode::kWorkspaceTooSmall, "postprocess: workspace too small for NMS");
  }
  out->count = int(kept < kN ? kept : kN);
  for (int i = 0; i < out->count; ++i) {
    const int64_t k = keep[i];
    std::memcpy(out->boxes[i], boxes[k], sizeof(out->boxes[i]));
    out->labels[i] = labels[k];
    out->scores[i] = scores[k];
    out->proposal[i] = source[k];
    std::memcpy(out->features[i], head.features + std::size_t(source[k]) * kF, sizeof(out->features[i]));
  }
  for (int i = out->count; i < kN; ++i) {  // padding rows: zeros, no source proposal
    std::memset(out->boxes[i], 0, sizeof(out->boxes[i]));
    out->labels[i] = 0;
    out->scores[i] = 0.0f;
    out->proposal[i] = -1;
    std::memset(out->features[i], 0, sizeof(out->features[i]));
  }
  return Status::Ok();
}

}  // namespace lwit
