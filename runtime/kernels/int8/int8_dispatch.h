// Which compiled int8 body runs (int8_gemm.h and what is built on it). Every build has the
// plain C++ body; x86-64 builds add AVX2, AVX-VNNI, AVX-512BW and AVX-512 VNNI bodies,
// AArch64 builds NEON and NEON dotprod; the widest the CPU (and its OS) supports is chosen
// on the first int8 call. All give bit-identical results (int8_gemm.h), so the choice
// changes only speed. set_int8_isa() is for tests and benchmarks; the runtime never reads
// the environment. Nothing here allocates or throws.
#pragma once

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
// The widest available int8 body usable with fp32 family `family` (kPlain for kPlain).
Int8Isa best_int8_isa_for(Isa family);
// The widest available int8 body.
Int8Isa best_int8_isa();
// The body the next int8 call uses.
Int8Isa active_int8_isa();
// Makes `isa` the body of every later int8 call. Returns false, changing nothing, when it
// is not available. Not to be called while kernels run on other threads.
bool set_int8_isa(Int8Isa isa);

}  // namespace kernels
}  // namespace lwit
