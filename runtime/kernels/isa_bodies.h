// The bodies each vector ISA's translation units define (kernels/simd/*_body.cpp, compiled
// once per ISA with its flags into namespace lwit::kernels::<isa>; runtime/CMakeLists.txt).
// Declared for every ISA; kernel_table.cpp refers only to those the build compiles
// (LWIT_HAVE_<ISA>). Declarations only: nothing here is compiled with ISA flags.
#pragma once

#include "kernels/gemm_body.h"
#include "kernels/gemv_body.h"
#include "kernels/nms_body.h"
#include "kernels/roi_align_body.h"
#include "kernels/winograd_body.h"

namespace lwit {
namespace kernels {

#define LWIT_DECLARE_ISA_BODIES                 \
  extern const gemm_detail::GemmBody kGemmBody; \
  extern const gemv_detail::GemvBody kGemvBody; \
  extern const NmsBody kNmsBody;                \
  extern const RoiAlignBody kRoiAlignBody;      \
  extern const WinogradBody kWinogradBody;

namespace avx2 { LWIT_DECLARE_ISA_BODIES }
namespace avx512 { LWIT_DECLARE_ISA_BODIES }
namespace neon { LWIT_DECLARE_ISA_BODIES }

#undef LWIT_DECLARE_ISA_BODIES

}  // namespace kernels
}  // namespace lwit
