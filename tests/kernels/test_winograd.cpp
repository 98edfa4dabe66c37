// winograd_conv3x3 (F(2,3) and F(4,3)) against reference::conv2d on odd shapes, within a
// tolerance from fp32 error analysis; bit-identical for every GEMM body and 1/2/3 threads
// (several blocks: the lanes of >= 2 threads); the stated scratch bytes are exact, per
// thread count.
//
// Error bound (first order in u = 2^-24, the standard model fl(a op b) = (a op b)(1 + e),
// |e| <= u): every output is y = A^T [ sum_c (G g_c G^T) . (B^T d_c B) ] A + bias + res.
// Each transform stage of length <= 6 with the constants of F(4,3) costs at most 5
// roundings per output (4 per filter stage, incl. the rounded 1/6, 1/12, 1/24), the
// product 1, the fma chain over c in_c, bias and residual 2: n = in_c + 32 bounds the
// roundings on any path. Hence
//   |y_wino - y| <= gamma_n * S,  S = |A^T| [ sum_c (|G||g_c||G^T|) . (|B^T||d_c||B|) ] |A|
//                                     + |bias| + |res|,  gamma_n = n u / (1 - n u),
// computed here in double from the absolute values of the transform matrices. The naive
// reference has its own error <= gamma_{9 in_c + 2} * sum |w||x| (+ |bias| + |res|), so each
// element is checked against the sum of both; relative L2 against the L2 norm of the
// per-element bounds. The test prints the observed max |err| / sum|w||x| and relative L2.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "alloc_counter.h"
#include "test_harness.h"
#include "kernels/dispatch.h"
#include "kernels/reference/conv2d.h"
#include "kernels/winograd_conv3x3.h"

using lwit::Conv2dShape;
using lwit_test::first_difference;
using lwit_test::random_floats;

