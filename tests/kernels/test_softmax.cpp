// softmax, sigmoid and argmax against their naive versions.
#include <doctest/doctest.h>

#include <cmath>
#include <cstring>
#include <vector>

#include "kernels/reference/softmax.h"
#include "kernels/softmax.h"
#include "test_harness.h"

TEST_CASE("softmax, sigmoid and argmax") {
  for (int n : {1, 5, 13, 119}) {
    auto x = lwit_test::uniform_floats(n, n, 20.0f);
    std::vector<float> want(n), got(n);
    lwit::reference::softmax(x.data(), n, want.data());
    lwit::softmax(x.data(), n, got.data());
    CHECK(lwit_test::worst_relative_error(got.data(), want.data(), n) <= 1e-6f);
    lwit::softmax(x.data(), n, x.data());  // in place
    CHECK(std::memcmp(x.data(), got.data(), n * sizeof(float)) == 0);
  }
  const float big[3] = {1000.0f, 999.0f, -1000.0f};  // no overflow
  float p[3];
  lwit::softmax(big, 3, p);
  CHECK(std::isfinite(p[0]));
  CHECK(p[0] > p[1]);
  for (float v : {-100.0f, -20.0f, -1.5f, 0.0f, 0.3f, 7.0f, 50.0f, 100.0f}) {
    CAPTURE(v);
    CHECK(std::fabs(lwit::sigmoid(v) - lwit::reference::sigmoid(v)) <= 1e-7f);
  }
  const float ties[4] = {1.0f, 3.0f, 3.0f, 2.0f};
  CHECK(lwit::argmax(ties, 4) == 1);  // the first largest, as torch.argmax
}
