// lstm_cell and lstm_cell_input_gates against the naive LSTM cell, on 1 and 2 threads, and
// lstm_cell_input_gates bit-identical to lstm_cell.
#include <doctest/doctest.h>

#include <cmath>
#include <cstring>
#include <vector>

#include "kernels/gemv.h"
#include "kernels/lstm_cell.h"
#include "kernels/reference/lstm_cell.h"
#include "lwit/thread_pool.h"
#include "test_harness.h"

TEST_CASE("lstm_cell matches the naive LSTM cell") {
  lwit::ThreadPool pool(2);
  for (int input : {300, 512, 1155}) {
    CAPTURE(input);
    const int H = 512;
    const float s = 1.0f / std::sqrt(float(H));
    const auto w_ih = lwit_test::uniform_floats(std::size_t(4) * H * input, 1, 3 * s);
    const auto w_hh = lwit_test::uniform_floats(std::size_t(4) * H * H, 2, 3 * s);
    const auto b_ih = lwit_test::uniform_floats(4 * H, 3, s), b_hh = lwit_test::uniform_floats(4 * H, 4, s);
    const auto x = lwit_test::uniform_floats(input, 5), h = lwit_test::uniform_floats(H, 6), c = lwit_test::uniform_floats(H, 7, 2.0f);
    const lwit::LstmCellWeights w{w_ih.data(), w_hh.data(), b_ih.data(), b_hh.data(), input, H};
    for (bool zero_input : {false, true}) {
      CAPTURE(zero_input);
      std::vector<float> want_h(H), want_c(H), gates(4 * H);
      const std::vector<float> zeros(input, 0.0f);
      lwit::reference::lstm_cell(w, zero_input ? zeros.data() : x.data(), h.data(), c.data(),
                                 want_h.data(), want_c.data());
      for (lwit::Executor* ex : {&lwit::serial_executor(), static_cast<lwit::Executor*>(&pool)}) {
        std::vector<float> hh = h, cc = c;  // in place, as the policy uses it
        lwit::lstm_cell(w, zero_input ? nullptr : x.data(), hh.data(), cc.data(), hh.data(), cc.data(),
                        gates.data(), *ex);
        CHECK(lwit_test::worst_relative_error(hh.data(), want_h.data(), H) <= 2e-6f);
        CHECK(lwit_test::worst_relative_error(cc.data(), want_c.data(), H) <= 2e-6f);
      }
    }
  }
}

TEST_CASE("lstm_cell_input_gates matches the naive LSTM cell and lstm_cell bit for bit") {
  const int H = 512, input = 512;
  const float s = 1.0f / std::sqrt(float(H));
  const auto w_ih = lwit_test::uniform_floats(std::size_t(4) * H * input, 11, 3 * s);
  const auto w_hh = lwit_test::uniform_floats(std::size_t(4) * H * H, 12, 3 * s);
  const auto b_ih = lwit_test::uniform_floats(4 * H, 13, s), b_hh = lwit_test::uniform_floats(4 * H, 14, s);
  const auto x = lwit_test::uniform_floats(input, 15), h = lwit_test::uniform_floats(H, 16), c = lwit_test::uniform_floats(H, 17, 2.0f);
  const lwit::LstmCellWeights w{w_ih.data(), w_hh.data(), b_ih.data(), b_hh.data(), input, H};
  lwit::ThreadPool pool(2);
  for (bool zero_input : {false, true}) {
    CAPTURE(zero_input);
    std::vector<float> want_h(H), want_c(H), gates(4 * H), input_gates(4 * H);
    const std::vector<float> zeros(input, 0.0f);
    lwit::reference::lstm_cell(w, zero_input ? zeros.data() : x.data(), h.data(), c.data(),
                               want_h.data(), want_c.data());
    // W_ih x as the policy's tables hold it: gemv() of the input.
    lwit::gemv(4 * H, input, w_ih.data(), input, x.data(), nullptr, input_gates.data(), false,
               lwit::serial_executor());
    std::vector<float> plain_h(H), plain_c(H);
    lwit::lstm_cell(w, zero_input ? nullptr : x.data(), h.data(), c.data(), plain_h.data(),
                    plain_c.data(), gates.data(), lwit::serial_executor());
    for (lwit::Executor* ex : {&lwit::serial_executor(), static_cast<lwit::Executor*>(&pool)}) {
      std::vector<float> hh = h, cc = c;
      lwit::lstm_cell_input_gates(w, zero_input ? nullptr : input_gates.data(), hh.data(), cc.data(),
                                  hh.data(), cc.data(), gates.data(), *ex);
      CHECK(lwit_test::worst_relative_error(hh.data(), want_h.data(), H) <= 2e-6f);
      CHECK(lwit_test::worst_relative_error(cc.data(), want_c.data(), H) <= 2e-6f);
      CHECK(std::memcmp(hh.data(), plain_h.data(), H * sizeof(float)) == 0);
      CHECK(std::memcmp(cc.data(), plain_c.data(), H * sizeof(float)) == 0);
    }
  }
}
