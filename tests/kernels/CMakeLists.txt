# Kernel tests: one file per op, each kernel against its naive reference (kernels/reference/)
# and every body of the kernel table (kernels/kernel_table.h) bit-identical to the plain one,
# on any thread count. No fixtures (but test_int8_lstm, at the end): they run anywhere, also
# under qemu-aarch64 (scripts/test-aarch64.sh). The harness they share:
# tests/support/test_harness.h.

# GEMM and conv once per body family of the build: test_kernels_<isa> selects it with
# LWIT_ISA (test_kernel_table.cpp) and is skipped (exit 77) when the CPU lacks it;
# test_kernels_bodies itself runs the start-up default.
lwit_add_doctest(test_kernels_bodies LABELS "kernels;unit" SOURCES test_gemm.cpp test_conv.cpp
  test_kernel_table.cpp)
foreach(isa ${LWIT_KERNEL_ISAS})
  add_test(NAME test_kernels_${isa} COMMAND test_kernels_bodies)
  set_tests_properties(test_kernels_${isa} PROPERTIES ENVIRONMENT LWIT_ISA=${isa}
    SKIP_RETURN_CODE 77 LABELS "kernels;unit")
endforeach()
# Every ISA-flagged body unit exports nothing but its body (no weak symbol the linker could
# pick for generic code).
if(LWIT_ISA_OBJECTS AND CMAKE_NM)
  add_test(NAME test_kernels_body_symbols COMMAND ${CMAKE_COMMAND} -DNM=${CMAKE_NM}
    "-DOBJECTS=${LWIT_ISA_OBJECTS}" "-DOBJECT_REGEX=/kernels/simd/[a-z0-9_]+_body\\.cpp\\.o$"
    "-DBODY_REGEX=_ZN4lwit7kernels[0-9]+(avx2|avx512|neon)[0-9]+k[A-Za-z0-9]+BodyE"
    -P ${CMAKE_CURRENT_SOURCE_DIR}/check_body_symbols.cmake)
  set_tests_properties(test_kernels_body_symbols PROPERTIES LABELS "kernels;unit")
endif()

# The ops that loop over every body themselves (lwit_test::available_isas()).
lwit_add_doctest(test_kernels_pool SOURCES test_pool.cpp LABELS "kernels;unit")
lwit_add_doctest(test_kernels_winograd SOURCES test_winograd.cpp LABELS "kernels;unit")
lwit_add_doctest(test_kernels_roi_align SOURCES test_roi_align.cpp LIBS lwit_threads LABELS "kernels;unit")
lwit_add_doctest(test_kernels_nms SOURCES test_nms.cpp LABELS "kernels;unit")
lwit_add_doctest(test_kernels_gemv SOURCES test_gemv.cpp LIBS lwit_threads LABELS "kernels;unit")
lwit_add_doctest(test_kernels_lstm_cell SOURCES test_lstm_cell.cpp LIBS lwit_threads LABELS "kernels;unit")
lwit_add_doctest(test_kernels_softmax SOURCES test_softmax.cpp LABELS "kernels;unit")

# int8 kernels (issue 14): every int8 body against the naive integer reference, bit for bit.
# test_int8_kernels runs every body the build and CPU have (and the VNNI bodies' loops with
# vpdpbusd emulated, tests/kernels/int8_bodies_emulated.cpp); test_int8_<body> runs one body
# (LWIT_INT8_ISA), skipped (77) when this CPU lacks it.
set(LWIT_INT8_TEST_SOURCES test_int8_gemm.cpp test_int8_conv.cpp test_int8_isa.cpp test_int8_lstm_bodies.cpp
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
    "-DOBJECTS=$<TARGET_OBJECTS:lwit_objects>" "-DOBJECT_REGEX=int8_body_(avx2|avxvnni|avx512bw|avx512vnni)\\.cpp\\.o$"
    "-DBODY_REGEX=_ZN4lwit11int8_detail[0-9]+kInt8Body[A-Za-z0-9]+E" -DEXPECT=4
    -P ${CMAKE_CURRENT_SOURCE_DIR}/check_body_symbols.cmake)
  set_tests_properties(test_int8_body_symbols PROPERTIES LABELS "kernels;unit")
endif()

# The integer LSTM cell (issue 14) vs lwit.int8_lstm's simulation, bit for bit, on every int8
# body the CPU has at 1/2/3 threads. Unlike the tests above it reads a Python fixture
# (int8_lstm_ref: ${LWIT_FIXTURES_DIR}/int8_lstm, lwit.fixtures.int8_lstm), so it needs lwit_io.
add_test(NAME fixtures_int8_lstm
  COMMAND ${LWIT_PYTHON} -m lwit.fixtures.int8_lstm ${LWIT_FIXTURES_DIR}/int8_lstm)
set_tests_properties(fixtures_int8_lstm PROPERTIES FIXTURES_SETUP int8_lstm_ref
  LABELS "python;fixtures" ENVIRONMENT "PYTHONPATH=${LWIT_CONVERTERS_DIR}" TIMEOUT 300)
lwit_add_doctest(test_int8_lstm SOURCES test_int8_lstm.cpp LIBS lwit_io lwit_threads
  LABELS "kernels;int8" FIXTURES int8_lstm_ref)
if(TARGET test_int8_lstm)
  target_include_directories(test_int8_lstm PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}
    ${PROJECT_SOURCE_DIR}/tests/detector)
endif()
# The scheme's agreement with the fp32 torch LSTMCell on the fixture policy's own inputs
# (printed: relative error of h after 1 and 20 steps).
lwit_add_pytest(test_int8_lstm_agreement ${CMAKE_CURRENT_SOURCE_DIR}/int8_lstm_agreement.py)
# Its file tensors (FORMAT.md "Integer LSTM") through a weight file and back, steps equal.
lwit_add_pytest(test_int8_lstm_tensors ${CMAKE_CURRENT_SOURCE_DIR}/int8_lstm_tensors.py)
