#!/usr/bin/env bash
# Installs what lwit needs to build, test and run, from Debian's packages only.
# Idempotent: packages already present are not reinstalled, and nothing is downloaded
# when everything is there. Needs root (or sudo) only when something is missing.
#   scripts/setup.sh          what the build, tests, converter and demo need
#   scripts/setup.sh --cross  also the aarch64 cross toolchain and qemu-user
#                             (scripts/test-aarch64.sh; doctest is header-only and
#                             architecture-independent, so the host's serves the cross build)
#   scripts/setup.sh --fuzz   also clang and libFuzzer (scripts/fuzz.sh; Debian 12's clang is 14)
# The flags combine (--cross --fuzz).
set -euo pipefail

PACKAGES=(
  build-essential cmake git pkg-config
  libstb-dev doctest-dev libbenchmark-dev
  python3-numpy python3-torch python3-torchvision
  # The Python module (python/): pybind11 and the headers of Debian's python3.
  pybind11-dev python3-pybind11 python3-dev
  # Without it Debian's torch falls back to the reference BLAS and runs ~12x slower.
  libopenblas0-pthread
)
for flag in "$@"; do
  case "$flag" in
    --cross) PACKAGES+=(g++-aarch64-linux-gnu libc6-dev-arm64-cross qemu-user) ;;
    --fuzz) PACKAGES+=(clang libfuzzer-14-dev) ;;
    *) echo "setup: unknown flag $flag (expected --cross or --fuzz)" >&2; exit 2 ;;
  esac
done

missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#PACKAGES[@]} packages present"
  exit 0
fi

SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"
echo "setup: installing ${missing[*]}"
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
