// The policy's kernels (gemv, gemv_t, linear_rows, lstm_cell(_input_gates), softmax, sigmoid) against
// their naive versions, and bit-identical for 1, 2 and 3 threads and for every gemv body
// (plain, AVX2, AVX-512: kernels/gemv_body.h).
#include <cmath>
#include <cstring>
#include <random>
#include <vector>

#include "doctest/doctest.h"
#include "kernels/dispatch.h"
#include "kernels/gemv.h"
#include "kernels/lstm_cell.h"
#include "kernels/reference/gemv.h"
#include "kernels/reference/lstm_cell.h"
#include "kernels/reference/softmax.h"
#include "kernels/softmax.h"
#include "lwit/thread_pool.h"

namespace {

using lwit::kernels::Isa;

std::vector<float> random_vector(std::size_t n, uint32_t seed, float scale = 1.0f) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-scale, scale);
  std::vector<float> v(n);
  for (auto& x : v) x = u(rng);
  return v;
}

// |a - b| <= tol * (1 + |b|) everywhere.
void check_near(const float* a, const float* b, std::size_t n, float tol) {
  float worst = 0;
  std::size_t at = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const float e = std::fabs(a[i] - b[i]) / (1.0f + std::fabs(b[i]));
    if (!(e <= worst)) {
      worst = e;
      at = i;
    }
  }
  CHECK_MESSAGE(worst <= tol, "worst " << worst << " at " << at << ": " << a[at] << " vs " << b[at]);
}

}  // namespace

TEST_CASE("gemv, gemv_t and linear_rows match the naive versions on every body and thread count") {
  lwit::ThreadPool pool2(2), pool3(3);
  lwit::Executor* executors[] = {&lwit::serial_executor(), &pool2, &pool3};
  const int shapes[][2] = {{1, 1}, {13, 512}, {119, 512}, {2048, 1155}, {512, 1024}, {37, 17}, {631, 512}};
  for (const auto& s : shapes) {
    const int rows = s[0], cols = s[1];
    CAPTURE(rows);
    CAPTURE(cols);
    const int ldw = cols + 3;
    const auto W = random_vector(std::size_t(rows) * ldw, rows * 31 + cols, 0.1f);
    const auto x = random_vector(cols, 7);
    const auto xt = random_vector(rows, 8);
    const auto bias = random_vector(rows, 9);
    std::vector<float> want(rows), want_acc(rows, 0.5f), want_t(cols);
    lwit::reference::gemv(rows, cols, W.data(), ldw, x.data(), bias.data(), want.data(), false);
    lwit::reference::gemv(rows, cols, W.data(), ldw, x.data(), nullptr, want_acc.data(), true);
    lwit::reference::gemv_t(rows, cols, W.data(), ldw, xt.data(), want_t.data());
    const int n = 7;
    const int ldx = cols + 1;
    const auto X = random_vector(std::size_t(n) * ldx, 11);
    std::vector<float> want_rows(std::size_t(n) * rows);
    lwit::reference::linear_rows(n, rows, cols, X.data(), ldx, W.data(), ldw, bias.data(), true,
                                 want_rows.data(), rows);

    std::vector<float> first, first_t, first_rows;
    // Every gemv body this build and CPU have (plain first), each on every executor: the
    // same bits as the plain body on one thread.
    for (Isa isa : {Isa::kPlain, Isa::kAvx2, Isa::kAvx512, Isa::kNeon}) {
      if (!lwit::kernels::set_isa(isa)) continue;
      CAPTURE(lwit::gemv_body_name());
      for (lwit::Executor* ex : executors) {
        std::vector<float> y(rows), y_acc(rows, 0.5f), y_t(cols), y_rows(std::size_t(n) * rows);
        lwit::gemv(rows, cols, W.data(), ldw, x.data(), bias.data(), y.data(), false, *ex);
        lwit::gemv(rows, cols, W.data(), ldw, x.data(), nullptr, y_acc.data(), true, *ex);
        lwit::gemv_t(rows, cols, W.data(), ldw, xt.data(), y_t.data(), *ex);
        lwit::linear_rows(n, rows, cols, X.data(), ldx, W.data(), ldw, bias.data(), true,
                          y_rows.data(), rows, *ex);
        check_near(y.data(), want.data(), rows, 1e-5f);
        check_near(y_acc.data(), want_acc.data(), rows, 1e-5f);
        check_near(y_t.data(), want_t.data(), cols, 1e-5f);
        check_near(y_rows.data(), want_rows.data(), y_rows.size(), 1e-5f);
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

TEST_CASE("lstm_cell matches the naive LSTM cell") {
  lwit::ThreadPool pool(2);
  for (int input : {300, 512, 1155}) {
    CAPTURE(input);
    const int H = 512;
    const float s = 1.0f / std::sqrt(float(H));
    const auto w_ih = random_vector(std::size_t(4) * H * input, 1, 3 * s);
    const auto w_hh = random_vector(std::size_t(4) * H * H, 2, 3 * s);
    const auto b_ih = random_vector(4 * H, 3, s), b_hh = random_vector(4 * H, 4, s);
    const auto x = random_vector(input, 5), h = random_vector(H, 6), c = random_vector(H, 7, 2.0f);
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
        check_near(hh.data(), want_h.data(), H, 2e-6f);
        check_near(cc.data(), want_c.data(), H, 2e-6f);
      }
    }
  }
}

TEST_CASE("lstm_cell_input_gates matches the naive LSTM cell and lstm_cell bit for bit") {
  const int H = 512, input = 512;
  const float s = 1.0f / std::sqrt(float(H));
  const auto w_ih = random_vector(std::size_t(4) * H * input, 11, 3 * s);
  const auto w_hh = random_vector(std::size_t(4) * H * H, 12, 3 * s);
  const auto b_ih = random_vector(4 * H, 13, s), b_hh = random_vector(4 * H, 14, s);
  const auto x = random_vector(input, 15), h = random_vector(H, 16), c = random_vector(H, 17, 2.0f);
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
      check_near(hh.data(), want_h.data(), H, 2e-6f);
      check_near(cc.data(), want_c.data(), H, 2e-6f);
      CHECK(std::memcmp(hh.data(), plain_h.data(), H * sizeof(float)) == 0);
      CHECK(std::memcmp(cc.data(), plain_c.data(), H * sizeof(float)) == 0);
    }
  }
}

TEST_CASE("softmax, sigmoid and argmax") {
  for (int n : {1, 5, 13, 119}) {
    auto x = random_vector(n, n, 20.0f);
    std::vector<float> want(n), got(n);
    lwit::reference::softmax(x.data(), n, want.data());
    lwit::softmax(x.data(), n, got.data());
    check_near(got.data(), want.data(), n, 1e-6f);
    lwit::softmax(x.data(), n, x.data());  // in place
    CHECK(std::memcmp(x.data(), got.data(), n * sizeof(float)) == 0);
  }
  const float big[3] = {1000.0f, 999.0f, -1000.0f};  // no overflow
  float p[3];
  lwit::softmax(big, 3, p);
  CHECK(std::isfinite(p[0]));
  CHECK(p[0] > p[1]);
  for (float v : {-100.0f, -20.0f, -1.5f, 0.0f, 0.3f, 7.0f, 50.0f, 100.0f}) {
    CAPTURE(v);
    CHECK(std::fabs(lwit::sigmoid(v) - lwit::reference::sigmoid(v)) <= 1e-7f);
  }
  const float ties[4] = {1.0f, 3.0f, 3.0f, 2.0f};
  CHECK(lwit::argmax(ties, 4) == 1);  // the first largest, as torch.argmax
}
