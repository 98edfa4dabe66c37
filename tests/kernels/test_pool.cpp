// max_pool2d and upsample_nearest_add against their naive references (exact), plus
// hand-computed cases that pin the PyTorch semantics (padding, floor mode, NaN, nearest index).
#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <vector>

#include "test_harness.h"
#include "kernels/pool.h"
#include "kernels/reference/pool.h"
#include "kernels/reference/upsample.h"
#include "kernels/upsample.h"

using lwit_test::first_difference;
using lwit_test::random_floats;

TEST_CASE("max_pool2d matches the reference on odd sizes, any thread count") {
  struct Case { int c, h, w, k, s, p; };
  for (const Case& c : {Case{3, 11, 9, 3, 2, 1}, Case{4, 160, 160, 3, 2, 1}, Case{5, 10, 10, 1, 2, 0},
                        Case{2, 7, 7, 1, 2, 0}, Case{3, 8, 13, 2, 2, 0}, Case{1, 1, 1, 3, 2, 1},
                        Case{6, 6, 5, 3, 1, 1}, Case{2, 5, 601, 3, 2, 1}, Case{1, 4, 300, 3, 1, 1}}) {
    CAPTURE(c.h);
    CAPTURE(c.k);
    const int oh = lwit::pool_out_size(c.h, c.k, c.s, c.p), ow = lwit::pool_out_size(c.w, c.k, c.s, c.p);
    const auto in = random_floats(std::size_t(c.c) * c.h * c.w, 31 + c.h);
    std::vector<float> expected(std::size_t(c.c) * oh * ow), out(expected.size(), 9.0f);
    lwit::reference::max_pool2d(c.c, c.h, c.w, c.k, c.s, c.p, in.data(), expected.data());
    lwit::max_pool2d(c.c, c.h, c.w, c.k, c.s, c.p, in.data(), out.data(), lwit::serial_executor());
    CHECK(first_difference(out.data(), expected.data(), out.size()) == -1);
    lwit_test::ThreadedExecutor ex(3);
    std::fill(out.begin(), out.end(), 9.0f);
    lwit::max_pool2d(c.c, c.h, c.w, c.k, c.s, c.p, in.data(), out.data(), ex);
    CHECK(first_difference(out.data(), expected.data(), out.size()) == -1);
  }
}

TEST_CASE("max_pool2d is bit-identical to the reference on ties of -0/+0 and NaN payloads") {
  // The separable kernel must keep the row-major scan's choice: the first of equal maxima
  // (-0 vs +0 compare equal) and the last NaN (payloads differ).
  const uint32_t patterns[] = {0x00000000u, 0x80000000u, 0x3f800000u, 0x7fc00001u, 0x7fc00002u, 0xff800000u};
  for (const int w : {7, 600}) {
    const int c = 3, h = 9;
    std::vector<float> in(std::size_t(c) * h * w);
    uint32_t state = 12345u;
    for (float& v : in) {
      state = state * 1664525u + 1013904223u;
      const uint32_t bits = patterns[(state >> 24) % 6];
      std::memcpy(&v, &bits, 4);
    }
    for (const int s : {1, 2}) {
      const int oh = lwit::pool_out_size(h, 3, s, 1), ow = lwit::pool_out_size(w, 3, s, 1);
      std::vector<float> expected(std::size_t(c) * oh * ow), out(expected.size());
      lwit::reference::max_pool2d(c, h, w, 3, s, 1, in.data(), expected.data());
      lwit::max_pool2d(c, h, w, 3, s, 1, in.data(), out.data(), lwit::serial_executor());
      CAPTURE(w);
      CAPTURE(s);
      CHECK(std::memcmp(out.data(), expected.data(), out.size() * sizeof(float)) == 0);
    }
  }
}

TEST_CASE("max_pool2d: PyTorch semantics by hand") {
  // 1 x 3 x 3, k 3 s 2 p 1 -> 2 x 2: windows clipped at the border (padding is -inf).
  const float in[9] = {-1, -2, -3, -4, -5, -6, -7, -8, -9};
  float out[4];
  lwit::max_pool2d(1, 3, 3, 3, 2, 1, in, out, lwit::serial_executor());
  CHECK(out[0] == -1.0f);
  CHECK(out[1] == -2.0f);
  CHECK(out[2] == -4.0f);
  CHECK(out[3] == -5.0f);
  // k 1 s 2 on 5 x 5 picks pixels (0,0), (0,2), (0,4), ... -> 3 x 3.
  std::vector<float> grid(25);
  for (int i = 0; i < 25; ++i) grid[i] = float(i);
  float picked[9];
  lwit::max_pool2d(1, 5, 5, 1, 2, 0, grid.data(), picked, lwit::serial_executor());
  const float expected[9] = {0, 2, 4, 10, 12, 14, 20, 22, 24};
  CHECK(first_difference(picked, expected, 9) == -1);
  // NaN propagates as in PyTorch.
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float with_nan[4] = {1, nan, 3, 4};
  float one;
  lwit::max_pool2d(1, 2, 2, 2, 2, 0, with_nan, &one, lwit::serial_executor());
  CHECK(std::isnan(one));
}

TEST_CASE("upsample_nearest_add matches the reference; 2x and non-integer ratios") {
  struct Case { int c, ih, iw, oh, ow; };
  for (const Case& c : {Case{3, 10, 10, 20, 20}, Case{2, 5, 7, 13, 9}, Case{4, 3, 3, 3, 3},
                        Case{1, 1, 1, 4, 5}, Case{256, 20, 20, 40, 40}}) {
    const auto top = random_floats(std::size_t(c.c) * c.ih * c.iw, 41);
    const auto lateral = random_floats(std::size_t(c.c) * c.oh * c.ow, 42);
    std::vector<float> expected(lateral.size()), out(lateral.size()), inplace = lateral;
    lwit::reference::upsample_nearest_add(c.c, c.ih, c.iw, top.data(), c.oh, c.ow, lateral.data(),
                                          expected.data());
    lwit::upsample_nearest_add(c.c, c.ih, c.iw, top.data(), c.oh, c.ow, lateral.data(), out.data(),
                               lwit::serial_executor());
    CHECK(first_difference(out.data(), expected.data(), out.size()) == -1);
    lwit_test::ThreadedExecutor ex(2);
    lwit::upsample_nearest_add(c.c, c.ih, c.iw, top.data(), c.oh, c.ow, inplace.data(),
                               inplace.data(), ex);
    CHECK(first_difference(inplace.data(), expected.data(), out.size()) == -1);
  }
  // By hand: 2 -> 5 (scale 0.4): sources floor(0, .4, .8, 1.2, 1.6) = 0, 0, 0, 1, 1.
  const float top[2] = {10, 20};
  const float zeros[5] = {0, 0, 0, 0, 0};
  float out[5];
  lwit::upsample_nearest_add(1, 1, 2, top, 1, 5, zeros, out, lwit::serial_executor());
  const float expected[5] = {10, 10, 10, 20, 20};
  CHECK(first_difference(out, expected, 5) == -1);
}
