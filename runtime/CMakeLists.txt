# The runtime library: no exceptions, no RTTI, no heap. The weight-file reader
# (weights/) is part of it. Sources are picked up per folder so that each concern
# adds files without touching this list.
file(GLOB_RECURSE LWIT_RUNTIME_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/core/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/kernels/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/detector/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/policy/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/agent/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/frames/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/io/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/capi/*.cpp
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
  set(LWIT_ISA_FLAGS_avx512 -mavx512f -mfma)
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
    set_target_properties(lwit_kernels_${isa} PROPERTIES POSITION_INDEPENDENT_CODE ON
      CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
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

include(kernels/int8/int8_bodies.cmake)
# The runtime's objects, compiled once for every library below: position-independent (so
# that a static liblwit links into an application's shared library) and with hidden
# visibility (a shared liblwit exports only what lwit/export.h marks LWIT_API). The per-ISA
# kernel objects above join them in each library.
add_library(lwit_objects OBJECT ${LWIT_RUNTIME_SOURCES})
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/kernels/kernel_table.cpp PROPERTIES
  COMPILE_DEFINITIONS "${LWIT_ISA_DEFINES}")
set(LWIT_PUBLIC_INCLUDES
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/weights/include>
  $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/include>  # lwit/version.h
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_include_directories(lwit_objects PUBLIC ${LWIT_PUBLIC_INCLUDES}
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(lwit_objects PRIVATE lwit_warnings)
target_compile_options(lwit_objects PRIVATE -fno-exceptions -fno-rtti)
set(LWIT_LIBRARY_PROPERTIES POSITION_INDEPENDENT_CODE ON
  CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
set_target_properties(lwit_objects PROPERTIES ${LWIT_LIBRARY_PROPERTIES})
# Nothing interposes lwit's exported functions: GCC may inline and call them directly, as
# it does without -fPIC (Clang does so by default).
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  target_compile_options(lwit_objects PRIVATE -fno-semantic-interposition)
endif()

# lwit (lwit::lwit): static, or shared with BUILD_SHARED_LIBS. Its only usage requirement
# is the include path.
add_library(lwit $<TARGET_OBJECTS:lwit_objects> ${LWIT_ISA_OBJECTS})
add_library(lwit::lwit ALIAS lwit)
target_include_directories(lwit PUBLIC ${LWIT_PUBLIC_INCLUDES})
set_target_properties(lwit PROPERTIES ${LWIT_LIBRARY_PROPERTIES}
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})

# lwit_internal: what the tests and benchmarks link, as they also call the runtime's
# internals (kernels, detector stages), which a shared liblwit does not export. It is lwit
# itself when that is static, else a static library of the same objects.
if(BUILD_SHARED_LIBS)
  add_library(lwit_internal STATIC $<TARGET_OBJECTS:lwit_objects> ${LWIT_ISA_OBJECTS})
  target_include_directories(lwit_internal PUBLIC ${LWIT_PUBLIC_INCLUDES})
else()
  add_library(lwit_internal ALIAS lwit)
endif()

# The default thread pool (lwit::threads): the one piece that allocates (its threads, once,
# when the application creates it). Kept out of the runtime library on purpose.
file(GLOB LWIT_THREAD_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/threads/*.cpp)
find_package(Threads REQUIRED)
add_library(lwit_threads_objects OBJECT ${LWIT_THREAD_SOURCES})
target_include_directories(lwit_threads_objects PRIVATE ${LWIT_PUBLIC_INCLUDES})
target_link_libraries(lwit_threads_objects PRIVATE lwit_warnings Threads::Threads)
set_target_properties(lwit_threads_objects PROPERTIES ${LWIT_LIBRARY_PROPERTIES})

add_library(lwit_threads $<TARGET_OBJECTS:lwit_threads_objects>)
add_library(lwit::threads ALIAS lwit_threads)
target_link_libraries(lwit_threads PUBLIC lwit Threads::Threads)
set_target_properties(lwit_threads PROPERTIES ${LWIT_LIBRARY_PROPERTIES} EXPORT_NAME threads
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
if(BUILD_SHARED_LIBS)
  # Only lwit's own symbols in the shared libraries' dynamic symbol tables (cmake/lwit.map).
  if(NOT APPLE AND NOT WIN32)
    foreach(lib lwit lwit_threads)
      target_link_options(${lib} PRIVATE "LINKER:--version-script=${PROJECT_SOURCE_DIR}/cmake/lwit.map")
      set_property(TARGET ${lib} APPEND PROPERTY LINK_DEPENDS ${PROJECT_SOURCE_DIR}/cmake/lwit.map)
    endforeach()
  endif()
  add_library(lwit_threads_internal STATIC $<TARGET_OBJECTS:lwit_threads_objects>)
  target_link_libraries(lwit_threads_internal PUBLIC lwit_internal Threads::Threads)
else()
  add_library(lwit_threads_internal ALIAS lwit_threads)
endif()
