# A real consumer project of lwit (tests/package/CMakeLists.txt builds it in ctest):
#   -DLWIT_CONSUMER_MODE=package  find_package(lwit) from an install tree (CMAKE_PREFIX_PATH)
#   -DLWIT_CONSUMER_MODE=subdir   add_subdirectory(LWIT_SOURCE_DIR), as a subproject
# LWIT_EXPECT_TYPE (STATIC_LIBRARY or SHARED_LIBRARY) is the library type lwit::lwit must have.
cmake_minimum_required(VERSION 3.18)
project(lwit_consumer LANGUAGES CXX)

set(LWIT_CONSUMER_MODE package CACHE STRING "package or subdir")
if(LWIT_CONSUMER_MODE STREQUAL "package")
  find_package(lwit 0.1 REQUIRED CONFIG)
  message(STATUS "lwit ${lwit_VERSION} from ${lwit_DIR}")
elseif(LWIT_CONSUMER_MODE STREQUAL "subdir")
  add_subdirectory(${LWIT_SOURCE_DIR} lwit)
  # As a subproject lwit builds its libraries only, and leaves the build type alone.
  foreach(target lwit_test_support lwit-run lwit_io bench_agent)
    if(TARGET ${target})
      message(FATAL_ERROR "lwit as a subproject defines ${target}")
    endif()
  endforeach()
  if(NOT "${LWIT_CONSUMER_BUILD_TYPE}" STREQUAL "${CMAKE_BUILD_TYPE}")
    message(FATAL_ERROR "lwit changed the consumer's CMAKE_BUILD_TYPE to '${CMAKE_BUILD_TYPE}'")
  endif()
else()
  message(FATAL_ERROR "LWIT_CONSUMER_MODE: package or subdir, not '${LWIT_CONSUMER_MODE}'")
endif()

get_target_property(lwit_type lwit::lwit TYPE)
if(LWIT_EXPECT_TYPE AND NOT lwit_type STREQUAL LWIT_EXPECT_TYPE)
  message(FATAL_ERROR "lwit::lwit is a ${lwit_type}, ${LWIT_EXPECT_TYPE} expected")
endif()

add_executable(lwit_consumer main.cpp)
set_target_properties(lwit_consumer PROPERTIES CXX_STANDARD 17 CXX_STANDARD_REQUIRED ON
  CXX_EXTENSIONS OFF)
# The public headers stay clean under strict flags, without exceptions or RTTI.
target_compile_options(lwit_consumer PRIVATE -Wall -Wextra -Wpedantic -Werror
  -fno-exceptions -fno-rtti)
target_link_libraries(lwit_consumer PRIVATE lwit::lwit lwit::threads)
