// The int8 GEMM / FC / convolution bodies against the naive integer reference
// (kernels/reference/int8_gemm.h): bit for bit, on odd shapes (M, N, K not multiples of any
// tile, K = 1, tiny and large, several column blocks), zero points and clamps at their
// extremes, u8 and int32 outputs, plain and transposed stores, at 1, 2 and 3 threads and in
// reversed work order, with no heap allocation. Every body this build and CPU can run is
// tested (or the one LWIT_INT8_ISA names: ctest runs the program once per body).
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

using int8_test::Body;
using int8_test::Rng;

struct Executors {
  lwit::ThreadPool one{1}, two{2}, three{3};
  lwit_test::ReverseExecutor reverse;
  lwit::Executor* all[4] = {&one, &two, &three, &reverse};
};

Executors& executors() {
  static Executors e;
  static const bool warm = (int8_test::warm_up(e.all, 4), true);
  (void)warm;
  return e;
}

// Runs `call` (one kernel call writing `got`) on every body and executor and compares it
// with `expected`; the reported context names the body and thread count.
template <typename Call>
void check_all(const std::vector<uint8_t>& expected_u8, const std::vector<int32_t>& expected_i32,
               std::vector<uint8_t>& got_u8, std::vector<int32_t>& got_i32, const Call& call) {
  for (const Body& b : int8_test::bodies_under_test()) {
    lwit::int8_detail::set_active_int8_body(b.body);
    for (lwit::Executor* ex : executors().all) {
      CAPTURE(std::string(b.name));
      CAPTURE(ex->threads());
      std::memset(got_u8.data(), 0xA5, got_u8.size());
      std::memset(got_i32.data(), 0xA5, got_i32.size() * 4);
      lwit_test::TestArena arena(lwit::kInt8GemmScratchBytes);
      lwit::Status st;
      {
        lwit_test::AllocationCounter counter;
        st = call(arena.arena, *ex);
        CHECK(counter.count() == 0);
      }
      REQUIRE_MESSAGE(st.ok(), st.message);
      CHECK(got_u8 == expected_u8);
      CHECK(got_i32 == expected_i32);
    }
  }
  lwit::int8_detail::set_active_int8_body(nullptr);  // the kernel table's body again
}

struct Shape {
  int M, N, K;
};

const Shape kShapes[] = {
    {1, 1, 1},    {1, 1, 4},     {3, 5, 7},      {13, 33, 1},    {12, 32, 16},  {4, 31, 3},
    {25, 70, 130}, {7, 64, 577}, {64, 100, 576}, {17, 9, 2305},  {6, 300, 12544}, {200, 45, 64},
    {37, 129, 147},
};

const int kZeroPoints[][2] = {{0, 0}, {255, 255}, {1, 128}, {128, 1}, {254, 37}};

