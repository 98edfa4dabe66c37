// int8_lstm_cell against lwit.int8_lstm's simulation, BIT FOR BIT (fixture int8_lstm_ref,
// lwit.fixtures.int8_lstm): every step's h codes and int16 cell state of a sequence, on odd
// shapes (I=37, H=19), the fixture policy's d=512 action decoder (I=1155) and two
// saturating cases (codes at 0/255, c at the int16 extremes, gate sums beyond int16), on
// every int8 body this CPU has, at 1, 2 and 3 threads and in reversed work order; the
// batched form (int8_lstm_cells) on the sequence's steps side by side; a zero
// input (x == nullptr) equal to the simulation's and to x at its zero point; no heap
// allocation; and the tables equal the simulation's.
#include <doctest/doctest.h>

#include <cstring>
#include <string>
#include <vector>

#include "alloc_counter.h"
#include "heads_npy.h"
#include "int8_test_util.h"
#include "kernels/int8/int8_lstm_cell.h"
#include "kernels/int8/int8_lstm_tables.h"
#include "lwit/thread_pool.h"
#include "test_harness.h"

namespace {

const std::string kDir = std::string(LWIT_FIXTURES_DIR) + "/int8_lstm";
const char* const kCases[] = {"odd", "d512", "saturate8", "saturate15"};

// One case of the fixture: the cell's parameters in the kernel's layout and its reference.
struct Case {
  int I = 0, H = 0, T = 0;
  std::vector<int8_t> w_ih, w_hh;  // rows padded to a multiple of 4 bytes with zeros
  std::vector<int32_t> sums_ih, sums_hh, bias, ih_mult, ih_shift, hh_mult, hh_shift;
  std::vector<int32_t> scalars;
  std::vector<uint8_t> x, h0, h, h_zero;
  std::vector<int16_t> c0, c, c_zero;
  lwit::Int8LstmCellWeights w;
};

std::vector<int32_t> load_i32(const std::string& path) {
  const std::vector<int64_t> v = heads_test::load_int(path);
  return std::vector<int32_t>(v.begin(), v.end());
}

std::vector<int16_t> load_i16(const std::string& path) {
  const std::vector<int64_t> v = heads_test::load_int(path);
  return std::vector<int16_t>(v.begin(), v.end());
}

std::vector<uint8_t> load_u8(const std::string& path) {
  const lwit_io::NpyArray a = heads_test::load(path);
  REQUIRE_MESSAGE(a.dtype == lwit_io::NpyDType::kU8, path << " is not uint8");
  return std::vector<uint8_t>(a.u8(), a.u8() + a.numel());
}

// s8 rows [M, K] (int32 values) padded to ldw = round_up(K, 4), and their row sums.
lwit::Int8Weights pad_rows(const std::vector<int32_t>& v, int M, int K, std::vector<int8_t>* rows,
                           std::vector<int32_t>* sums) {
  const int ldw = (K + 3) / 4 * 4;
  REQUIRE(v.size() == std::size_t(M) * K);
  rows->assign(std::size_t(M) * ldw, 0);
  for (int i = 0; i < M; ++i) {
    for (int k = 0; k < K; ++k) (*rows)[std::size_t(i) * ldw + k] = int8_t(v[std::size_t(i) * K + k]);
  }
  sums->resize(std::size_t(M));
  lwit::int8_row_sums(rows->data(), M, K, ldw, sums->data());
  return lwit::Int8Weights{rows->data(), ldw, sums->data()};
}

const Case& load_case(const char* name) {
  static Case cases[sizeof(kCases) / sizeof(kCases[0])];
  static bool loaded[sizeof(kCases) / sizeof(kCases[0])] = {};
  int n = 0;
  while (std::strcmp(kCases[n], name) != 0) ++n;
  Case& k = cases[n];
  if (loaded[n]) return k;
  const std::string d = kDir + "/" + name + "/";
  k.scalars = load_i32(d + "scalars.npy");
  REQUIRE(k.scalars.size() == 7);
  k.I = k.scalars[0];
  k.H = k.scalars[1];
  k.w.input = k.I;
  k.w.hidden = k.H;
  k.w.w_ih = pad_rows(load_i32(d + "w_ih.npy"), 4 * k.H, k.I, &k.w_ih, &k.sums_ih);
  k.w.w_hh = pad_rows(load_i32(d + "w_hh.npy"), 4 * k.H, k.H, &k.w_hh, &k.sums_hh);
  k.bias = load_i32(d + "bias.npy");
  k.ih_mult = load_i32(d + "ih_mult.npy");
  k.ih_shift = load_i32(d + "ih_shift.npy");
  k.hh_mult = load_i32(d + "hh_mult.npy");
  k.hh_shift = load_i32(d + "hh_shift.npy");
  k.w.bias = k.bias.data();
  k.w.ih_multiplier = k.ih_mult.data();
  k.w.ih_shift = k.ih_shift.data();
  k.w.hh_multiplier = k.hh_mult.data();
  k.w.hh_shift = k.hh_shift.data();
  k.w.input_zero_point = k.scalars[2];
  k.w.h_zero_point = k.scalars[3];
  k.w.h_multiplier = k.scalars[4];
  k.w.h_shift = k.scalars[5];
  k.w.cell_shift = k.scalars[6];
  k.x = load_u8(d + "x.npy");
  k.h0 = load_u8(d + "h0.npy");
  k.h = load_u8(d + "h.npy");
  k.h_zero = load_u8(d + "h_zero.npy");
  k.c0 = load_i16(d + "c0.npy");
  k.c = load_i16(d + "c.npy");
  k.c_zero = load_i16(d + "c_zero.npy");
  k.T = int(k.x.size() / std::size_t(k.I));
  REQUIRE(k.h.size() == std::size_t(k.T) * k.H);
  loaded[n] = true;
  return k;
}

// The arena of one call: exactly int8_lstm_cell_scratch_bytes(H, batch).
struct Scratch : lwit_test::TestArena {
  explicit Scratch(int H, int batch = 1) : TestArena(lwit::int8_lstm_cell_scratch_bytes(H, batch)) {}
};

// Runs check(executor) on every int8 body at 1, 2, 3 threads and in reverse order, then
// restores the dispatched body.
template <typename F>
void on_every_body(F&& check) {
  static lwit::ThreadPool one(1), two(2), three(3);
  static lwit_test::ReverseExecutor reverse(3);
  static lwit::Executor* executors[] = {&one, &two, &three, &reverse};
  static const bool warm = (int8_test::warm_up(executors, 4), true);
  (void)warm;
  const lwit::kernels::Int8Isa dispatched = lwit::kernels::active_int8_isa();
  for (lwit::kernels::Int8Isa isa : int8_test::available_int8_isas()) {
    const std::string body = lwit::kernels::int8_isa_name(isa);
    CAPTURE(body);
    REQUIRE(lwit::kernels::set_int8_isa(isa));
    for (lwit::Executor* ex : executors) {
      CAPTURE(ex->threads());
      CAPTURE(ex == &reverse);
      check(*ex);
    }
  }
  REQUIRE(lwit::kernels::set_int8_isa(dispatched));
}

// Index of the first element where a and b differ, -1 if none.
template <typename T>
long first_difference(const T* a, const T* b, int n) {
  for (int i = 0; i < n; ++i) {
    if (a[i] != b[i]) return i;
  }
  return -1;
}

}  // namespace

