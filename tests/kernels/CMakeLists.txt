# Kernel tests: one file per op, each kernel against its naive reference (kernels/reference/)
# and every body of the kernel table (kernels/kernel_table.h) bit-identical to the plain one,
# on any thread count. No fixtures: they run anywhere, also under qemu-aarch64
# (scripts/test-aarch64.sh). The harness they share: tests/support/test_harness.h.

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
    "-DOBJECTS=${LWIT_ISA_OBJECTS}" -P ${CMAKE_CURRENT_SOURCE_DIR}/test_body_symbols.cmake)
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
