// The AVX-512BW (no VNNI) int8 body: 8 x 32 micro-tile (2 vectors of 16 columns per
// chunk), even/odd bytes in int16, two vpmaddwd zmm.
// Built with -mavx512f -mavx512bw (int8_bodies.cmake); run only when the CPU reports AVX-512F and BW
// (int8_dispatch.cpp).
#define LWIT_INT8_X86_512 1
namespace lwit {
namespace int8_detail {
namespace {
constexpr int kMr = 8;
constexpr int kNv = 2;
}  // namespace
}  // namespace int8_detail
}  // namespace lwit

#include "kernels/int8/x86/int8_body_x86.h"

namespace lwit {
namespace int8_detail {

const Int8GemmBody kInt8BodyAvx512Bw = {"avx512bw", kMr, &run_panels};

}  // namespace int8_detail
}  // namespace lwit
