// gemm: the optimized body against reference::gemm, exactly, on odd shapes and every
// epilogue; 1, 2, 3 threads and reversed work order give identical bits; no heap use.
// gemm_prepacked_b (B in the weight file's layout 1 panels): the same, and the same bits
// as gemm with trans_b.
#include <doctest/doctest.h>

#include <cmath>
#include <vector>

#include "alloc_counter.h"
#include "test_harness.h"
#include "kernels/gemm.h"
#include "kernels/reference/gemm.h"

using lwit::BiasAxis;
using lwit::GemmEpilogue;
using lwit_test::first_difference;
using lwit_test::random_floats;

namespace {

struct Case {
  int M, N, K;
  bool trans_b;
  BiasAxis bias;
  bool residual, relu;
  int pad;  // extra elements on every leading dimension
};

// Runs the optimized gemm on `ex`, returns C (ldc = N + pad).
// The allocation count is checked for the executors that do not allocate themselves.
std::vector<float> run(const Case& c, lwit::Executor& ex, std::vector<float>* reference,
                       bool executor_allocates = false) {
  const int lda = c.K + c.pad, ldc = c.N + c.pad;
  const int ldb = (c.trans_b ? c.K : c.N) + c.pad;
  const auto A = random_floats(std::size_t(c.M) * lda, 1 + c.M);
  const auto B = random_floats(std::size_t(c.trans_b ? c.N : c.K) * ldb, 2 + c.N);
  const auto bias = random_floats(c.bias == BiasAxis::kPerRow ? c.M : c.N, 3);
  const auto res = random_floats(std::size_t(c.M) * ldc, 4);
  GemmEpilogue ep;
  ep.bias_axis = c.bias;
  ep.bias = c.bias == BiasAxis::kNone ? nullptr : bias.data();
  ep.residual = c.residual ? res.data() : nullptr;
  ep.ldr = ldc;
  ep.relu = c.relu;
  std::vector<float> C(std::size_t(c.M) * ldc, -7.0f);
  lwit_test::TestArena arena(lwit::gemm_scratch_bytes());
  lwit::Status st;
  {
    lwit_test::AllocationCounter counter;
    st = lwit::gemm(c.M, c.N, c.K, A.data(), lda, B.data(), ldb, c.trans_b, C.data(), ldc, ep,
                    arena.arena, ex);
    if (!executor_allocates) CHECK(counter.count() == 0);
  }
  REQUIRE_MESSAGE(st.ok(), st.message);
  CHECK(arena.arena.used() == 0);
  if (reference) {
    reference->assign(std::size_t(c.M) * ldc, -7.0f);
    lwit::reference::gemm(c.M, c.N, c.K, A.data(), lda, B.data(), ldb, c.trans_b,
                          reference->data(), ldc, ep);
  }
  return C;
}

const Case kCases[] = {
    {1, 1, 1, false, BiasAxis::kNone, false, false, 0},
    {1, 1, 1, true, BiasAxis::kPerCol, false, true, 3},
    {3, 5, 7, false, BiasAxis::kPerRow, true, true, 1},
    {14, 32, 256, false, BiasAxis::kPerRow, false, false, 0},
    {15, 33, 257, true, BiasAxis::kPerCol, true, false, 2},
    {13, 31, 255, false, BiasAxis::kNone, true, true, 0},
    {29, 600, 300, false, BiasAxis::kPerRow, true, true, 5},   // N > one block, K > one block
    {64, 100, 513, true, BiasAxis::kPerCol, false, true, 0},
    {100, 17, 1000, true, BiasAxis::kPerCol, false, true, 1},   // FC-like: rows = batch
    {2, 1100, 3, false, BiasAxis::kPerRow, false, false, 0},
    {7, 4500, 64, false, BiasAxis::kPerRow, true, true, 0},    // small K, many N blocks
    {57, 1, 45, false, BiasAxis::kPerRow, true, true, 0},
};

}  // namespace

TEST_CASE("gemm matches the reference exactly, for any thread count") {
  for (const Case& c : kCases) {
    CAPTURE(c.M);
    CAPTURE(c.N);
    CAPTURE(c.K);
    CAPTURE(c.trans_b);
    std::vector<float> expected;
    const auto serial = run(c, lwit::serial_executor(), &expected);
    CHECK(first_difference(serial.data(), expected.data(), expected.size()) == -1);
    lwit_test::ReverseExecutor reverse;
    const auto reversed = run(c, reverse, nullptr);
    CHECK(first_difference(reversed.data(), serial.data(), serial.size()) == -1);
    for (int threads : {2, 3}) {
      lwit_test::ThreadedExecutor ex(threads);
      const auto threaded = run(c, ex, nullptr, true);
      CHECK(first_difference(threaded.data(), serial.data(), serial.size()) == -1);
    }
  }
}