namespace {

// The transform matrices (Lavin & Gray), in double: only their absolute values are used.
const double kBt2[4][4] = {{1, 0, -1, 0}, {0, 1, 1, 0}, {0, -1, 1, 0}, {0, 1, 0, -1}};
const double kG2[4][3] = {{1, 0, 0}, {0.5, 0.5, 0.5}, {0.5, -0.5, 0.5}, {0, 0, 1}};
const double kAt2[2][4] = {{1, 1, 1, 0}, {0, 1, -1, -1}};
const double kBt4[6][6] = {{4, 0, -5, 0, 1, 0},  {0, -4, -4, 1, 1, 0}, {0, 4, -4, -1, 1, 0},
                           {0, -2, -1, 2, 1, 0}, {0, 2, -1, -2, 1, 0}, {0, 4, 0, -5, 0, 1}};
const double kG4[6][3] = {{1.0 / 4, 0, 0},           {-1.0 / 6, -1.0 / 6, -1.0 / 6},
                          {-1.0 / 6, 1.0 / 6, -1.0 / 6}, {1.0 / 24, 1.0 / 12, 1.0 / 6},
                          {1.0 / 24, -1.0 / 12, 1.0 / 6}, {0, 0, 1}};
const double kAt4[4][6] = {{1, 1, 1, 1, 1, 0}, {0, 1, -1, 2, -2, 0}, {0, 1, 1, 4, 4, 0},
                           {0, 1, -1, 8, -8, 1}};

double bt(int m, int i, int j) { return std::fabs(m == 2 ? kBt2[i][j] : kBt4[i][j]); }
double gm(int m, int i, int j) { return std::fabs(m == 2 ? kG2[i][j] : kG4[i][j]); }
double at(int m, int i, int j) { return std::fabs(m == 2 ? kAt2[i][j] : kAt4[i][j]); }

double gamma(double n) {
  const double u = std::ldexp(1.0, -24);
  return n * u / (1.0 - n * u);
}

struct Case {
  int c, h, w, o, batch;
  bool bias, residual, relu;
};

const Case kCases[] = {
    {3, 5, 5, 5, 1, true, false, true},        // 5x5: one or two tiles, all edge
    {4, 1, 1, 3, 1, true, true, false},        // 1x1 image
    {37, 14, 14, 21, 1, true, false, true},    // the mask head's size, odd channels
    {33, 13, 17, 19, 1, true, true, true},     // odd H, W: partial tiles on both edges
    {5, 7, 9, 7, 1, false, false, false},      // no epilogue
    {300, 6, 7, 9, 1, true, false, false},     // in_c > kGemmKc: several K blocks
    {8, 45, 37, 16, 1, true, true, true},      // > kWinogradBlockTiles tiles: several blocks
    {17, 14, 14, 11, 3, true, true, true},     // a batch of three images
    {2, 3, 2, 2, 2, false, true, false},       // batch of tiny images
};

struct Data {
  Conv2dShape s;
  std::vector<float> in, w, bias, res;
  lwit::Conv2dEpilogue ep;
  std::size_t image_in, image_out;
};

Data make(const Case& k) {
  Data d;
  d.s = lwit::conv_shape(k.c, k.h, k.w, k.o, 3, 1, 1);
  d.image_in = std::size_t(k.c) * k.h * k.w;
  d.image_out = std::size_t(k.o) * k.h * k.w;
  d.in = random_floats(d.image_in * k.batch, 21 + k.c);
  d.w = random_floats(std::size_t(k.o) * k.c * 9, 22 + k.o, -0.5f, 0.5f);
  d.bias = random_floats(k.o, 23);
  d.res = random_floats(d.image_out * k.batch, 24);
  d.ep.bias = k.bias ? d.bias.data() : nullptr;
  d.ep.residual = k.residual ? d.res.data() : nullptr;
  d.ep.relu = k.relu;
  return d;
}

// winograd_conv3x3_transformed over the whole batch (or winograd_conv3x3 per image when
// batch == 1 and `direct_api`), with exactly the stated scratch.
std::vector<float> run_wino(int tile, const Case& k, const Data& d, lwit::Executor& ex,
                            bool direct_api, bool count_allocations = true) {
  std::vector<float> out(d.image_out * k.batch, -7.0f);
  lwit::Status st;
  if (direct_api) {
    REQUIRE(k.batch == 1);
    lwit_test::TestArena arena(lwit::winograd_conv3x3_scratch_bytes(tile, k.c, k.o, k.h, k.w));
    lwit_test::AllocationCounter counter;
    st = lwit::winograd_conv3x3(tile, d.s, d.in.data(), d.w.data(), d.ep, out.data(), arena.arena, ex);
    if (count_allocations) CHECK(counter.count() == 0);
  } else {
    std::vector<float> u(lwit::winograd_weight_floats(tile, k.c, k.o));
    REQUIRE(lwit::winograd_transform_weights(tile, k.c, k.o, d.w.data(), u.data(), ex).ok());
    lwit_test::TestArena arena(
        lwit::winograd_conv3x3_transformed_scratch_bytes(tile, k.c, k.o, k.h, k.w, k.batch));
    lwit_test::AllocationCounter counter;
    st = lwit::winograd_conv3x3_transformed(tile, d.s, k.batch, d.in.data(), u.data(), d.ep,
                                            out.data(), arena.arena, ex);
    if (count_allocations) CHECK(counter.count() == 0);
  }
  REQUIRE_MESSAGE(st.ok(), st.message);
  return out;
}

// Per-element bound of |winograd - reference::conv2d| for one image (see the top comment).
std::vector<double> error_bound(int m, const Case& k, const Data& d, const float* in,
                                const float* res, std::vector<double>* direct_sums) {
  const int a = m + 2, h = k.h, w = k.w;
  const int ty = (h + m - 1) / m, tx = (w + m - 1) / m;
  std::vector<double> bound(d.image_out, 0.0);
  direct_sums->assign(d.image_out, 0.0);
  std::vector<double> u(std::size_t(k.o) * k.c * a * a), v(std::size_t(k.c) * a * a);
  for (int o = 0; o < k.o; ++o)
    for (int c = 0; c < k.c; ++c)
      for (int i = 0; i < a; ++i)
        for (int j = 0; j < a; ++j) {
          double s = 0;
          for (int p = 0; p < 3; ++p)
            for (int q = 0; q < 3; ++q)
              s += gm(m, i, p) * std::fabs(double(d.w[((o * k.c + c) * 3 + p) * 3 + q])) * gm(m, j, q);
          u[((std::size_t(o) * k.c + c) * a + i) * a + j] = s;
        }
  const double g_wino = gamma(k.c + 32), g_ref = gamma(9.0 * k.c + 2);
  for (int y0 = 0; y0 < ty; ++y0)
    for (int x0 = 0; x0 < tx; ++x0) {
      for (int c = 0; c < k.c; ++c)
        for (int i = 0; i < a; ++i)
          for (int j = 0; j < a; ++j) {
            double s = 0;
            for (int p = 0; p < a; ++p)
              for (int q = 0; q < a; ++q) {
                const int y = y0 * m - 1 + p, x = x0 * m - 1 + q;
                if (y < 0 || y >= h || x < 0 || x >= w) continue;
                s += bt(m, i, p) * std::fabs(double(in[(std::size_t(c) * h + y) * w + x])) * bt(m, j, q);
              }
            v[(std::size_t(c) * a + i) * a + j] = s;
          }
      for (int o = 0; o < k.o; ++o) {
        std::vector<double> pm(a * a, 0.0);
        for (int c = 0; c < k.c; ++c)
          for (int xi = 0; xi < a * a; ++xi)
            pm[xi] += u[(std::size_t(o) * k.c + c) * a * a + xi] * v[std::size_t(c) * a * a + xi];
        for (int i = 0; i < m; ++i)
          for (int j = 0; j < m; ++j) {
            const int y = y0 * m + i, x = x0 * m + j;
            if (y >= h || x >= w) continue;
            double s = 0;
            for (int p = 0; p < a; ++p)
              for (int q = 0; q < a; ++q) s += at(m, i, p) * pm[p * a + q] * at(m, j, q);
            // The naive reference's own error: sum |w||x| over the valid taps.
            double direct = 0;
            for (int c = 0; c < k.c; ++c)
              for (int p = 0; p < 3; ++p)
                for (int q = 0; q < 3; ++q) {
                  const int iy = y - 1 + p, ix = x - 1 + q;
                  if (iy < 0 || iy >= h || ix < 0 || ix >= w) continue;
                  direct += std::fabs(double(d.w[((o * k.c + c) * 3 + p) * 3 + q]) *
                                      double(in[(std::size_t(c) * h + iy) * w + ix]));
                }
            const std::size_t at_out = (std::size_t(o) * h + y) * w + x;
            const double extra = (d.ep.bias ? std::fabs(d.bias[o]) : 0.0) +
                                 (d.ep.residual ? std::fabs(double(res[at_out])) : 0.0);
            bound[at_out] = g_wino * (s + extra) + g_ref * (direct + extra);
            (*direct_sums)[at_out] = direct + extra;
          }
      }
    }
  return bound;
}

void check_against_reference(int m, const Case& k, const Data& d, const std::vector<float>& out) {
  double err2 = 0, ref2 = 0, bound2 = 0, worst_ratio = 0, worst_scaled = 0;
  for (int b = 0; b < k.batch; ++b) {
    lwit::Conv2dEpilogue ep = d.ep;
    if (ep.residual) ep.residual = d.res.data() + b * d.image_out;
    std::vector<float> ref(d.image_out);
    lwit::reference::conv2d(d.s, d.in.data() + b * d.image_in, d.w.data(), ep, ref.data());
    std::vector<double> direct;
    const std::vector<double> bound = error_bound(m, k, d, d.in.data() + b * d.image_in,
                                                  d.res.data() + b * d.image_out, &direct);
    for (std::size_t i = 0; i < d.image_out; ++i) {
      const double e = std::fabs(double(out[b * d.image_out + i]) - ref[i]);
      if (!(e <= bound[i])) {
        FAIL_CHECK("element " << i << " of image " << b << ": |err| " << e << " > bound " << bound[i]);
        return;
      }
      err2 += e * e;
      ref2 += double(ref[i]) * ref[i];
      bound2 += bound[i] * bound[i];
      if (bound[i] > 0) worst_ratio = std::fmax(worst_ratio, e / bound[i]);
      if (direct[i] > 0) worst_scaled = std::fmax(worst_scaled, e / direct[i]);
    }
  }
  const double rel = ref2 > 0 ? std::sqrt(err2 / ref2) : std::sqrt(err2);
  const double rel_bound = ref2 > 0 ? std::sqrt(bound2 / ref2) : std::sqrt(bound2);
  CHECK(rel <= rel_bound);
  MESSAGE("F(" << m << ",3) C" << k.c << " " << k.h << "x" << k.w << " O" << k.o << " batch "
               << k.batch << ": rel L2 " << rel << " (bound " << rel_bound
               << "), max |err|/bound " << worst_ratio << ", max |err|/sum|w||x| " << worst_scaled);
}

std::vector<lwit::kernels::Isa> available_bodies() {
  std::vector<lwit::kernels::Isa> v;
  using lwit::kernels::Isa;
  for (Isa isa : {Isa::kPlain, Isa::kAvx2, Isa::kAvx512, Isa::kNeon})
    if (lwit::kernels::isa_available(isa)) v.push_back(isa);
  return v;
}

}  // namespace

