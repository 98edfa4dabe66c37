#!/usr/bin/env bash
# The package tests' steps (tests/package/CMakeLists.txt registers one ctest test each).
# Configuration comes from the environment: CMAKE (the cmake program), GENERATOR, CXX,
# LWIT_SOURCE_DIR, LWIT_BUILD_DIR (lwit's build tree), WORK (scratch folder of this step),
# PREFIX (install prefix), LIBDIR (its library folder, relative), MODEL (a weight file for the consumer), VERSION (lwit's).
#   package_test.sh install             cmake --install LWIT_BUILD_DIR into PREFIX, check the tree
#   package_test.sh find_package TYPE   consumer via find_package(lwit) from PREFIX; lwit::lwit is TYPE
#   package_test.sh pkg_config          a program built with `pkg-config --cflags --libs lwit`
#   package_test.sh subdir_shared       consumer via add_subdirectory with BUILD_SHARED_LIBS=ON,
#                                       exported symbols checked, then installed into PREFIX
set -euo pipefail
consumer_src=$LWIT_SOURCE_DIR/tests/package/consumer
nested=(-G "$GENERATOR" -DCMAKE_CXX_COMPILER="$CXX")

# The consumer prints "lwit <version> (...): action <name>" (or "...: done") when every call
# succeeded.
run_consumer() {
  local out
  out=$("$1" "$MODEL")
  echo "$out"
  [[ $out == "lwit $VERSION ("*"): action "?* || $out == "lwit $VERSION ("*"): done " ]] ||
    { echo "unexpected output" >&2; exit 1; }
}

# Every dynamic symbol a shared library defines is lwit's own: namespace lwit, or the C API's
# lwit_* functions (lwit/lwit.h).
check_exports() {
  local lib=$1 others
  others=$(nm -D --defined-only "$lib" | awk '{ print $3 }' | c++filt | grep -Ev '^(((vtable|typeinfo|typeinfo name|VTT|guard variable) for |(non-)?virtual thunk to )?lwit::|lwit_[A-Za-z0-9_]+$)' || true)
  if [ -n "$others" ]; then
    echo "$lib exports symbols outside namespace lwit:" >&2
    echo "$others" >&2
    exit 1
  fi
  echo "$lib: $(nm -D --defined-only "$lib" | wc -l) exported symbols, all lwit:: or lwit_* (C API)"
}

case $1 in
  install)
    rm -rf "$PREFIX"
    "$CMAKE" --install "$LWIT_BUILD_DIR" --prefix "$PREFIX"
    for f in include/lwit/agent.h include/lwit/model_file.h include/lwit/export.h \
             include/lwit/version.h include/lwit/thread_pool.h "$LIBDIR"/cmake/lwit/lwitConfig.cmake \
             "$LIBDIR"/cmake/lwit/lwitConfigVersion.cmake "$LIBDIR"/pkgconfig/lwit.pc; do
      [ -f "$PREFIX/$f" ] || { echo "not installed: $f" >&2; exit 1; }
    done
    # Each installed header compiles on its own with only the installed include folder:
    # none needs a private header of the runtime.
    for h in "$PREFIX"/include/lwit/*.h; do
      echo "#include \"lwit/${h##*/}\"" |
        "$CXX" -std=c++17 -Wall -Wextra -Wpedantic -Werror -fsyntax-only -I"$PREFIX/include" -x c++ -
    done
    echo "installed: $(cd "$PREFIX" && find . -type f | sort | tr '\n' ' ')"
    ;;
  find_package)
    rm -rf "$WORK"
    "$CMAKE" -S "$consumer_src" -B "$WORK" "${nested[@]}" -DCMAKE_PREFIX_PATH="$PREFIX" \
      -DLWIT_CONSUMER_MODE=package -DLWIT_EXPECT_TYPE="$2"
    "$CMAKE" --build "$WORK" -j2
    run_consumer "$WORK/lwit_consumer"
    ;;
  pkg_config)
    rm -rf "$WORK" && mkdir -p "$WORK"
    export PKG_CONFIG_PATH=$PREFIX/$LIBDIR/pkgconfig
    [ "$(pkg-config --modversion lwit)" = "$VERSION" ] || { echo "lwit.pc: wrong version" >&2; exit 1; }
    # shellcheck disable=SC2046  # the flags are meant to be split
    "$CXX" -std=c++17 -O1 -o "$WORK/lwit_consumer" "$consumer_src/main.cpp" $(pkg-config --cflags --libs lwit)
    run_consumer "$WORK/lwit_consumer"
    ;;
  subdir_shared)
    rm -rf "$WORK" "$PREFIX"
    # No build type (lwit must not set one), and without doctest, Google Benchmark and
    # pkg-config (libstb): lwit as a subproject must not need them.
    "$CMAKE" -S "$consumer_src" -B "$WORK" "${nested[@]}" -DLWIT_CONSUMER_MODE=subdir \
      -DLWIT_SOURCE_DIR="$LWIT_SOURCE_DIR" -DBUILD_SHARED_LIBS=ON -DLWIT_EXPECT_TYPE=SHARED_LIBRARY \
      -DLWIT_CONSUMER_BUILD_TYPE= -DCMAKE_CXX_FLAGS=-O1 -DCMAKE_DISABLE_FIND_PACKAGE_doctest=ON \
      -DCMAKE_DISABLE_FIND_PACKAGE_benchmark=ON -DCMAKE_DISABLE_FIND_PACKAGE_PkgConfig=ON
    "$CMAKE" --build "$WORK" -j2 --target lwit_consumer
    run_consumer "$WORK/lwit_consumer"
    check_exports "$WORK/lwit/lib/liblwit.so"
    check_exports "$WORK/lwit/lib/liblwit_threads.so"
    "$CMAKE" --install "$WORK" --prefix "$PREFIX"
    ;;
  *)
    echo "package_test.sh: unknown step $1" >&2
    exit 2
    ;;
esac
