# The runtime library: no exceptions, no RTTI, no heap. The weight-file reader
# (weights/) is part of it. Sources are picked up per folder so that each concern
# adds files without touching this list.
file(GLOB_RECURSE LWIT_RUNTIME_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/core/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/kernels/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/detector/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/policy/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/agent/*.cpp
  ${PROJECT_SOURCE_DIR}/weights/*.cpp)


# Per-ISA kernel bodies (kernels/kernel_table.h): every source in kernels/simd/ is compiled
# once per vector ISA of the target, into an object library of that ISA's flags with
# LWIT_SIMD_<ISA> defined (kernels/simd/vec.h), its body in namespace lwit::kernels::<isa>.
# The plain bodies are in the operators' own files, built with the project's flags.
# kernel_table.cpp learns which ISAs exist from LWIT_HAVE_<ISA>. The bodies are built
# without FMA contraction (they reproduce the plain bodies' separate roundings), except the
# GEMM's, whose numerics need fused multiply-adds (-ffp-contract=fast lets the compiler
# fuse the vector a * b + acc).
list(FILTER LWIT_RUNTIME_SOURCES EXCLUDE REGEX "/kernels/simd/")
file(GLOB LWIT_SIMD_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/kernels/simd/*.cpp)
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/kernels/simd/gemm_body.cpp PROPERTIES
  COMPILE_OPTIONS -ffp-contract=fast)
set(LWIT_KERNEL_ISAS plain)
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  set(LWIT_KERNEL_ISAS avx512 avx2 plain)
  set(LWIT_ISA_FLAGS_avx2 -mavx2 -mfma)
  # AVX-512BW too: with it the NMS suppression loop vectorises at 16 lanes (its byte flags);
  # every AVX-512 CPU since Skylake-SP has it (kernel_table.cpp requires it for the family).
  set(LWIT_ISA_FLAGS_avx512 -mavx512f -mavx512bw -mfma)
elseif(CMAKE_SYSTEM_PROCESSOR MATCHES "^(aarch64|arm64|ARM64)$")
  set(LWIT_KERNEL_ISAS neon plain)
  set(LWIT_ISA_FLAGS_neon "")
endif()
set(LWIT_ISA_DEFINES)
set(LWIT_ISA_OBJECTS)
foreach(isa ${LWIT_KERNEL_ISAS})
  if(NOT isa STREQUAL "plain")
    string(TOUPPER ${isa} ISA)
    add_library(lwit_kernels_${isa} OBJECT ${LWIT_SIMD_SOURCES})
    target_include_directories(lwit_kernels_${isa} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}
      ${CMAKE_CURRENT_SOURCE_DIR}/include ${PROJECT_SOURCE_DIR}/weights/include)
    target_compile_definitions(lwit_kernels_${isa} PRIVATE LWIT_SIMD_${ISA}=1)
    target_compile_options(lwit_kernels_${isa} PRIVATE ${LWIT_ISA_FLAGS_${isa}} -ffp-contract=off
      -fno-exceptions -fno-rtti)
    target_link_libraries(lwit_kernels_${isa} PRIVATE lwit_warnings)
    if(BUILD_SHARED_LIBS)
      set_target_properties(lwit_kernels_${isa} PROPERTIES POSITION_INDEPENDENT_CODE ON)
    endif()
    list(APPEND LWIT_ISA_DEFINES LWIT_HAVE_${ISA}=1)
    list(APPEND LWIT_ISA_OBJECTS $<TARGET_OBJECTS:lwit_kernels_${isa}>)
  endif()
endforeach()
# The bodies this build has, best first: tests/ runs the kernel tests once per body; the
# object libraries, for tests/ to check their symbols.
set(LWIT_KERNEL_ISAS ${LWIT_KERNEL_ISAS} PARENT_SCOPE)
set(LWIT_ISA_OBJECTS "${LWIT_ISA_OBJECTS}" PARENT_SCOPE)
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/kernels/gemv.cpp PROPERTIES
  COMPILE_OPTIONS -ffp-contract=off)

# These files reproduce torchvision's float32 rounding (box coding, level mapping, RoIAlign,
# NMS IoU, mask pasting), which is not FMA-contracted: keep the compiler from fusing here.
set_source_files_properties(
  kernels/roi_align.cpp kernels/nms.cpp kernels/reference/roi_align.cpp kernels/reference/nms.cpp
  detector/box_coder.cpp detector/masks.cpp detector/roi_heads.cpp
  PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
# The Winograd transforms' plain body must round as the vector ones (no FMA contraction).
set_source_files_properties(kernels/winograd_conv3x3.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)

add_library(lwit STATIC ${LWIT_RUNTIME_SOURCES} ${LWIT_ISA_OBJECTS})
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/kernels/kernel_table.cpp PROPERTIES
  COMPILE_DEFINITIONS "${LWIT_ISA_DEFINES}")
target_include_directories(lwit
  PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include ${PROJECT_SOURCE_DIR}/weights/include
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(lwit PRIVATE lwit_warnings Eigen3::Eigen)
target_compile_options(lwit PRIVATE -fno-exceptions -fno-rtti)

# The default thread pool: the one piece that allocates (its threads, once, when the
# application creates it). Kept out of the runtime library on purpose.
file(GLOB LWIT_THREAD_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/threads/*.cpp)
if(LWIT_THREAD_SOURCES)
  find_package(Threads REQUIRED)
  add_library(lwit_threads STATIC ${LWIT_THREAD_SOURCES})
  target_include_directories(lwit_threads PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(lwit_threads PUBLIC lwit Threads::Threads PRIVATE lwit_warnings)
endif()