TEST_CASE("winograd_conv3x3 is within the fp32 error bound of the naive conv, on every body") {
  const lwit::kernels::Isa before = lwit::kernels::active_isa();
  for (int tile : {2, 4}) {
    for (const Case& k : kCases) {
      CAPTURE(tile);
      CAPTURE(k.c);
      CAPTURE(k.h);
      CAPTURE(k.w);
      CAPTURE(k.o);
      CAPTURE(k.batch);
      const Data d = make(k);
      REQUIRE(lwit::kernels::set_isa(lwit::kernels::Isa::kPlain));
      const std::vector<float> plain = run_wino(tile, k, d, lwit::serial_executor(), false);
      check_against_reference(tile, k, d, plain);
      if (k.batch == 1) {
        // The per-call weight transform gives the same bits as the separate one.
        const std::vector<float> direct = run_wino(tile, k, d, lwit::serial_executor(), true);
        CHECK(first_difference(plain.data(), direct.data(), plain.size()) == -1);
      }
      for (lwit::kernels::Isa isa : available_bodies()) {
        const std::string body = lwit::kernels::isa_name(isa);
        CAPTURE(body);
        REQUIRE(lwit::kernels::set_isa(isa));
        lwit_test::ReverseExecutor reverse;
        lwit_test::ThreadedExecutor two(2), three(3);
        for (lwit::Executor* ex : {static_cast<lwit::Executor*>(&reverse),
                                   static_cast<lwit::Executor*>(&two),
                                   static_cast<lwit::Executor*>(&three)}) {
          // (the test's threaded executors start std::threads: allocations not counted)
          const std::vector<float> out = run_wino(tile, k, d, *ex, false, ex == &reverse);
          CHECK(first_difference(plain.data(), out.data(), plain.size()) == -1);
        }
      }
    }
  }
  lwit::kernels::set_isa(before);
}