TEST_CASE("int8 LSTM tables equal lwit.int8_lstm's") {
  const std::vector<int32_t> t = load_i32(kDir + "/tables.npy");
  const int n = lwit::int8_detail::kInt8LstmTableSize;
  REQUIRE(t.size() == std::size_t(2 * n));
  for (int k = 0; k < n; ++k) {
    CAPTURE(k);
    CHECK(lwit::int8_detail::kInt8LstmSigmoidTable[k] == t[k]);
    CHECK(lwit::int8_detail::kInt8LstmTanhTable[k] == t[n + k]);
  }
}

TEST_CASE("int8_lstm_cell equals lwit.int8_lstm bit for bit, every body, 1/2/3 threads") {
  for (const char* name : kCases) {
    CAPTURE(name);
    const Case& k = load_case(name);
    Scratch scratch(k.H);
    std::vector<uint8_t> h(std::size_t(k.H));
    std::vector<int16_t> c(std::size_t(k.H));
    on_every_body([&](lwit::Executor& ex) {
      h = k.h0;
      c = k.c0;
      for (int t = 0; t < k.T; ++t) {
        CAPTURE(t);
        lwit::Status st;
        {
          lwit_test::AllocationCounter counter;
          // In place, as a policy step would run it.
          st = lwit::int8_lstm_cell(k.w, k.x.data() + std::size_t(t) * k.I, h.data(), c.data(),
                                    h.data(), c.data(), scratch.arena, ex);
          CHECK(counter.count() == 0);
        }
        REQUIRE_MESSAGE(st.ok(), st.message);
        CHECK(first_difference(h.data(), k.h.data() + std::size_t(t) * k.H, k.H) == -1);
        CHECK(first_difference(c.data(), k.c.data() + std::size_t(t) * k.H, k.H) == -1);
      }
      CHECK(scratch.arena.used() == 0);
    });
  }
}

