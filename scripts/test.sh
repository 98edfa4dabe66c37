#!/usr/bin/env bash
# Sets up (Debian packages), builds and runs the whole test suite through ctest.
#   scripts/test.sh             Release build in build/
#   scripts/test.sh --sanitize  ASan+UBSan build in build-asan/: the C++ tests, then lwit-run
#                               itself end to end (its error, hostile-input and BYO pipeline
#                               checks, Python-driven). Left out there, run in the plain build:
#                               the Python checks, the torchvision parity tests (label parity)
#                               and the tests that take over ~5 minutes under the sanitizers
#                               (label slow: whole-suite detector passes, workspace sweeps);
#                               reuses build/fixtures when the plain run made it.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh

jobs=$(nproc)
if [ "${1:-}" = "--sanitize" ]; then
  fixtures=()
  [ -d build/fixtures ] && fixtures=(-DLWIT_FIXTURES_DIR="$PWD/build/fixtures")
  # -g1 (line tables) is all the sanitizers' reports need, and compiles a third faster than -g.
  cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DLWIT_SANITIZE=ON \
    -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O2 -g1 -DNDEBUG" -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O2 -g1 -DNDEBUG" -DLWIT_BUILD_BENCH=OFF "${fixtures[@]}"
  cmake --build build-asan -j "$jobs"
  cd build-asan
  export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
  ctest --output-on-failure -j "$jobs" -LE "python|parity|slow"
  # lwit-run under the sanitizers: any report aborts it, which its checks see as a failure.
  ctest --output-on-failure -j "$jobs" -R "^test_lwit_run_(errors|hostile|byo)$"
else
  cmake -S . -B build -DCMAKE_BUILD_TYPE=Release
  cmake --build build -j "$jobs"
  cd build
  ctest --output-on-failure -j "$jobs"
fi
