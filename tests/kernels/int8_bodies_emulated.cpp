// The AVX-512 VNNI and AVX-VNNI bodies compiled once more with vpdpbusd replaced by its
// exact arithmetic in AVX-512BW / AVX2 instructions (LWIT_INT8_EMULATE_DP), so that their
// tile loops, chunking and epilogue are tested on a CPU without VNNI. Each part is built
// with its own flags (tests/kernels/CMakeLists.txt) and compiled from the body's own file.
#include "kernels/int8/int8_body.h"

namespace lwit {
namespace int8_detail {
#if defined(LWIT_TEST_EMULATE_512)
extern const Int8GemmBody kInt8TestAvx512VnniEmulated;
#define LWIT_INT8_BODY_NAME kInt8TestAvx512VnniEmulated
#else
extern const Int8GemmBody kInt8TestAvxVnniEmulated;
#define LWIT_INT8_BODY_NAME kInt8TestAvxVnniEmulated
#endif
}  // namespace int8_detail
}  // namespace lwit

#define LWIT_INT8_EMULATE_DP 1
#if defined(LWIT_TEST_EMULATE_512)
#include "kernels/int8/x86/int8_body_avx512vnni.cpp"
#else
#include "kernels/int8/x86/int8_body_avxvnni.cpp"
#endif
