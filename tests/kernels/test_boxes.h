// Boxes for the RoIAlign and NMS tests (test_roi_align.cpp, test_nms.cpp).
#pragma once

#include <cstdint>
#include <random>
#include <vector>

namespace lwit_test {

struct Box4 {
  float v[4];
};

// n boxes with corners in [0, 300) and sides in [1, max_side).
inline std::vector<Box4> random_boxes(std::mt19937& rng, int n, float max_side) {
  std::uniform_real_distribution<float> pos(0.0f, 300.0f), side(1.0f, max_side);
  std::vector<Box4> b(n);
  for (Box4& x : b) {
    x.v[0] = pos(rng);
    x.v[1] = pos(rng);
    x.v[2] = x.v[0] + side(rng);
    x.v[3] = x.v[1] + side(rng);
  }
  return b;
}

inline const float (*as_boxes(const std::vector<Box4>& b))[4] {
  return reinterpret_cast<const float(*)[4]>(b.data());
}

}  // namespace lwit_test
