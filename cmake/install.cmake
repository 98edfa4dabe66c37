# Install rules (cmake --install): the public headers under include/lwit/, liblwit and
# liblwit_threads (static, or shared with BUILD_SHARED_LIBS), the CMake package (lwitConfig.cmake
# + lwitConfigVersion.cmake + lwitTargets.cmake: targets lwit::lwit and lwit::threads) and
# lwit.pc for pkg-config. lwit_io and lwit-run are the example program's and are not installed.
include(CMakePackageConfigHelpers)

set(LWIT_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/lwit)

# Every header of the public include folders (the API's headers include only each other).
install(DIRECTORY ${PROJECT_SOURCE_DIR}/runtime/include/lwit ${PROJECT_SOURCE_DIR}/weights/include/lwit
  ${PROJECT_BINARY_DIR}/include/lwit
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} FILES_MATCHING PATTERN "*.h")

install(TARGETS lwit lwit_threads EXPORT lwitTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT lwitTargets NAMESPACE lwit:: DESTINATION ${LWIT_CMAKE_DIR})

configure_package_config_file(${CMAKE_CURRENT_LIST_DIR}/lwitConfig.cmake.in
  ${PROJECT_BINARY_DIR}/lwitConfig.cmake INSTALL_DESTINATION ${LWIT_CMAKE_DIR})
# 0.x: a new minor version may change the API, so only the same major.minor is compatible.
write_basic_package_version_file(${PROJECT_BINARY_DIR}/lwitConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/lwitConfig.cmake ${PROJECT_BINARY_DIR}/lwitConfigVersion.cmake
  DESTINATION ${LWIT_CMAKE_DIR})

# lwit.pc, relocatable: its prefix is found from its own folder (${pcfiledir}), so that
# cmake --install --prefix anywhere gives a working file.
file(RELATIVE_PATH LWIT_PC_PREFIX_FROM_PCDIR ${CMAKE_INSTALL_FULL_LIBDIR}/pkgconfig
  ${CMAKE_INSTALL_PREFIX})
string(REGEX REPLACE "/$" "" LWIT_PC_PREFIX_FROM_PCDIR "${LWIT_PC_PREFIX_FROM_PCDIR}")
if(BUILD_SHARED_LIBS)
  set(LWIT_PC_LIBS "")
  set(LWIT_PC_LIBS_PRIVATE "")
else()
  # Static libraries: the thread pool's -pthread for every link, and the C++ runtime for
  # a link by the C compiler (pkg-config --static).
  set(LWIT_PC_LIBS "-pthread")
  set(LWIT_PC_LIBS_PRIVATE "-lstdc++ -lm")
endif()
configure_file(${CMAKE_CURRENT_LIST_DIR}/lwit.pc.in ${PROJECT_BINARY_DIR}/lwit.pc @ONLY)
install(FILES ${PROJECT_BINARY_DIR}/lwit.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
