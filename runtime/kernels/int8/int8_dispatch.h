// Which compiled int8 body runs (int8_gemm.h and what is built on it). Every build has the
// plain C++ body; x86-64 builds add AVX2, AVX-VNNI, AVX-512BW and AVX-512 VNNI bodies,
// AArch64 builds NEON and NEON dotprod. The kernel table (kernel_table.h) holds the int8
// body of its fp32 family, the widest whose CPU features it may use. All give bit-identical results (int8_gemm.h), so the choice
// changes only speed. set_int8_isa() is for tests and benchmarks; the runtime never reads
// the environment. Nothing here allocates or throws.
#pragma once

#include <cstdint>

#include "kernels/dispatch.h"

namespace lwit {
namespace int8_detail { struct Int8GemmBody; }
namespace kernels {

enum class Int8Isa { kPlain, kAvx2, kAvxVnni, kAvx512Bw, kAvx512Vnni, kNeon, kNeonDot };

// "plain", "avx2", "avxvnni", "avx512bw", "avx512vnni", "neon", "neondot".
const char* int8_isa_name(Int8Isa isa);
// Parses int8_isa_name()'s spelling; false for anything else.
bool int8_isa_from_name(const char* name, Int8Isa* isa);

// The body compiled for `isa` in this build, or nullptr (whatever the CPU supports).
const int8_detail::Int8GemmBody* int8_gemm_body(Int8Isa isa);
// Compiled into this build and supported by this CPU (and its OS).
bool int8_isa_available(Int8Isa isa);
// The fp32 family (kernels/dispatch.h) an int8 body belongs to: the vector registers it
// uses (AVX-VNNI and AVX2 are 256-bit bodies, usable under the avx2 and avx512 families).
Isa int8_isa_family(Int8Isa isa);
// The widest compiled int8 variant of fp32 family `family` whose CPU features
// (kernel_table.h CpuFeature bits) are all in `features`: the kernel table's int8 slot
// (make_kernel_table). kPlain for the plain family or when none fits.
Int8Isa int8_isa_for_features(Isa family, uint32_t features);
// The same with this CPU's features.
Int8Isa best_int8_isa_for(Isa family);
// The int8 body of the start-up kernel table (the widest family's).
Int8Isa best_int8_isa();
// The body the next int8 call uses: the active kernel table's int8 body, unless
// set_int8_isa() chose another.
Int8Isa active_int8_isa();
// Makes `isa` the body of every later int8 call, whatever the kernel table (tests and
// benchmarks). Returns false, changing nothing, when it is not available. Not to be called
// while kernels run on other threads.
bool set_int8_isa(Int8Isa isa);

}  // namespace kernels
}  // namespace lwit
