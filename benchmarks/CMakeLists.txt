find_package(benchmark REQUIRED)

add_library(ccge_bench_support STATIC peak_flops.cpp)
# The calibration kernels pick their ISA with target attributes. Their own flags keep the
# compiler from rewriting them: no contraction of the SSE multiply-add, and no -O3/-march=native
# SLP vectorisation merging the 256-bit chains into 512-bit ones (which measured 45 instead of
# ~100 GFLOP/s here).
set_source_files_properties(peak_flops.cpp PROPERTIES COMPILE_OPTIONS
  "-O2;-march=x86-64;-mtune=generic;-fno-tree-slp-vectorize;-fno-tree-loop-vectorize;-ffp-contract=off")
target_include_directories(ccge_bench_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ccge_bench_support PUBLIC benchmark::benchmark)
ccge_target_warnings(ccge_bench_support)

# bench_core: networks and optimizers (Google Benchmark; --benchmark_format=json for JSON).
add_executable(bench_core bench_mlp.cpp)
target_link_libraries(bench_core PRIVATE ccge::core ccge::host ccge_bench_support)
ccge_target_warnings(bench_core)

# A short smoke run keeps the benchmarks working; the figures come from scripts/bench.sh.
add_test(NAME bench_core_smoke
  COMMAND bench_core --benchmark_min_time=0.001 --benchmark_filter=Batch1)

# bench_sim: physics, controller, task agent steps and the PID oracle (counter x_realtime).
add_executable(bench_sim bench_sim.cpp)
target_link_libraries(bench_sim PRIVATE ccge::sim benchmark::benchmark)
ccge_target_warnings(bench_sim)
add_test(NAME bench_sim_smoke
  COMMAND bench_sim --benchmark_min_time=0.001 --benchmark_filter=AgentStep)
