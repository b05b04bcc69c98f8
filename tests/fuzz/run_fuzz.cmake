# Runs a libFuzzer target for ctest (tests/fuzz/CMakeLists.txt):
#   cmake -DMODE=regression -DFUZZER=<binary> -DNAME=<name> -DSOURCE_DIR=<tests/fuzz>
#         [-DEXTRA=<file;...>] -P run_fuzz.cmake
#     every committed input once: corpus/<name>/*, regressions/<name>/* and the EXTRA files;
#   cmake -DMODE=fuzz -DFUZZER=<binary> -DNAME=<name> -DSOURCE_DIR=<tests/fuzz>
#         -DWORK_DIR=<dir> -DTIME=<seconds> -DSEED=<n> -P run_fuzz.cmake
#     a bounded fuzzing run from a fresh copy of those inputs in WORK_DIR (the tree is never
#     written), with a fixed seed; a failing input is written under WORK_DIR/artifacts/.
#   cmake -DMODE=seeds -DGENERATOR=<make_fuzz_seeds> -DSOURCE_DIR=<tests/fuzz>
#         -DWORK_DIR=<dir> -P run_fuzz.cmake
#     the seed generator's output must equal the committed corpora.
cmake_minimum_required(VERSION 3.25)

set(_limits -rss_limit_mb=2048 -timeout=25)

if(MODE STREQUAL "regression")
  file(GLOB _inputs LIST_DIRECTORIES false ${SOURCE_DIR}/corpus/${NAME}/*
       ${SOURCE_DIR}/regressions/${NAME}/*)
  list(APPEND _inputs ${EXTRA})
  list(LENGTH _inputs _count)
  if(_count EQUAL 0)
    message(FATAL_ERROR "${NAME}: no committed inputs under ${SOURCE_DIR}/corpus/${NAME}")
  endif()
  execute_process(COMMAND ${FUZZER} ${_limits} ${_inputs} RESULT_VARIABLE _rc)
  if(NOT _rc EQUAL 0)
    message(FATAL_ERROR
      "${NAME}: a committed input fails (exit ${_rc}): the file of the last \"Running:\" line "
      "above. It passed when it was committed, so a loader regressed: fix the loader (the "
      "input stays in the tree).")
  endif()
  message(STATUS "${NAME}: ${_count} committed inputs pass")

elseif(MODE STREQUAL "fuzz")
  set(_corpus ${WORK_DIR}/corpus)
  set(_artifacts ${WORK_DIR}/artifacts)
  file(REMOVE_RECURSE ${WORK_DIR})
  file(MAKE_DIRECTORY ${_corpus} ${_artifacts})
  foreach(_dir corpus regressions)
    if(IS_DIRECTORY ${SOURCE_DIR}/${_dir}/${NAME})
      file(COPY ${SOURCE_DIR}/${_dir}/${NAME}/ DESTINATION ${_corpus})
    endif()
  endforeach()
  execute_process(
    COMMAND ${FUZZER} ${_limits} -max_total_time=${TIME} -seed=${SEED} -use_value_profile=1
            -print_final_stats=1 -artifact_prefix=${_artifacts}/ ${_corpus}
    RESULT_VARIABLE _rc)
  if(NOT _rc EQUAL 0)
    file(GLOB _found ${_artifacts}/*)
    list(JOIN _found "\n    " _found)
    message(FATAL_ERROR
      "${NAME}: fuzzing found an input that fails (exit ${_rc}); it was written to\n"
      "    ${_found}\n"
      "Reproduce it with `${FUZZER} <file>`, fix the loader, and add the file to "
      "tests/fuzz/regressions/${NAME}/ (named for what it breaks) with the fix: the "
      "regression test then runs it on every build.")
  endif()

elseif(MODE STREQUAL "seeds")
  file(REMOVE_RECURSE ${WORK_DIR})
  execute_process(COMMAND ${GENERATOR} ${WORK_DIR} RESULT_VARIABLE _rc)
  if(NOT _rc EQUAL 0)
    message(FATAL_ERROR "make_fuzz_seeds failed (exit ${_rc})")
  endif()
  file(GLOB_RECURSE _generated RELATIVE ${WORK_DIR} ${WORK_DIR}/*)
  set(_stale)
  foreach(_f IN LISTS _generated)
    execute_process(COMMAND ${CMAKE_COMMAND} -E compare_files ${WORK_DIR}/${_f}
                            ${SOURCE_DIR}/corpus/${_f} RESULT_VARIABLE _differs)
    if(NOT _differs EQUAL 0)
      list(APPEND _stale ${_f})
    endif()
  endforeach()
  if(_stale)
    list(JOIN _stale "\n    " _stale)
    message(FATAL_ERROR
      "the committed fuzz seeds are not what make_fuzz_seeds writes now (a format changed?):\n"
      "    ${_stale}\n"
      "Regenerate them with `cmake --build build/fuzz --target fuzz_seeds` and commit "
      "tests/fuzz/corpus/, so that the seeds stay valid inputs.")
  endif()
  list(LENGTH _generated _count)
  message(STATUS "fuzz seeds: ${_count} committed seeds are current")

else()
  message(FATAL_ERROR "run_fuzz.cmake: MODE must be regression, fuzz or seeds")
endif()
