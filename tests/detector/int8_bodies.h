// The int8 kernel bodies this build and CPU have (kernels/int8/int8_dispatch.h), for the
// detector tests that run every one of them.
#pragma once

#include <vector>

#include "kernels/int8/int8_dispatch.h"

namespace int8_test {

inline std::vector<lwit::kernels::Int8Isa> bodies() {
  using lwit::kernels::Int8Isa;
  std::vector<Int8Isa> v;
  for (Int8Isa isa : {Int8Isa::kPlain, Int8Isa::kAvx2, Int8Isa::kAvxVnni, Int8Isa::kAvx512Bw,
                      Int8Isa::kAvx512Vnni, Int8Isa::kNeon, Int8Isa::kNeonDot}) {
    if (lwit::kernels::int8_isa_available(isa)) v.push_back(isa);
  }
  return v;
}

}  // namespace int8_test
