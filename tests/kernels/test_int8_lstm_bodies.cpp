// int8_lstm_cell gives the same bits on every int8 body (LWIT_INT8_ISA: one body per ctest
// run, the VNNI bodies' loops emulated on x86, NEON and dotprod under qemu-aarch64) at 1, 2
// and 3 threads as on the plain body serially, on random cells: no fixture, so it runs
// wherever test_int8_kernels runs. test_int8_lstm checks the cell against the Python
// simulation itself.
#include <doctest/doctest.h>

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

}  // namespace

TEST_CASE("int8_lstm_cell: every body and thread count gives the plain body's bits") {
  lwit::ThreadPool one(1), two(2), three(3);
  lwit::Executor* executors[] = {&one, &two, &three};
  int8_test::warm_up(executors, 3);
  const int kSteps = 4;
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
      }
    }
    lwit::int8_detail::set_active_int8_body(nullptr);  // the kernel table's body again
  }
}
