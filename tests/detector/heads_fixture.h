// Shared by the heads' stage tests and the full-detector test: the detector fixture
// (torchvision outputs, LWIT_FIXTURES_DIR/detector, fixture detector_ref) and the same
// seeded detector converted by lwit-convert (LWIT_FIXTURES_DIR/model/model.lwt, fixture
// model_ref), mapped and bound once per test program.
#pragma once

#include <doctest/doctest.h>

#include <cmath>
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

}  // namespace heads_test
