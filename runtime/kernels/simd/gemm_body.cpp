// The vector GEMM bodies, one per vector ISA, from gemm_microkernel.h (compiled once per
// ISA with its flags and -ffp-contract=fast, which fuses a * b + acc into FMA instructions
// as the numerics require; runtime/CMakeLists.txt):
//   AVX-512  14 x 32 micro-tile (28 zmm accumulators of 32, two B vectors)
//   AVX2      6 x 16, twice per 32-column panel (12 ymm accumulators)
//   NEON      8 x 8, four times per panel (16 q-register accumulators; not tuned on
//             hardware: run under qemu so far)
#include "kernels/simd/vec.h"

#if defined(LWIT_SIMD_AVX512)
#define LWIT_GEMM_MR 14
#elif defined(LWIT_SIMD_AVX2)
#define LWIT_GEMM_MR 6
#else
#define LWIT_GEMM_MR 8
#endif
#define LWIT_GEMM_VECTOR_FLOATS LWIT_SIMD_WIDTH
#include "kernels/gemm_microkernel.h"
#include "kernels/isa_bodies.h"

namespace lwit {
namespace kernels {
namespace LWIT_SIMD_NS {

const gemm_detail::GemmBody kGemmBody = {LWIT_SIMD_NAME, gemm_detail::kMr, &gemm_detail::run_panels};

}  // namespace LWIT_SIMD_NS
}  // namespace kernels
}  // namespace lwit
