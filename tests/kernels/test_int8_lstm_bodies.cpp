// int8_lstm_cell gives the same bits on every int8 body (LWIT_INT8_ISA: one body per ctest
// run, the VNNI bodies' loops emulated on x86, NEON and dotprod under qemu-aarch64) at 1, 2
// and 3 threads as on the plain body serially, on random cells, and int8_lstm_cells (a batch
// of cells) as int8_lstm_cell row by row: no fixture, so it runs
// wherever test_int8_kernels runs. test_int8_lstm checks the cell against the Python
// simulation itself.
#include <doctest/doctest.h>

#include <algorithm>
#include <cstddef>
#include <string>
#include <vector>

#include "alloc_counter.h"
#include "int8_test_util.h"
#include "kernels/int8/int8_lstm_cell.h"
#include "lwit/thread_pool.h"
#include "test_harness.h"

namespace {

// A random cell: weights over the whole s8 range, shifts that put some gate sums beyond
// int16 and most within, every cell shift in turn.
struct RandomCell {
  int8_test::Weights w_ih, w_hh;
  std::vector<int32_t> bias, ih_mult, ih_shift, hh_mult, hh_shift;
  lwit::Int8LstmCellWeights w;

  RandomCell(int I, int H, int8_test::Rng& rng)
      : w_ih(int8_test::random_weights(4 * H, I, rng, -127, 127)),
        w_hh(int8_test::random_weights(4 * H, H, rng, -127, 127)) {
    for (int r = 0; r < 4 * H; ++r) {
      bias.push_back(rng.range(-100000, 100000));
      ih_mult.push_back(rng.range(1 << 30, 0x7fffffff));
      hh_mult.push_back(rng.range(1 << 30, 0x7fffffff));
      ih_shift.push_back(rng.range(28, 40));
      hh_shift.push_back(rng.range(28, 40));
    }
    w.input = I;
    w.hidden = H;
    w.w_ih = w_ih.view();
    w.w_hh = w_hh.view();
    w.bias = bias.data();
    w.ih_multiplier = ih_mult.data();
    w.ih_shift = ih_shift.data();
    w.hh_multiplier = hh_mult.data();
    w.hh_shift = hh_shift.data();
    w.input_zero_point = rng.range(0, 255);
    w.h_zero_point = rng.range(64, 192);
    w.h_multiplier = rng.range(1 << 30, 0x7fffffff);
    w.h_shift = 53;
    w.cell_shift = rng.range(lwit::kInt8LstmMinCellShift, lwit::kInt8LstmMaxCellShift);
  }
};

struct State {
  std::vector<uint8_t> h;
  std::vector<int16_t> c;
};

// `steps` steps from (h0, c0) over the inputs xs (nullptr rows: zero inputs on odd steps).
State run(const RandomCell& cell, const std::vector<uint8_t>& xs, int steps, State s,
          lwit::Executor& ex) {
  lwit_test::TestArena arena(lwit::int8_lstm_cell_scratch_bytes(cell.w.hidden));
  for (int t = 0; t < steps; ++t) {
    const uint8_t* x = t % 2 == 1 ? nullptr : xs.data() + std::size_t(t) * cell.w.input;
    lwit::Status st;
    {
      lwit_test::AllocationCounter counter;
      st = lwit::int8_lstm_cell(cell.w, x, s.h.data(), s.c.data(), s.h.data(), s.c.data(),
                                arena.arena, ex);
      CHECK(counter.count() == 0);
    }
    REQUIRE_MESSAGE(st.ok(), st.message);
  }
  return s;
}

// int8_lstm_cells over kBatch rows (row b: input row b of xs, state s0 for b even and the
// state after the steps, `after`, for b odd) equals int8_lstm_cell on each row.
void check_batch(const RandomCell& cell, const std::vector<uint8_t>& xs, const State& s0,
                 const State& after, lwit::Executor& ex) {
  constexpr int kBatch = 3;
  const int H = cell.w.hidden;
  std::vector<uint8_t> h;
  std::vector<int16_t> c;
  for (int b = 0; b < kBatch; ++b) {
    const State& s = b % 2 == 0 ? s0 : after;
    h.insert(h.end(), s.h.begin(), s.h.end());
    c.insert(c.end(), s.c.begin(), s.c.end());
  }
  std::vector<uint8_t> h_out(h.size());
  std::vector<int16_t> c_out(c.size());
  lwit_test::TestArena arena(lwit::int8_lstm_cell_scratch_bytes(H, kBatch));
  lwit::Status st = lwit::int8_lstm_cells(cell.w, kBatch, xs.data(), h.data(), c.data(),
                                          h_out.data(), c_out.data(), arena.arena, ex);
  REQUIRE_MESSAGE(st.ok(), st.message);
  for (int b = 0; b < kBatch; ++b) {
    CAPTURE(b);
    std::vector<uint8_t> h1(static_cast<std::size_t>(H));
    std::vector<int16_t> c1(static_cast<std::size_t>(H));
    st = lwit::int8_lstm_cell(cell.w, xs.data() + std::size_t(b) * cell.w.input,
                              h.data() + std::size_t(b) * H, c.data() + std::size_t(b) * H,
                              h1.data(), c1.data(), arena.arena, ex);
    REQUIRE_MESSAGE(st.ok(), st.message);
    CHECK(std::equal(h1.begin(), h1.end(), h_out.begin() + std::ptrdiff_t(b) * H));
    CHECK(std::equal(c1.begin(), c1.end(), c_out.begin() + std::ptrdiff_t(b) * H));
  }
}

}  // namespace

TEST_CASE("int8_lstm_cell: every body and thread count gives the plain body's bits") {
  lwit::ThreadPool one(1), two(2), three(3);
  lwit::Executor* executors[] = {&one, &two, &three};
  int8_test::warm_up(executors, 3);
  const int kSteps = 4;  // >= check_batch's kBatch: xs has a row per batch row
  const int shapes[][2] = {{37, 19}, {1, 1}, {300, 33}, {1155, 512}};
  int8_test::Rng rng(1414);
  for (const auto& shape : shapes) {
    const int I = shape[0], H = shape[1];
    CAPTURE(I);
    CAPTURE(H);
    const RandomCell cell(I, H, rng);
    const std::vector<uint8_t> xs = int8_test::random_u8(std::size_t(kSteps) * I, rng);
    State s0{int8_test::random_u8(std::size_t(H), rng), {}};
    for (int j = 0; j < H; ++j) s0.c.push_back(int16_t(rng.range(-32768, 32767)));
    lwit::int8_detail::set_active_int8_body(
        lwit::kernels::int8_gemm_body(lwit::kernels::Int8Isa::kPlain));
    const State want = run(cell, xs, kSteps, s0, lwit::serial_executor());
    for (const int8_test::Body& b : int8_test::bodies_under_test()) {
      lwit::int8_detail::set_active_int8_body(b.body);
      for (lwit::Executor* ex : executors) {
        CAPTURE(std::string(b.name));
        CAPTURE(ex->threads());
        const State got = run(cell, xs, kSteps, s0, *ex);
        CHECK(got.h == want.h);
        CHECK(got.c == want.c);
        check_batch(cell, xs, s0, want, *ex);
      }
    }
    lwit::int8_detail::set_active_int8_body(nullptr);  // the kernel table's body again
  }
}
