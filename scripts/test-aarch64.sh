#!/usr/bin/env bash
# Cross-builds the runtime and its C++ tests for AArch64 (cmake/aarch64-linux-gnu.cmake)
# and runs, under qemu-aarch64, every C++ test program that needs no fixture made by
# torch: the kernels on their NEON and plain bodies (fp32, and int8: test_int8_neondot runs
# the dotprod body under QEMU_CPU=max and fails if it is missing), threads, policy kernels, heads
# kernels, the weight-file reader (its small fixtures come from numpy on the host).
# Tests that read images or .npy through lwit_io are not built: there is no arm64 libstb.
#   scripts/test-aarch64.sh   build in build-aarch64/ (or $LWIT_AARCH64_BUILD_DIR)
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh --cross  # host packages + g++-aarch64-linux-gnu, libc6-dev-arm64-cross, qemu-user

build=${LWIT_AARCH64_BUILD_DIR:-build-aarch64}
jobs=$(nproc)
cmake -S . -B "$build" -DCMAKE_TOOLCHAIN_FILE=cmake/aarch64-linux-gnu.cmake \
  -DCMAKE_BUILD_TYPE=Release -DLWIT_BUILD_BENCH=OFF -DLWIT_BUILD_EXAMPLES=OFF -DLWIT_BUILD_IO=OFF

# Fixtures that are cheap and torch-free (tests/weights: numpy only); a test needing any
# other fixture (torch / torchvision references) is not run here, and its program is not
# built (scripts/ctest_targets.py: the emulated tests, their names and targets).
allowed_fixtures="weight_files"
selected=$(scripts/ctest_targets.py "$build" --emulated --fixtures "$allowed_fixtures")
tests=${selected%%$'\n'*}
# shellcheck disable=SC2086 # the second line: the targets, one word each
cmake --build "$build" -j "$jobs" --target ${selected#*$'\n'}
cd "$build"
echo "test-aarch64: running ${tests//|/ }"
ctest --output-on-failure -j "$jobs" -R "^(${tests})\$"
