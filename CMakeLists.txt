cmake_minimum_required(VERSION 3.18)
project(lwit VERSION 0.1.0 LANGUAGES CXX)

# lwit is either the top-level project (its own build: tests, benchmarks and lwit-run by
# default) or a subproject of an application (add_subdirectory / FetchContent: only the
# libraries, unless asked for more with the options below). PROJECT_IS_TOP_LEVEL needs 3.21.
if(CMAKE_SOURCE_DIR STREQUAL PROJECT_SOURCE_DIR)
  set(LWIT_TOP_LEVEL ON)
else()
  set(LWIT_TOP_LEVEL OFF)
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
# Release by default in lwit's own build only: a consumer's build type is the consumer's.
if(LWIT_TOP_LEVEL AND NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Off by default: the GEMM bodies are picked at run time from the CPU's features
# (runtime/kernels/README.md), so a portable build is as fast where it matters.
option(LWIT_NATIVE "Compile everything for the build machine's CPU (-march=native)" OFF)
option(LWIT_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(LWIT_BUILD_TESTS "Build the doctest suite (needs doctest)" ${LWIT_TOP_LEVEL})
option(LWIT_BUILD_BENCH "Build the Google Benchmark programs (needs benchmark)" ${LWIT_TOP_LEVEL})
option(LWIT_BUILD_EXAMPLES "Build lwit-run (needs lwit_io: LWIT_BUILD_IO)" ${LWIT_TOP_LEVEL})
option(LWIT_WERROR "Treat warnings in lwit's own code as errors" ${LWIT_TOP_LEVEL})
option(LWIT_INSTALL "Generate lwit's install rules (headers, libraries, CMake and pkg-config files)" ON)
# BUILD_SHARED_LIBS (CMake's own switch) makes liblwit and liblwit_threads shared libraries.
option(LWIT_BUILD_FUZZ "Build the libFuzzer targets of fuzz/ (needs clang; ASan+UBSan everywhere)" OFF)
set(LWIT_PYTHON /usr/bin/python3 CACHE FILEPATH "Python with torch and torchvision (Debian's)")

# lwit's own programs and libraries (this directory scope only, not the consumer's).
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib)

# Flags for every target of ours (not for third-party headers).
add_library(lwit_warnings INTERFACE)
target_compile_options(lwit_warnings INTERFACE -Wall -Wextra)
if(LWIT_WERROR)
  target_compile_options(lwit_warnings INTERFACE -Werror -Wno-error=deprecated-declarations)
endif()
if(LWIT_NATIVE)
  add_compile_options(-march=native)
endif()
if(LWIT_SANITIZE)
  # No vptr check: the runtime is built without RTTI, so UBSan cannot identify the
  # dynamic type of its objects (e.g. the Executor behind serial_executor()).
  add_compile_options(-fsanitize=address,undefined -fno-sanitize=vptr -fno-sanitize-recover=undefined
    -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

if(LWIT_BUILD_FUZZ)
  # Every target of this build is instrumented for libFuzzer's coverage and sanitized, so
  # that a finding anywhere under a fuzz target stops it (fuzz/CMakeLists.txt).
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "LWIT_BUILD_FUZZ needs clang (libFuzzer): configure with "
      "CC=clang CXX=clang++ (scripts/fuzz.sh does)")
  endif()
  # The kernels (runtime/kernels/) get no coverage instrumentation (fuzz/coverage_ignorelist.txt).
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined,float-cast-overflow
    -fsanitize-coverage-ignorelist=${PROJECT_SOURCE_DIR}/fuzz/coverage_ignorelist.txt
    -fno-sanitize=vptr -fno-sanitize-recover=all -fno-omit-frame-pointer -gline-tables-only)
  add_link_options(-fsanitize=address,undefined,float-cast-overflow)
endif()

include(GNUInstallDirs)
configure_file(cmake/version.h.in ${PROJECT_BINARY_DIR}/include/lwit/version.h @ONLY)
add_subdirectory(runtime)

# examples/ holds lwit_io (images, .npy, JSON, file mapping: the file I/O of lwit-run and
# the tests; not installed, not part of the embedding API) and, with LWIT_BUILD_EXAMPLES,
# lwit-run. lwit_io needs libstb for the target: a cross build without one
# (scripts/test-aarch64.sh) turns it off, and the tests that use it are left out.
if(LWIT_BUILD_TESTS OR LWIT_BUILD_EXAMPLES OR LWIT_BUILD_BENCH OR LWIT_BUILD_FUZZ)
  set(LWIT_IO_DEFAULT ON)
else()
  set(LWIT_IO_DEFAULT OFF)
endif()
option(LWIT_BUILD_IO "Build lwit_io and what needs it (examples/; needs libstb)" ${LWIT_IO_DEFAULT})
if(LWIT_BUILD_EXAMPLES AND NOT LWIT_BUILD_IO)
  message(STATUS "lwit: lwit-run not built: it needs lwit_io (LWIT_BUILD_IO=OFF)")
endif()
if(LWIT_BUILD_IO)
  add_subdirectory(examples)
endif()
if(LWIT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(LWIT_BUILD_FUZZ)
  add_subdirectory(fuzz)
endif()
if(LWIT_BUILD_BENCH)
  add_subdirectory(bench)
endif()
# python/: the Python module `import lwit` (pybind11), after tests/ (its test uses the
# fixtures defined there). On by default when lwit is the top-level project; built only when
# pybind11 and Python's headers are found (it says so). Not in sanitizer or cross builds
# (the host's Python cannot load those).
if(LWIT_TOP_LEVEL AND NOT LWIT_SANITIZE AND NOT CMAKE_CROSSCOMPILING)
  set(LWIT_PYTHON_DEFAULT ON)
else()
  set(LWIT_PYTHON_DEFAULT OFF)
endif()
option(LWIT_BUILD_PYTHON "Build the Python module (python/; needs pybind11)" ${LWIT_PYTHON_DEFAULT})
if(LWIT_BUILD_PYTHON)
  add_subdirectory(python)
endif()
if(LWIT_INSTALL)
  include(cmake/install.cmake)
endif()
