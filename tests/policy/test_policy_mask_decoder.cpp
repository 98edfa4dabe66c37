// The mask decoder (policy/mask_decoder.h, its four linear layers folded into two products
// of PolicyTables) against a naive double-precision version of SPEC section 4's equations,
// layer by layer, on random weights and 1, 7 and 32 detections; bit-identical for 1 and 2
// threads.
#include <cmath>
#include <cstring>
#include <memory>
#include <random>
#include <vector>

#include "doctest/doctest.h"
#include "kernels/gemm.h"
#include "lwit/policy.h"
#include "lwit/thread_pool.h"
#include "policy/mask_decoder.h"

namespace {

constexpr int kD = lwit::kD;

std::vector<float> random_vector(std::size_t n, uint32_t seed, float scale) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-scale, scale);
  std::vector<float> v(n);
  for (auto& x : v) x = u(rng);
  return v;
}

struct Layer {
  std::vector<float> weight, bias;
};

Layer random_layer(uint32_t seed) {
  const float s = 1.0f / std::sqrt(float(kD));
  return Layer{random_vector(std::size_t(kD) * kD, seed, s), random_vector(kD, seed + 1, s)};
}

// y = W x + b in double.
std::vector<double> linear(const Layer& l, const std::vector<double>& x) {
  std::vector<double> y(kD);
  for (int r = 0; r < kD; ++r) {
    double s = l.bias[r];
    for (int c = 0; c < kD; ++c) s += double(l.weight[std::size_t(r) * kD + c]) * x[c];
    y[r] = s;
  }
  return y;
}

// SPEC section 4, layer by layer: rows[i] = x_i.
std::vector<double> naive_mask(const Layer& q, const Layer& k, const Layer& v, const Layer& fc,
                               const std::vector<float>& bilinear, const std::vector<float>& guide,
                               const std::vector<std::vector<double>>& rows) {
  const int n = static_cast<int>(rows.size());
  std::vector<std::vector<double>> Q, K, V;
  for (const auto& x : rows) {
    Q.push_back(linear(q, x));
    K.push_back(linear(k, x));
    V.push_back(linear(v, x));
  }
  std::vector<double> p(n);
  std::vector<double> u(kD, 0.0);  // W_m^T g
  for (int r = 0; r < lwit::kMaskGuide; ++r) {
    for (int c = 0; c < kD; ++c) u[c] += double(bilinear[std::size_t(r) * kD + c]) * guide[r];
  }
  for (int i = 0; i < n; ++i) {
    std::vector<double> a(n);
    double max = -1e300, sum = 0;
    for (int j = 0; j < n; ++j) {
      double d = 0;
      for (int c = 0; c < kD; ++c) d += Q[i][c] * K[j][c];
      a[j] = d / std::sqrt(double(kD));
      max = a[j] > max ? a[j] : max;
    }
    for (int j = 0; j < n; ++j) sum += (a[j] = std::exp(a[j] - max));
    std::vector<double> att(kD, 0.0);
    for (int j = 0; j < n; ++j) {
      for (int c = 0; c < kD; ++c) att[c] += a[j] / sum * V[j][c];
    }
    std::vector<double> x_hat = linear(fc, att);
    double score = 0;
    for (int c = 0; c < kD; ++c) score += ((x_hat[c] > 0 ? x_hat[c] : 0) + rows[i][c]) * u[c];
    p[i] = 1.0 / (1.0 + std::exp(-score));
  }
  return p;
}

}  // namespace

TEST_CASE("mask decoder matches the naive layer-by-layer equations") {
  const Layer q = random_layer(1), k = random_layer(3), v = random_layer(5), fc = random_layer(7);
  const auto bilinear = random_vector(std::size_t(lwit::kMaskGuide) * kD, 9, 0.05f);
  lwit::PolicyWeights w{};
  w.mdec_query = {q.weight.data(), q.bias.data()};
  w.mdec_key = {k.weight.data(), k.bias.data()};
  w.mdec_value = {v.weight.data(), v.bias.data()};
  w.mdec_fc = {fc.weight.data(), fc.bias.data()};
  w.mdec_bilinear = bilinear.data();
  auto tables = std::make_unique<lwit::PolicyTables>();
  lwit::mask_decoder_tables(w, tables.get(), lwit::serial_executor());

  const auto s = random_vector(kD, 10, 1.0f);
  const auto q_a = random_vector(lwit::kNA, 11, 0.5f), q_o = random_vector(lwit::kNO, 12, 0.5f);
  std::vector<float> guide(s);
  guide.insert(guide.end(), q_a.begin(), q_a.end());
  guide.insert(guide.end(), q_o.begin(), q_o.end());
  std::vector<uint8_t> workspace(lwit::kMaskDecoderArenaBytes);
  lwit::ThreadPool pool(2);
  for (int n : {1, 7, 32}) {
    CAPTURE(n);
    const int ld = n + 3;  // the detections are columns of a wider block, as in a step
    const auto x_t = random_vector(std::size_t(kD) * ld, 20 + n, 1.0f);  // ReLU'd features are >= 0,
    std::vector<float> x_pos(x_t);                                           // but any sign works
    for (auto& e : x_pos) e = std::fabs(e);
    std::vector<std::vector<double>> rows(n, std::vector<double>(kD));
    for (int i = 0; i < n; ++i) {
      for (int c = 0; c < kD; ++c) rows[i][c] = x_pos[std::size_t(c) * ld + i];
    }
    const std::vector<double> want = naive_mask(q, k, v, fc, bilinear, guide, rows);
    std::vector<float> first;
    for (lwit::Executor* ex : {&lwit::serial_executor(), static_cast<lwit::Executor*>(&pool)}) {
      lwit::Arena arena(workspace.data(), workspace.size());
      std::vector<float> p(lwit::kN, -1.0f);
      REQUIRE(lwit::mask_decoder(w, *tables, x_pos.data(), ld, n, s.data(), q_a.data(), q_o.data(),
                                 p.data(), arena, *ex)
                  .ok());
      for (int i = 0; i < n; ++i) CHECK(std::fabs(p[i] - want[i]) <= 1e-5);
      if (first.empty()) {
        first = p;
      } else {
        CHECK(std::memcmp(first.data(), p.data(), sizeof(float) * n) == 0);
      }
    }
  }
}
