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
target_link_libraries(bench_learner PRIVATE ccge::core ccge::host ccge::host_runtime ccge::sim
  ccge_bench_support)
ccge_target_warnings(bench_learner)
add_test(NAME bench_learner_smoke
  COMMAND bench_learner --benchmark_min_time=0.001 "--benchmark_filter=LearnerUpdate/SAC/H64/Batch64|LearnerAct/CCGE/H64$")

# bench_control_latency: per-step latency of the runtime's control loop (QuadX-Hover, the hover
# oracle and a 64-unit CCGE learner's decision), two-core and single-core, learner idle and
# busy, and the training throughput of each mode; one JSON document per line (docs/runtime.md).
add_executable(bench_control_latency bench_control_latency.cpp)
target_link_libraries(bench_control_latency PRIVATE ccge::core ccge::sim ccge::host_runtime)
ccge_target_warnings(bench_control_latency)
string(TOUPPER "${CMAKE_BUILD_TYPE}" _ccge_bt)
target_compile_definitions(bench_control_latency PRIVATE
  "CCGE_BUILD_FLAGS=\"${CMAKE_BUILD_TYPE}: ${CMAKE_CXX_FLAGS} ${CMAKE_CXX_FLAGS_${_ccge_bt}}$<$<BOOL:${CCGE_NATIVE}>: -march=native>\"")
# Smoke: two short runs into a fresh history file, then the comparison and the plots of
# scripts/bench_history.py on it; and a short paced run.
set(_ccge_history ${CMAKE_CURRENT_BINARY_DIR}/control_latency_smoke.jsonl)
add_test(NAME bench_control_latency_history_reset COMMAND ${CMAKE_COMMAND} -E rm -f ${_ccge_history})
set_tests_properties(bench_control_latency_history_reset PROPERTIES FIXTURES_SETUP ccge_history_fresh)
foreach(_run smoke smoke_again)
  add_test(NAME bench_control_latency_${_run}
    COMMAND bench_control_latency --steps 2000 --no-pin --history ${_ccge_history})
  set_tests_properties(bench_control_latency_${_run} PROPERTIES
    PASS_REGULAR_EXPRESSION "\"p99.9\"" RESOURCE_LOCK ccge_history
    FIXTURES_REQUIRED ccge_history_fresh FIXTURES_SETUP ccge_history_runs)
endforeach()
set_tests_properties(bench_control_latency_smoke_again PROPERTIES DEPENDS bench_control_latency_smoke)
add_test(NAME bench_control_latency_paced COMMAND bench_control_latency --steps 300 --rate 2000 --no-pin)
set_tests_properties(bench_control_latency_paced PROPERTIES PASS_REGULAR_EXPRESSION "\"deadline_misses\"")
find_program(CCGE_SYSTEM_PYTHON3 NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(CCGE_SYSTEM_PYTHON3)
  add_test(NAME bench_history_compare
    COMMAND ${CCGE_SYSTEM_PYTHON3} ${PROJECT_SOURCE_DIR}/scripts/bench_history.py compare ${_ccge_history})
  set_tests_properties(bench_history_compare PROPERTIES FIXTURES_REQUIRED ccge_history_runs
    PASS_REGULAR_EXPRESSION "compared with 1 earlier run.*figure\\(s\\) regressed")
  add_test(NAME bench_history_plot
    COMMAND ${CCGE_SYSTEM_PYTHON3} ${PROJECT_SOURCE_DIR}/scripts/bench_history.py plot ${_ccge_history}
            ${CMAKE_CURRENT_BINARY_DIR}/history-plots)
  set_tests_properties(bench_history_plot PROPERTIES FIXTURES_REQUIRED ccge_history_runs
    PASS_REGULAR_EXPRESSION "wrote .*latency_history.png")
endif()
