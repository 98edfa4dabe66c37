# lwit_io: all of the project's file I/O (.npy, images, JSON, file mapping, episode
# directories). Outside the runtime library: it may allocate and uses the standard
# library freely. Always built, because the tests use it.
find_package(PkgConfig REQUIRED)
pkg_check_modules(STB REQUIRED IMPORTED_TARGET stb)

file(GLOB LWIT_IO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/common/*.cpp)
add_library(lwit_io STATIC ${LWIT_IO_SOURCES})
target_include_directories(lwit_io PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/common)
# Debian's libstb ships the compiled stb_image / stb_image_write implementations in
# libstb.so, so the headers are only included for declarations here.
target_include_directories(lwit_io PUBLIC ${PROJECT_SOURCE_DIR}/runtime/include)
# MappedFile is lwit::MappedModel (lwit_internal: lwit itself when static, else the same
# objects, as the tests link).
target_link_libraries(lwit_io PRIVATE PkgConfig::STB lwit_warnings lwit_internal)

if(LWIT_BUILD_EXAMPLES AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/lwit_run/main.cpp)
  file(GLOB LWIT_RUN_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/lwit_run/*.cpp)
  add_executable(lwit-run ${LWIT_RUN_SOURCES})
  target_link_libraries(lwit-run PRIVATE lwit_io lwit lwit_warnings)
  if(TARGET lwit_threads)
    target_link_libraries(lwit-run PRIVATE lwit_threads)
    target_compile_definitions(lwit-run PRIVATE LWIT_HAVE_THREAD_POOL=1)
  endif()
endif()
