# int8 kernels (issue 14): every int8 body against the naive integer reference, bit for bit.
# test_int8_kernels runs every body the build and CPU have (and the VNNI bodies' loops with
# vpdpbusd emulated, tests/kernels/int8_bodies_emulated.cpp); test_int8_<body> runs one body
# (LWIT_INT8_ISA), skipped (77) when this CPU lacks it.
set(LWIT_INT8_TEST_SOURCES test_int8_gemm.cpp test_int8_conv.cpp test_int8_isa.cpp
  int8_test_util.cpp)
lwit_add_doctest(test_int8_kernels SOURCES ${LWIT_INT8_TEST_SOURCES} LIBS lwit_threads
  LABELS "kernels;unit")
if(TARGET test_int8_kernels)
  target_include_directories(test_int8_kernels PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  set(emulated)
  if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
    add_library(lwit_int8_emulated_512 OBJECT int8_bodies_emulated.cpp)
    target_compile_definitions(lwit_int8_emulated_512 PRIVATE LWIT_TEST_EMULATE_512=1)
    target_compile_options(lwit_int8_emulated_512 PRIVATE -mavx512f -mavx512bw)
    add_library(lwit_int8_emulated_256 OBJECT int8_bodies_emulated.cpp)
    target_compile_options(lwit_int8_emulated_256 PRIVATE -mavx2)
    foreach(lib lwit_int8_emulated_512 lwit_int8_emulated_256)
      target_include_directories(${lib} PRIVATE ${PROJECT_SOURCE_DIR}/runtime
        ${PROJECT_SOURCE_DIR}/runtime/include ${PROJECT_SOURCE_DIR}/weights/include)
      target_sources(test_int8_kernels PRIVATE $<TARGET_OBJECTS:${lib}>)
    endforeach()
    set(emulated avx512vnni-emulated avxvnni-emulated)
  endif()
  foreach(body ${LWIT_INT8_BODIES} ${emulated})
    add_test(NAME test_int8_${body} COMMAND test_int8_kernels)
    set_tests_properties(test_int8_${body} PROPERTIES ENVIRONMENT LWIT_INT8_ISA=${body}
      SKIP_RETURN_CODE 77 LABELS "kernels;unit")
  endforeach()
  if(CMAKE_CROSSCOMPILING AND CMAKE_SYSTEM_PROCESSOR MATCHES "^(aarch64|arm64)$")
    # qemu-aarch64 -cpu max has FEAT_DotProd: the dotprod body must run there, not be skipped.
    set_tests_properties(test_int8_neondot PROPERTIES
      ENVIRONMENT "LWIT_INT8_ISA=neondot;LWIT_INT8_REQUIRE=1;QEMU_CPU=max")
    set_tests_properties(test_int8_kernels PROPERTIES
      ENVIRONMENT "LWIT_INT8_REQUIRE_DOTPROD=1;QEMU_CPU=max")
  endif()
endif()
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$" AND CMAKE_NM)
  add_test(NAME test_int8_body_symbols COMMAND ${CMAKE_COMMAND} -DNM=${CMAKE_NM}
    "-DOBJECTS=$<TARGET_OBJECTS:lwit>" -P ${CMAKE_CURRENT_SOURCE_DIR}/test_int8_body_symbols.cmake)
  set_tests_properties(test_int8_body_symbols PROPERTIES LABELS "kernels;unit")
endif()
