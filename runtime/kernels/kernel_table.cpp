#include "kernels/kernel_table.h"

#include <atomic>
#include <cstring>

#include "kernels/int8/int8_dispatch.h"
#include "kernels/isa_bodies.h"

#if defined(__x86_64__) || defined(__i386__)
#include <cpuid.h>
#endif
#if defined(__aarch64__) && defined(__linux__)
#include <sys/auxv.h>
#endif

namespace lwit {
namespace kernels {
namespace {

constexpr Isa kAllIsas[] = {Isa::kPlain, Isa::kAvx2, Isa::kAvx512, Isa::kNeon};
constexpr int kIsaCount = 4;
constexpr Isa kWidestFirst[] = {Isa::kAvx512, Isa::kAvx2, Isa::kNeon};

// The features a family needs, and the optional ones its bodies may use.
uint32_t required_features(Isa isa) {
  switch (isa) {
    case Isa::kPlain: return 0;
    case Isa::kAvx2: return kCpuAvx2;
    case Isa::kAvx512: return kCpuAvx512 | kCpuAvx2;
    case Isa::kNeon: return kCpuNeon;
  }
  return 0;
}
uint32_t usable_features(Isa isa) {
  switch (isa) {
    case Isa::kPlain: return 0;
    case Isa::kAvx2: return kCpuAvx2 | kCpuAvxVnni;
    case Isa::kAvx512: return kCpuAvx512 | kCpuAvx2 | kCpuAvx512Bw | kCpuAvx512Vnni | kCpuAvxVnni;
    case Isa::kNeon: return kCpuNeon | kCpuDotprod;
  }
  return 0;
}

uint32_t detect_features() {
  uint32_t f = 0;
#if defined(__x86_64__) || defined(__i386__)
  // __builtin_cpu_init: the first call may come from a static constructor (a test choosing
  // its table), before libgcc's own has run. __builtin_cpu_supports also checks (XGETBV)
  // that the OS saves the AVX / AVX-512 state.
  __builtin_cpu_init();
  const bool fma = __builtin_cpu_supports("fma");
  if (fma && __builtin_cpu_supports("avx2")) f |= kCpuAvx2;
  if (fma && __builtin_cpu_supports("avx512f")) f |= kCpuAvx512;
  if ((f & kCpuAvx512) && __builtin_cpu_supports("avx512bw")) f |= kCpuAvx512Bw;
  if ((f & kCpuAvx512) && __builtin_cpu_supports("avx512vnni")) f |= kCpuAvx512Vnni;
  unsigned eax = 0, ebx = 0, ecx = 0, edx = 0;  // AVX-VNNI: CPUID.(EAX=7, ECX=1):EAX[4]
  if ((f & kCpuAvx2) && __get_cpuid_count(7, 1, &eax, &ebx, &ecx, &edx) && (eax & (1u << 4))) {
    f |= kCpuAvxVnni;
  }
#elif defined(__aarch64__)
  f |= kCpuNeon;  // part of the AArch64 base ISA
#if defined(__linux__) && defined(HWCAP_ASIMDDP)
  if (getauxval(AT_HWCAP) & HWCAP_ASIMDDP) f |= kCpuDotprod;
#endif
#endif
  return f;
}

// Family isa's bodies compiled into this build (LWIT_HAVE_<ISA>: runtime/CMakeLists.txt),
// with gemm == nullptr when there are none.
KernelTable compiled_table(Isa isa) {
  KernelTable t{isa, 0, nullptr, nullptr, nullptr, nullptr, nullptr, nullptr};
  switch (isa) {
    case Isa::kPlain:
      t = KernelTable{isa, 0, &gemm_detail::kGemmBodyPlain, &gemv_detail::kGemvBodyPlain,
                      &kNmsBodyPlain, &kRoiAlignBodyPlain, &kWinogradBodyPlain,
                      int8_gemm_body(Int8Isa::kPlain)};
      break;
#define LWIT_ISA_TABLE(ns) \
  t = KernelTable{isa, 0, &ns::kGemmBody, &ns::kGemvBody, &ns::kNmsBody, &ns::kRoiAlignBody, &ns::kWinogradBody, nullptr}
    case Isa::kAvx2:
#if defined(LWIT_HAVE_AVX2)
      LWIT_ISA_TABLE(avx2);
#endif
      break;
    case Isa::kAvx512:
#if defined(LWIT_HAVE_AVX512)
      LWIT_ISA_TABLE(avx512);
#endif
      break;
    case Isa::kNeon:
#if defined(LWIT_HAVE_NEON)
      LWIT_ISA_TABLE(neon);
#endif
      break;
#undef LWIT_ISA_TABLE
  }
  return t;
}

int index_of(Isa isa) { return static_cast<int>(isa); }

// The start-up table of every family (plain where the build or CPU lacks it), made once.
struct StartupTables {
  KernelTable table[kIsaCount];
  bool available[kIsaCount];
  int best;  // index of the widest available family
};

const StartupTables& startup_tables() {
  static const StartupTables tables = [] {
    StartupTables t{};
    for (Isa isa : kAllIsas) {
      bool ok = false;
      t.table[index_of(isa)] = make_kernel_table(isa, ~0u, &ok);
      t.available[index_of(isa)] = ok;
    }
    t.best = index_of(Isa::kPlain);
    for (Isa isa : kWidestFirst) {
      if (t.available[index_of(isa)]) {
        t.best = index_of(isa);
        break;
      }
    }
    return t;
  }();
  return tables;
}

// The active table; nullptr until the first kernel call (or set_kernel_table) sets it.
std::atomic<const KernelTable*> g_active{nullptr};

}  // namespace

uint32_t cpu_features() {
  static const uint32_t features = detect_features();
  return features;
}

KernelTable make_kernel_table(Isa isa, uint32_t features, bool* ok) {
  features &= cpu_features();
  KernelTable t = compiled_table(isa);
  const uint32_t required = required_features(isa);
  const bool available = t.gemm != nullptr && (features & required) == required;
  if (ok) *ok = available;
  if (!available) return compiled_table(Isa::kPlain);
  t.features = features & usable_features(isa);
  t.int8_gemm = int8_gemm_body(int8_isa_for_features(isa, t.features));
  return t;
}

const KernelTable& kernel_table() {
  const KernelTable* t = g_active.load(std::memory_order_acquire);
  if (!t) {
    // Racing first calls all store the same table.
    t = &startup_tables().table[startup_tables().best];
    g_active.store(t, std::memory_order_release);
  }
  return *t;
}

bool set_kernel_table(const KernelTable* table) {
  if (!table || !table->gemm || !table->gemv || !table->nms || !table->roi_align ||
      !table->winograd || (table->features & ~cpu_features()) != 0 || !isa_available(table->isa)) {
    return false;
  }
  g_active.store(table, std::memory_order_release);
  return true;
}

const char* isa_name(Isa isa) {
  switch (isa) {
    case Isa::kPlain: return "plain";
    case Isa::kAvx2: return "avx2";
    case Isa::kAvx512: return "avx512";
    case Isa::kNeon: return "neon";
  }
  return "?";
}

bool isa_from_name(const char* name, Isa* isa) {
  if (!name) return false;
  for (Isa candidate : kAllIsas) {
    if (std::strcmp(name, isa_name(candidate)) == 0) {
      *isa = candidate;
      return true;
    }
  }
  return false;
}

bool isa_available(Isa isa) { return startup_tables().available[index_of(isa)]; }

Isa best_isa() { return kAllIsas[startup_tables().best]; }

Isa active_isa() { return kernel_table().isa; }

bool set_isa(Isa isa) {
  if (!isa_available(isa)) return false;
  g_active.store(&startup_tables().table[index_of(isa)], std::memory_order_release);
  return true;
}

}  // namespace kernels
}  // namespace lwit