TEST_CASE("winograd scratch: the stated bytes suffice at any alignment, one byte less fails") {
  // One block (one lane whatever the executor), and several blocks (a lane per thread, up
  // to kWinogradLanes, on an executor of >= 2 threads; one lane on the serial executor).
  const Case cases[] = {{19, 11, 9, 13, 1, true, false, true}, {6, 45, 37, 5, 1, true, true, true}};
  lwit_test::ThreadedExecutor two(2);
  for (const Case& k : cases) {
    const Data d = make(k);
    for (int tile : {2, 4}) {
      CAPTURE(k.h);
      CAPTURE(tile);
      std::vector<float> u(lwit::winograd_weight_floats(tile, k.c, k.o));
      REQUIRE(lwit::winograd_transform_weights(tile, k.c, k.o, d.w.data(), u.data(),
                                               lwit::serial_executor()).ok());
      const int blocks = lwit::winograd_blocks(tile, k.h, k.w, 1);
      CHECK(lwit::winograd_lanes(blocks, 2) == (blocks > 1 ? 2 : 1));
      CHECK(lwit::winograd_lanes(blocks, 1) == 1);
      for (int threads : {1, 2}) {
        CAPTURE(threads);
        lwit::Executor& ex = threads == 1 ? lwit::serial_executor() : static_cast<lwit::Executor&>(two);
        for (int with_weights = 0; with_weights < 2; ++with_weights) {
          CAPTURE(with_weights);
          const std::size_t bytes =
              with_weights ? lwit::winograd_conv3x3_scratch_bytes(tile, k.c, k.o, k.h, k.w, threads)
                           : lwit::winograd_conv3x3_transformed_scratch_bytes(tile, k.c, k.o, k.h, k.w, 1,
                                                                              threads);
          // The any-size bound covers this size.
          CHECK(bytes <= (with_weights ? lwit::winograd_conv3x3_scratch_bytes(tile, k.c, k.o)
                                       : lwit::winograd_conv3x3_transformed_scratch_bytes(tile, k.c, k.o)));
          std::vector<unsigned char> storage(bytes + 128);
          // Offset 1 past a 64-byte boundary: the worst alignment pad (63 bytes).
          unsigned char* aligned =
              storage.data() + (64 - reinterpret_cast<std::uintptr_t>(storage.data()) % 64) % 64;
          for (int offset : {0, 1, 17, 63}) {
            for (int less = 0; less < 2; ++less) {
              if (less && offset != 1) continue;
              CAPTURE(offset);
              CAPTURE(less);
              lwit::Arena arena(aligned + offset, bytes - less);
              std::vector<float> out(d.image_out, 0.0f);
              const lwit::Status st =
                  with_weights
                      ? lwit::winograd_conv3x3(tile, d.s, d.in.data(), d.w.data(), d.ep, out.data(), arena, ex)
                      : lwit::winograd_conv3x3_transformed(tile, d.s, 1, d.in.data(), u.data(), d.ep,
                                                           out.data(), arena, ex);
              if (less) {
                CHECK(st.code == lwit::StatusCode::kWorkspaceTooSmall);
              } else {
                CHECK_MESSAGE(st.ok(), st.message);
                CHECK(arena.used() == 0);  // everything released
                CHECK(arena.high_water() <= bytes);
              }
            }
          }
        }
      }
    }
  }
}

