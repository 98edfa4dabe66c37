// conv2d and conv_transpose2d_k2s2 against their naive references, exactly: strides,
// padding, dilation, non-square kernels, 1x1 fast path, residual + ReLU; 1, 2, 3 threads.
#include <doctest/doctest.h>

#include <vector>

#include "alloc_counter.h"
#include "test_harness.h"
#include "kernels/conv2d.h"
#include "kernels/conv_transpose2d.h"
#include "kernels/reference/conv2d.h"
#include "kernels/reference/conv_transpose2d.h"

using lwit::Conv2dShape;
using lwit_test::first_difference;
using lwit_test::random_floats;

namespace {

Conv2dShape shape(int c, int h, int w, int o, int kh, int kw, int sh, int sw, int ph, int pw,
                  int dh = 1, int dw = 1) {
  Conv2dShape s;
  s.in_c = c; s.in_h = h; s.in_w = w; s.out_c = o;
  s.kernel_h = kh; s.kernel_w = kw; s.stride_h = sh; s.stride_w = sw;
  s.pad_h = ph; s.pad_w = pw; s.dilation_h = dh; s.dilation_w = dw;
  return s;
}

struct ConvCase {
  Conv2dShape s;
  bool bias, residual, relu;
};

std::vector<float> run_conv(const ConvCase& c, lwit::Executor& ex, bool check_allocations,
                            std::vector<float>* reference) {
  const Conv2dShape& s = c.s;
  const std::size_t out_n = std::size_t(s.out_c) * s.out_h() * s.out_w();
  const auto in = random_floats(std::size_t(s.in_c) * s.in_h * s.in_w, 11 + s.in_c);
  const auto w = random_floats(std::size_t(s.out_c) * s.k_size(), 12 + s.out_c);
  const auto bias = random_floats(s.out_c, 13);
  const auto res = random_floats(out_n, 14);
  lwit::Conv2dEpilogue ep;
  ep.bias = c.bias ? bias.data() : nullptr;
  ep.residual = c.residual ? res.data() : nullptr;
  ep.relu = c.relu;
  std::vector<float> out(out_n, -5.0f);
  lwit_test::TestArena arena(lwit::conv2d_scratch_bytes());
  lwit::Status st;
  {
    lwit_test::AllocationCounter counter;
    st = lwit::conv2d(s, in.data(), w.data(), ep, out.data(), arena.arena, ex);
    if (check_allocations) CHECK(counter.count() == 0);
  }
  REQUIRE_MESSAGE(st.ok(), st.message);
  if (reference) {
    reference->assign(out_n, -5.0f);
    lwit::reference::conv2d(s, in.data(), w.data(), ep, reference->data());
  }
  return out;
}

const ConvCase kConvCases[] = {
    {shape(3, 37, 29, 8, 7, 7, 2, 2, 3, 3), true, false, true},       // stem-like
    {shape(5, 9, 11, 7, 3, 3, 1, 1, 1, 1), true, true, true},         // 3x3 + residual
    {shape(16, 13, 13, 20, 3, 3, 2, 2, 1, 1), true, false, false},    // strided 3x3
    {shape(33, 7, 9, 17, 1, 1, 1, 1, 0, 0), true, true, true},        // 1x1 fast path
    {shape(33, 7, 9, 17, 1, 1, 2, 2, 0, 0), true, false, false},      // downsample 1x1 s2
    {shape(6, 15, 12, 9, 3, 3, 1, 1, 2, 2, 2, 2), false, false, true}, // dilation 2
    {shape(4, 10, 8, 5, 3, 1, 1, 2, 1, 0), true, true, false},        // non-square
    {shape(2, 5, 5, 3, 5, 5, 1, 1, 0, 0), false, false, false},       // 1x1 output
    {shape(300, 6, 6, 30, 3, 3, 1, 1, 1, 1), true, true, true},       // K = 2700: many K blocks
    {shape(8, 30, 25, 16, 3, 3, 1, 1, 1, 1), true, false, true},      // N = 750: two N blocks
    {shape(1, 1, 1, 1, 1, 1, 1, 1, 0, 0), true, false, false},
};

}  // namespace

