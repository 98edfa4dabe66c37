# The integrator API: lwit::Agent's names, MappedModel, unknown words, timings and
# detect() (C++), and the C API from a C99 program (fixture model_ref: tests/converter).
lwit_add_doctest(test_agent_api SOURCES test_agent_api.cpp LIBS lwit_io lwit_threads
  LABELS "agent;api;slow" FIXTURES model_ref)

# The C API from C: a C99 program compiled by the C compiler with warnings as errors.
enable_language(C)
add_executable(test_capi test_capi.c)
set_target_properties(test_capi PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
target_compile_options(test_capi PRIVATE -Wall -Wextra -Wpedantic -Werror)
target_link_libraries(test_capi PRIVATE lwit lwit_threads)
add_test(NAME test_capi COMMAND test_capi ${LWIT_FIXTURES_DIR}/model/model.lwt)
set_tests_properties(test_capi PROPERTIES LABELS "agent;api" FIXTURES_REQUIRED model_ref)

lwit_test_costs(PLAIN test_agent_api 50 test_capi 40 SANITIZED test_capi 650)
