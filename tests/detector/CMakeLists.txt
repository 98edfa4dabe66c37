# Detector tests. Kernels: optimized vs reference (exact), any thread count (exact).
# Trunk and heads: vs torchvision (fixtures from converters, setup test fixtures_detector).
# h3a: kernels + trunk tests (test_kernels_*, test_backbone_*); h3b: appends RPN / RoI /
# heads / detector tests below.
lwit_add_doctest(test_kernels_pool SOURCES test_kernels_pool.cpp LABELS "kernels;unit")
# The same GEMM / conv tests once per GEMM body of the build (kernels/dispatch.h; h6):
# test_kernels_<isa> selects it with LWIT_ISA and is skipped when the CPU lacks it;
# test_kernels_bodies itself runs the dispatched default.
lwit_add_doctest(test_kernels_bodies LABELS "kernels;unit" SOURCES test_kernels_gemm.cpp
  test_kernels_conv.cpp test_kernels_isa.cpp)
foreach(isa ${LWIT_KERNEL_ISAS})
  add_test(NAME test_kernels_${isa} COMMAND test_kernels_bodies)
  set_tests_properties(test_kernels_${isa} PROPERTIES ENVIRONMENT LWIT_ISA=${isa}
    SKIP_RETURN_CODE 77 LABELS "kernels;unit")
endforeach()
if("avx512" IN_LIST LWIT_KERNEL_ISAS AND CMAKE_NM)
  add_test(NAME test_kernels_body_symbols COMMAND ${CMAKE_COMMAND} -DNM=${CMAKE_NM}
    "-DOBJECTS=$<TARGET_OBJECTS:lwit_objects>" -P ${CMAKE_CURRENT_SOURCE_DIR}/test_kernels_body_symbols.cmake)
  set_tests_properties(test_kernels_body_symbols PROPERTIES LABELS "kernels;unit")
endif()

# h2 (issue 6): Winograd 3x3 conv vs the naive conv; loops over every GEMM body itself.
lwit_add_doctest(test_kernels_winograd SOURCES test_kernels_winograd.cpp LABELS "kernels;unit")

# --- h3b: RPN / RoI heads / masks / detector -------------------------------------------
lwit_add_doctest(test_heads_kernels SOURCES test_heads_kernels.cpp LIBS lwit_threads LABELS detector)
# torchvision run on crafted inputs for the heads' ops (NMS, top-k, RoIAlign, anchors, ...).
add_test(NAME fixtures_heads_ops
         COMMAND ${LWIT_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/heads_ops_reference.py ${LWIT_FIXTURES_DIR}/heads_ops)
set_tests_properties(fixtures_heads_ops PROPERTIES FIXTURES_SETUP heads_ops_ref LABELS python
                     ENVIRONMENT "PYTHONPATH=${LWIT_CONVERTERS_DIR}")
lwit_add_doctest(test_heads_torch_ops SOURCES test_heads_torch_ops.cpp LIBS lwit_io LABELS detector
                 FIXTURES heads_ops_ref)
lwit_add_doctest(test_backbone_torchvision SOURCES test_backbone_torchvision.cpp LABELS parity
  FIXTURES "detector_ref;model_ref;policy_ref" LIBS lwit_io lwit_threads)
lwit_add_doctest(test_heads_stages SOURCES test_heads_stages.cpp LIBS lwit_io LABELS detector
                 FIXTURES "detector_ref;model_ref")
lwit_add_doctest(test_detector_full SOURCES test_detector_full.cpp LIBS lwit_io lwit_threads LABELS detector
                 FIXTURES "detector_ref;model_ref")
# h5: the batched mask head (all_masks) and its batched conv vs the naive one; all_masks
# after detect() on every view vs torchvision (parity: not in the sanitizer run).
lwit_add_doctest(test_mask_batch SOURCES test_mask_batch.cpp LIBS lwit_io lwit_threads LABELS detector
                 FIXTURES "detector_ref;model_ref")
lwit_add_doctest(test_mask_batch_views SOURCES test_mask_batch_views.cpp LIBS lwit_io lwit_threads
                 LABELS "detector;parity" FIXTURES "detector_ref;model_ref")
# h9 (issue 6): the model file's Winograd F(4,3) weights (layout 2) vs the C++ transform, bit
# for bit, and the detector without them (per-call transform) bit-identical.
lwit_add_doctest(test_winograd_weights SOURCES test_winograd_weights.cpp LIBS lwit_io lwit_threads
                 LABELS detector FIXTURES "detector_ref;model_ref")
