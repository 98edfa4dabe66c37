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


# Per-ISA bodies of the GEMM micro-kernel (kernels/gemm_body.h): each its own translation
# unit with its own flags, chosen at run time on x86-64 (kernels/dispatch.cpp). The plain
# body (kernels/gemm_body_plain.cpp) is always built. -ffp-contract=fast lets the compiler
# fuse the vector bodies' a * b + acc into FMA instructions, as their numerics require.
list(FILTER LWIT_RUNTIME_SOURCES EXCLUDE REGEX "/kernels/(x86|arm)/")
set(LWIT_KERNEL_ISAS plain)
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  set(LWIT_KERNEL_ISAS avx512 avx2 plain)
  set(LWIT_ISA_FLAGS_avx2 -mavx2 -mfma)
  set(LWIT_ISA_FLAGS_avx512 -mavx512f -mfma)
  set(LWIT_ISA_DIR x86)
elseif(CMAKE_SYSTEM_PROCESSOR MATCHES "^(aarch64|arm64|ARM64)$")
  set(LWIT_KERNEL_ISAS neon plain)
  set(LWIT_ISA_FLAGS_neon "")
  set(LWIT_ISA_DIR arm)
endif()
set(LWIT_ISA_DEFINES)
foreach(isa ${LWIT_KERNEL_ISAS})
  if(NOT isa STREQUAL "plain")
    set(body ${CMAKE_CURRENT_SOURCE_DIR}/kernels/${LWIT_ISA_DIR}/gemm_body_${isa}.cpp)
    list(APPEND LWIT_RUNTIME_SOURCES ${body})
    set_source_files_properties(${body} PROPERTIES
      COMPILE_OPTIONS "${LWIT_ISA_FLAGS_${isa}};-ffp-contract=fast")
    string(TOUPPER ${isa} ISA)
    list(APPEND LWIT_ISA_DEFINES LWIT_HAVE_${ISA}=1)
    # The policy's gemv body for this ISA, where there is one (kernels/gemv_body.h): not
    # FMA-contracted, as gemv.cpp's plain body, so that all give the same bits.
    set(gemv_body ${CMAKE_CURRENT_SOURCE_DIR}/kernels/${LWIT_ISA_DIR}/gemv_body_${isa}.cpp)
    if(EXISTS ${gemv_body})
      list(APPEND LWIT_RUNTIME_SOURCES ${gemv_body})
      set_source_files_properties(${gemv_body} PROPERTIES
        COMPILE_OPTIONS "${LWIT_ISA_FLAGS_${isa}};-ffp-contract=off")
      list(APPEND LWIT_GEMV_DEFINES LWIT_HAVE_GEMV_${ISA}=1)
    endif()
  endif()
endforeach()
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/kernels/gemv.cpp PROPERTIES
  COMPILE_DEFINITIONS "${LWIT_GEMV_DEFINES}" COMPILE_OPTIONS -ffp-contract=off)
# The bodies this build has, best first: tests/ runs the kernel tests once per body.
set(LWIT_KERNEL_ISAS ${LWIT_KERNEL_ISAS} PARENT_SCOPE)

# These files reproduce torchvision's float32 rounding (box coding, level mapping, RoIAlign,
# NMS IoU, mask pasting), which is not FMA-contracted: keep the compiler from fusing here.
set_source_files_properties(
  kernels/roi_align.cpp kernels/nms.cpp kernels/reference/roi_align.cpp kernels/reference/nms.cpp
  detector/box_coder.cpp detector/masks.cpp detector/roi_heads.cpp
  PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
# The Winograd conv's per-body copies of its transforms must round alike (no FMA contraction).
set_source_files_properties(kernels/winograd_conv3x3.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)

# The runtime's objects, compiled once for every library below: position-independent (so
# that a static liblwit links into an application's shared library) and with hidden
# visibility (a shared liblwit exports only what lwit/export.h marks LWIT_API).
add_library(lwit_objects OBJECT ${LWIT_RUNTIME_SOURCES})
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/kernels/dispatch.cpp PROPERTIES
  COMPILE_DEFINITIONS "${LWIT_ISA_DEFINES}")
set(LWIT_PUBLIC_INCLUDES
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/weights/include>
  $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/include>  # lwit/version.h
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_include_directories(lwit_objects PUBLIC ${LWIT_PUBLIC_INCLUDES}
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(lwit_objects PRIVATE lwit_warnings Eigen3::Eigen)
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
# is the include path: Eigen is used inside the runtime and never reaches a consumer.
add_library(lwit $<TARGET_OBJECTS:lwit_objects>)
add_library(lwit::lwit ALIAS lwit)
target_include_directories(lwit PUBLIC ${LWIT_PUBLIC_INCLUDES})
set_target_properties(lwit PROPERTIES ${LWIT_LIBRARY_PROPERTIES}
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})

# lwit_internal: what the tests and benchmarks link, as they also call the runtime's
# internals (kernels, detector stages), which a shared liblwit does not export. It is lwit
# itself when that is static, else a static library of the same objects.
if(BUILD_SHARED_LIBS)
  add_library(lwit_internal STATIC $<TARGET_OBJECTS:lwit_objects>)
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
