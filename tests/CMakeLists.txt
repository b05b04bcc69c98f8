find_package(GTest REQUIRED)
include(GoogleTest)

# ccge_add_test(<name> <sources...>): a GoogleTest binary registered with ctest.
function(ccge_add_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE ccge::core GTest::gtest GTest::gtest_main)
  ccge_target_warnings(${name})
  # Tests compute references in double on purpose; the core is held to float by the firmware
  # build, which keeps -Wdouble-promotion.
  target_compile_options(${name} PRIVATE -Wno-double-promotion)
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST)
endfunction()

ccge_add_test(test_core
  test_rng.cpp
  test_activation_gradients.cpp
  test_mlp.cpp
  test_mlp_batched_64.cpp
  test_mlp_batched_256.cpp
  test_optim.cpp
  test_serialize.cpp
  test_eigen_guard.cpp
  test_kernels.cpp
  test_replay.cpp
  test_squashed_gaussian.cpp
  test_learner.cpp)

# Separate binaries: counting_allocator.cpp replaces the global allocator to count allocations.
ccge_add_test(test_no_alloc test_no_alloc.cpp counting_allocator.cpp)
target_include_directories(test_no_alloc PRIVATE ${PROJECT_SOURCE_DIR}/sim/include)

# Control (PID, rate controller, action map, oracle) and Pendulum: no ODE needed.
ccge_add_test(test_control test_control.cpp test_pendulum.cpp)
target_include_directories(test_control PRIVATE ${PROJECT_SOURCE_DIR}/sim/include)

# sim: QuadX dynamics on ODE and the QuadX tasks.
ccge_add_test(test_sim test_quadx_physics.cpp test_quadx_tasks.cpp)
target_link_libraries(test_sim PRIVATE ccge::sim)

# Separate binary: it replaces the global allocator to count the simulator's allocations.
ccge_add_test(test_sim_no_alloc test_sim_no_alloc.cpp counting_allocator.cpp)
target_link_libraries(test_sim_no_alloc PRIVATE ccge::sim)

# Learning end to end (SAC on Pendulum, CCGE vs SAC on QuadX-Hover, checkpoint-resume): a
# minute or so in Release; label "learning". Not built under the sanitizers (the asan preset
# leaves the label out: too slow instrumented, and the same code runs in its other tests).
if(NOT CCGE_SANITIZE)
add_executable(test_learning test_learning.cpp)
target_link_libraries(test_learning PRIVATE ccge::core ccge::sim ccge::host ccge::host_runtime
  GTest::gtest GTest::gtest_main)
ccge_target_warnings(test_learning)
target_compile_options(test_learning PRIVATE -Wno-double-promotion)
gtest_discover_tests(test_learning DISCOVERY_MODE PRE_TEST PROPERTIES LABELS learning)
endif()

# The two-core runtime: SPSC queue and parameter snapshot, single-threaded and under
# concurrent stress, the host's thread placement and pacer, two-core training and the learner's
# fork-join thread; label
# "runtime" (the tsan preset runs only these).
find_package(Threads REQUIRED)
add_executable(test_runtime test_runtime.cpp test_host_runtime.cpp test_two_core_training.cpp
  test_fork_join.cpp)
target_link_libraries(test_runtime PRIVATE ccge::core ccge::host_runtime ccge::sim Threads::Threads
  GTest::gtest GTest::gtest_main)
ccge_target_warnings(test_runtime)
target_compile_options(test_runtime PRIVATE -Wno-double-promotion)
gtest_discover_tests(test_runtime DISCOVERY_MODE PRE_TEST PROPERTIES LABELS runtime)

# Separate binary: the control side's queue and snapshot operations allocate nothing
# (counting_allocator.cpp replaces the global allocator; not built under ThreadSanitizer).
ccge_add_test(test_runtime_no_alloc test_runtime_no_alloc.cpp counting_allocator.cpp)
target_link_libraries(test_runtime_no_alloc PRIVATE ccge::host_runtime ccge::sim)

# The deployed guard (policy, critics and oracle: ccge/rl/guard.hpp), its file
# (ccge/rl/guard_file.hpp), and the simulator's distribution shifts (QuadXShift).
# counting_allocator.cpp replaces the global allocator (the guard's step allocates nothing).
ccge_add_test(test_guard test_guard.cpp test_guard_file.cpp counting_allocator.cpp)
target_link_libraries(test_guard PRIVATE ccge::sim)
target_sources(test_sim PRIVATE test_quadx_shift.cpp)

# The link between a simulator and a learning flight controller (ccge/link: frames, the SITL
# messages), the compact replay store the firmware's learner uses (ccge/rl/compact_replay.hpp),
# and the onboard training halves against TrainingLoop on QuadX-Hover (ccge/rl/onboard.hpp).
ccge_add_test(test_frame test_frame.cpp test_compact_replay.cpp)
ccge_add_test(test_onboard test_onboard.cpp)
target_link_libraries(test_onboard PRIVATE ccge::sim)
# The frame decoder's fuzz target (fuzz/fuzz_frame_decoder.cpp) built without libFuzzer, replaying
# its seed corpus: the target stays compiled and its checks run on every build.
add_executable(fuzz_frame_decoder_corpus fuzz/fuzz_frame_decoder.cpp)
target_compile_definitions(fuzz_frame_decoder_corpus PRIVATE CCGE_FUZZ_STANDALONE)
target_link_libraries(fuzz_frame_decoder_corpus PRIVATE ccge::core)
ccge_target_warnings(fuzz_frame_decoder_corpus)
add_test(NAME fuzz_frame_decoder_corpus
  COMMAND fuzz_frame_decoder_corpus ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus/frame_decoder)
set_tests_properties(fuzz_frame_decoder_corpus PROPERTIES
  PASS_REGULAR_EXPRESSION "fuzz_frame_decoder: [1-9][0-9]* inputs ran clean")

# The baselines' training schedules (ccge/rl/training.hpp: JSRL-random's roll-in, AWAC's
# demonstrations and pre-training, the reservoir store in the loop, resume equality) and the
# bootstrapped oracle (ccge/rl/bootstrapped_oracle.hpp), on a small counting task.
ccge_add_test(test_schedules test_schedules.cpp)

# Non-finite values injected into a task's observations and rewards during training: refused,
# counted, and never reaching the learner's weights or optimizer moments.
ccge_add_test(test_non_finite test_non_finite.cpp)
target_link_libraries(test_non_finite PRIVATE ccge::sim)
