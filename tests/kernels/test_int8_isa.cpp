// The int8 body names, availability and choice (kernels/int8/int8_dispatch.h).
#include <doctest/doctest.h>

#include <cstdlib>
#include <string>

#include "kernels/int8/int8_body.h"
#include "kernels/int8/int8_dispatch.h"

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
  REQUIRE(lwit::kernels::set_int8_isa(best));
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
