// The one kernel table: for every operator that has per-ISA bodies, the body that runs.
// Kernels read their body from kernel_table() — one atomic load, then a call through the
// body's function pointers — and nowhere else: no op switches on the ISA.
//
// Tables are made once, on first use (a function-local static: thread-safe, no heap),
// one per fp32 ISA family (kernels/dispatch.h Isa) from the CPU's features; the widest
// family the CPU and the build have is active unless set_isa() (tests, benchmarks) swapped
// in another whole table. Bodies of one op give bit-identical results on every table
// (each op's header says why), so the table changes only speed.
//
// Adding an op: a body struct of function pointers in the op's <op>_body.h, one instance
// per ISA (kernels/simd/<op>_body.cpp compiled once per vector ISA, plus the plain one),
// a pointer here, and a line in kernel_table.cpp's compiled_table(). Adding an ISA
// variant that is not a new fp32 family (int8 dot-product instructions): a CpuFeature bit,
// its detection in cpu_features(), and the choice among the variants in
// make_kernel_table() from the features. See kernels/README.md.
#pragma once

#include <cstdint>

#include "kernels/dispatch.h"

namespace lwit {

namespace gemm_detail { struct GemmBody; }
namespace gemv_detail { struct GemvBody; }
namespace int8_detail { struct Int8GemmBody; }
namespace kernels {

struct NmsBody;
struct RoiAlignBody;
struct WinogradBody;

// What the CPU (and its OS) supports, as a bit set.
enum CpuFeature : uint32_t {
  kCpuAvx2 = 1u << 0,        // AVX2 and FMA
  kCpuAvx512 = 1u << 1,      // AVX-512F and FMA
  kCpuAvx512Bw = 1u << 2,    // AVX-512BW
  kCpuAvx512Vnni = 1u << 3,  // AVX-512 VNNI (vpdpbusd on zmm)
  kCpuAvxVnni = 1u << 4,     // AVX-VNNI (vpdpbusd on ymm, VEX)
  kCpuNeon = 1u << 5,        // AArch64 Advanced SIMD (base ISA)
  kCpuDotprod = 1u << 6,     // AArch64 SDOT/UDOT (FEAT_DotProd)
};

// The features of this CPU, detected once (x86: __builtin_cpu_supports, which also checks
// that the OS saves the vector state; AArch64: getauxval(AT_HWCAP)).
uint32_t cpu_features();

struct KernelTable {
  Isa isa;            // the fp32 family: which vector width the bodies below are built for
  uint32_t features;  // the CPU features this table's bodies may use (a subset of cpu_features())
  const gemm_detail::GemmBody* gemm;        // kernels/gemm_body.h
  const gemv_detail::GemvBody* gemv;        // kernels/gemv_body.h
  const NmsBody* nms;                       // kernels/nms_body.h
  const RoiAlignBody* roi_align;            // kernels/roi_align_body.h
  const WinogradBody* winograd;             // kernels/winograd_body.h
  // int8 GEMM (kernels/int8/int8_body.h): the widest of this family's variants that
  // `features` allows (int8_isa_for_features: AVX-512 VNNI, AVX-VNNI, AVX-512BW, AVX2 on
  // x86-64; dotprod or plain NEON on AArch64; plain).
  const int8_detail::Int8GemmBody* int8_gemm;
};

// The table every kernel call uses now. Never null.
const KernelTable& kernel_table();

// The table of family `isa` restricted to the CPU features in `features & cpu_features()`
// (a test can mask out, e.g., kCpuAvx512Vnni to run the next int8 variant). Its bodies are
// those compiled into this build; `ok` is false (and the plain table returned) when the
// build or CPU lacks the family. Pure: changes nothing.
KernelTable make_kernel_table(Isa isa, uint32_t features, bool* ok);

// Makes *table the table of every later kernel call (tests and benchmarks only; the caller
// keeps *table alive while it is active). Refuses (false, nothing changed) a table with a
// null fp32 body or one using features the CPU lacks. set_isa(isa) is
// set_kernel_table() of family isa's start-up table. Not to be called while kernels run
// on other threads.
bool set_kernel_table(const KernelTable* table);

}  // namespace kernels
}  // namespace lwit
