# Weight-file reader tests. The small files they read are written by the Python writer
# at test time (make_weight_fixtures.py, setup test weights_fixtures).
lwit_add_pytest(weights_fixtures ${CMAKE_CURRENT_SOURCE_DIR}/make_weight_fixtures.py)
set_tests_properties(weights_fixtures PROPERTIES FIXTURES_SETUP weight_files LABELS "python;unit")

lwit_add_doctest(test_model_file SOURCES test_model_file.cpp
  LABELS unit FIXTURES weight_files)
lwit_add_doctest(test_model_file_bad_input SOURCES test_model_file_bad_input.cpp
  LABELS unit FIXTURES weight_files)
lwit_add_doctest(test_model_file_alloc SOURCES test_model_file_alloc.cpp
  LABELS unit memory FIXTURES weight_files)

# The full converted model (setup test fixtures_model of tests/converter, fixture model_ref).
lwit_add_doctest(test_model_file_full SOURCES test_model_file_full.cpp
  LABELS unit memory FIXTURES model_ref)

# The int8 model (setup test fixtures_model_int8 of tests/converter, fixture model_int8_ref).
lwit_add_doctest(test_model_file_int8 SOURCES test_model_file_int8.cpp
  LABELS unit FIXTURES model_int8_ref)
