#!/usr/bin/env bash
# Sets up (Debian packages), builds and runs the whole test suite through ctest.
#   scripts/test.sh             Release build in build/
#   scripts/test.sh --sanitize  ASan+UBSan build in build-asan/ (only the programs its run
#                               starts): the C++ tests and lwit-run itself end to end (its
#                               error, hostile-input and BYO pipeline checks, Python-driven),
#                               in one ctest run. Left out there, run in the plain build:
#                               the Python checks, the torchvision parity tests (label parity)
#                               and the tests that take over ~5 minutes under the sanitizers
#                               (label slow: whole-suite detector passes, workspace sweeps),
#                               and the second rounds of runs repeated only to run the same
#                               code again (LWIT_TEST_ROUNDS=1, tests/agent/CMakeLists.txt);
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
  # The C++ tests and lwit-run under the sanitizers (any report aborts it, which its checks
  # see as a failure), in one ctest run so that the long ones overlap the rest. Only the
  # programs they start are compiled, not those of the tests left out here
  # (scripts/ctest_targets.py prints the selected names, then the targets).
  cxx=$(scripts/ctest_targets.py build-asan -LE "python|parity|slow")
  lwit_run=$(scripts/ctest_targets.py build-asan -R "^test_lwit_run_(errors|hostile|byo)$")
  # shellcheck disable=SC2086 # one word per target
  cmake --build build-asan -j "$jobs" --target ${cxx#*$'\n'} ${lwit_run#*$'\n'}
  cd build-asan
  export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
  ctest --output-on-failure -j "$jobs" -R "^(${cxx%%$'\n'*}|${lwit_run%%$'\n'*})\$"
else
  cmake -S . -B build -DCMAKE_BUILD_TYPE=Release
  cmake --build build -j "$jobs"
  cd build
  ctest --output-on-failure -j "$jobs"
fi
