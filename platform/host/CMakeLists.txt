# Host platform: file I/O helpers and the `ccge` command-line tool.
find_package(CLI11 CONFIG REQUIRED)

add_library(ccge_host STATIC src/file_io.cpp)
add_library(ccge::host ALIAS ccge_host)
target_include_directories(ccge_host PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ccge_host PUBLIC ccge::core)
ccge_target_warnings(ccge_host)

# The two-core runtime's host side: thread placement, real-time scheduling where
# permitted, the monotonic clock and the absolute-deadline pacer. A library of its own so that
# users of ccge::host do not link pthreads for it.
find_package(Threads REQUIRED)
add_library(ccge_host_runtime STATIC src/runtime.cpp src/fork_join_thread.cpp)
add_library(ccge::host_runtime ALIAS ccge_host_runtime)
target_include_directories(ccge_host_runtime PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ccge_host_runtime PUBLIC ccge::core Threads::Threads)
ccge_target_warnings(ccge_host_runtime)

# The `ccge` tool. Only the sized part of a run (sized_run_impl.hpp: the learner, the loop, the
# environments and the runtime of one task and (hidden, batch) pair) is a template; each
# combination built is a translation unit generated from sized_instance.cpp.in, and
# sized_registry.cpp lists them. CCGE_TRAIN_SIZES says which: "HIDDEN/BATCH" builds the pair
# for every task, "TASK:HIDDEN/BATCH" for one. Each is a whole learner to compile (about a
# minute), so the default is what `ccge train` uses by default (waypoints 128/256, hover and
# pendulum 64/64) and waypoints 64/64 (the quick tests); others, e.g.
#   cmake --preset release-native -DCCGE_TRAIN_SIZES="64/64;128/128;128/256;128/512;256/256"
find_package(nlohmann_json 3.10 REQUIRED)
set(CCGE_TRAIN_SIZES "64/64;waypoints:128/256" CACHE STRING
  "the (hidden/batch) pairs ccge train is built for: HIDDEN/BATCH or TASK:HIDDEN/BATCH")
set(_sized_sources)
set(_sized_table "")
set(_sized_seen)
foreach(_entry IN LISTS CCGE_TRAIN_SIZES)
  if(NOT _entry MATCHES "^((waypoints|hover|pendulum):)?([0-9]+)/([0-9]+)$")
    message(FATAL_ERROR "CCGE_TRAIN_SIZES: '${_entry}' is not HIDDEN/BATCH or TASK:HIDDEN/BATCH "
                        "(e.g. 64/64, waypoints:128/256)")
  endif()
  set(HIDDEN ${CMAKE_MATCH_3})
  set(BATCH ${CMAKE_MATCH_4})
  set(_tasks Waypoints Hover Pendulum)
  if(CMAKE_MATCH_2)
    string(SUBSTRING ${CMAKE_MATCH_2} 0 1 _first)
    string(TOUPPER ${_first} _first)
    string(SUBSTRING ${CMAKE_MATCH_2} 1 -1 _rest)
    set(_tasks ${_first}${_rest})
  endif()
  foreach(_task IN LISTS _tasks)
    string(TOLOWER ${_task} _name)
    if("${_name}_${HIDDEN}_${BATCH}" IN_LIST _sized_seen)
      continue()
    endif()
    list(APPEND _sized_seen ${_name}_${HIDDEN}_${BATCH})
    set(TASK_TYPE ${_task}Task)
    set(FUNCTION make_sized_run_${_name}_${HIDDEN}_${BATCH})
    set(POLICY_FUNCTION make_sized_policy_${_name}_${HIDDEN}_${BATCH})
    set(GUARD_FUNCTION make_sized_guard_${_name}_${HIDDEN}_${BATCH})
    set(_file ${CMAKE_CURRENT_BINARY_DIR}/sized/${_name}_${HIDDEN}_${BATCH}.cpp)
    configure_file(src/sized_instance.cpp.in ${_file} @ONLY)
    list(APPEND _sized_sources ${_file})
    string(APPEND _sized_table
      "CCGE_SIZED(${_task}, ${HIDDEN}, ${BATCH}, ${FUNCTION}, ${POLICY_FUNCTION}, ${GUARD_FUNCTION})\n")
  endforeach()
