# libFuzzer targets (fuzz/README.md), one per input surface. Built only with
# -DLWIT_BUILD_FUZZ=ON and clang; the top-level CMakeLists.txt then instruments and sanitizes
# (ASan + UBSan with float-cast-overflow, nothing recoverable) every target of the build.
# scripts/fuzz.sh configures build-fuzz/, makes the seed corpora (make_seeds.py) and runs them.
set(LWIT_FUZZ_FIXTURES_DIR ${PROJECT_SOURCE_DIR}/build/fixtures CACHE PATH
  "Fixtures the fuzz targets read at start-up (the policy weight file); env LWIT_FIXTURES_DIR overrides")
if(NOT TARGET lwit_io)
  message(FATAL_ERROR "the fuzz targets need lwit_io: configure with -DLWIT_BUILD_IO=ON (needs libstb)")
endif()
find_package(PkgConfig REQUIRED)
pkg_check_modules(STB REQUIRED stb)

# lwit_fuzz_add(NAME [IO] [STB]): fuzz/NAME.cpp -> bin/NAME.
#   IO: links lwit_io (examples/common). STB: compiles stb_image itself, instrumented, so that
#   the fuzzer sees the decoder's branches (Debian's libstb.so is not instrumented); the
#   executable's definitions take precedence over the shared library's.
function(lwit_fuzz_add name)
  cmake_parse_arguments(F "IO;STB" "" "" ${ARGN})
  set(sources ${CMAKE_CURRENT_SOURCE_DIR}/${name}.cpp)
  if(F_STB)
    list(APPEND sources ${CMAKE_CURRENT_SOURCE_DIR}/stb_image_impl.cpp)
    # Third-party code: its warnings are not ours to fix (its UB still stops the fuzzer).
    set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/stb_image_impl.cpp PROPERTIES
      COMPILE_OPTIONS "-w" INCLUDE_DIRECTORIES "${STB_INCLUDE_DIRS}")
  endif()
  add_executable(${name} ${sources})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/runtime)
  target_link_libraries(${name} PRIVATE lwit_internal)
  if(F_IO)
    target_link_libraries(${name} PRIVATE lwit_io)
  endif()
  target_compile_definitions(${name} PRIVATE LWIT_FUZZ_FIXTURES_DIR="${LWIT_FUZZ_FIXTURES_DIR}"
    LWIT_FUZZ_EPISODE_FILES="${CMAKE_BINARY_DIR}/seeds/episode_files")
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_libraries(${name} PRIVATE lwit_warnings)
endfunction()

lwit_fuzz_add(fuzz_model_file)
lwit_fuzz_add(fuzz_json IO)
lwit_fuzz_add(fuzz_npy IO)
lwit_fuzz_add(fuzz_image IO STB)
lwit_fuzz_add(fuzz_episode IO STB)
lwit_fuzz_add(fuzz_tokenizer)
lwit_fuzz_add(fuzz_begin_episode)
lwit_fuzz_add(fuzz_step_detections)
