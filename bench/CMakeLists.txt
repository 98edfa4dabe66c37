# Google Benchmark programs: speed is measured here, never asserted by tests.
# h3a: kernels + trunk; h3b appends the heads / detector benches below.
find_package(benchmark REQUIRED)

function(lwit_add_bench name)
  cmake_parse_arguments(B "" "" "SOURCES;LIBS" ${ARGN})
  # Like the tests, the benchmarks call runtime internals: lwit_internal (runtime/CMakeLists.txt).
  list(TRANSFORM B_LIBS REPLACE "^lwit_threads$" lwit_threads_internal)
  add_executable(${name} ${B_SOURCES})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/runtime)
  target_link_libraries(${name} PRIVATE lwit_internal benchmark::benchmark lwit_warnings ${B_LIBS})
  target_compile_definitions(${name} PRIVATE LWIT_FIXTURES_DIR="${PROJECT_BINARY_DIR}/fixtures")
endfunction()

# h3a: GEMM / conv2d on the detector's shapes; backbone + FPN on one view (needs the test
# fixtures: ctest -R fixtures_model).
lwit_add_bench(bench_kernels SOURCES bench_kernels.cpp bench_int8.cpp bench_int8_lstm.cpp LIBS lwit_threads)
lwit_add_bench(bench_trunk SOURCES bench_trunk.cpp LIBS lwit_io lwit_threads)

# h4: the policy (needs the policy fixtures: ctest -R fixtures_policy).
lwit_add_bench(bench_policy SOURCES bench_policy.cpp LIBS lwit_io lwit_threads)

# h1: CRC-32 of the weight-file reader, ThreadPool call overhead.
lwit_add_bench(bench_weights SOURCES bench_weights.cpp LIBS lwit_threads)

# h3b: the detector per view and per stage after the trunk (needs ctest -R fixtures_model);
# compare_torch.py times it against torchvision on the same frames and thread count.
lwit_add_bench(bench_detector SOURCES bench_detector.cpp LIBS lwit_io lwit_threads)

# h3 (session 2): one full agent step (5 views + policy + the chosen object's mask), 1 and 2
# threads (needs ctest -R fixtures_model); compare_agent_torch.py times it against PyTorch.
lwit_add_bench(bench_agent SOURCES bench_agent.cpp LIBS lwit_io lwit_threads)
target_compile_definitions(bench_agent PRIVATE LWIT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
