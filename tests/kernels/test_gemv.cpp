// gemv, gemv_t and linear_rows against their naive versions, and bit-identical for 1, 2 and
// 3 threads and for every gemv body of the kernel table (plain, AVX2, AVX-512, NEON:
// kernels/gemv_body.h).
#include <doctest/doctest.h>

#include <cstring>
#include <vector>

#include "kernels/dispatch.h"
#include "kernels/gemv.h"
#include "kernels/reference/gemv.h"
#include "lwit/thread_pool.h"
#include "test_harness.h"

TEST_CASE("gemv, gemv_t and linear_rows match the naive versions on every body and thread count") {
  lwit::ThreadPool pool2(2), pool3(3);
  lwit::Executor* executors[] = {&lwit::serial_executor(), &pool2, &pool3};
  const int shapes[][2] = {{1, 1}, {13, 512}, {119, 512}, {2048, 1155}, {512, 1024}, {37, 17}, {631, 512}};
  for (const auto& s : shapes) {
    const int rows = s[0], cols = s[1];
    CAPTURE(rows);
    CAPTURE(cols);
    const int ldw = cols + 3;
    const auto W = lwit_test::uniform_floats(std::size_t(rows) * ldw, rows * 31 + cols, 0.1f);
    const auto x = lwit_test::uniform_floats(cols, 7);
    const auto xt = lwit_test::uniform_floats(rows, 8);
    const auto bias = lwit_test::uniform_floats(rows, 9);
    std::vector<float> want(rows), want_acc(rows, 0.5f), want_t(cols);
    lwit::reference::gemv(rows, cols, W.data(), ldw, x.data(), bias.data(), want.data(), false);
    lwit::reference::gemv(rows, cols, W.data(), ldw, x.data(), nullptr, want_acc.data(), true);
    lwit::reference::gemv_t(rows, cols, W.data(), ldw, xt.data(), want_t.data());
    const int n = 7;
    const int ldx = cols + 1;
    const auto X = lwit_test::uniform_floats(std::size_t(n) * ldx, 11);
    std::vector<float> want_rows(std::size_t(n) * rows);
    lwit::reference::linear_rows(n, rows, cols, X.data(), ldx, W.data(), ldw, bias.data(), true,
                                 want_rows.data(), rows);

    std::vector<float> first, first_t, first_rows;
    // Every gemv body this build and CPU have (plain first), each on every executor: the
    // same bits as the plain body on one thread.
    for (lwit::kernels::Isa isa : lwit_test::available_isas()) {
      if (!lwit::kernels::set_isa(isa)) continue;
      CAPTURE(lwit::gemv_body_name());
      for (lwit::Executor* ex : executors) {
        std::vector<float> y(rows), y_acc(rows, 0.5f), y_t(cols), y_rows(std::size_t(n) * rows);
        lwit::gemv(rows, cols, W.data(), ldw, x.data(), bias.data(), y.data(), false, *ex);
        lwit::gemv(rows, cols, W.data(), ldw, x.data(), nullptr, y_acc.data(), true, *ex);
        lwit::gemv_t(rows, cols, W.data(), ldw, xt.data(), y_t.data(), *ex);
        lwit::linear_rows(n, rows, cols, X.data(), ldx, W.data(), ldw, bias.data(), true,
                          y_rows.data(), rows, *ex);
        CHECK(lwit_test::worst_relative_error(y.data(), want.data(), rows) <= 1e-5f);
        CHECK(lwit_test::worst_relative_error(y_acc.data(), want_acc.data(), rows) <= 1e-5f);
        CHECK(lwit_test::worst_relative_error(y_t.data(), want_t.data(), cols) <= 1e-5f);
        CHECK(lwit_test::worst_relative_error(y_rows.data(), want_rows.data(), y_rows.size()) <= 1e-5f);
        if (first.empty()) {
          first = y, first_t = y_t, first_rows = y_rows;
        } else {
          CHECK(std::memcmp(first.data(), y.data(), rows * sizeof(float)) == 0);
          CHECK(std::memcmp(first_t.data(), y_t.data(), cols * sizeof(float)) == 0);
          CHECK(std::memcmp(first_rows.data(), y_rows.data(), y_rows.size() * sizeof(float)) == 0);
        }
      }
    }
  }
  lwit::kernels::set_isa(lwit::kernels::best_isa());
}
