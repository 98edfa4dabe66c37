# Test suite: doctest programs and Python reference checks, all run through ctest.
# Each area has its own folder and CMakeLists.txt; fixtures (reference data computed by
# PyTorch/torchvision) are generated into the build tree by setup tests, once per run.
find_package(doctest REQUIRED)

# Reference data lives in the build tree. A second build of the same checkout (the sanitizer
# build) may point here at the first one's, so that torch generates it once per run.
set(LWIT_FIXTURES_DIR ${PROJECT_BINARY_DIR}/fixtures CACHE PATH "Where generated reference data goes")
set(LWIT_CONVERTERS_DIR ${PROJECT_SOURCE_DIR}/converters)

# Shared test support: doctest main, allocation counting, the harness (test_harness.h).
add_library(lwit_test_support STATIC
  support/doctest_main.cpp
  support/alloc_counter.cpp)
target_include_directories(lwit_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support
  ${PROJECT_SOURCE_DIR}/runtime)
# The tests call the runtime's internals too: they link lwit_internal (runtime/CMakeLists.txt),
# which is the static lwit, or in a shared build a static library of the same objects.
target_link_libraries(lwit_test_support PUBLIC lwit_internal doctest::doctest PRIVATE lwit_warnings)

# lwit_add_doctest(NAME src... [LABELS l...] [FIXTURES f...]): one doctest program = one ctest test.
function(lwit_add_doctest name)
  cmake_parse_arguments(T "" "" "SOURCES;LABELS;FIXTURES;LIBS" ${ARGN})
  foreach(lib ${T_LIBS})
    if(lib MATCHES "^lwit_" AND NOT TARGET ${lib})  # lwit_io with LWIT_BUILD_IO=OFF
      message(STATUS "${name} left out: this build has no ${lib}")
      return()
    endif()
  endforeach()
  list(TRANSFORM T_LIBS REPLACE "^lwit_threads$" lwit_threads_internal)
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE lwit_test_support lwit_internal lwit_warnings ${T_LIBS})
  target_compile_definitions(${name} PRIVATE
    LWIT_FIXTURES_DIR="${LWIT_FIXTURES_DIR}" LWIT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_test(NAME ${name} COMMAND ${name})
  if(T_LABELS)
    set_tests_properties(${name} PROPERTIES LABELS "${T_LABELS}")
  endif()
  if(T_FIXTURES)
    set_tests_properties(${name} PROPERTIES FIXTURES_REQUIRED "${T_FIXTURES}")
  endif()
endfunction()

# lwit_add_pytest(NAME script [args...]): a Python check run with Debian's python3.
function(lwit_add_pytest name script)
  add_test(NAME ${name} COMMAND ${LWIT_PYTHON} ${script} ${ARGN})
  set_tests_properties(${name} PROPERTIES LABELS "python"
    ENVIRONMENT "PYTHONPATH=${LWIT_CONVERTERS_DIR};LWIT_FIXTURES_DIR=${LWIT_FIXTURES_DIR};LWIT_BUILD_DIR=${PROJECT_BINARY_DIR}")
endfunction()

# lwit_test_costs(PLAIN name seconds... SANITIZED name seconds...): ctest -j starts the tests
# of highest COST first. A fresh build (CI's clone) has no timing history of its own, and the
# long tests defined last would start last, one core running them while the other idles.
# The seconds are ctest's measured times on 2 cores, in the plain and the ASan+UBSan build.
function(lwit_test_costs)
  cmake_parse_arguments(C "" "" "PLAIN;SANITIZED" ${ARGN})
  if(LWIT_SANITIZE)
    set(costs ${C_SANITIZED})
  else()
    set(costs ${C_PLAIN})
  endif()
  while(costs)
    list(POP_FRONT costs name seconds)
    if(TEST ${name})
      set_tests_properties(${name} PROPERTIES COST ${seconds})
    endif()
  endwhile()
endfunction()

foreach(area weights threads kernels converter detector policy agent frames api memory package)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${area}/CMakeLists.txt)
    add_subdirectory(${area})
  endif()
endforeach()
