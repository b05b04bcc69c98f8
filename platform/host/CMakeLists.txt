# Host platform: file I/O helpers and the `ccge` command-line tool.
find_package(CLI11 CONFIG REQUIRED)

add_library(ccge_host STATIC src/file_io.cpp)
add_library(ccge::host ALIAS ccge_host)
target_include_directories(ccge_host PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ccge_host PUBLIC ccge::core)
ccge_target_warnings(ccge_host)

# The two-core runtime's host side (issue 5): thread placement, real-time scheduling where
# permitted, the monotonic clock and the absolute-deadline pacer. A library of its own so that
# users of ccge::host do not link pthreads for it.
find_package(Threads REQUIRED)
add_library(ccge_host_runtime STATIC src/runtime.cpp)
add_library(ccge::host_runtime ALIAS ccge_host_runtime)
target_include_directories(ccge_host_runtime PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ccge_host_runtime PUBLIC ccge::core Threads::Threads)
ccge_target_warnings(ccge_host_runtime)

add_executable(ccge src/main.cpp src/demo.cpp src/fly.cpp src/evaluate.cpp
  src/train.cpp src/checkpoint.cpp src/train_report.cpp
  src/train_waypoints.cpp src/train_hover.cpp src/train_pendulum.cpp)
target_link_libraries(ccge PRIVATE ccge::host ccge::host_runtime ccge::sim CLI11::CLI11)
ccge_target_warnings(ccge)
# The sanitizer presets build `ccge train` for two (hidden, batch) pairs instead of all of them
# (src/train_sizes.hpp): each pair is a full learner instantiation, slow to compile instrumented.
option(CCGE_REDUCED_TRAIN_SIZES "ccge train supports only 64/64 and 128/256" OFF)
if(CCGE_REDUCED_TRAIN_SIZES)
  target_compile_definitions(ccge PRIVATE CCGE_REDUCED_TRAIN_SIZES)
endif()
# How many of the next targets the Waypoints learner observes (zero-padded once fewer remain):
# the observation is 20 + 3 N values, a compile-time size of every network. 1 by default since
# 2026-12-20: docs/results.md ("How many targets the learner observes") measured 1, 2 (every
# sweep before) and 5; the others build in their own directory, e.g.
#   cmake --preset release-native -B build/targets2 -DCCGE_WAYPOINTS_OBSERVED_TARGETS=2
set(CCGE_WAYPOINTS_OBSERVED_TARGETS 1 CACHE STRING
  "targets the ccge train Waypoints learner observes (1 to 16)")
if(NOT CCGE_WAYPOINTS_OBSERVED_TARGETS MATCHES "^[0-9]+$" OR CCGE_WAYPOINTS_OBSERVED_TARGETS LESS 1
   OR CCGE_WAYPOINTS_OBSERVED_TARGETS GREATER 16)
  message(FATAL_ERROR "CCGE_WAYPOINTS_OBSERVED_TARGETS must be an integer from 1 to 16 (got "
                      "'${CCGE_WAYPOINTS_OBSERVED_TARGETS}')")
endif()
target_compile_definitions(ccge PRIVATE
  CCGE_WAYPOINTS_OBSERVED_TARGETS=${CCGE_WAYPOINTS_OBSERVED_TARGETS})
math(EXPR _waypoints_observation_size "20 + 3 * ${CCGE_WAYPOINTS_OBSERVED_TARGETS}")

# The command-line tool, end to end: flying the oracle writes a trajectory; bad input is refused.
add_test(NAME ccge_fly_waypoints COMMAND ccge fly --task waypoints --episodes 2 --out ${CMAKE_CURRENT_BINARY_DIR}/fly-test)
set_tests_properties(ccge_fly_waypoints PROPERTIES PASS_REGULAR_EXPRESSION "mean targets reached")
add_test(NAME ccge_fly_rejects_bad_task COMMAND ccge fly --task nope)
set_tests_properties(ccge_fly_rejects_bad_task PROPERTIES WILL_FAIL TRUE)
add_test(NAME ccge_demo_short COMMAND ccge demo --steps 200 --out ${CMAKE_CURRENT_BINARY_DIR}/demo-test)
set_tests_properties(ccge_demo_short PROPERTIES PASS_REGULAR_EXPRESSION "reloaded: grid MSE")

