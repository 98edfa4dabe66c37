# lwit as a package (label "package"): a real consumer project (consumer/) built against
# an install tree with find_package(lwit), with pkg-config, and as a subproject
# (add_subdirectory) with BUILD_SHARED_LIBS=ON, whose liblwit.so must export lwit:: symbols
# only, then against that shared build's install tree. The consumer runs one agent step on
# the policy fixture. package_test.sh holds the steps. The nested builds compile only
# lwit, lwit_threads and the consumer, with -j2.
#
# Not in a sanitizer build (the installed libraries would need the sanitizer runtime in the
# consumer) nor in a cross build (the consumer could not run on the host).
if(LWIT_SANITIZE OR CMAKE_CROSSCOMPILING)
  message(STATUS "package tests left out: a sanitizer or cross build")
  return()
endif()
find_program(LWIT_PKG_CONFIG pkg-config)
find_program(LWIT_NM nm)
find_program(LWIT_CXXFILT c++filt)
if(NOT LWIT_PKG_CONFIG OR NOT LWIT_NM OR NOT LWIT_CXXFILT)
  message(STATUS "package tests left out: they need pkg-config, nm and c++filt")
  return()
endif()

set(LWIT_PACKAGE_WORK ${PROJECT_BINARY_DIR}/package)
set(LWIT_PACKAGE_ENV
  CMAKE=${CMAKE_COMMAND} "GENERATOR=${CMAKE_GENERATOR}" CXX=${CMAKE_CXX_COMPILER}
  LWIT_SOURCE_DIR=${PROJECT_SOURCE_DIR} LWIT_BUILD_DIR=${PROJECT_BINARY_DIR}
  LIBDIR=${CMAKE_INSTALL_LIBDIR} VERSION=${PROJECT_VERSION}
  MODEL=${LWIT_FIXTURES_DIR}/policy/policy.lwt)

# lwit_add_package_test(NAME STEP [ARGS...] WORK dir PREFIX dir [SETUP f] [REQUIRES f...])
function(lwit_add_package_test name step)
  cmake_parse_arguments(P "" "WORK;PREFIX;SETUP" "ARGS;REQUIRES" ${ARGN})
  add_test(NAME ${name} COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/package_test.sh ${step} ${P_ARGS})
  set_tests_properties(${name} PROPERTIES LABELS package
    ENVIRONMENT "${LWIT_PACKAGE_ENV};WORK=${P_WORK};PREFIX=${P_PREFIX}"
    FIXTURES_REQUIRED "${P_REQUIRES}")
  if(P_SETUP)
    set_tests_properties(${name} PROPERTIES FIXTURES_SETUP ${P_SETUP})
  endif()
endfunction()

# This build's libraries (static unless BUILD_SHARED_LIBS), installed into build/package-install.
if(BUILD_SHARED_LIBS)
  set(LWIT_TYPE SHARED_LIBRARY)
else()
  set(LWIT_TYPE STATIC_LIBRARY)
endif()
set(LWIT_PACKAGE_PREFIX ${PROJECT_BINARY_DIR}/package-install)
lwit_add_package_test(package_install install PREFIX ${LWIT_PACKAGE_PREFIX} SETUP package_tree)
lwit_add_package_test(package_find_package find_package ARGS ${LWIT_TYPE}
  WORK ${LWIT_PACKAGE_WORK}/find_package PREFIX ${LWIT_PACKAGE_PREFIX}
  REQUIRES package_tree policy_ref)
lwit_add_package_test(package_pkg_config pkg_config
  WORK ${LWIT_PACKAGE_WORK}/pkg_config PREFIX ${LWIT_PACKAGE_PREFIX}
  REQUIRES package_tree policy_ref)

# A second build of lwit, shared, as a subproject of the consumer; then its install tree.
set(LWIT_SHARED_PREFIX ${PROJECT_BINARY_DIR}/package-install-shared)
lwit_add_package_test(package_subdir_shared subdir_shared
  WORK ${LWIT_PACKAGE_WORK}/subdir_shared PREFIX ${LWIT_SHARED_PREFIX}
  SETUP package_shared_tree REQUIRES policy_ref)
lwit_add_package_test(package_find_package_shared find_package ARGS SHARED_LIBRARY
  WORK ${LWIT_PACKAGE_WORK}/find_package_shared PREFIX ${LWIT_SHARED_PREFIX}
  REQUIRES package_shared_tree policy_ref)