// One int8_gemm / int8_gemm_xt case: u8 output (plain or transposed store) and int32 output.
void check_gemm_case(const Shape& s, int variant, bool xt) {
  Rng rng(uint64_t(s.M) * 1000003 + s.N * 1009 + s.K + variant * 77 + (xt ? 5 : 0));
  const int zx = kZeroPoints[variant % 5][0], zo = kZeroPoints[variant % 5][1];
  const int8_test::Weights w = int8_test::random_weights(s.M, s.K, rng, -128, 127, variant % 3);
  int8_test::Requant r = int8_test::random_requant(s.M, rng, zx, zo, 1 << 20, variant % 4 != 3);
  if (variant % 2) {  // a fused ReLU-like clamp
    r.rq.out_min = zo;
    r.rq.out_max = zo < 200 ? zo + 50 : 255;
  }
  const int ldx = xt ? s.K + variant % 3 : s.N + variant % 2;
  const std::vector<uint8_t> X = int8_test::random_u8(std::size_t(xt ? s.N : s.K) * ldx, rng);
  const bool transposed = variant % 2 == 1;
  lwit::Int8Output out8, out32;
  out8.ld = transposed ? s.M + 1 : s.N + 2;
  out8.transposed = transposed;
  out32.transposed = !transposed;
  out32.ld = out32.transposed ? s.M : s.N;
  const std::size_t n8 = std::size_t(transposed ? s.N : s.M) * out8.ld;
  const std::size_t n32 = std::size_t(out32.transposed ? s.N : s.M) * out32.ld;
  std::vector<uint8_t> exp8(n8, 0xA5), got8(n8);
  std::vector<int32_t> exp32(n32, int32_t(0xA5A5A5A5)), got32(n32);
  out8.u8 = exp8.data();
  out32.i32 = exp32.data();
  const long ks = xt ? 1 : ldx, js = xt ? ldx : 1;
  lwit::reference::int8_gemm(s.M, s.N, s.K, w.data.data(), w.ldw, X.data(), ks, js, r.rq, out8);
  lwit::reference::int8_gemm(s.M, s.N, s.K, w.data.data(), w.ldw, X.data(), ks, js, r.rq, out32);
  out8.u8 = got8.data();
  out32.i32 = got32.data();
  check_all(exp8, exp32, got8, got32, [&](lwit::Arena& arena, lwit::Executor& ex) {
    auto f = xt ? &lwit::int8_gemm_xt : &lwit::int8_gemm;
    lwit::Status st = f(s.M, s.N, s.K, w.view(), X.data(), ldx, r.rq, out8, arena, ex);
    if (!st.ok()) return st;
    return f(s.M, s.N, s.K, w.view(), X.data(), ldx, r.rq, out32, arena, ex);
  });
}

}  // namespace

TEST_CASE("int8 gemm (X plain, conv-like) equals the reference on every body and thread count") {
  int variant = 0;
  for (const Shape& s : kShapes) {
    CAPTURE(s.M);
    CAPTURE(s.N);
    CAPTURE(s.K);
    check_gemm_case(s, variant++, false);
  }
}

TEST_CASE("int8 gemm_xt (fully connected) equals the reference on every body and thread count") {
  int variant = 0;
  for (const Shape& s : kShapes) {
    CAPTURE(s.M);
    CAPTURE(s.N);
    CAPTURE(s.K);
    check_gemm_case(s, variant++, true);
  }
}

TEST_CASE("int8 gemm: the longest K at the extreme values sums exactly in int32") {
  const int M = 3, N = 33, K = lwit::kInt8MaxK;
  // |sum| = 128 * 255 * 65536 = 2,139,095,040 < 2^31: the largest accumulator there is.
  struct Extreme {
    int w, x, zx;
  };
  for (const Extreme& e : {Extreme{-128, 255, 0}, Extreme{-128, 0, 255}, Extreme{127, 0, 255}}) {
    Rng rng(9);
    int8_test::Weights w = int8_test::random_weights(M, K, rng, e.w, e.w);
    const std::vector<uint8_t> X(std::size_t(K) * N, uint8_t(e.x));
    int8_test::Requant r = int8_test::random_requant(M, rng, e.zx, 0, 0, false);
    lwit::Int8Output out8, out32;
    out8.ld = out32.ld = N;
    std::vector<uint8_t> exp8(std::size_t(M) * N), got8(exp8.size());
    std::vector<int32_t> exp32(std::size_t(M) * N), got32(exp32.size());
    out8.u8 = exp8.data();
    out32.i32 = exp32.data();
    lwit::reference::int8_gemm(M, N, K, w.data.data(), w.ldw, X.data(), N, 1, r.rq, out8);
    lwit::reference::int8_gemm(M, N, K, w.data.data(), w.ldw, X.data(), N, 1, r.rq, out32);
    CHECK(exp32[0] == int32_t(int64_t(e.w) * (e.x - e.zx) * K));
    out8.u8 = got8.data();
    out32.i32 = got32.data();
    check_all(exp8, exp32, got8, got32, [&](lwit::Arena& arena, lwit::Executor& ex) {
      lwit::Status st = lwit::int8_gemm(M, N, K, w.view(), X.data(), N, r.rq, out8, arena, ex);
      if (!st.ok()) return st;
      return lwit::int8_gemm(M, N, K, w.view(), X.data(), N, r.rq, out32, arena, ex);
    });
  }
}

