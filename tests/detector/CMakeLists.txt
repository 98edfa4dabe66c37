# Detector tests: trunk and heads vs torchvision (fixtures from converters, setup test
# fixtures_detector). The kernels' own tests: tests/kernels/.
# torchvision run on crafted inputs for the heads' ops (NMS, top-k, RoIAlign, anchors, ...).
add_test(NAME fixtures_heads_ops
         COMMAND ${LWIT_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/heads_ops_reference.py ${LWIT_FIXTURES_DIR}/heads_ops)
set_tests_properties(fixtures_heads_ops PROPERTIES FIXTURES_SETUP heads_ops_ref LABELS python
                     ENVIRONMENT "PYTHONPATH=${LWIT_CONVERTERS_DIR}")
lwit_add_doctest(test_heads_torch_ops SOURCES test_heads_torch_ops.cpp LIBS lwit_io LABELS detector
                 FIXTURES heads_ops_ref)
lwit_add_doctest(test_backbone_torchvision SOURCES test_backbone_torchvision.cpp LABELS parity
  FIXTURES "detector_ref;model_ref;policy_ref" LIBS lwit_io lwit_threads)
lwit_add_doctest(test_heads_stages SOURCES test_heads_stages.cpp LIBS lwit_io LABELS "detector;parity"
                 FIXTURES "detector_ref;model_ref")
lwit_add_doctest(test_detector_full SOURCES test_detector_full.cpp LIBS lwit_io lwit_threads LABELS "detector;parity"
                 FIXTURES "detector_ref;model_ref")
# h5: the batched mask head (all_masks) and its batched conv vs the naive one; all_masks
# after detect() on every view vs torchvision (parity: not in the sanitizer run).
lwit_add_doctest(test_mask_batch SOURCES test_mask_batch.cpp LIBS lwit_io lwit_threads LABELS "detector;slow"
                 FIXTURES "detector_ref;model_ref")
lwit_add_doctest(test_mask_batch_views SOURCES test_mask_batch_views.cpp LIBS lwit_io lwit_threads
                 LABELS "detector;parity" FIXTURES "detector_ref;model_ref")
# h9 (issue 6): the model file's Winograd F(4,3) weights (layout 2) vs the C++ transform, bit
# for bit, and the detector without them (per-call transform) bit-identical.
lwit_add_doctest(test_winograd_weights SOURCES test_winograd_weights.cpp LIBS lwit_io lwit_threads
                 LABELS "detector;slow" FIXTURES "detector_ref;model_ref")
# The detector's memory plan: every stage's arena high water equals its plan constant.
lwit_add_doctest(test_detector_plan SOURCES test_detector_plan.cpp LIBS lwit_io lwit_threads LABELS "detector;slow"
                 FIXTURES "detector_ref;model_ref")
# Issue 14: the int8 trunk vs lwit.int8_reference's simulation, code for code
# (int8_trunk_ref: ${LWIT_FIXTURES_DIR}/int8_trunk, lwit.fixtures.int8_trunk).
add_test(NAME fixtures_int8_trunk
  COMMAND ${LWIT_PYTHON} -m lwit.fixtures.int8_trunk ${LWIT_FIXTURES_DIR}/detector ${LWIT_FIXTURES_DIR}/model
          ${LWIT_FIXTURES_DIR}/model_int8 ${LWIT_FIXTURES_DIR}/int8_trunk)
set_tests_properties(fixtures_int8_trunk PROPERTIES
  FIXTURES_SETUP int8_trunk_ref FIXTURES_REQUIRED "detector_ref;model_ref;model_int8_ref" LABELS "python;fixtures"
  ENVIRONMENT "PYTHONPATH=${LWIT_CONVERTERS_DIR}" TIMEOUT 600)
lwit_add_doctest(test_int8_trunk SOURCES test_int8_trunk.cpp LIBS lwit_io lwit_threads LABELS "detector;int8"
                 FIXTURES "model_ref;model_int8_ref;int8_trunk_ref")
# Under ASan+UBSan it took 548 s beside the other tests (145 s alone): it runs in the plain
# build only, like the other slow tests (its int8 kernels run sanitized in test_int8_kernels).
if(LWIT_SANITIZE AND TEST test_int8_trunk)
  set_tests_properties(test_int8_trunk PROPERTIES LABELS "detector;int8;slow")
endif()
# Issue 14: the whole int8 detector (detect, mask_for, all_masks) vs the simulation's final
# detections (int8_detections_ref: ${LWIT_FIXTURES_DIR}/int8_detections, lwit.fixtures.int8_detections).
add_test(NAME fixtures_int8_detections
  COMMAND ${LWIT_PYTHON} -m lwit.fixtures.int8_detections ${LWIT_FIXTURES_DIR}/detector ${LWIT_FIXTURES_DIR}/model
          ${LWIT_FIXTURES_DIR}/model_int8 ${LWIT_FIXTURES_DIR}/int8_detections)
set_tests_properties(fixtures_int8_detections PROPERTIES
  FIXTURES_SETUP int8_detections_ref FIXTURES_REQUIRED "detector_ref;model_ref;model_int8_ref"
  LABELS "python;fixtures" ENVIRONMENT "PYTHONPATH=${LWIT_CONVERTERS_DIR}" TIMEOUT 900)
lwit_add_doctest(test_detector_int8 SOURCES test_detector_int8.cpp LIBS lwit_io lwit_threads
                 LABELS "detector;int8;slow" FIXTURES "detector_ref;model_ref;model_int8_ref;int8_detections_ref")

lwit_test_costs(PLAIN test_detector_int8 90 test_detector_full 85 test_mask_batch_views 45 fixtures_int8_trunk 50
  fixtures_int8_detections 45 test_int8_trunk 35 test_detector_plan 30)
