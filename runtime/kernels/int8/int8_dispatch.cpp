#include "kernels/int8/int8_dispatch.h"

#include <atomic>
#include <cstring>

#if defined(__aarch64__) && defined(__linux__)
#include <asm/hwcap.h>
#include <sys/auxv.h>
#endif

#include "kernels/int8/int8_body.h"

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

// What the CPU runs. libgcc's __builtin_cpu_supports also checks that the OS saves the
// AVX / AVX-512 state; __builtin_cpu_init: the first call may come from a static constructor.
bool cpu_supports(Int8Isa isa) {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_cpu_init();
  const bool avx2 = __builtin_cpu_supports("avx2");
  const bool avx512bw = __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw");
  switch (isa) {
    case Int8Isa::kPlain: return true;
    case Int8Isa::kAvx2: return avx2;
    case Int8Isa::kAvxVnni: return avx2 && __builtin_cpu_supports("avxvnni");
    case Int8Isa::kAvx512Bw: return avx512bw;
    case Int8Isa::kAvx512Vnni: return avx512bw && __builtin_cpu_supports("avx512vnni");
    default: return false;
  }
#elif defined(__aarch64__)
  switch (isa) {
    case Int8Isa::kPlain:
    case Int8Isa::kNeon: return true;  // part of the AArch64 base ISA
    case Int8Isa::kNeonDot:
#if defined(__linux__) && defined(HWCAP_ASIMDDP)
      return (getauxval(AT_HWCAP) & HWCAP_ASIMDDP) != 0;
#else
      return false;
#endif
    default: return false;
  }
#else
  return isa == Int8Isa::kPlain;
#endif
}

std::atomic<const int8_detail::Int8GemmBody*> g_active{nullptr};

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

bool int8_isa_available(Int8Isa isa) { return int8_gemm_body(isa) != nullptr && cpu_supports(isa); }

Isa int8_isa_family(Int8Isa isa) {
  switch (isa) {
    case Int8Isa::kAvx2:
    case Int8Isa::kAvxVnni: return Isa::kAvx2;
    case Int8Isa::kAvx512Bw:
    case Int8Isa::kAvx512Vnni: return Isa::kAvx512;
    case Int8Isa::kNeon:
    case Int8Isa::kNeonDot: return Isa::kNeon;
    default: return Isa::kPlain;
  }
}

Int8Isa best_int8_isa_for(Isa family) {
  for (Int8Isa isa : kInt8WidestFirst) {
    const Isa f = int8_isa_family(isa);
    const bool usable = f == family || (family == Isa::kAvx512 && f == Isa::kAvx2);
    if (usable && int8_isa_available(isa)) return isa;
  }
  return Int8Isa::kPlain;
}

Int8Isa best_int8_isa() {
  for (Int8Isa isa : kInt8WidestFirst) {
    if (int8_isa_available(isa)) return isa;
  }
  return Int8Isa::kPlain;
}

Int8Isa active_int8_isa() {
  const int8_detail::Int8GemmBody* body = &int8_detail::active_int8_body();
  for (Int8Isa isa : kAllInt8) {
    if (int8_gemm_body(isa) == body) return isa;
  }
  return Int8Isa::kPlain;
}

bool set_int8_isa(Int8Isa isa) {
  if (!int8_isa_available(isa)) return false;
  g_active.store(int8_gemm_body(isa), std::memory_order_release);
  return true;
}

}  // namespace kernels

namespace int8_detail {

const Int8GemmBody& active_int8_body() {
  const Int8GemmBody* body = kernels::g_active.load(std::memory_order_acquire);
  if (!body) {
    body = kernels::int8_gemm_body(kernels::best_int8_isa());
    kernels::g_active.store(body, std::memory_order_release);
  }
  return *body;
}

void set_active_int8_body(const Int8GemmBody* body) {
  kernels::g_active.store(body, std::memory_order_release);
}

}  // namespace int8_detail
}  // namespace lwit