TEST_CASE("gemm leaves the padding of C untouched and applies relu") {
  const Case c{5, 9, 11, false, BiasAxis::kNone, false, true, 4};
  const auto C = run(c, lwit::serial_executor(), nullptr);
  for (int i = 0; i < c.M; ++i) {
    for (int j = 0; j < c.N; ++j) CHECK(C[i * (c.N + 4) + j] >= 0.0f);
    for (int j = c.N; j < c.N + 4; ++j) CHECK(C[i * (c.N + 4) + j] == -7.0f);
  }
}

TEST_CASE("gemm refuses bad arguments and a small workspace") {
  std::vector<float> a(64, 1.0f), b(64, 1.0f), c(64);
  lwit_test::TestArena small(lwit::gemm_scratch_bytes() - 128);
  lwit_test::TestArena enough(lwit::gemm_scratch_bytes());
  GemmEpilogue ep;
  auto& ex = lwit::serial_executor();
  CHECK(lwit::gemm(4, 4, 4, a.data(), 4, b.data(), 4, false, c.data(), 4, ep, small.arena, ex)
            .code == lwit::StatusCode::kWorkspaceTooSmall);
  CHECK(lwit::gemm(0, 4, 4, a.data(), 4, b.data(), 4, false, c.data(), 4, ep, enough.arena, ex)
            .code == lwit::StatusCode::kInvalidArgument);
  CHECK(lwit::gemm(4, 4, 4, a.data(), 3, b.data(), 4, false, c.data(), 4, ep, enough.arena, ex)
            .code == lwit::StatusCode::kInvalidArgument);
  CHECK(lwit::gemm(4, 4, 4, a.data(), 4, nullptr, 4, false, c.data(), 4, ep, enough.arena, ex)
            .code == lwit::StatusCode::kInvalidArgument);
  ep.bias_axis = BiasAxis::kPerRow;  // without a bias pointer
  CHECK(lwit::gemm(4, 4, 4, a.data(), 4, b.data(), 4, false, c.data(), 4, ep, enough.arena, ex)
            .code == lwit::StatusCode::kInvalidArgument);
}

namespace {

// W [N x K] (row-major, ldw) in gemm_prepacked_b's panels, written from gemm.h's formula
// op(B)[k][j] = W[j][k] at ((j / 32) * K + k) * 32 + j % 32; the padding columns of the
// last panel hold `pad_value` (zeros in a converted file; any value must be ignored).
float* pack_panels(const std::vector<float>& W, int N, int K, int ldw, float pad_value,
                   lwit::Arena& arena) {
  float* packed = arena.alloc<float>(lwit::gemm_prepacked_b_floats(N, K));
  REQUIRE(packed != nullptr);
  const int panels = (N + lwit::kGemmPanel - 1) / lwit::kGemmPanel;
  for (int p = 0; p < panels; ++p)
    for (int k = 0; k < K; ++k)
      for (int c = 0; c < lwit::kGemmPanel; ++c) {
        const int j = p * lwit::kGemmPanel + c;
        packed[(std::size_t(p) * K + k) * lwit::kGemmPanel + c] =
            j < N ? W[std::size_t(j) * ldw + k] : pad_value;
      }
  return packed;
}

// FC-like cases (rows = batch, W = [N x K] = [out x in]): N not a multiple of 32, K not
// a multiple of the K block, N over several N blocks, one row, and the box head's shape class.
const Case kPrepackedCases[] = {
    {1, 1, 1, true, BiasAxis::kPerCol, false, true, 0},
    {3, 5, 7, true, BiasAxis::kNone, true, false, 1},
    {15, 33, 257, true, BiasAxis::kPerCol, false, true, 2},
    {29, 119, 300, true, BiasAxis::kPerCol, false, false, 0},   // cls_score-like: 3 panels + 23
    {100, 476, 513, true, BiasAxis::kPerCol, false, false, 3},  // bbox_pred-like: 14 panels + 28
    {57, 1100, 45, true, BiasAxis::kPerRow, true, true, 0},     // 3 N blocks, row bias, residual
    {44, 64, 1030, true, BiasAxis::kPerCol, false, true, 0},    // K blocks: 2 of 512 (prepacked) or 4 of 256, then 6
};

}  // namespace