TEST_CASE("int8_lstm_cells: a batch of the sequence's steps, one per row, equals the simulation") {
  for (const char* name : kCases) {
    CAPTURE(name);
    const Case& k = load_case(name);
    // Row t: step t's input and the state before it (h0/c0, else the reference's step t-1).
    std::vector<uint8_t> h(std::size_t(k.T) * k.H);
    std::vector<int16_t> c(std::size_t(k.T) * k.H);
    std::memcpy(h.data(), k.h0.data(), std::size_t(k.H));
    std::memcpy(c.data(), k.c0.data(), std::size_t(k.H) * 2);
    std::memcpy(h.data() + k.H, k.h.data(), std::size_t(k.T - 1) * k.H);
    std::memcpy(c.data() + k.H, k.c.data(), std::size_t(k.T - 1) * k.H * 2);
    Scratch scratch(k.H, k.T);
    on_every_body([&](lwit::Executor& ex) {
      std::vector<uint8_t> h_out(h.size());
      std::vector<int16_t> c_out(c.size());
      lwit::Status st;
      {
        lwit_test::AllocationCounter counter;
        st = lwit::int8_lstm_cells(k.w, k.T, k.x.data(), h.data(), c.data(), h_out.data(),
                                   c_out.data(), scratch.arena, ex);
        CHECK(counter.count() == 0);
      }
      REQUIRE_MESSAGE(st.ok(), st.message);
      CHECK(first_difference(h_out.data(), k.h.data(), k.T * k.H) == -1);
      CHECK(first_difference(c_out.data(), k.c.data(), k.T * k.H) == -1);
    });
  }
}

TEST_CASE("int8_lstm_cell: a zero input (x == nullptr) equals the simulation's and x at its zero point") {
  for (const char* name : kCases) {
    CAPTURE(name);
    const Case& k = load_case(name);
    Scratch scratch(k.H);
    const std::vector<uint8_t> at_zero(std::size_t(k.I), uint8_t(k.w.input_zero_point));
    on_every_body([&](lwit::Executor& ex) {
      std::vector<uint8_t> h(std::size_t(k.H)), h2(std::size_t(k.H));
      std::vector<int16_t> c(std::size_t(k.H)), c2(std::size_t(k.H));
      lwit::Status st = lwit::int8_lstm_cell(k.w, nullptr, k.h0.data(), k.c0.data(), h.data(),
                                             c.data(), scratch.arena, ex);
      REQUIRE_MESSAGE(st.ok(), st.message);
      CHECK(first_difference(h.data(), k.h_zero.data(), k.H) == -1);
      CHECK(first_difference(c.data(), k.c_zero.data(), k.H) == -1);
      st = lwit::int8_lstm_cell(k.w, at_zero.data(), k.h0.data(), k.c0.data(), h2.data(),
                                c2.data(), scratch.arena, ex);
      REQUIRE_MESSAGE(st.ok(), st.message);
      CHECK(h2 == h);
      CHECK(c2 == c);
    });
  }
}

TEST_CASE("int8_lstm_cell refuses bad parameters and too small a scratch") {
  const Case& k = load_case("odd");
  std::vector<uint8_t> h = k.h0;
  std::vector<int16_t> c = k.c0;
  Scratch scratch(k.H);
  lwit::Executor& ex = lwit::serial_executor();
  lwit::Int8LstmCellWeights w = k.w;
  w.cell_shift = 16;
  lwit::Status st = lwit::int8_lstm_cell(w, k.x.data(), h.data(), c.data(), h.data(), c.data(), scratch.arena, ex);
  CHECK(st.code == lwit::StatusCode::kInvalidArgument);
  CHECK(std::string(st.message).find("cell_shift 16") != std::string::npos);
  w = k.w;
  w.hidden = 0;
  st = lwit::int8_lstm_cell(w, k.x.data(), h.data(), c.data(), h.data(), c.data(), scratch.arena, ex);
  CHECK(st.code == lwit::StatusCode::kInvalidArgument);
  std::vector<int32_t> shifts = k.hh_shift;
  shifts[5] = 0;
  w = k.w;
  w.hh_shift = shifts.data();
  st = lwit::int8_lstm_cell(w, k.x.data(), h.data(), c.data(), h.data(), c.data(), scratch.arena, ex);
  CHECK(std::string(st.message).find("gate row 5") != std::string::npos);
  lwit_test::TestArena small(lwit::int8_gemm_scratch_bytes(1, k.w.input > k.w.hidden ? k.w.input : k.w.hidden));  // no room beside the GEMM's block
  st = lwit::int8_lstm_cell(k.w, k.x.data(), h.data(), c.data(), h.data(), c.data(), small.arena, ex);
  CHECK(st.code == lwit::StatusCode::kWorkspaceTooSmall);
  CHECK(h == k.h0);  // nothing written on a refusal
}
