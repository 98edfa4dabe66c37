// The int8 body a bench runs: LWIT_INT8_ISA=name, else the dispatched one (bench_int8.cpp,
// bench_int8_lstm.cpp).
#pragma once

#include <benchmark/benchmark.h>

#include <cstdlib>

#include "kernels/int8/int8_dispatch.h"

namespace lwit_bench {

// Installs the body and labels the run with its name; false (the run skipped with an
// error) when that body is not available on this build/CPU.
inline bool select_int8_body(benchmark::State& state) {
  const char* name = std::getenv("LWIT_INT8_ISA");
  lwit::kernels::Int8Isa isa = lwit::kernels::best_int8_isa();
  if (name && *name && (!lwit::kernels::int8_isa_from_name(name, &isa) || !lwit::kernels::set_int8_isa(isa))) {
    state.SkipWithError("LWIT_INT8_ISA: body not available on this build/CPU");
    return false;
  }
  lwit::kernels::set_int8_isa(isa);
  state.SetLabel(lwit::kernels::int8_isa_name(isa));
  return true;
}

}  // namespace lwit_bench
