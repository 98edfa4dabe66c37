# The default thread pool (runtime/threads, library lwit_threads).
lwit_add_doctest(test_thread_pool SOURCES test_thread_pool.cpp LABELS unit LIBS lwit_threads)
set_tests_properties(test_thread_pool PROPERTIES TIMEOUT 120)
# The same pool when the OS refuses some of its threads (pthread_create interposed).
lwit_add_doctest(test_thread_pool_faults SOURCES test_thread_pool_faults.cpp
  ${PROJECT_SOURCE_DIR}/tests/support/thread_start_faults.cpp LABELS unit LIBS lwit_threads ${CMAKE_DL_LIBS})
set_tests_properties(test_thread_pool_faults PROPERTIES TIMEOUT 120)