TEST_CASE("int8 requantisation: the one rounding rule at its edges") {
  using lwit::reference::int8_requantize;
  // 5 * 2^30 / 2^31 = 2.5 rounds half up to 3; -2.5 to -2 (toward +infinity).
  CHECK(int8_requantize(5, 1 << 30, 31, 100, 0, 255) == 103);
  CHECK(int8_requantize(-5, 1 << 30, 31, 100, 0, 255) == 98);
  CHECK(int8_requantize(-7, 1 << 30, 31, 100, 0, 255) == 97);  // -3.5 -> -3
  CHECK(int8_requantize(7, 1 << 30, 31, 100, 0, 255) == 104);  // 3.5 -> 4
  CHECK(int8_requantize(int32_t(0x7fffffff), 0x7fffffff, 62, 0, 0, 255) == 1);  // 1 - 2^-30
  CHECK(int8_requantize(int32_t(0x80000000), 0x7fffffff, 1, 128, 0, 255) == 0);
  CHECK(int8_requantize(1000, 1 << 30, 32, 10, 10, 60) == 60);  // clamped to out_max
}

TEST_CASE("int8 gemm refuses bad arguments and a small workspace") {
  Rng rng(3);
  int8_test::Weights w = int8_test::random_weights(4, 6, rng);
  int8_test::Requant r = int8_test::random_requant(4, rng, 3, 4, 10);
  const std::vector<uint8_t> X(64, 1);
  std::vector<uint8_t> out(64);
  lwit::Int8Output o;
  o.u8 = out.data();
  o.ld = 8;
  lwit_test::TestArena arena(lwit::kInt8GemmScratchBytes);
  lwit::Executor& ex = lwit::serial_executor();
  CHECK(lwit::int8_gemm(4, 8, 6, w.view(), X.data(), 8, r.rq, o, arena.arena, ex).ok());
  CHECK_FALSE(lwit::int8_gemm(4, 8, lwit::kInt8MaxK + 1, w.view(), X.data(), 8, r.rq, o, arena.arena, ex).ok());
  CHECK_FALSE(lwit::int8_gemm(4, 9, 6, w.view(), X.data(), 8, r.rq, o, arena.arena, ex).ok());  // ldx < N
  lwit::Int8Requant bad = r.rq;
  bad.input_zero_point = 256;
  CHECK_FALSE(lwit::int8_gemm(4, 8, 6, w.view(), X.data(), 8, bad, o, arena.arena, ex).ok());
  bad = r.rq;
  bad.out_min = 9;
  bad.out_max = 8;
  CHECK_FALSE(lwit::int8_gemm(4, 8, 6, w.view(), X.data(), 8, bad, o, arena.arena, ex).ok());
  r.shift[2] = 63;
  CHECK_FALSE(lwit::int8_gemm(4, 8, 6, w.view(), X.data(), 8, r.rq, o, arena.arena, ex).ok());
  r.shift[2] = 30;
  r.mult[1] = -1;
  CHECK_FALSE(lwit::int8_gemm(4, 8, 6, w.view(), X.data(), 8, r.rq, o, arena.arena, ex).ok());
  r.mult[1] = 1 << 30;
  w.data[std::size_t(3) * w.ldw + 7] = 1;  // K = 6: bytes 6, 7 of each row must be 0
  const lwit::Status pad = lwit::int8_gemm(4, 8, 6, w.view(), X.data(), 8, r.rq, o, arena.arena, ex);
  CHECK_FALSE(pad.ok());
  CHECK(std::string(pad.message).find("zero-padded") != std::string::npos);
  w.data[std::size_t(3) * w.ldw + 7] = 0;
  lwit_test::TestArena small(lwit::kInt8GemmScratchBytes - 128);
  CHECK(lwit::int8_gemm(4, 8, 6, w.view(), X.data(), 8, r.rq, o, small.arena, ex).code ==
        lwit::StatusCode::kWorkspaceTooSmall);
}