endforeach()
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/sized/sized_table.inc.new "${_sized_table}")
file(COPY_FILE ${CMAKE_CURRENT_BINARY_DIR}/sized/sized_table.inc.new
     ${CMAKE_CURRENT_BINARY_DIR}/sized/sized_table.inc ONLY_IF_DIFFERENT)

# The longest translation units first (the learners, then sitl_run.cpp): Ninja starts edges in
# the order they are declared, so the short ones fill the other core instead of waiting at the end.
list(REVERSE _sized_sources)
add_executable(ccge ${_sized_sources} src/sitl/sitl_run.cpp src/main.cpp src/demo.cpp src/fly.cpp
  src/evaluate.cpp src/episodes.cpp src/train.cpp src/training_run.cpp src/run_files.cpp
  src/run_settings.cpp src/checkpoint.cpp src/console.cpp src/field_options.cpp src/signals.cpp
  src/sized_registry.cpp src/sitl/sitl_policy.cpp)
target_include_directories(ccge PRIVATE src ${CMAKE_CURRENT_BINARY_DIR}/sized)
target_link_libraries(ccge PRIVATE ccge::host ccge::host_runtime ccge::sim ccge_sitl CLI11::CLI11
  nlohmann_json::nlohmann_json)
ccge_target_warnings(ccge)
# How many of the next targets the Waypoints learner observes (zero-padded once fewer remain):
# the observation is 20 + 3 N values, a compile-time size of every network. docs/results.md
# measures 1, 2 and 5; the others build in their own directory, e.g.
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

# `ccge train` and `ccge export`, end to end (short budgets; 64/64 where the size does not
# matter). Every test of this directory requires ccge_train_clean, which empties it first: a
# run directory that holds a run is refused by a new run.
set(_train_dir ${CMAKE_CURRENT_BINARY_DIR}/train-test)
add_test(NAME ccge_train_clean COMMAND ${CMAKE_COMMAND} -E rm -rf ${_train_dir})
set_tests_properties(ccge_train_clean PROPERTIES FIXTURES_SETUP ccge_train_clean)
add_test(NAME ccge_train_pendulum
  COMMAND ccge train --task pendulum --algo sac --steps 3000 --eval-every 1000
          --out ${_train_dir}/pendulum)
set_tests_properties(ccge_train_pendulum PROPERTIES FIXTURES_SETUP ccge_train_runs)
add_test(NAME ccge_train_waypoints_ccge
  COMMAND ccge train --task waypoints --algo ccge --hidden 64 --batch 64 --steps 3000
          --eval-every 1000 --eval-episodes 5 --final-episodes 5 --out ${_train_dir}/waypoints)
set_tests_properties(ccge_train_waypoints_ccge PROPERTIES FIXTURES_SETUP ccge_train_runs)
# Two-core runtime: control loop and learner on two threads (cores 0 and 1; where a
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
          "-DEXTRA=--hidden;64;--batch;64" -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/train_resume_equal.cmake)
add_test(NAME ccge_eval_rejects_wrong_task
  COMMAND ccge eval --task hover --policy ${_train_dir}/waypoints)
add_test(NAME ccge_eval_rejects_wrong_shape
  COMMAND ccge eval --task pendulum --policy ${_train_dir}/waypoints)
add_test(NAME ccge_eval_rejects_missing_policy
  COMMAND ccge eval --task waypoints --policy ${_train_dir}/no-such-run)