TEST_CASE("gemm_prepacked_b matches the reference and gemm(trans_b) exactly, for any thread count") {
  for (const Case& c : kPrepackedCases) {
    CAPTURE(c.M);
    CAPTURE(c.N);
    CAPTURE(c.K);
    const int lda = c.K + c.pad, ldc = c.N + c.pad, ldw = c.K + c.pad;
    const auto A = random_floats(std::size_t(c.M) * lda, 11 + c.M);
    const auto W = random_floats(std::size_t(c.N) * ldw, 12 + c.N);
    const auto bias = random_floats(c.bias == BiasAxis::kPerRow ? c.M : c.N, 13);
    const auto res = random_floats(std::size_t(c.M) * ldc, 14);
    GemmEpilogue ep;
    ep.bias_axis = c.bias;
    ep.bias = c.bias == BiasAxis::kNone ? nullptr : bias.data();
    ep.residual = c.residual ? res.data() : nullptr;
    ep.ldr = ldc;
    ep.relu = c.relu;
    std::vector<float> expected(std::size_t(c.M) * ldc, -7.0f), unpacked = expected;
    lwit::reference::gemm(c.M, c.N, c.K, A.data(), lda, W.data(), ldw, true, expected.data(), ldc, ep);
    lwit_test::TestArena scratch(lwit::gemm_scratch_bytes());
    REQUIRE(lwit::gemm(c.M, c.N, c.K, A.data(), lda, W.data(), ldw, true, unpacked.data(), ldc, ep,
                       scratch.arena, lwit::serial_executor())
                .ok());
    REQUIRE(first_difference(unpacked.data(), expected.data(), expected.size()) == -1);
    // NaN in the padding columns: a body that let them into C (or into a sum) would show.
    lwit_test::TestArena storage(lwit::gemm_prepacked_b_floats(c.N, c.K) * sizeof(float) + 64);
    const float* packed = pack_panels(W, c.N, c.K, ldw, std::nanf(""), storage.arena);
    auto run_prepacked = [&](lwit::Executor& ex, bool executor_allocates) {
      std::vector<float> C(std::size_t(c.M) * ldc, -7.0f);
      lwit::Status st;
      {
        lwit_test::AllocationCounter counter;
        st = lwit::gemm_prepacked_b(c.M, c.N, c.K, A.data(), lda, packed, C.data(), ldc, ep, ex);
        if (!executor_allocates) CHECK(counter.count() == 0);
      }
      REQUIRE_MESSAGE(st.ok(), st.message);
      return C;
    };
    const auto serial = run_prepacked(lwit::serial_executor(), false);
    CHECK(first_difference(serial.data(), expected.data(), expected.size()) == -1);
    lwit_test::ReverseExecutor reverse;
    const auto reversed = run_prepacked(reverse, false);
    CHECK(first_difference(reversed.data(), expected.data(), expected.size()) == -1);
    for (int threads : {2, 3}) {
      lwit_test::ThreadedExecutor ex(threads);
      const auto threaded = run_prepacked(ex, true);
      CHECK(first_difference(threaded.data(), expected.data(), expected.size()) == -1);
    }
  }
}

TEST_CASE("gemm_prepacked_b refuses bad arguments and a misaligned B") {
  lwit_test::TestArena storage((lwit::gemm_prepacked_b_floats(4, 4) + 16) * sizeof(float) + 64);
  float* b = storage.arena.alloc<float>(lwit::gemm_prepacked_b_floats(4, 4) + 16);
  REQUIRE(b != nullptr);
  std::vector<float> a(64, 1.0f), c(64);
  GemmEpilogue ep;
  auto& ex = lwit::serial_executor();
  CHECK(lwit::gemm_prepacked_b(4, 4, 4, a.data(), 4, b, c.data(), 4, ep, ex).ok());
  CHECK(lwit::gemm_prepacked_b(4, 4, 4, a.data(), 4, b + 1, c.data(), 4, ep, ex).code ==
        lwit::StatusCode::kInvalidArgument);
  CHECK(lwit::gemm_prepacked_b(4, 4, 4, a.data(), 4, nullptr, c.data(), 4, ep, ex).code ==
        lwit::StatusCode::kInvalidArgument);
  CHECK(lwit::gemm_prepacked_b(4, 0, 4, a.data(), 4, b, c.data(), 4, ep, ex).code ==
        lwit::StatusCode::kInvalidArgument);
  CHECK(lwit::gemm_prepacked_b(4, 4, 4, a.data(), 3, b, c.data(), 4, ep, ex).code ==
        lwit::StatusCode::kInvalidArgument);
  ep.bias_axis = BiasAxis::kPerCol;  // without a bias pointer
  CHECK(lwit::gemm_prepacked_b(4, 4, 4, a.data(), 4, b, c.data(), 4, ep, ex).code ==
        lwit::StatusCode::kInvalidArgument);
}
