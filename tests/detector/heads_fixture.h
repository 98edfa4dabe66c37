// Shared by the heads' stage tests and the full-detector test: the detector fixture
// (torchvision outputs, LWIT_FIXTURES_DIR/detector, fixture detector_ref) and the same
// seeded detector converted by lwit-convert (LWIT_FIXTURES_DIR/model/model.lwt, fixture
// model_ref), mapped and bound once per test program.
#pragma once

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "detector/detector.h"
#include "heads_npy.h"
#include "mapped_file.h"
#include "test_harness.h"

namespace heads_test {

inline std::string detector_dir() { return std::string(LWIT_FIXTURES_DIR) + "/detector/"; }

struct FixtureView {
  std::string dir;  // .../detector/viewNN/
  std::string name;
  int count = 0;
  bool staged = false;
};

inline std::vector<FixtureView> fixture_views() {
  std::ifstream in(detector_dir() + "views.txt");
  REQUIRE_MESSAGE(in.good(), "missing " << detector_dir() << "views.txt (fixture detector_ref)");
  std::vector<FixtureView> views;
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream fields(line);
    FixtureView v;
    std::string dir, flag;
    if (!(fields >> dir >> v.name >> v.count)) continue;
    v.dir = detector_dir() + dir + "/";
    v.staged = (fields >> flag) && flag == "staged";
    views.push_back(v);
  }
  return views;
}

// The mapped model and its bound detector (bind_detector), shared by a program's tests.
struct BoundModel {
  lwit_io::MappedFile file;
  lwit::ModelFile model;
  lwit::DetectorWeights weights;
};

inline BoundModel& bound_model() {
  static std::unique_ptr<BoundModel> m;
  if (!m) {
    m.reset(new BoundModel);
    std::string error;
    const std::string path = std::string(LWIT_FIXTURES_DIR) + "/model/model.lwt";
    REQUIRE_MESSAGE(m->file.open(path, &error), error);
    const lwit::Status open = m->model.open(m->file.data(), m->file.size());
    REQUIRE_MESSAGE(open.ok(), open.message);
    const lwit::Status bind = lwit::bind_detector(m->model, &m->weights);
    REQUIRE_MESSAGE(bind.ok(), bind.message);
  }
  return *m;
}

using lwit_test::Workspace;  // tests/support/test_harness.h

inline double relative_l2(const float* a, const float* b, std::size_t n) {
  double num = 0.0, den = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    num += (double(a[i]) - b[i]) * (double(a[i]) - b[i]);
    den += double(b[i]) * b[i];
  }
  return den > 0.0 ? std::sqrt(num / den) : std::sqrt(num);
}

inline double max_abs_diff(const float* a, const float* b, std::size_t n) {
  double worst = 0.0;
  for (std::size_t i = 0; i < n; ++i) worst = std::max(worst, std::fabs(double(a[i]) - b[i]));
  return worst;
}

inline float box_iou(const float* a, const float* b) {
  const float iw = std::max(0.0f, std::min(a[2], b[2]) - std::max(a[0], b[0]));
  const float ih = std::max(0.0f, std::min(a[3], b[3]) - std::max(a[1], b[1]));
  const float inter = iw * ih;
  const float u = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter;
  return u > 0.0f ? inter / u : (inter == 0.0f && a[0] == b[0] && a[1] == b[1] && a[2] == b[2] && a[3] == b[3]);
}

// Matches each torchvision detection i to ours (returned[i]) by label and box IoU >= 0.99
// (SPEC section 7): at the same index, or, where torchvision's scores are within 1e-4 (a
// near-tie whose order float rounding may flip), at another unmatched index.
inline std::vector<int> match_detections(const lwit::ViewDetections& d, const std::vector<float>& boxes,
                                         const std::vector<float>& scores, const std::vector<int64_t>& labels) {
  REQUIRE(d.count == int(scores.size()));
  std::vector<bool> used(d.count, false);
  std::vector<int> match(d.count, -1);
  for (int i = 0; i < d.count; ++i) {
    INFO("detection " << i);
    int j = -1;
    for (int c = 0; c < d.count && j < 0; ++c) {
      const int k = c == 0 ? i : (c <= i ? c - 1 : c);  // i first, then the others
      if (used[k] || d.labels[k] != labels[i]) continue;
      if (k != i && std::fabs(double(scores[k]) - scores[i]) > 1e-4) continue;
      if (box_iou(d.boxes[k], &boxes[4 * i]) >= 0.99) j = k;
    }
    REQUIRE_MESSAGE(j >= 0, "no detection with label " << labels[i] << " and IoU >= 0.99");
    used[j] = true;
    match[i] = j;
  }
  return match;
}

// The integer grid torchvision pastes a mask on (paste_masks_in_image: expand_boxes by
// (28 + 2) / 28 in float32, then .to(int64)). The paste is discontinuous in the box: two
// boxes 1e-3 px apart can truncate to grids a pixel apart, and then every pasted
// probability moves, so masks are only comparable on the same grid.
inline bool same_paste_grid(const float* a, const float* b) {
  auto grid = [](const float* box, int64_t out[4]) {
    const float scale = float(30.0 / 28.0);
    const float w_half = ((box[2] - box[0]) * 0.5f) * scale, h_half = ((box[3] - box[1]) * 0.5f) * scale;
    const float x_c = (box[2] + box[0]) * 0.5f, y_c = (box[3] + box[1]) * 0.5f;
    out[0] = int64_t(x_c - w_half);
    out[1] = int64_t(y_c - h_half);
    out[2] = int64_t(x_c + w_half);
    out[3] = int64_t(y_c + h_half);
  };
  int64_t ga[4], gb[4];
  grid(a, ga);
  grid(b, gb);
  return ga[0] == gb[0] && ga[1] == gb[1] && ga[2] == gb[2] && ga[3] == gb[3];
}

// Binary (p > 0.5) mask IoU of two H x W probability maps.
inline double binary_mask_iou(const float* a, const float* b, std::size_t n) {
  int inter = 0, uni = 0;
  for (std::size_t k = 0; k < n; ++k) {
    inter += (a[k] > 0.5f) && (b[k] > 0.5f);
    uni += (a[k] > 0.5f) || (b[k] > 0.5f);
  }
  return uni ? double(inter) / uni : 1.0;
}

}  // namespace heads_test
