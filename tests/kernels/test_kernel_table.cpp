// Runs the kernel tests it is linked with on one table of the kernel table (kernels/
// kernel_table.h): the family named by the environment variable LWIT_ISA (kernels/dispatch.h
// spelling), or the start-up default when it is unset. ctest runs the program once per
// family of the build (tests/kernels/CMakeLists.txt); a family the CPU lacks exits with 77,
// which ctest reports as skipped rather than passed. Also checks the table itself: every
// family's table is complete and named after it, and set_kernel_table() refuses what the
// build or CPU cannot run.
#include <doctest/doctest.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <initializer_list>
#include <string>

#include "kernels/dispatch.h"
#include "kernels/gemm_body.h"
#include "kernels/gemv.h"
#include "kernels/gemv_body.h"
#include "kernels/kernel_table.h"
#include "kernels/nms_body.h"
#include "kernels/roi_align_body.h"
#include "kernels/winograd_body.h"

namespace {

using lwit::kernels::Isa;

// Chosen before main(), so before any test case runs.
const char* const kRequested = [] {
  const char* name = std::getenv("LWIT_ISA");
  if (!name || !*name) return static_cast<const char*>(nullptr);
  Isa isa;
  if (!lwit::kernels::isa_from_name(name, &isa)) {
    std::fprintf(stderr, "LWIT_ISA=%s: not a kernel body (plain, avx2, avx512, neon)\n", name);
    std::exit(2);
  }
  if (!lwit::kernels::set_isa(isa)) {
    std::fprintf(stderr, "LWIT_ISA=%s: not available on this build/CPU, skipped\n", name);
    std::exit(77);
  }
  std::fprintf(stderr, "kernel body: %s\n", name);
  return name;
}();

}  // namespace

TEST_CASE("the kernel tests run on the requested kernel table") {
  const Isa active = lwit::kernels::active_isa();
  MESSAGE("active kernel body: " << std::string(lwit::kernels::isa_name(active)));
  if (kRequested) {
    CHECK(std::strcmp(lwit::kernels::isa_name(active), kRequested) == 0);
  } else {
    CHECK(active == lwit::kernels::best_isa());
  }
  CHECK(lwit::kernels::isa_available(active));
}

TEST_CASE("kernel body names and availability") {
  Isa isa;
  CHECK_FALSE(lwit::kernels::isa_from_name("sse9", &isa));
  CHECK_FALSE(lwit::kernels::isa_from_name(nullptr, &isa));
  for (Isa each : {Isa::kPlain, Isa::kAvx2, Isa::kAvx512, Isa::kNeon}) {
    REQUIRE(lwit::kernels::isa_from_name(lwit::kernels::isa_name(each), &isa));
    CHECK(isa == each);
  }
  CHECK(lwit::kernels::isa_available(Isa::kPlain));  // the portable body is always there
  const Isa before = lwit::kernels::active_isa();
  for (Isa each : {Isa::kPlain, Isa::kAvx2, Isa::kAvx512, Isa::kNeon}) {
    CHECK(lwit::kernels::set_isa(each) == lwit::kernels::isa_available(each));
  }
#if defined(__x86_64__)
  CHECK_FALSE(lwit::kernels::isa_available(Isa::kNeon));
#endif
#if defined(__aarch64__)
  CHECK(lwit::kernels::isa_available(Isa::kNeon));
  CHECK_FALSE(lwit::kernels::isa_available(Isa::kAvx2));
#endif
  REQUIRE(lwit::kernels::set_isa(before));
}

TEST_CASE("every family's table is complete, named after it, and uses only the CPU's features") {
  namespace k = lwit::kernels;
  const k::KernelTable* before = &k::kernel_table();
  for (Isa isa : {Isa::kPlain, Isa::kAvx2, Isa::kAvx512, Isa::kNeon}) {
    const std::string name = k::isa_name(isa);
    CAPTURE(name);
    bool ok = false;
    const k::KernelTable t = k::make_kernel_table(isa, ~0u, &ok);
    CHECK(ok == k::isa_available(isa));
    // A family the build or CPU lacks gives the plain table.
    const std::string want = ok ? name : "plain";
    CHECK(t.isa == (ok ? isa : Isa::kPlain));
    REQUIRE(t.gemm != nullptr);
    REQUIRE(t.gemv != nullptr);
    REQUIRE(t.nms != nullptr);
    REQUIRE(t.roi_align != nullptr);
    REQUIRE(t.winograd != nullptr);
    CHECK(want == t.gemm->name);
    CHECK(want == t.gemv->name);
    CHECK(want == t.nms->name);
    CHECK(want == t.roi_align->name);
    CHECK(want == t.winograd->name);
    CHECK((t.features & ~k::cpu_features()) == 0u);
    if (!ok) continue;
    // The start-up table of the family is the one set_isa() makes active.
    REQUIRE(k::set_isa(isa));
    CHECK(k::active_isa() == isa);
    CHECK(std::string(k::kernel_table().gemm->name) == name);
    CHECK(std::string(lwit::gemv_body_name()) == name);
  }
  REQUIRE(k::set_kernel_table(before));
  CHECK(&k::kernel_table() == before);
}

TEST_CASE("set_kernel_table refuses an incomplete table or one using features the CPU lacks") {
  namespace k = lwit::kernels;
  const k::KernelTable* before = &k::kernel_table();
  bool ok = false;
  static k::KernelTable t = k::make_kernel_table(Isa::kPlain, ~0u, &ok);
  REQUIRE(ok);
  CHECK_FALSE(k::set_kernel_table(nullptr));
  k::KernelTable missing = t;
  missing.roi_align = nullptr;
  CHECK_FALSE(k::set_kernel_table(&missing));
  uint32_t lacking = 0;
  for (uint32_t bit = 1; bit != 0; bit <<= 1) {
    if (!(k::cpu_features() & bit)) {
      lacking = bit;
      break;
    }
  }
  if (lacking) {
    k::KernelTable unsupported = t;
    unsupported.features = lacking;
    CHECK_FALSE(k::set_kernel_table(&unsupported));
  }
  CHECK(&k::kernel_table() == before);  // nothing refused changed the active table
  REQUIRE(k::set_kernel_table(&t));
  CHECK(&k::kernel_table() == &t);
  CHECK(k::active_isa() == Isa::kPlain);
  REQUIRE(k::set_kernel_table(before));
  // A vector family with its required features masked out is not available: plain table.
  for (Isa isa : {Isa::kAvx2, Isa::kAvx512, Isa::kNeon}) {
    const k::KernelTable none = k::make_kernel_table(isa, 0u, &ok);
    CHECK_FALSE(ok);
    CHECK(none.isa == Isa::kPlain);
  }
}
