# libFuzzer targets for everything that parses bytes from outside (docs/testing.md,
# "Fuzzing"), built with clang under AddressSanitizer and UndefinedBehaviorSanitizer when
# CCGE_FUZZ is ON (the fuzz preset, which builds nothing else). Per target N, two ctests:
#   fuzz_N_regression  every committed input once (corpus/N/, regressions/N/)
#   fuzz_N             CCGE_FUZZ_TIME seconds of fuzzing from a copy of them, fixed seed
# and fuzz_seeds_current checks that corpus/ is what make_fuzz_seeds writes.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "CCGE_FUZZ needs clang with libFuzzer (the fuzz preset: /usr/bin/clang++); "
                      "this is ${CMAKE_CXX_COMPILER_ID}")
endif()

set(CCGE_FUZZ_TIME 30 CACHE STRING "seconds each fuzz_<target> ctest fuzzes")
set(CCGE_FUZZ_SEED 1 CACHE STRING "libFuzzer -seed of the fuzz_<target> ctests")
set(CCGE_FUZZ_SANITIZERS "address,undefined" CACHE STRING
  "sanitizers the fuzz targets are built with, besides libFuzzer's coverage")

find_package(nlohmann_json 3.10 REQUIRED)

set(_fuzz_compile -fsanitize=fuzzer-no-link,${CCGE_FUZZ_SANITIZERS} -fno-sanitize-recover=all
                  -fno-omit-frame-pointer)

# The host tool's sources the host targets parse with (and the seed generator writes with).
set(_host_src ${PROJECT_SOURCE_DIR}/platform/host/src)
add_library(ccge_fuzz_host STATIC ${_host_src}/checkpoint.cpp ${_host_src}/run_settings.cpp
  ${_host_src}/run_files.cpp ${PROJECT_SOURCE_DIR}/platform/host/src/file_io.cpp)
target_include_directories(ccge_fuzz_host PUBLIC ${_host_src}
  ${PROJECT_SOURCE_DIR}/platform/host/include)
target_link_libraries(ccge_fuzz_host PUBLIC ccge::core nlohmann_json::nlohmann_json)
target_compile_options(ccge_fuzz_host PRIVATE ${_fuzz_compile} ${CCGE_WARNING_FLAGS})

# The small instantiations' learning, compiled once (fuzz_sizes.hpp).
add_library(ccge_fuzz_small STATIC fuzz_sizes.cpp)
target_include_directories(ccge_fuzz_small PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ccge_fuzz_small PUBLIC ccge::core)
target_compile_options(ccge_fuzz_small PRIVATE ${_fuzz_compile} ${CCGE_WARNING_FLAGS})

# ccge_add_fuzzer(<name> [HOST] [SMALL] [EXTRA <file>...]): fuzz_<name> from fuzz_<name>.cpp,
# with its two ctests; HOST links the host tool's sources, SMALL the small instantiations'
# learning; EXTRA inputs join its regression run.
function(ccge_add_fuzzer name)
  cmake_parse_arguments(PARSE_ARGV 1 F "HOST;SMALL" "" "EXTRA")
  set(target fuzz_${name})
  add_executable(${target} fuzz_${name}.cpp)
  target_include_directories(${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(${target} PRIVATE ccge::core)
  if(F_HOST)
    target_link_libraries(${target} PRIVATE ccge_fuzz_host)
  endif()
  if(F_SMALL)
    target_link_libraries(${target} PRIVATE ccge_fuzz_small)
  endif()
  target_compile_options(${target} PRIVATE ${_fuzz_compile} ${CCGE_WARNING_FLAGS})
  target_link_options(${target} PRIVATE -fsanitize=fuzzer,${CCGE_FUZZ_SANITIZERS})
  set(_args -DFUZZER=$<TARGET_FILE:${target}> -DNAME=${name}
            -DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR})
  add_test(NAME ${target}_regression
    COMMAND ${CMAKE_COMMAND} -DMODE=regression ${_args} "-DEXTRA=${F_EXTRA}"
            -P ${CMAKE_CURRENT_SOURCE_DIR}/run_fuzz.cmake)
  add_test(NAME ${target}
    COMMAND ${CMAKE_COMMAND} -DMODE=fuzz ${_args} -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/work/${name}
            -DTIME=${CCGE_FUZZ_TIME} -DSEED=${CCGE_FUZZ_SEED}
            -P ${CMAKE_CURRENT_SOURCE_DIR}/run_fuzz.cmake)
  math(EXPR _timeout "${CCGE_FUZZ_TIME} + 120")
  set_tests_properties(${target}_regression ${target} PROPERTIES LABELS fuzz)
  set_tests_properties(${target} PROPERTIES TIMEOUT ${_timeout} DEPENDS ${target}_regression)
endfunction()

ccge_add_fuzzer(network)
ccge_add_fuzzer(learner SMALL)
ccge_add_fuzzer(training_loop SMALL)
ccge_add_fuzzer(guard_file)
ccge_add_fuzzer(run_state HOST)
# The tool's own checkpoint at its own sizes (277 KB, so not in the fuzzing corpus).
ccge_add_fuzzer(checkpoint HOST
  EXTRA ${PROJECT_SOURCE_DIR}/tests/data/checkpoint-format-1/checkpoint.bin)
ccge_add_fuzzer(summary_json HOST)
# The link's frame decoder, where its headers are in the tree.
if(EXISTS ${PROJECT_SOURCE_DIR}/core/include/ccge/link/sitl_protocol.hpp)
  ccge_add_fuzzer(frame_decoder)
else()
  message(STATUS "fuzz: no ccge/link/sitl_protocol.hpp: fuzz_frame_decoder is not built")
endif()

# The seed corpora's generator: `--target fuzz_seeds` rewrites tests/fuzz/corpus/ from it;
# fuzz_seeds_current checks the committed seeds are its output.
add_executable(make_fuzz_seeds make_fuzz_seeds.cpp)
target_include_directories(make_fuzz_seeds PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(make_fuzz_seeds PRIVATE ccge_fuzz_host ccge_fuzz_small)
target_compile_options(make_fuzz_seeds PRIVATE ${_fuzz_compile} ${CCGE_WARNING_FLAGS})
target_link_options(make_fuzz_seeds PRIVATE -fsanitize=${CCGE_FUZZ_SANITIZERS})
add_custom_target(fuzz_seeds
  COMMAND make_fuzz_seeds ${CMAKE_CURRENT_SOURCE_DIR}/corpus
  COMMENT "writing the fuzz seed corpora under tests/fuzz/corpus/")
add_test(NAME fuzz_seeds_current
  COMMAND ${CMAKE_COMMAND} -DMODE=seeds -DGENERATOR=$<TARGET_FILE:make_fuzz_seeds>
          -DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR} -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/seeds
          -P ${CMAKE_CURRENT_SOURCE_DIR}/run_fuzz.cmake)
set_tests_properties(fuzz_seeds_current PROPERTIES LABELS fuzz)