TEST_CASE("winograd_conv3x3 rejects what it does not compute") {
  const Case k{4, 6, 6, 4, 1, false, false, false};
  const Data d = make(k);
  std::vector<float> out(d.image_out);
  lwit_test::TestArena arena(lwit::winograd_conv3x3_scratch_bytes(4, k.c, k.o, k.h, k.w));
  lwit::Executor& ex = lwit::serial_executor();
  const Conv2dShape bad[] = {lwit::conv_shape(4, 6, 6, 4, 3, 2, 1), lwit::conv_shape(4, 6, 6, 4, 3, 1, 0),
                             lwit::conv_shape(4, 6, 6, 4, 3, 1, 1, 2), lwit::conv_shape(4, 6, 6, 4, 1, 1, 0)};
  for (const Conv2dShape& s : bad) {
    CHECK_FALSE(lwit::winograd_conv3x3_applies(s));
    CHECK(lwit::winograd_conv3x3(4, s, d.in.data(), d.w.data(), d.ep, out.data(), arena.arena, ex).code ==
          lwit::StatusCode::kInvalidArgument);
  }
  CHECK(lwit::winograd_conv3x3_applies(d.s));
  CHECK(lwit::winograd_conv3x3(3, d.s, d.in.data(), d.w.data(), d.ep, out.data(), arena.arena, ex).code ==
        lwit::StatusCode::kInvalidArgument);
  CHECK(lwit::winograd_conv3x3(4, d.s, nullptr, d.w.data(), d.ep, out.data(), arena.arena, ex).code ==
        lwit::StatusCode::kInvalidArgument);
  CHECK(lwit::winograd_conv3x3_transformed(4, d.s, 0, d.in.data(), d.w.data(), d.ep, out.data(),
                                           arena.arena, ex).code == lwit::StatusCode::kInvalidArgument);
}
