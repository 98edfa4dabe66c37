// Which family of compiled kernel bodies runs (kernels/kernel_table.h holds the bodies
// themselves). Every build has the plain C++ bodies; x86-64 builds add AVX2+FMA and
// AVX-512 ones, chosen at run time from the CPU's features (so one binary built without
// -march=native runs the best bodies the CPU has); AArch64 builds add the NEON ones.
// All bodies of an op give bit-identical results (each op's header says why), so the
// choice changes only speed.
//
// The choice is made once, on the first kernel call, and costs one atomic load per call
// after that. set_isa() is for tests and benchmarks (which may read it from an
// environment variable); the runtime itself never reads the environment. Nothing here
// allocates or throws.
#pragma once

namespace lwit {
namespace kernels {

// The fp32 families (the vector width the bodies are built for). Variants within a family
// (int8 dot-product instructions) are chosen from CPU features: kernel_table.h.
enum class Isa { kPlain, kAvx2, kAvx512, kNeon };

// "plain", "avx2", "avx512", "neon".
const char* isa_name(Isa isa);
// Parses isa_name()'s spelling; false for anything else.
bool isa_from_name(const char* name, Isa* isa);

// Compiled into this build and supported by this CPU (and its OS).
bool isa_available(Isa isa);
// The family used unless set_isa() chose another: the widest available one.
Isa best_isa();
// The family of the table the next kernel call uses.
Isa active_isa();

// Makes family `isa`'s table (kernel_table.h) the one of every later kernel call. Returns
// false, changing nothing, when it is not available. Not to be called while kernels run on
// other threads.
bool set_isa(Isa isa);

}  // namespace kernels
}  // namespace lwit
