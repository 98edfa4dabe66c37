// The plain C++ int8 body: 4 x 32 micro-tile, one multiply-add per byte pair (wrapping
// uint32 sums). The exact fallback of every CPU, compiled with the project's flags.
#include <cstring>

#include "kernels/int8/int8_body.h"

namespace lwit {
namespace int8_detail {
namespace {

constexpr int kMr = 4;
constexpr int32_t kFlip = 0;

template <int MR>
void micro_tile(int kq, const int8_t* w, long ldw, const uint8_t* panel, int32_t* tile) {
  uint32_t acc[MR][kNr] = {};
  for (int g = 0; g < kq; ++g) {
    const uint8_t* x = panel + long(g) * kNr * 4;
    for (int r = 0; r < MR; ++r) {
      const int8_t* a = w + r * ldw + g * 4;
      for (int j = 0; j < kNr; ++j) {
        const uint8_t* b = x + j * 4;
        acc[r][j] += uint32_t(a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]);
      }
    }
  }
  for (int r = 0; r < MR; ++r)
    for (int j = 0; j < kNr; ++j) tile[r * kNr + j] = int32_t(acc[r][j]);
}

}  // namespace
}  // namespace int8_detail
}  // namespace lwit

#include "kernels/int8/int8_microkernel.h"

namespace lwit {
namespace int8_detail {

const Int8GemmBody kInt8BodyPlain = {"plain", kMr, &run_panels};

}  // namespace int8_detail
}  // namespace lwit
