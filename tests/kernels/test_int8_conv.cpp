// int8_conv2d against the naive integer convolution (kernels/reference/int8_gemm.h): bit
// for bit on every body, at 1, 2 and 3 threads and in reversed work order, for the
// layer kinds of the detector (3x3 stride 1 and 2, 1x1 on the direct path and strided,
// 7x7 stride 2, dilation, rectangular kernels, images smaller than a panel), with the
// padding at the input's zero point.
#include <doctest/doctest.h>

#include <cstring>
#include <string>
#include <vector>

#include "test_harness.h"
#include "alloc_counter.h"
#include "int8_test_util.h"
#include "kernels/reference/int8_gemm.h"
#include "lwit/thread_pool.h"

namespace {

using int8_test::Rng;

struct ConvCase {
  lwit::Conv2dShape s;
  int zx, zo;
};

lwit::Conv2dShape shape(int c, int h, int w, int o, int kh, int kw, int stride, int pad,
                        int dilation = 1) {
  lwit::Conv2dShape s = lwit::conv_shape(c, h, w, o, 1, stride, pad, dilation);
  s.kernel_h = kh;
  s.kernel_w = kw;
  return s;
}

void check_conv(const ConvCase& c, int variant) {
  const lwit::Conv2dShape& s = c.s;
  Rng rng(uint64_t(variant) * 7919 + s.in_c * 31 + s.out_c);
  const int K = s.k_size();
  const int8_test::Weights w = int8_test::random_weights(s.out_c, K, rng, -128, 127, variant % 2);
  int8_test::Requant r = int8_test::random_requant(s.out_c, rng, c.zx, c.zo, 1 << 18);
  if (variant % 2) r.rq.out_min = c.zo;  // ReLU
  const std::vector<uint8_t> input =
      int8_test::random_u8(std::size_t(s.in_c) * s.in_h * s.in_w, rng);
  const std::size_t n = std::size_t(s.out_c) * s.out_h() * s.out_w();
  lwit::Int8Output out8, out32;
  std::vector<uint8_t> exp8(n), got8(n);
  std::vector<int32_t> exp32(n), got32(n);
  out8.u8 = exp8.data();
  out32.i32 = exp32.data();
  lwit::reference::int8_conv2d(s, input.data(), w.data.data(), w.ldw, r.rq, out8);
  lwit::reference::int8_conv2d(s, input.data(), w.data.data(), w.ldw, r.rq, out32);
  out8.u8 = got8.data();
  out32.i32 = got32.data();
  static lwit::ThreadPool one(1), two(2), three(3);
  static lwit_test::ReverseExecutor reverse;
  lwit::Executor* executors[] = {&one, &two, &three, &reverse};
  int8_test::warm_up(executors, 4);
  for (const int8_test::Body& b : int8_test::bodies_under_test()) {
    lwit::int8_detail::set_active_int8_body(b.body);
    for (lwit::Executor* ex : executors) {
      CAPTURE(std::string(b.name));
      CAPTURE(ex->threads());
      std::memset(got8.data(), 0xA5, n);
      std::memset(got32.data(), 0xA5, n * 4);
      lwit_test::TestArena arena(lwit::kInt8GemmScratchBytes);
      lwit::Status st8, st32;
      {
        lwit_test::AllocationCounter counter;
        st8 = lwit::int8_conv2d(s, input.data(), w.view(), r.rq, out8, arena.arena, *ex);
        st32 = lwit::int8_conv2d(s, input.data(), w.view(), r.rq, out32, arena.arena, *ex);
        CHECK(counter.count() == 0);
      }
      REQUIRE_MESSAGE(st8.ok(), st8.message);
      REQUIRE_MESSAGE(st32.ok(), st32.message);
      CHECK(got8 == exp8);
      CHECK(got32 == exp32);
    }
  }
  lwit::int8_detail::set_active_int8_body(nullptr);  // the kernel table's body again
}

}  // namespace

TEST_CASE("int8 conv2d equals the naive integer convolution on every body and thread count") {
  const ConvCase cases[] = {
      {shape(5, 9, 11, 7, 3, 3, 1, 1), 0, 0},       // 3x3 s1, K = 45
      {shape(16, 13, 10, 33, 3, 3, 2, 1), 255, 255},  // 3x3 s2
      {shape(12, 7, 9, 20, 1, 1, 1, 0), 128, 3},    // pointwise: X is the image itself
      {shape(24, 11, 11, 13, 1, 1, 2, 0), 1, 254},  // 1x1 s2 (downsample)
      {shape(3, 23, 19, 8, 7, 7, 2, 3), 37, 128},   // the stem, K = 147
      {shape(6, 12, 12, 5, 3, 3, 1, 2, 2), 200, 0}, // dilation 2
      {shape(4, 6, 17, 9, 1, 3, 1, 1), 9, 90},      // rectangular kernel
      {shape(3, 1, 1, 2, 1, 1, 1, 0), 0, 255},      // one pixel
      {shape(2, 2, 3, 3, 3, 3, 1, 1), 255, 1},      // mostly padding
      {shape(64, 10, 10, 70, 3, 3, 1, 1), 100, 100},  // K = 576, the 10x10 FPN level
  };
  int variant = 0;
  for (const ConvCase& c : cases) {
    CAPTURE(c.s.in_c);
    CAPTURE(c.s.out_c);
    CAPTURE(c.s.kernel_h);
    CAPTURE(c.s.stride_h);
    check_conv(c, variant++);
  }
}

TEST_CASE("int8 conv2d refuses a bad shape, a transposed output and wrong weights") {
  Rng rng(1);
  const lwit::Conv2dShape s = lwit::conv_shape(3, 5, 5, 4, 3, 1, 1);
  int8_test::Weights w = int8_test::random_weights(4, s.k_size(), rng);
  int8_test::Requant r = int8_test::random_requant(4, rng, 0, 0, 0);
  const std::vector<uint8_t> input(75, 7);
  std::vector<uint8_t> out(100);
  lwit::Int8Output o;
  o.u8 = out.data();
  lwit_test::TestArena arena(lwit::kInt8GemmScratchBytes);
  lwit::Executor& ex = lwit::serial_executor();
  CHECK(lwit::int8_conv2d(s, input.data(), w.view(), r.rq, o, arena.arena, ex).ok());
  lwit::Conv2dShape bad = s;
  bad.kernel_h = 9;  // larger than the padded input
  CHECK_FALSE(lwit::int8_conv2d(bad, input.data(), w.view(), r.rq, o, arena.arena, ex).ok());
  o.transposed = true;
  CHECK_FALSE(lwit::int8_conv2d(s, input.data(), w.view(), r.rq, o, arena.arena, ex).ok());
  o.transposed = false;
  lwit::Int8Weights short_rows = w.view();
  short_rows.ldw = 24;  // K = 27 needs rows of at least 28 bytes
  CHECK_FALSE(lwit::int8_conv2d(s, input.data(), short_rows, r.rq, o, arena.arena, ex).ok());
}
