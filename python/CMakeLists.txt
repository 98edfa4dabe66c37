# The Python module `import lwit`: a pybind11 extension (lwit._lwit, src/) and its thin
# Python package (lwit/), both put into ${PROJECT_BINARY_DIR}/python/lwit, so that
# PYTHONPATH=${PROJECT_BINARY_DIR}/python imports it (README "Python"). Built for
# LWIT_PYTHON (Debian's /usr/bin/python3, which has numpy) with Debian's pybind11.
# The module uses lwit's public API only (lwit::lwit, lwit::threads).
set(Python_EXECUTABLE ${LWIT_PYTHON})
find_package(Python 3 COMPONENTS Interpreter Development.Module QUIET)
if(Python_FOUND)
  find_package(pybind11 2.6 CONFIG QUIET)
endif()
if(NOT Python_FOUND OR NOT pybind11_FOUND)
  message(STATUS "lwit: the Python module is not built: it needs pybind11 and the headers of "
                 "${LWIT_PYTHON} (Debian: pybind11-dev python3-dev, scripts/setup.sh)")
  return()
endif()
message(STATUS "lwit: Python module for ${Python_EXECUTABLE} (${Python_VERSION}, pybind11 ${pybind11_VERSION})")

set(LWIT_PYTHON_DIR ${PROJECT_BINARY_DIR}/python CACHE INTERNAL "Where the lwit Python package is built")
file(GLOB LWIT_PYTHON_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
# NO_EXTRAS: no LTO or stripping of the module (pybind11's extras); visibility set below.
pybind11_add_module(lwit_python MODULE NO_EXTRAS ${LWIT_PYTHON_SOURCES})
set_target_properties(lwit_python PROPERTIES
  OUTPUT_NAME _lwit
  LIBRARY_OUTPUT_DIRECTORY ${LWIT_PYTHON_DIR}/lwit
  CXX_VISIBILITY_PRESET hidden
  VISIBILITY_INLINES_HIDDEN ON)
target_link_libraries(lwit_python PRIVATE lwit::lwit lwit::threads lwit_warnings)

# The package's Python files, copied next to the module whenever they change.
file(GLOB LWIT_PYTHON_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/lwit/*.py)
set(copied)
foreach(f ${LWIT_PYTHON_FILES})
  get_filename_component(name ${f} NAME)
  add_custom_command(OUTPUT ${LWIT_PYTHON_DIR}/lwit/${name}
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${f} ${LWIT_PYTHON_DIR}/lwit/${name}
    DEPENDS ${f} COMMENT "lwit Python package: ${name}")
  list(APPEND copied ${LWIT_PYTHON_DIR}/lwit/${name})
endforeach()
add_custom_target(lwit_python_files ALL DEPENDS ${copied})
add_dependencies(lwit_python lwit_python_files)

# The module vs lwit-run (tests/: label "python").
if(LWIT_BUILD_TESTS AND TARGET lwit-run)
  add_subdirectory(tests)
endif()