set_tests_properties(ccge_eval_rejects_wrong_task ccge_eval_rejects_wrong_shape PROPERTIES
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
set_property(TEST ccge_train_pendulum ccge_train_waypoints_ccge ccge_train_pendulum_two_core
  ccge_train_pendulum_two_core_resume ccge_train_rejects_bad_lambda
  ccge_train_rejects_unsupported_sizes ccge_train_rejects_pendulum_ccge
  ccge_train_rejects_flags_on_resume ccge_train_rejects_two_core_flags_without_two_core
  ccge_train_corrupt_checkpoint ccge_train_resume_equal ccge_train_resume_equal_waypoints
  ccge_eval_rejects_wrong_task ccge_eval_rejects_wrong_shape ccge_eval_rejects_missing_policy
  APPEND PROPERTY FIXTURES_REQUIRED ccge_train_clean)
# The learning-curve script on the runs above (system python3 with matplotlib).
find_program(CCGE_SYSTEM_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(CCGE_SYSTEM_PYTHON)
  # `ccge eval` of the Waypoints run's policy reproduces its last evaluation exactly, and of
  # best_policy.bin the evaluation that chose it (summary.json best_policy.step).
  add_test(NAME ccge_eval_matches_training
    COMMAND ${CCGE_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/cmake/eval_matches_training.py
            $<TARGET_FILE:ccge> ${_train_dir}/waypoints waypoints 5
            --observation-size ${_waypoints_observation_size})
  add_test(NAME ccge_eval_best_matches_training
    COMMAND ${CCGE_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/cmake/eval_matches_training.py
            $<TARGET_FILE:ccge> ${_train_dir}/waypoints waypoints 5 best)
  set_tests_properties(ccge_eval_matches_training ccge_eval_best_matches_training PROPERTIES
    FIXTURES_REQUIRED ccge_train_runs PASS_REGULAR_EXPRESSION "eval matches training: PASS")
  add_test(NAME ccge_plot_learning
    COMMAND ${CCGE_SYSTEM_PYTHON} ${PROJECT_SOURCE_DIR}/scripts/plot_learning.py
            ${_train_dir}/learning.png ${_train_dir}/waypoints --oracle-level 3.0)
  set_tests_properties(ccge_plot_learning PROPERTIES FIXTURES_REQUIRED ccge_train_runs
    PASS_REGULAR_EXPRESSION "wrote .*learning.png")
  # A checkpoint from before best-policy tracking (run state version 1) still resumes; a
  # damaged best-policy record is refused.
  add_test(NAME ccge_train_resume_checkpoint_v1
    COMMAND ${CCGE_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/cmake/checkpoint_v1_resume.py
            $<TARGET_FILE:ccge> ${_train_dir}/checkpoint-v1
            ${PROJECT_SOURCE_DIR}/tests/data/checkpoint-format-1)
  set_tests_properties(ccge_train_resume_checkpoint_v1 PROPERTIES
    PASS_REGULAR_EXPRESSION "checkpoint version 1 resume: PASS")
  # A checkpoint of the first format continues exactly as the ccge that wrote it continued it.
  add_test(NAME ccge_train_resume_checkpoint_format_1
    COMMAND ${CCGE_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/cmake/checkpoint_format_1.py
            $<TARGET_FILE:ccge> ${PROJECT_SOURCE_DIR}/tests/data/checkpoint-format-1
            ${_train_dir}/checkpoint-format-1 $<$<NOT:$<BOOL:${CCGE_NATIVE}>>:--exact-continuation>)
  set_tests_properties(ccge_train_resume_checkpoint_format_1 PROPERTIES
    PASS_REGULAR_EXPRESSION "checkpoint format 1: .*PASS")
  # Which runs the plot draws as one curve, on hand-made runs.
  # The guard end to end on the Waypoints run: guard files, export, eval --guard, shifts.
  add_test(NAME ccge_guard_eval
    COMMAND ${CCGE_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/cmake/guard_eval.py
            $<TARGET_FILE:ccge> ${_train_dir}/waypoints ${_train_dir}/guard-eval)
  set_tests_properties(ccge_guard_eval PROPERTIES FIXTURES_REQUIRED ccge_train_runs
    PASS_REGULAR_EXPRESSION "guard end to end: PASS")
  # Bad input and faults: every numeric flag's bad values, a run directory that holds a run,
  # stale temporaries, special files, damaged summaries, SIGTERM; kill -9 at random moments
  # and resume; a full disk (a tmpfs the test mounts, skipped where it may not).
  add_test(NAME ccge_bad_input
    COMMAND ${CCGE_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/cmake/bad_input.py
            $<TARGET_FILE:ccge> ${_train_dir}/bad-input)
  set_tests_properties(ccge_bad_input PROPERTIES PASS_REGULAR_EXPRESSION "bad input: PASS")
  add_test(NAME ccge_kill_resume
    COMMAND ${CCGE_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/cmake/kill_resume.py
            $<TARGET_FILE:ccge> ${_train_dir}/kill-resume)
  set_tests_properties(ccge_kill_resume PROPERTIES PASS_REGULAR_EXPRESSION "PASS" TIMEOUT 900
    LABELS uninstrumented)
  add_test(NAME ccge_disk_full
    COMMAND ${CCGE_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/cmake/disk_full.py
            $<TARGET_FILE:ccge> ${_train_dir}/disk-full)
  set_tests_properties(ccge_disk_full PROPERTIES SKIP_RETURN_CODE 77)
  # What the README's main job writes is ignored by git and every check.
  add_test(NAME readme_main_job_ignored
    COMMAND ${CCGE_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/cmake/main_job_ignored.py
            $<TARGET_FILE:ccge> ${PROJECT_SOURCE_DIR} ${_train_dir}/main-job)
  set_tests_properties(readme_main_job_ignored PROPERTIES SKIP_RETURN_CODE 77)
  set_property(TEST ccge_guard_eval ccge_bad_input ccge_kill_resume ccge_disk_full
    readme_main_job_ignored APPEND PROPERTY FIXTURES_REQUIRED ccge_train_clean)
  set_property(TEST ccge_eval_matches_training ccge_eval_best_matches_training ccge_plot_learning
    ccge_train_resume_checkpoint_v1 ccge_train_resume_checkpoint_format_1
    APPEND PROPERTY FIXTURES_REQUIRED ccge_train_clean)
  add_test(NAME plot_learning_groups
    COMMAND ${CCGE_SYSTEM_PYTHON} ${PROJECT_SOURCE_DIR}/scripts/test_plot_learning.py)
  set_tests_properties(plot_learning_groups PROPERTIES
    PASS_REGULAR_EXPRESSION "plot_learning groups: PASS")
  # The results table and comparisons of docs/results.md, on hand-made runs.
  add_test(NAME summarize_results
    COMMAND ${CCGE_SYSTEM_PYTHON} ${PROJECT_SOURCE_DIR}/scripts/test_summarize_results.py)
  # Statistics (stats.py) on hand-worked data; seed sweeps (sweep.py) locally and on a real Slurm.
  add_test(NAME stats COMMAND ${CCGE_SYSTEM_PYTHON} ${PROJECT_SOURCE_DIR}/scripts/test_stats.py)
  add_test(NAME sweep_local
    COMMAND ${CCGE_SYSTEM_PYTHON} ${PROJECT_SOURCE_DIR}/scripts/test_sweep_local.py
            $<TARGET_FILE:ccge>)
  set_tests_properties(sweep_local PROPERTIES PROCESSORS 2 TIMEOUT 300 LABELS uninstrumented)
  add_test(NAME sweep_slurm
    COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/test_sweep_slurm.sh $<TARGET_FILE:ccge>)
  set_tests_properties(sweep_slurm PROPERTIES LABELS "slurm;uninstrumented" PROCESSORS 2
    TIMEOUT 300)
  # Label "uninstrumented": tests whose subject is the process around the C++ (kill -9 and
  # resume, the sweep scripts locally and on Slurm, the statistics scripts). The asan preset
  # leaves them out: the C++ they run is the same as the other ccge tests run instrumented.
  set_property(TEST summarize_results stats APPEND PROPERTY LABELS uninstrumented)
endif()

# --- SITL: the host's end of the link to the learning firmware (src/sitl/) ------------------
# SitlTarget (QEMU, the UART socket, the protocol client), which `ccge sitl` (sitl_run.cpp, in
# the ccge target above) uses to fly QuadX-Hover against the image. The smoke test needs the image: the host build makes it from this source
# tree with the Cortex-M7 toolchain (CCGE_SITL_BUILD_FIRMWARE, off in sanitizer builds), or
# CCGE_SITL_FIRMWARE names one; without either the test reports itself skipped.
add_library(ccge_sitl STATIC src/sitl/sitl_target.cpp)
target_include_directories(ccge_sitl PUBLIC src/sitl)
target_link_libraries(ccge_sitl PUBLIC ccge::core)
ccge_target_warnings(ccge_sitl)

find_program(CCGE_ARM_CXX arm-none-eabi-g++)
if(CCGE_SANITIZE OR NOT CCGE_ARM_CXX)
  set(_sitl_build_default OFF)
else()
  set(_sitl_build_default ON)
endif()
option(CCGE_SITL_BUILD_FIRMWARE "build fw_sitl.elf (Cortex-M7) for the SITL smoke test"
       ${_sitl_build_default})
set(CCGE_SITL_FIRMWARE "" CACHE FILEPATH "a fw_sitl.elf for the SITL smoke test (instead of building one)")
if(CCGE_SITL_FIRMWARE)
  set(_sitl_image ${CCGE_SITL_FIRMWARE})
elseif(CCGE_SITL_BUILD_FIRMWARE)
  include(ExternalProject)
  set(_sitl_fw_dir ${CMAKE_BINARY_DIR}/sitl-firmware-m7)
  set(_sitl_image ${_sitl_fw_dir}/platform/cortex-m/sitl/fw_sitl.elf)
  ExternalProject_Add(sitl_firmware
    SOURCE_DIR ${PROJECT_SOURCE_DIR}
    BINARY_DIR ${_sitl_fw_dir}
    CMAKE_ARGS -DCMAKE_TOOLCHAIN_FILE=${PROJECT_SOURCE_DIR}/cmake/toolchain-cortex-m7.cmake
               -DCMAKE_BUILD_TYPE=Release "-DCMAKE_CXX_FLAGS_RELEASE=-O3 -DNDEBUG"
               "-DCMAKE_C_FLAGS_RELEASE=-O2 -DNDEBUG" -DCCGE_WERROR=${CCGE_WERROR}
    BUILD_COMMAND ${CMAKE_COMMAND} --build ${_sitl_fw_dir} --target fw_sitl
    INSTALL_COMMAND ""
    BUILD_ALWAYS ON
    BUILD_BYPRODUCTS ${_sitl_image})
else()
  set(_sitl_image ${CMAKE_BINARY_DIR}/sitl-firmware-m7/platform/cortex-m/sitl/fw_sitl.elf)
endif()
# A few hundred steps with updates and two evaluations over the real UART link: protocol
# counters, zero heap requests, finite statistics, and the fetched policy's actions against the
# target's (1e-4 relative); `ccge sitl` exits non-zero on any failed check.
# The smoke run also sends garbage and three damaged Steps first (counted by kind, none acted
# on); sitl_host_gone goes silent after 40 steps and requires the target's host-gone exit (20).
add_test(NAME sitl_smoke
  COMMAND ccge sitl --firmware ${_sitl_image} --skip-if-missing --steps 300 --eval-every 150
          --eval-episodes 2 --learning-starts 100 --seed 1 --timeout 120 --inject-bad-frames --overwrite
          --out ${CMAKE_CURRENT_BINARY_DIR}/sitl-smoke)
add_test(NAME sitl_host_gone
  COMMAND ccge sitl --firmware ${_sitl_image} --skip-if-missing --steps 40 --eval-every 0
          --learning-starts 100 --abandon --target-timeout 3 --timeout 60 --overwrite
          --out ${CMAKE_CURRENT_BINARY_DIR}/sitl-host-gone)
# The same image learning QuadX-Waypoints (the Hello names the task; the target flies that
# task's oracle).
add_test(NAME sitl_waypoints_smoke
  COMMAND ccge sitl --task waypoints --firmware ${_sitl_image} --skip-if-missing --steps 300
          --eval-every 150 --eval-episodes 1 --learning-starts 100 --seed 1 --timeout 120
          --overwrite --out ${CMAKE_CURRENT_BINARY_DIR}/sitl-waypoints-smoke)
# The in-process reference (--target host: no image needed) writes a run, with two of `ccge
# train`'s learner flags (sitl_run_files finds them in its summary.json); a second `ccge sitl`
# into the same directory is refused without --overwrite; a bad learner flag is refused by
# name; `ccge eval` flies the policy it fetched (the image's width, not a trained size).
add_test(NAME sitl_host_reference
  COMMAND ccge sitl --target host --steps 2000 --eval-every 1000 --eval-episodes 1
          --learning-starts 100 --seed 1 --lambda 0.2 --critic-lr 0.0003 --overwrite
          --out ${CMAKE_CURRENT_BINARY_DIR}/sitl-host-ref)
set_tests_properties(sitl_host_reference PROPERTIES FIXTURES_SETUP sitl_run_dir
  PASS_REGULAR_EXPRESSION "ccge sitl: PASS")
add_test(NAME sitl_refuses_a_run_directory
  COMMAND ccge sitl --target host --steps 200 --out ${CMAKE_CURRENT_BINARY_DIR}/sitl-host-ref)
set_tests_properties(sitl_refuses_a_run_directory PROPERTIES FIXTURES_REQUIRED sitl_run_dir
  PASS_REGULAR_EXPRESSION "already holds a run \\(summary.json\\)")
add_test(NAME sitl_refuses_a_bad_learner_flag
  COMMAND ccge sitl --target host --steps 200 --lambda "" --out ${CMAKE_CURRENT_BINARY_DIR}/sitl-bad-flag)
set_tests_properties(sitl_refuses_a_bad_learner_flag PROPERTIES
  PASS_REGULAR_EXPRESSION "--lambda '': a number is required")
add_test(NAME sitl_policy_evaluates
  COMMAND ccge eval --task hover --policy ${CMAKE_CURRENT_BINARY_DIR}/sitl-host-ref --episodes 2)
set_tests_properties(sitl_policy_evaluates PROPERTIES FIXTURES_REQUIRED sitl_run_dir
  PASS_REGULAR_EXPRESSION "policy.bin \\(hover, hidden 32\\), 2 evaluation episodes")
# QuadX-Waypoints in process with no learner flag: ccge train --task waypoints's defaults
# (sitl_waypoints_run_files checks its lambda and task); ccge eval flies its policy on Waypoints.
add_test(NAME sitl_waypoints_host
  COMMAND ccge sitl --task waypoints --target host --steps 1000 --eval-every 500
          --eval-episodes 1 --learning-starts 100 --seed 1 --overwrite
          --out ${CMAKE_CURRENT_BINARY_DIR}/sitl-waypoints-host)
set_tests_properties(sitl_waypoints_host PROPERTIES FIXTURES_SETUP sitl_waypoints_run_dir
  PASS_REGULAR_EXPRESSION "ccge sitl: PASS")
add_test(NAME sitl_waypoints_policy_evaluates
  COMMAND ccge eval --task waypoints --policy ${CMAKE_CURRENT_BINARY_DIR}/sitl-waypoints-host
          --episodes 2)
set_tests_properties(sitl_waypoints_policy_evaluates PROPERTIES
  FIXTURES_REQUIRED sitl_waypoints_run_dir
  PASS_REGULAR_EXPRESSION "policy.bin \\(waypoints, hidden 32\\), 2 evaluation episodes")
# Its run directory is ccge train's (the Waypoints run's headers), and plot_learning.py draws it.
if(CCGE_SYSTEM_PYTHON)
  add_test(NAME sitl_run_files
    COMMAND ${CCGE_SYSTEM_PYTHON} ${PROJECT_SOURCE_DIR}/scripts/test_sitl_run_files.py
            ${CMAKE_CURRENT_BINARY_DIR}/sitl-host-ref ${_train_dir}/waypoints)
  set_tests_properties(sitl_run_files PROPERTIES FIXTURES_REQUIRED "sitl_run_dir;ccge_train_runs"
    PASS_REGULAR_EXPRESSION "sitl run files: PASS")
  add_test(NAME sitl_waypoints_run_files
    COMMAND ${CCGE_SYSTEM_PYTHON} ${PROJECT_SOURCE_DIR}/scripts/test_sitl_run_files.py
            ${CMAKE_CURRENT_BINARY_DIR}/sitl-waypoints-host ${_train_dir}/waypoints
            --task waypoints --lambda 0.03 --critic-lr 0.0004)
  set_tests_properties(sitl_waypoints_run_files PROPERTIES
    FIXTURES_REQUIRED "sitl_waypoints_run_dir;ccge_train_runs"
    PASS_REGULAR_EXPRESSION "sitl run files: PASS")
endif()
set_tests_properties(sitl_smoke sitl_host_gone sitl_waypoints_smoke PROPERTIES
  SKIP_RETURN_CODE 77 TIMEOUT 900
  LABELS sitl PASS_REGULAR_EXPRESSION "ccge sitl: PASS" SKIP_REGULAR_EXPRESSION "ccge sitl: SKIPPED")
