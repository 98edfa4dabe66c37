# Converter tests and the reference data (fixtures) generated with torch/torchvision.
set(LWIT_PY_ENV "PYTHONPATH=${LWIT_CONVERTERS_DIR};LWIT_FIXTURES_DIR=${LWIT_FIXTURES_DIR};LWIT_BUILD_DIR=${PROJECT_BINARY_DIR}")

# detector_ref: ${LWIT_FIXTURES_DIR}/detector (README.md there lists every file).
add_test(NAME fixtures_detector
  COMMAND ${LWIT_PYTHON} -m lwit.fixtures.detector_reference ${LWIT_FIXTURES_DIR}/detector)
set_tests_properties(fixtures_detector PROPERTIES
  FIXTURES_SETUP detector_ref LABELS "python;fixtures" ENVIRONMENT "${LWIT_PY_ENV}" TIMEOUT 600)

# model_ref: ${LWIT_FIXTURES_DIR}/model/{detector.pth, policy.pth, vocab.txt, model.lwt}, the
# seeded detector and policy converted by lwit-convert (the full-model file of the tests).
add_test(NAME fixtures_model
  COMMAND ${LWIT_PYTHON} -m lwit.fixtures.model ${LWIT_FIXTURES_DIR}/detector ${LWIT_FIXTURES_DIR}/model)
set_tests_properties(fixtures_model PROPERTIES
  FIXTURES_SETUP model_ref FIXTURES_REQUIRED detector_ref LABELS "python;fixtures"
  ENVIRONMENT "${LWIT_PY_ENV}" TIMEOUT 600)

# model_int8_ref: ${LWIT_FIXTURES_DIR}/model_int8/{calibration/, model.lwt}, the model
# fixture's checkpoints through lwit-convert --quantize int8, calibrated on one frame.
add_test(NAME fixtures_model_int8
  COMMAND ${LWIT_PYTHON} -m lwit.fixtures.model_int8 ${LWIT_FIXTURES_DIR}/model ${LWIT_FIXTURES_DIR}/model_int8)
set_tests_properties(fixtures_model_int8 PROPERTIES
  FIXTURES_SETUP model_int8_ref FIXTURES_REQUIRED model_ref LABELS "python;fixtures"
  ENVIRONMENT "${LWIT_PY_ENV}" TIMEOUT 600)

# trained_detector_ref: ${LWIT_FIXTURES_DIR}/trained_detector/{detector.pth, test/, check.json},
# the trained-like detector of issue 14 (the int8 agreement is measured on it).
add_test(NAME fixtures_trained_detector
  COMMAND ${LWIT_PYTHON} -m lwit.fixtures.trained_detector ${LWIT_FIXTURES_DIR}/trained_detector)
set_tests_properties(fixtures_trained_detector PROPERTIES
  FIXTURES_SETUP trained_detector_ref LABELS "python;fixtures" ENVIRONMENT "${LWIT_PY_ENV}" TIMEOUT 1500)

# Converter checks (unittest scripts).
lwit_add_pytest(converter_bn_fold ${CMAKE_CURRENT_SOURCE_DIR}/test_bn_fold.py)
lwit_add_pytest(converter_layouts ${CMAKE_CURRENT_SOURCE_DIR}/test_lwt_layouts.py)
lwit_add_pytest(converter_int8_scheme ${CMAKE_CURRENT_SOURCE_DIR}/test_int8_scheme.py)
lwit_add_pytest(converter_int8_layers ${CMAKE_CURRENT_SOURCE_DIR}/test_int8_layers.py)
lwit_add_pytest(converter_int8_reference ${CMAKE_CURRENT_SOURCE_DIR}/test_int8_reference.py)
lwit_add_pytest(converter_int8_rounding ${CMAKE_CURRENT_SOURCE_DIR}/test_int8_rounding.py)
lwit_add_pytest(converter_int8_equalize ${CMAKE_CURRENT_SOURCE_DIR}/test_int8_equalize.py)
lwit_add_pytest(converter_policy ${CMAKE_CURRENT_SOURCE_DIR}/test_convert_policy.py)
lwit_add_pytest(converter_detector ${CMAKE_CURRENT_SOURCE_DIR}/test_convert_detector.py)
set_tests_properties(converter_detector PROPERTIES FIXTURES_REQUIRED detector_ref)
lwit_add_pytest(converter_safety ${CMAKE_CURRENT_SOURCE_DIR}/test_convert_safety.py)
lwit_add_pytest(converter_cli ${CMAKE_CURRENT_SOURCE_DIR}/test_convert_cli.py)
set_tests_properties(converter_cli PROPERTIES FIXTURES_REQUIRED model_ref)
lwit_add_pytest(detector_fixture_conditioning ${CMAKE_CURRENT_SOURCE_DIR}/test_detector_fixture_conditioning.py)
set_tests_properties(detector_fixture_conditioning PROPERTIES FIXTURES_REQUIRED detector_ref)
lwit_add_pytest(converter_int8 ${CMAKE_CURRENT_SOURCE_DIR}/test_convert_int8.py)
set_tests_properties(converter_int8 PROPERTIES FIXTURES_REQUIRED "model_ref;model_int8_ref")
lwit_add_pytest(detector_trained_fixture ${CMAKE_CURRENT_SOURCE_DIR}/test_trained_detector_fixture.py)
set_tests_properties(detector_trained_fixture PROPERTIES FIXTURES_REQUIRED trained_detector_ref)

lwit_test_costs(PLAIN fixtures_trained_detector 260 fixtures_detector 160 converter_cli 75
  detector_fixture_conditioning 55 fixtures_model_int8 55 converter_int8 40 converter_safety 35)
