cmake_minimum_required(VERSION 3.18)
project(lwit VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Off by default: the GEMM bodies are picked at run time from the CPU's features
# (runtime/kernels/README.md), so a portable build is as fast where it matters.
option(LWIT_NATIVE "Compile everything for the build machine's CPU (-march=native)" OFF)
option(LWIT_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(LWIT_BUILD_TESTS "Build the doctest suite" ON)
option(LWIT_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(LWIT_BUILD_EXAMPLES "Build lwit-run" ON)
set(LWIT_PYTHON /usr/bin/python3 CACHE FILEPATH "Python with torch and torchvision (Debian's)")

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

# Flags for every target of ours (not for third-party headers).
add_library(lwit_warnings INTERFACE)
target_compile_options(lwit_warnings INTERFACE -Wall -Wextra -Werror -Wno-error=deprecated-declarations)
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

add_subdirectory(runtime)

# examples/ holds lwit_io (images, .npy, JSON, file mapping: the only file I/O of the
# project, used by lwit-run and the tests) and, with LWIT_BUILD_EXAMPLES, lwit-run.
# lwit_io needs libstb for the target: a cross build without one (scripts/test-aarch64.sh)
# turns it off, and the tests that use it are left out.
option(LWIT_BUILD_IO "Build lwit_io and what needs it (examples/; needs libstb)" ON)
if(LWIT_BUILD_IO AND EXISTS ${CMAKE_SOURCE_DIR}/examples/CMakeLists.txt)
  add_subdirectory(examples)
endif()
if(LWIT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(LWIT_BUILD_BENCH AND EXISTS ${CMAKE_SOURCE_DIR}/bench/CMakeLists.txt)
  add_subdirectory(bench)
endif()
