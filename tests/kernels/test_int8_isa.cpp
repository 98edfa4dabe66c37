// The int8 body names, availability and choice (kernels/int8/int8_dispatch.h).
#include <doctest/doctest.h>

#include <cstdlib>
#include <string>

#include "kernels/int8/int8_body.h"
#include "kernels/int8/int8_dispatch.h"
#include "kernels/kernel_table.h"

using lwit::kernels::Int8Isa;

namespace {
const Int8Isa kAll[] = {Int8Isa::kPlain,      Int8Isa::kAvx2, Int8Isa::kAvxVnni, Int8Isa::kAvx512Bw,
                        Int8Isa::kAvx512Vnni, Int8Isa::kNeon, Int8Isa::kNeonDot};
}

TEST_CASE("int8 body names, availability and the dispatched choice") {
  Int8Isa isa;
  CHECK_FALSE(lwit::kernels::int8_isa_from_name("avx1024", &isa));
  CHECK_FALSE(lwit::kernels::int8_isa_from_name(nullptr, &isa));
  std::string available;
  for (Int8Isa each : kAll) {
    REQUIRE(lwit::kernels::int8_isa_from_name(lwit::kernels::int8_isa_name(each), &isa));
    CHECK(isa == each);
    if (lwit::kernels::int8_isa_available(each)) {
      available += std::string(" ") + lwit::kernels::int8_isa_name(each);
      CHECK(std::string(lwit::kernels::int8_gemm_body(each)->name) == lwit::kernels::int8_isa_name(each));
    }
  }
  MESSAGE("int8 bodies available:" << available << "; best: "
          << std::string(lwit::kernels::int8_isa_name(lwit::kernels::best_int8_isa())));
  CHECK(lwit::kernels::int8_isa_available(Int8Isa::kPlain));
  const Int8Isa best = lwit::kernels::best_int8_isa();
  CHECK(lwit::kernels::active_int8_isa() == best);
  for (Int8Isa each : kAll) CHECK(lwit::kernels::set_int8_isa(each) == lwit::kernels::int8_isa_available(each));
  lwit::int8_detail::set_active_int8_body(nullptr);
  CHECK(lwit::kernels::active_int8_isa() == best);
  CHECK(lwit::kernels::best_int8_isa_for(lwit::kernels::Isa::kPlain) == Int8Isa::kPlain);
#if defined(__x86_64__)
  CHECK_FALSE(lwit::kernels::int8_isa_available(Int8Isa::kNeon));
  CHECK(lwit::kernels::int8_gemm_body(Int8Isa::kAvx512Vnni) != nullptr);  // compiled, if not run
  CHECK(lwit::kernels::int8_isa_family(lwit::kernels::best_int8_isa_for(lwit::kernels::Isa::kAvx2)) ==
        lwit::kernels::Isa::kAvx2);
#endif
#if defined(__aarch64__)
  CHECK(lwit::kernels::int8_isa_available(Int8Isa::kNeon));
  CHECK_FALSE(lwit::kernels::int8_isa_available(Int8Isa::kAvx2));
  // Under qemu-aarch64 -cpu max (scripts/test-aarch64.sh) the dotprod body must be run,
  // not skipped: LWIT_INT8_REQUIRE_DOTPROD=1 makes its absence a failure.
  const char* need = std::getenv("LWIT_INT8_REQUIRE_DOTPROD");
  if (need && *need == '1') CHECK(lwit::kernels::int8_isa_available(Int8Isa::kNeonDot));
#endif
}

TEST_CASE("the kernel table's int8 slot: the widest variant its family and features allow") {
  using lwit::kernels::Isa;
  for (Isa family : {Isa::kPlain, Isa::kAvx2, Isa::kAvx512, Isa::kNeon}) {
    if (!lwit::kernels::isa_available(family)) continue;
    CAPTURE(std::string(lwit::kernels::isa_name(family)));
    bool ok = false;
    const lwit::kernels::KernelTable t = lwit::kernels::make_kernel_table(family, ~0u, &ok);
    REQUIRE(ok);
    REQUIRE(t.int8_gemm != nullptr);
    const Int8Isa chosen = lwit::kernels::best_int8_isa_for(family);
    CHECK(t.int8_gemm == lwit::kernels::int8_gemm_body(chosen));
    CHECK(lwit::kernels::int8_isa_available(chosen));
    // Masking out the features of the chosen variant gives the next one, never it.
    const lwit::kernels::KernelTable masked = lwit::kernels::make_kernel_table(
        family, ~(lwit::kernels::kCpuAvx512Vnni | lwit::kernels::kCpuAvxVnni | lwit::kernels::kCpuDotprod), &ok);
    REQUIRE(ok);
    CHECK(masked.int8_gemm != lwit::kernels::int8_gemm_body(Int8Isa::kAvx512Vnni));
    CHECK(masked.int8_gemm != lwit::kernels::int8_gemm_body(Int8Isa::kAvxVnni));
    CHECK(masked.int8_gemm != lwit::kernels::int8_gemm_body(Int8Isa::kNeonDot));
    // The int8 calls follow the active table.
    REQUIRE(lwit::kernels::set_isa(family));
    CHECK(lwit::kernels::active_int8_isa() == chosen);
  }
  REQUIRE(lwit::kernels::set_isa(lwit::kernels::best_isa()));
  CHECK(lwit::kernels::active_int8_isa() == lwit::kernels::best_int8_isa());
#if defined(__x86_64__)
  // Without the VNNI bits the avx512 family takes the pair body.
  CHECK(lwit::kernels::int8_isa_for_features(Isa::kAvx512, lwit::kernels::kCpuAvx512 |
                                                               lwit::kernels::kCpuAvx512Bw |
                                                               lwit::kernels::kCpuAvx2) == Int8Isa::kAvx512Bw);
  CHECK(lwit::kernels::int8_isa_for_features(Isa::kAvx512, ~0u) == Int8Isa::kAvx512Vnni);
  CHECK(lwit::kernels::int8_isa_for_features(Isa::kAvx2, ~0u) == Int8Isa::kAvxVnni);
  CHECK(lwit::kernels::int8_isa_for_features(Isa::kAvx2, lwit::kernels::kCpuAvx2) == Int8Isa::kAvx2);
#endif
  CHECK(lwit::kernels::int8_isa_for_features(Isa::kPlain, ~0u) == Int8Isa::kPlain);
}
