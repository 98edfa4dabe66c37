# Policy tests (its kernels: tests/kernels/): the language side, and the whole C++
# policy vs the PyTorch reference over whole episodes (fixtures from fixtures_policy).
add_test(NAME fixtures_policy
  COMMAND ${LWIT_PYTHON} -m lwit.fixtures_policy ${LWIT_FIXTURES_DIR}/policy)
set_tests_properties(fixtures_policy PROPERTIES FIXTURES_SETUP policy_ref LABELS "python"
  ENVIRONMENT "PYTHONPATH=${LWIT_CONVERTERS_DIR}")

lwit_add_pytest(test_reference_policy ${CMAKE_CURRENT_SOURCE_DIR}/test_reference_policy.py)

lwit_add_doctest(test_policy_mask_decoder SOURCES test_policy_mask_decoder.cpp LABELS unit
  LIBS lwit_threads)
lwit_add_doctest(test_policy_language SOURCES test_policy_language.cpp policy_fixture.cpp
  LABELS policy FIXTURES policy_ref LIBS lwit_io)
lwit_add_doctest(test_policy_episode SOURCES test_policy_episode.cpp policy_fixture.cpp
  LABELS parity FIXTURES policy_ref LIBS lwit_io lwit_threads)
lwit_add_doctest(test_policy_state SOURCES test_policy_state.cpp policy_fixture.cpp
  LABELS "policy;slow" FIXTURES policy_ref LIBS lwit_io lwit_threads)
lwit_add_doctest(test_policy_plan SOURCES test_policy_plan.cpp policy_fixture.cpp
  LABELS policy FIXTURES policy_ref LIBS lwit_io)

# The int8 policy (issue 14) against its simulation (fixture policy_int8_ref: the int8 model
# fixture's file through converters/lwit/int8_policy.py over the policy episodes).
add_test(NAME fixtures_policy_int8
  COMMAND ${LWIT_PYTHON} -m lwit.fixtures.policy_int8 ${LWIT_FIXTURES_DIR}/model_int8
    ${LWIT_FIXTURES_DIR}/policy ${LWIT_FIXTURES_DIR}/policy_int8)
set_tests_properties(fixtures_policy_int8 PROPERTIES FIXTURES_SETUP policy_int8_ref
  FIXTURES_REQUIRED "policy_ref;model_int8_ref" LABELS "python;fixtures"
  ENVIRONMENT "PYTHONPATH=${LWIT_CONVERTERS_DIR}")
lwit_add_doctest(test_policy_int8 SOURCES test_policy_int8.cpp policy_fixture.cpp
  LABELS "policy;int8" FIXTURES "policy_ref;model_int8_ref;policy_int8_ref" LIBS lwit_io lwit_threads)

lwit_test_costs(SANITIZED test_policy_plan 145)
