// The integer LSTM cell (kernels/int8/int8_lstm_cell.h) beside the fp32 lstm_cell on the
// policy's shapes (H = 512; I = 512: the instruction decoder, 1155: the action decoder), one
// step at 1 thread by default; and int8_lstm_cells on 8 of the encoders' cells (E = 300) at once. Linked into bench_kernels; LWIT_INT8_ISA=name picks the int8
// body (the label names it). Weights and inputs are arbitrary but in range: the time of
// both cells does not depend on the values.
#include <benchmark/benchmark.h>

#include <cstdint>
#include <vector>

#include "core/arena.h"
#include "int8_select.h"
#include "kernels/int8/int8_lstm_cell.h"
#include "kernels/lstm_cell.h"
#include "lwit/thread_pool.h"

namespace {

std::vector<int8_t> s8_rows(int M, int K, uint32_t seed, std::vector<int32_t>* sums) {
  const int ldw = (K + 3) / 4 * 4;
  std::vector<int8_t> w(std::size_t(M) * ldw, 0);
  for (int i = 0; i < M; ++i)
    for (int k = 0; k < K; ++k) {
      seed = seed * 1664525u + 1013904223u;
      w[std::size_t(i) * ldw + k] = int8_t(int(seed >> 24) % 255 - 127);
    }
  sums->resize(std::size_t(M));
  lwit::int8_row_sums(w.data(), M, K, ldw, sums->data());
  return w;
}

// args: I, H, batch (int8_lstm_cells of that many cells; 1: int8_lstm_cell), threads.
void BM_Int8LstmCell(benchmark::State& state) {
  const int I = int(state.range(0)), H = int(state.range(1)), batch = int(state.range(2));
  if (!lwit_bench::select_int8_body(state)) return;
  lwit::ThreadPool pool(int(state.range(3)));
  std::vector<int32_t> sums_ih, sums_hh, mult(4 * H, 1 << 30), shift(4 * H, 36), bias(4 * H, 100);
  const auto w_ih = s8_rows(4 * H, I, 1, &sums_ih), w_hh = s8_rows(4 * H, H, 2, &sums_hh);
  lwit::Int8LstmCellWeights w;
  w.input = I;
  w.hidden = H;
  w.w_ih = lwit::Int8Weights{w_ih.data(), (I + 3) / 4 * 4, sums_ih.data()};
  w.w_hh = lwit::Int8Weights{w_hh.data(), (H + 3) / 4 * 4, sums_hh.data()};
  w.bias = bias.data();
  w.ih_multiplier = w.hh_multiplier = mult.data();
  w.ih_shift = w.hh_shift = shift.data();
  w.input_zero_point = 10;
  w.h_zero_point = 128;
  w.h_multiplier = 1 << 30;
  w.h_shift = 53;
  w.cell_shift = 12;
  std::vector<uint8_t> x(std::size_t(I) * batch, 77), h(std::size_t(H) * batch, 128);
  std::vector<int16_t> c(std::size_t(H) * batch, 0);
  std::vector<unsigned char> storage(lwit::int8_lstm_cell_scratch_bytes(H, batch) + 64);
  lwit::Arena arena(storage.data(), storage.size());
  for (auto _ : state) {
    const lwit::Status st = lwit::int8_lstm_cells(w, batch, x.data(), h.data(), c.data(), h.data(),
                                                  c.data(), arena, pool);
    if (!st.ok()) {
      state.SkipWithError(st.message);
      return;
    }
    benchmark::DoNotOptimize(h.data());
  }
  state.counters["weight_MB"] = double(w_ih.size() + w_hh.size()) / 1e6;
}

// args: I, H, threads: the fp32 cell on the same shapes.
void BM_LstmCell(benchmark::State& state) {
  const int I = int(state.range(0)), H = int(state.range(1));
  lwit::ThreadPool pool(int(state.range(2)));
  std::vector<float> w_ih(std::size_t(4) * H * I, 0.01f), w_hh(std::size_t(4) * H * H, -0.01f);
  std::vector<float> b(std::size_t(4) * H, 0.1f), x(std::size_t(I), 0.5f), h(std::size_t(H), 0.1f);
  std::vector<float> c(std::size_t(H), 0.0f), gates(std::size_t(4) * H);
  const lwit::LstmCellWeights w{w_ih.data(), w_hh.data(), b.data(), b.data(), I, H};
  for (auto _ : state) {
    lwit::lstm_cell(w, x.data(), h.data(), c.data(), h.data(), c.data(), gates.data(), pool);
    benchmark::DoNotOptimize(h.data());
  }
  state.counters["weight_MB"] = double(w_ih.size() + w_hh.size()) * 4 / 1e6;
}

}  // namespace

BENCHMARK(BM_LstmCell)->ArgNames({"I", "H", "threads"})->Args({512, 512, 1})->Args({1155, 512, 1})
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Int8LstmCell)->ArgNames({"I", "H", "batch", "threads"})->Args({512, 512, 1, 1})
    ->Args({1155, 512, 1, 1})->Args({300, 512, 8, 1})  // 8 encoder sequences side by side
    ->Unit(benchmark::kMicrosecond);