# `ccge train` and `ccge export`, end to end (short budgets).
set(_train_dir ${CMAKE_CURRENT_BINARY_DIR}/train-test)
add_test(NAME ccge_train_pendulum
  COMMAND ccge train --task pendulum --algo sac --steps 3000 --eval-every 1000
          --out ${_train_dir}/pendulum)
set_tests_properties(ccge_train_pendulum PROPERTIES FIXTURES_SETUP ccge_train_runs)
add_test(NAME ccge_train_waypoints_ccge
  COMMAND ccge train --task waypoints --algo ccge --steps 3000 --eval-every 1000
          --eval-episodes 5 --out ${_train_dir}/waypoints)
set_tests_properties(ccge_train_waypoints_ccge PROPERTIES FIXTURES_SETUP ccge_train_runs)
# Two-core runtime (issue 5): control loop and learner on two threads (cores 0 and 1; where a
# core is missing the thread runs unpinned and says so), then a resume of that run with the
# single-core runtime.
add_test(NAME ccge_train_pendulum_two_core
  COMMAND ccge train --task pendulum --algo sac --steps 3000 --eval-every 1000 --runtime two-core
          --out ${_train_dir}/pendulum-two-core)
set_tests_properties(ccge_train_pendulum_two_core PROPERTIES
  PASS_REGULAR_EXPRESSION "two-core runtime: .*locked")
add_test(NAME ccge_train_pendulum_two_core_resume
  COMMAND ccge train --resume ${_train_dir}/pendulum-two-core --steps 4000 --runtime single-core)
set_tests_properties(ccge_train_pendulum_two_core_resume PROPERTIES
  DEPENDS ccge_train_pendulum_two_core PASS_REGULAR_EXPRESSION "done at step 4000")
# Refused at start-up with a message (non-zero exit).
add_test(NAME ccge_train_rejects_bad_lambda
  COMMAND ccge train --task waypoints --lambda -1 --steps 10 --out ${_train_dir}/rejected)
add_test(NAME ccge_train_rejects_unsupported_sizes
  COMMAND ccge train --task pendulum --algo sac --hidden 100 --batch 64 --steps 10
          --out ${_train_dir}/rejected)
add_test(NAME ccge_train_rejects_pendulum_ccge
  COMMAND ccge train --task pendulum --algo ccge --steps 10 --out ${_train_dir}/rejected)
add_test(NAME ccge_train_rejects_flags_on_resume
  COMMAND ccge train --resume ${_train_dir}/pendulum --seed 7)
add_test(NAME ccge_train_rejects_two_core_flags_without_two_core
  COMMAND ccge train --task pendulum --algo sac --steps 10 --max-lead 4 --out ${_train_dir}/rejected)
set_tests_properties(ccge_train_rejects_bad_lambda ccge_train_rejects_unsupported_sizes
  ccge_train_rejects_pendulum_ccge ccge_train_rejects_flags_on_resume
  ccge_train_rejects_two_core_flags_without_two_core PROPERTIES WILL_FAIL TRUE)
# A damaged checkpoint (flipped bytes, truncation) is refused by resume and export, and
# nothing in the run directory changes.
add_test(NAME ccge_train_corrupt_checkpoint
  COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/cmake/train_corrupt_checkpoint.sh $<TARGET_FILE:ccge>
          ${_train_dir}/corrupt)
# Resume equality: 4000 steps uninterrupted against 2000 + resume to 4000 (pendulum: 200-step
# episodes, so both stops are episode boundaries); and waypoints stopping mid-episode, where
# the resumed run replays from the last boundary.
add_test(NAME ccge_train_resume_equal
  COMMAND ${CMAKE_COMMAND} -DCCGE=$<TARGET_FILE:ccge> -DDIR=${_train_dir}/resume-pendulum
          -DTASK=pendulum -DALGO=sac -DSTEPS=4000 -DSPLIT=2000 -DCKPT=1000 -DEXPORT_EQUAL=ON
          -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/train_resume_equal.cmake)
add_test(NAME ccge_train_resume_equal_waypoints
  COMMAND ${CMAKE_COMMAND} -DCCGE=$<TARGET_FILE:ccge> -DDIR=${_train_dir}/resume-waypoints
          -DTASK=waypoints -DALGO=ccge -DSTEPS=4000 -DSPLIT=2500 -DCKPT=1000
          -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/train_resume_equal.cmake)