TEST_CASE("conv2d matches the naive reference exactly, for any thread count") {
  for (const ConvCase& c : kConvCases) {
    CAPTURE(c.s.in_c);
    CAPTURE(c.s.in_h);
    CAPTURE(c.s.out_c);
    CAPTURE(c.s.kernel_h);
    CAPTURE(c.s.stride_h);
    std::vector<float> expected;
    const auto serial = run_conv(c, lwit::serial_executor(), true, &expected);
    CHECK(first_difference(serial.data(), expected.data(), expected.size()) == -1);
    lwit_test::ReverseExecutor reverse;
    const auto reversed = run_conv(c, reverse, true, nullptr);
    CHECK(first_difference(reversed.data(), serial.data(), serial.size()) == -1);
    for (int threads : {2, 3}) {
      lwit_test::ThreadedExecutor ex(threads);
      const auto threaded = run_conv(c, ex, false, nullptr);
      CHECK(first_difference(threaded.data(), serial.data(), serial.size()) == -1);
    }
  }
}

TEST_CASE("conv2d refuses bad shapes and a small workspace") {
  std::vector<float> buf(1024, 1.0f), out(1024);
  lwit::Conv2dEpilogue ep;
  lwit_test::TestArena enough(lwit::conv2d_scratch_bytes());
  lwit_test::TestArena small(1024);
  auto& ex = lwit::serial_executor();
  CHECK(lwit::conv2d(shape(2, 4, 4, 2, 3, 3, 1, 1, 1, 1), buf.data(), buf.data(), ep, out.data(),
                     small.arena, ex).code == lwit::StatusCode::kWorkspaceTooSmall);
  CHECK(lwit::conv2d(shape(2, 2, 2, 2, 5, 5, 1, 1, 0, 0), buf.data(), buf.data(), ep, out.data(),
                     enough.arena, ex).code == lwit::StatusCode::kInvalidArgument);
  // Kernel larger than the input with a stride that would round the extent up to 1.
  CHECK(lwit::conv2d(shape(2, 2, 2, 2, 5, 5, 4, 4, 0, 0), buf.data(), buf.data(), ep, out.data(),
                     enough.arena, ex).code == lwit::StatusCode::kInvalidArgument);
  CHECK(lwit::conv2d(shape(2, 4, 4, 2, 3, 3, 0, 1, 1, 1), buf.data(), buf.data(), ep, out.data(),
                     enough.arena, ex).code == lwit::StatusCode::kInvalidArgument);
  CHECK(lwit::conv2d(shape(2, 4, 4, 2, 3, 3, 1, 1, 1, 1), nullptr, buf.data(), ep, out.data(),
                     enough.arena, ex).code == lwit::StatusCode::kInvalidArgument);
}

TEST_CASE("conv_transpose2d_k2s2 matches the naive reference exactly") {
  struct Case { int c, h, w, o; bool bias, relu; };
  for (const Case& c : {Case{5, 3, 4, 7, true, true}, Case{40, 14, 14, 19, true, false},
                        Case{1, 1, 1, 1, false, false}, Case{300, 5, 3, 2, true, true}}) {
    CAPTURE(c.c);
    CAPTURE(c.o);
    const auto in = random_floats(std::size_t(c.c) * c.h * c.w, 21);
    const auto w = random_floats(std::size_t(c.c) * c.o * 4, 22);
    const auto bias = random_floats(c.o, 23);
    const std::size_t out_n = std::size_t(c.o) * 4 * c.h * c.w;
    std::vector<float> expected(out_n), serial(out_n, -1.0f), threaded(out_n, -2.0f);
    lwit::reference::conv_transpose2d_k2s2(c.c, c.h, c.w, c.o, in.data(), w.data(),
                                           c.bias ? bias.data() : nullptr, c.relu, expected.data());
    lwit_test::TestArena arena(lwit::conv_transpose2d_k2s2_scratch_bytes(c.c, c.h, c.w, c.o));
    {
      lwit_test::AllocationCounter counter;
      const auto st = lwit::conv_transpose2d_k2s2(c.c, c.h, c.w, c.o, in.data(), w.data(),
                                                  c.bias ? bias.data() : nullptr, c.relu,
                                                  serial.data(), arena.arena, lwit::serial_executor());
      REQUIRE_MESSAGE(st.ok(), st.message);
      CHECK(counter.count() == 0);
    }
    CHECK(first_difference(serial.data(), expected.data(), out_n) == -1);
    lwit_test::ThreadedExecutor ex(3);
    REQUIRE(lwit::conv_transpose2d_k2s2(c.c, c.h, c.w, c.o, in.data(), w.data(),
                                        c.bias ? bias.data() : nullptr, c.relu, threaded.data(),
                                        arena.arena, ex).ok());
    CHECK(first_difference(threaded.data(), expected.data(), out_n) == -1);
    CHECK(arena.arena.used() == 0);
  }
}
