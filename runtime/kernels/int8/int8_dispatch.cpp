#include "kernels/int8/int8_dispatch.h"

#include <atomic>
#include <cstring>

#include "kernels/int8/int8_body.h"
#include "kernels/kernel_table.h"

namespace lwit {
namespace kernels {
namespace {

constexpr Int8Isa kAllInt8[] = {Int8Isa::kPlain,    Int8Isa::kAvx2,       Int8Isa::kAvxVnni,
                                Int8Isa::kAvx512Bw, Int8Isa::kAvx512Vnni, Int8Isa::kNeon,
                                Int8Isa::kNeonDot};
// Widest first. AVX-VNNI (256-bit vpdpbusd) before AVX-512BW: one instruction per 32 MACs
// beats four per 64.
constexpr Int8Isa kInt8WidestFirst[] = {Int8Isa::kAvx512Vnni, Int8Isa::kAvxVnni,
                                        Int8Isa::kAvx512Bw,   Int8Isa::kAvx2,
                                        Int8Isa::kNeonDot,    Int8Isa::kNeon};

// The fp32 family an int8 variant runs under, and the CPU features (kernel_table.h) it needs.
struct Needs {
  Isa family;
  uint32_t features;
};
Needs needs_of(Int8Isa isa) {
  switch (isa) {
    case Int8Isa::kAvx2: return {Isa::kAvx2, kCpuAvx2};
    case Int8Isa::kAvxVnni: return {Isa::kAvx2, kCpuAvx2 | kCpuAvxVnni};
    case Int8Isa::kAvx512Bw: return {Isa::kAvx512, kCpuAvx512 | kCpuAvx512Bw};
    case Int8Isa::kAvx512Vnni: return {Isa::kAvx512, kCpuAvx512 | kCpuAvx512Bw | kCpuAvx512Vnni};
    case Int8Isa::kNeon: return {Isa::kNeon, kCpuNeon};
    case Int8Isa::kNeonDot: return {Isa::kNeon, kCpuNeon | kCpuDotprod};
    case Int8Isa::kPlain: break;
  }
  return {Isa::kPlain, 0};
}

// Tests' and benches' choice (set_int8_isa, set_active_int8_body); nullptr: the kernel
// table's int8 body.
std::atomic<const int8_detail::Int8GemmBody*> g_override{nullptr};

}  // namespace

const char* int8_isa_name(Int8Isa isa) {
  switch (isa) {
    case Int8Isa::kPlain: return "plain";
    case Int8Isa::kAvx2: return "avx2";
    case Int8Isa::kAvxVnni: return "avxvnni";
    case Int8Isa::kAvx512Bw: return "avx512bw";
    case Int8Isa::kAvx512Vnni: return "avx512vnni";
    case Int8Isa::kNeon: return "neon";
    case Int8Isa::kNeonDot: return "neondot";
  }
  return "?";
}

bool int8_isa_from_name(const char* name, Int8Isa* isa) {
  if (!name) return false;
  for (Int8Isa candidate : kAllInt8) {
    if (std::strcmp(name, int8_isa_name(candidate)) == 0) {
      *isa = candidate;
      return true;
    }
  }
  return false;
}

// runtime/kernels/int8/int8_bodies.cmake defines LWIT_HAVE_INT8_<ISA> for the bodies it compiles.
const int8_detail::Int8GemmBody* int8_gemm_body(Int8Isa isa) {
  switch (isa) {
    case Int8Isa::kPlain: return &int8_detail::kInt8BodyPlain;
#if defined(LWIT_HAVE_INT8_X86)
    case Int8Isa::kAvx2: return &int8_detail::kInt8BodyAvx2;
    case Int8Isa::kAvxVnni: return &int8_detail::kInt8BodyAvxVnni;
    case Int8Isa::kAvx512Bw: return &int8_detail::kInt8BodyAvx512Bw;
    case Int8Isa::kAvx512Vnni: return &int8_detail::kInt8BodyAvx512Vnni;
#endif
#if defined(LWIT_HAVE_INT8_ARM)
    case Int8Isa::kNeon: return &int8_detail::kInt8BodyNeon;
    case Int8Isa::kNeonDot: return &int8_detail::kInt8BodyNeonDot;
#endif
    default: return nullptr;
  }
}

bool int8_isa_available(Int8Isa isa) {
  const uint32_t needs = needs_of(isa).features;
  return int8_gemm_body(isa) != nullptr && (cpu_features() & needs) == needs;
}

Isa int8_isa_family(Int8Isa isa) { return needs_of(isa).family; }

Int8Isa int8_isa_for_features(Isa family, uint32_t features) {
  for (Int8Isa isa : kInt8WidestFirst) {
    const Needs n = needs_of(isa);
    const bool usable = n.family == family || (family == Isa::kAvx512 && n.family == Isa::kAvx2);
    if (usable && int8_gemm_body(isa) != nullptr && (features & n.features) == n.features) return isa;
  }
  return Int8Isa::kPlain;
}

Int8Isa best_int8_isa_for(Isa family) { return int8_isa_for_features(family, cpu_features()); }

Int8Isa best_int8_isa() { return best_int8_isa_for(best_isa()); }

Int8Isa active_int8_isa() {
  const int8_detail::Int8GemmBody* body = &int8_detail::active_int8_body();
  for (Int8Isa isa : kAllInt8) {
    if (int8_gemm_body(isa) == body) return isa;
  }
  return Int8Isa::kPlain;
}

bool set_int8_isa(Int8Isa isa) {
  if (!int8_isa_available(isa)) return false;
  g_override.store(int8_gemm_body(isa), std::memory_order_release);
  return true;
}

}  // namespace kernels

namespace int8_detail {

const Int8GemmBody& active_int8_body() {
  const Int8GemmBody* body = kernels::g_override.load(std::memory_order_acquire);
  if (!body) body = kernels::kernel_table().int8_gemm;
  return body ? *body : kInt8BodyPlain;
}

void set_active_int8_body(const Int8GemmBody* body) {
  kernels::g_override.store(body, std::memory_order_release);
}

}  // namespace int8_detail
}  // namespace lwit
