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

# bench_learner: one SAC / CCGE learner update, the rollout decision, the replay store and SAC
# on Pendulum end to end (FLOP counters against the in-run peak, as bench_core).
add_executable(bench_learner bench_learner.cpp)
target_link_libraries(bench_learner PRIVATE ccge::core ccge::host ccge::sim ccge_bench_support)
ccge_target_warnings(bench_learner)
add_test(NAME bench_learner_smoke
  COMMAND bench_learner --benchmark_min_time=0.001 "--benchmark_filter=LearnerUpdate/SAC/H64/Batch64|LearnerAct/CCGE/H64$")

# bench_control_latency: per-step latency of the two-core runtime's control loop (QuadX-Hover,
# the hover oracle and a 64-unit CCGE learner's act()), learner idle and busy; JSON on stdout.
add_executable(bench_control_latency bench_control_latency.cpp)
target_link_libraries(bench_control_latency PRIVATE ccge::core ccge::sim ccge::host_runtime)
ccge_target_warnings(bench_control_latency)
string(TOUPPER "${CMAKE_BUILD_TYPE}" _ccge_bt)
target_compile_definitions(bench_control_latency PRIVATE
  "CCGE_BUILD_FLAGS=\"${CMAKE_BUILD_TYPE}: ${CMAKE_CXX_FLAGS} ${CMAKE_CXX_FLAGS_${_ccge_bt}}$<$<BOOL:${CCGE_NATIVE}>: -march=native>\"")
add_test(NAME bench_control_latency_smoke COMMAND bench_control_latency --steps 2000)
set_tests_properties(bench_control_latency_smoke PROPERTIES PASS_REGULAR_EXPRESSION "\"p99.9\"")