# `ccge eval` of the Waypoints run's policy reproduces its last evaluation exactly; a policy
# flown on the wrong task, or a missing file, is refused.
add_test(NAME ccge_eval_matches_training
  COMMAND ${CMAKE_COMMAND} -DCCGE=$<TARGET_FILE:ccge> -DRUN=${_train_dir}/waypoints
          -DTASK=waypoints -DEPISODES=5 -DOBSERVATION_SIZE=${_waypoints_observation_size}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/eval_matches_training.cmake)
# The same for best_policy.bin and the evaluation that chose it (summary.json best_policy.step).
add_test(NAME ccge_eval_best_matches_training
  COMMAND ${CMAKE_COMMAND} -DCCGE=$<TARGET_FILE:ccge> -DRUN=${_train_dir}/waypoints
          -DTASK=waypoints -DEPISODES=5 -DWHICH=best
          -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/eval_matches_training.cmake)
add_test(NAME ccge_eval_rejects_wrong_task
  COMMAND ccge eval --task hover --policy ${_train_dir}/waypoints)
add_test(NAME ccge_eval_rejects_wrong_shape
  COMMAND ccge eval --task pendulum --policy ${_train_dir}/waypoints)
add_test(NAME ccge_eval_rejects_missing_policy
  COMMAND ccge eval --task waypoints --policy ${_train_dir}/no-such-run)
set_tests_properties(ccge_eval_matches_training ccge_eval_best_matches_training
  ccge_eval_rejects_wrong_task ccge_eval_rejects_wrong_shape PROPERTIES
  FIXTURES_REQUIRED ccge_train_runs)
# (The message is checked, not just a failing exit: a missing file must not pass for a shape
# mismatch.) Hover takes as many inputs as Waypoints observing one target, so the Waypoints
# policy fits Hover's networks and is refused by its run's summary.json; Pendulum's do not fit.
set_tests_properties(ccge_eval_rejects_wrong_task PROPERTIES
  PASS_REGULAR_EXPRESSION "refusing .*its run \\(summary.json\\) trained on waypoints, not hover")
set_tests_properties(ccge_eval_rejects_wrong_shape PROPERTIES
  PASS_REGULAR_EXPRESSION "refusing .*not a pendulum policy \\(observation 3, action 1")
set_tests_properties(ccge_eval_rejects_missing_policy PROPERTIES
  PASS_REGULAR_EXPRESSION "ccge eval: cannot open .*no-such-run")
# The learning-curve script on the runs above (system python3 with matplotlib).
find_program(CCGE_SYSTEM_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(CCGE_SYSTEM_PYTHON)
  add_test(NAME ccge_plot_learning
    COMMAND ${CCGE_SYSTEM_PYTHON} ${PROJECT_SOURCE_DIR}/scripts/plot_learning.py
            ${_train_dir}/learning.png ${_train_dir}/waypoints --oracle-level 3.0)
  set_tests_properties(ccge_plot_learning PROPERTIES FIXTURES_REQUIRED ccge_train_runs
    PASS_REGULAR_EXPRESSION "wrote .*learning.png")
  # A checkpoint from before best-policy tracking (run state version 1) still resumes; a
  # damaged best-policy record is refused.
  add_test(NAME ccge_train_resume_checkpoint_v1
    COMMAND ${CCGE_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/cmake/checkpoint_v1_resume.py
            $<TARGET_FILE:ccge> ${_train_dir}/checkpoint-v1)
  set_tests_properties(ccge_train_resume_checkpoint_v1 PROPERTIES
    PASS_REGULAR_EXPRESSION "checkpoint version 1 resume: PASS")
  # Which runs the plot draws as one curve, on hand-made runs.
  add_test(NAME plot_learning_groups
    COMMAND ${CCGE_SYSTEM_PYTHON} ${PROJECT_SOURCE_DIR}/scripts/test_plot_learning.py)
  set_tests_properties(plot_learning_groups PROPERTIES
    PASS_REGULAR_EXPRESSION "plot_learning groups: PASS")
  # The results table and comparisons of docs/results.md, on hand-made runs.
  add_test(NAME summarize_results
    COMMAND ${CCGE_SYSTEM_PYTHON} ${PROJECT_SOURCE_DIR}/scripts/test_summarize_results.py)
endif()
