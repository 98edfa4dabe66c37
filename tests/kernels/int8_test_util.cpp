#include "int8_test_util.h"

#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace lwit {
namespace int8_detail {
#if defined(__x86_64__)
extern const Int8GemmBody kInt8TestAvx512VnniEmulated;
extern const Int8GemmBody kInt8TestAvxVnniEmulated;
#endif
}  // namespace int8_detail
}  // namespace lwit

namespace int8_test {

using lwit::kernels::Int8Isa;

Weights random_weights(int M, int K, Rng& rng, int lo, int hi, int extra) {
  Weights w;
  w.M = M;
  w.K = K;
  w.ldw = (K + 3) / 4 * 4 + extra;
  w.data.assign(std::size_t(M) * w.ldw, 0);
  w.row_sums.resize(std::size_t(M));
  for (int i = 0; i < M; ++i) {
    for (int k = 0; k < K; ++k) w.data[std::size_t(i) * w.ldw + k] = int8_t(rng.range(lo, hi));
    for (int k = (K + 3) / 4 * 4; k < w.ldw; ++k) w.data[std::size_t(i) * w.ldw + k] = int8_t(rng.next());
  }
  lwit::int8_row_sums(w.data.data(), M, K, w.ldw, w.row_sums.data());
  return w;
}

Requant random_requant(int M, Rng& rng, int zx, int zo, int bias_range, bool with_bias) {
  Requant r;
  r.bias.resize(std::size_t(M));
  r.mult.resize(std::size_t(M));
  r.shift.resize(std::size_t(M));
  for (int i = 0; i < M; ++i) {
    r.bias[i] = bias_range ? rng.range(-bias_range, bias_range) : 0;
    switch (i % 5) {
      case 0: r.mult[i] = int32_t(0x7fffffff); r.shift[i] = rng.range(31, 45); break;
      case 1: r.mult[i] = int32_t(1u << 30); r.shift[i] = rng.range(30, 40); break;
      case 2: r.mult[i] = int32_t(rng.next() & 0x7fffffff); r.shift[i] = rng.range(1, 62); break;
      case 3: r.mult[i] = rng.range(0, 3); r.shift[i] = rng.range(1, 4); break;
      default: r.mult[i] = int32_t((1u << 30) + (rng.next() >> 2)); r.shift[i] = rng.range(36, 42);
    }
  }
  r.rq.bias = with_bias ? r.bias.data() : nullptr;
  r.rq.input_zero_point = zx;
  r.rq.multiplier = r.mult.data();
  r.rq.shift = r.shift.data();
  r.rq.output_zero_point = zo;
  r.rq.out_min = 0;
  r.rq.out_max = 255;
  return r;
}

std::vector<uint8_t> random_u8(std::size_t n, Rng& rng, int lo, int hi) {
  std::vector<uint8_t> v(n);
  for (auto& x : v) x = uint8_t(rng.range(lo, hi));
  return v;
}

std::vector<Body> bodies_under_test() {
  std::vector<Body> all;
  const char* want = std::getenv("LWIT_INT8_ISA");
  if (want && *want) {
#if defined(__x86_64__)
    if (std::strcmp(want, "avx512vnni-emulated") == 0 && lwit::kernels::int8_isa_available(Int8Isa::kAvx512Bw))
      return {Body{want, &lwit::int8_detail::kInt8TestAvx512VnniEmulated}};
    if (std::strcmp(want, "avxvnni-emulated") == 0 && lwit::kernels::int8_isa_available(Int8Isa::kAvx2))
      return {Body{want, &lwit::int8_detail::kInt8TestAvxVnniEmulated}};
#endif
    Int8Isa isa;
    if (lwit::kernels::int8_isa_from_name(want, &isa) && lwit::kernels::int8_isa_available(isa))
      return {Body{want, lwit::kernels::int8_gemm_body(isa)}};
    const char* require = std::getenv("LWIT_INT8_REQUIRE");
    std::fprintf(stderr, "LWIT_INT8_ISA=%s: not available on this build/CPU%s\n", want,
                 require && *require == '1' ? "" : ", skipped");
    std::exit(require && *require == '1' ? 1 : 77);
  }
  // Unset: the dispatched body (ctest runs every other one through LWIT_INT8_ISA).
  const Int8Isa best = lwit::kernels::best_int8_isa();
  all.push_back(Body{lwit::kernels::int8_isa_name(best), lwit::kernels::int8_gemm_body(best)});
  return all;
}

}  // namespace int8_test
