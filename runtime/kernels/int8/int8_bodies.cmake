# The int8 GEMM bodies (kernels/int8/int8_body.h): each its own translation unit with its
# own flags, chosen at run time from the CPU's features (kernels/int8/int8_dispatch.cpp).
# Included by runtime/CMakeLists.txt after its source glob, which picked up the generic
# int8 files (int8_gemm.cpp, int8_dispatch.cpp, int8_body_plain.cpp) and must not build
# the per-ISA ones with the project's flags.
list(FILTER LWIT_RUNTIME_SOURCES EXCLUDE REGEX "/kernels/int8/(x86|arm)/")
set(LWIT_INT8_DIR ${CMAKE_CURRENT_SOURCE_DIR}/kernels/int8)
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  set(LWIT_INT8_BODIES avx512vnni avx512bw avxvnni avx2)
  set(LWIT_INT8_FLAGS_avx512vnni -mavx512f -mavx512bw -mavx512vnni)
  set(LWIT_INT8_FLAGS_avx512bw -mavx512f -mavx512bw)
  set(LWIT_INT8_FLAGS_avxvnni -mavx2 -mavxvnni)
  set(LWIT_INT8_FLAGS_avx2 -mavx2)
  set(LWIT_INT8_ARCH x86)
elseif(CMAKE_SYSTEM_PROCESSOR MATCHES "^(aarch64|arm64|ARM64)$")
  set(LWIT_INT8_BODIES neondot neon)
  set(LWIT_INT8_FLAGS_neondot -march=armv8.2-a+dotprod)
  set(LWIT_INT8_FLAGS_neon "")
  set(LWIT_INT8_ARCH arm)
endif()
foreach(body ${LWIT_INT8_BODIES})
  set(src ${LWIT_INT8_DIR}/${LWIT_INT8_ARCH}/int8_body_${body}.cpp)
  list(APPEND LWIT_RUNTIME_SOURCES ${src})
  set_source_files_properties(${src} PROPERTIES COMPILE_OPTIONS "${LWIT_INT8_FLAGS_${body}}")
endforeach()
if(LWIT_INT8_ARCH)
  string(TOUPPER ${LWIT_INT8_ARCH} arch)
  set_source_files_properties(${LWIT_INT8_DIR}/int8_dispatch.cpp PROPERTIES
    COMPILE_DEFINITIONS LWIT_HAVE_INT8_${arch}=1)
endif()
# The int8 bodies this build has, best first: tests/kernels runs the int8 tests once per body.
set(LWIT_INT8_BODIES ${LWIT_INT8_BODIES} plain PARENT_SCOPE)
