# Firmware tests, run under QEMU by ctest (see ccge_add_firmware in ../CMakeLists.txt).
# A firmware test passes when main() returns 0 (or, with EXPECT_EXIT, the given status).

# Harness self-tests.
ccge_add_firmware(fw_smoke SOURCES fw_smoke.cpp TEST)
ccge_add_firmware(fw_exit_code SOURCES fw_exit_code.c TEST)
set_tests_properties(fw_exit_code PROPERTIES WILL_FAIL TRUE)
ccge_add_firmware(fw_instr_count SOURCES fw_instr_count.c TEST)
ccge_add_firmware(fw_no_heap SOURCES fw_no_heap.cpp TEST)
ccge_add_firmware(fw_assert SOURCES fw_assert.cpp EXPECT_EXIT 100)  # CCGE_FW_EXIT_ASSERT
ccge_add_firmware(fw_fault_udf SOURCES fw_fault.c EXPECT_EXIT 105)  # CCGE_FW_EXIT_USAGEFAULT
target_compile_definitions(fw_fault_udf PRIVATE FW_FAULT=1)
ccge_add_firmware(fw_fault_div0 SOURCES fw_fault.c EXPECT_EXIT 105)
target_compile_definitions(fw_fault_div0 PRIVATE FW_FAULT=2)
ccge_add_firmware(fw_abort SOURCES fw_fault.c EXPECT_EXIT 107)      # CCGE_FW_EXIT_ABORT
target_compile_definitions(fw_abort PRIVATE FW_FAULT=3)

# Core library tests (ccge::core on the target) go below, e.g.
#   ccge_add_firmware(fw_core_mlp SOURCES fw_core_mlp.cpp TEST LINK ccge::core)

# --- Core on the target ---------------------------------------------------------------
# Golden test: the host runs golden/mlp_golden_case.hpp (built with the host compiler at build
# time) and writes the expected values; the firmware runs the same case and compares.
find_program(CCGE_HOST_CXX NAMES g++ c++ REQUIRED DOC "host C++ compiler for the golden values")
get_target_property(_eigen_include Eigen3::Eigen INTERFACE_INCLUDE_DIRECTORIES)
set(_golden_dir ${CMAKE_CURRENT_SOURCE_DIR}/../golden)
file(GLOB_RECURSE _core_headers CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/core/include/*.hpp)
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/golden_values.hpp
  COMMAND ${CCGE_HOST_CXX} -std=c++20 -O2 -Wno-aggressive-loop-optimizations
          -I${PROJECT_SOURCE_DIR}/core/include
          -isystem ${_eigen_include} ${_golden_dir}/gen_golden.cpp
          -o ${CMAKE_CURRENT_BINARY_DIR}/gen_golden_host
  COMMAND ${CMAKE_CURRENT_BINARY_DIR}/gen_golden_host ${CMAKE_CURRENT_BINARY_DIR}/golden_values.hpp
  DEPENDS ${_golden_dir}/gen_golden.cpp ${_golden_dir}/mlp_golden_case.hpp ${_core_headers}
  COMMENT "Computing golden values on the host"
  VERBATIM)

ccge_add_firmware(fw_mlp_golden
  SOURCES ${_golden_dir}/fw_mlp_golden.cpp ${CMAKE_CURRENT_BINARY_DIR}/golden_values.hpp
  TEST LINK ccge::core)
target_include_directories(fw_mlp_golden PRIVATE ${_golden_dir} ${CMAKE_CURRENT_BINARY_DIR})

# Firmware benchmark (instruction counts per multiply-accumulate); registered as a test so
# that it keeps running, and its output is the figure docs/firmware.md quotes.
ccge_add_firmware(fw_bench_mlp SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/../bench/fw_bench_mlp.cpp
  TEST LINK ccge::core)

# The two-column kernels of ccge/nn/kernels/cortex_m.hpp and rl::critic_decision's Cortex-M
# path against batch-1 passes and scalar references (tails included), with the instruction
# counts of the passes that docs/firmware.md's guard section quotes.
ccge_add_firmware(fw_matvec2 SOURCES fw_matvec2.cpp TEST LINK ccge::core)

# Inference-only image: its size is the figure docs/firmware.md gives for a policy.
ccge_add_firmware(fw_policy SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/../examples/fw_policy.cpp
  TEST LINK ccge::core)

# Eigen heap use traps on the target as well (UsageFault from the trap instruction).
ccge_add_firmware(fw_eigen_no_malloc SOURCES fw_eigen_no_malloc.cpp EXPECT_EXIT 105
  LINK ccge::core)

# The replay store compiles and behaves on the target (kilobyte-sized ring).
ccge_add_firmware(fw_replay SOURCES fw_replay.cpp TEST LINK ccge::core)

# The SAC/CCGE learner and training loop build and run on the target (Pendulum, 16 units).
ccge_add_firmware(fw_learner SOURCES fw_learner.cpp TEST LINK ccge::core)
target_include_directories(fw_learner PRIVATE ${PROJECT_SOURCE_DIR}/sim/include)

# A policy exported as a C++ header by the writer `ccge train` uses
# (platform/host/include/ccge_host/policy_export.hpp, header-only): the host writes a
# deterministic actor with probe outputs at build time; the firmware compiles the header in
# and checks its forward pass against the host's.
set(_examples_dir ${CMAKE_CURRENT_SOURCE_DIR}/../examples)
set(_policy_export ${PROJECT_SOURCE_DIR}/platform/host/include/ccge_host/policy_export.hpp)
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/exported_policy.hpp
  COMMAND ${CCGE_HOST_CXX} -std=c++20 -O2 -Wno-aggressive-loop-optimizations
          -I${PROJECT_SOURCE_DIR}/core/include -I${PROJECT_SOURCE_DIR}/platform/host/include
          -isystem ${_eigen_include} ${_examples_dir}/gen_exported_policy.cpp
          -o ${CMAKE_CURRENT_BINARY_DIR}/gen_exported_policy_host
  COMMAND ${CMAKE_CURRENT_BINARY_DIR}/gen_exported_policy_host
          ${CMAKE_CURRENT_BINARY_DIR}/exported_policy.hpp
  DEPENDS ${_examples_dir}/gen_exported_policy.cpp ${_policy_export} ${_core_headers}
  COMMENT "Exporting a deterministic policy header on the host"
  VERBATIM)
ccge_add_firmware(fw_exported_policy
  SOURCES ${_examples_dir}/fw_exported_policy.cpp ${CMAKE_CURRENT_BINARY_DIR}/exported_policy.hpp
  TEST LINK ccge::core)
target_include_directories(fw_exported_policy PRIVATE ${CMAKE_CURRENT_BINARY_DIR})

# The two-core runtime's SPSC queue and parameter snapshot build (32-bit atomics only) and
# behave on the target, single-threaded.
ccge_add_firmware(fw_runtime SOURCES fw_runtime.cpp TEST LINK ccge::core)

# The deployed guard (ccge/rl/guard.hpp) from a header written by the writer `ccge train`
# uses (platform/host/include/ccge_host/guard_export.hpp): the host generates a deterministic
# learner's guard with probes at build time, at hidden 128 (the Waypoints default) and 64 (a
# size that fits 256 KB of RAM); the firmware flies the probes, matches the host's actions and
# decisions, and prints the instruction counts of a guarded and a plain policy step.
set(_guard_export ${PROJECT_SOURCE_DIR}/platform/host/include/ccge_host/guard_export.hpp)
set(_guard_headers ${CMAKE_CURRENT_BINARY_DIR}/guard_h128/exported_guard.hpp
                   ${CMAKE_CURRENT_BINARY_DIR}/guard_h64/exported_guard.hpp)
add_custom_command(
  OUTPUT ${_guard_headers}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_CURRENT_BINARY_DIR}/guard_h128
          ${CMAKE_CURRENT_BINARY_DIR}/guard_h64
  COMMAND ${CCGE_HOST_CXX} -std=c++20 -O2 -Wno-aggressive-loop-optimizations
          -I${PROJECT_SOURCE_DIR}/core/include -I${PROJECT_SOURCE_DIR}/platform/host/include
          -isystem ${_eigen_include} ${_examples_dir}/gen_guard.cpp
          -o ${CMAKE_CURRENT_BINARY_DIR}/gen_guard_host
  COMMAND ${CMAKE_CURRENT_BINARY_DIR}/gen_guard_host ${_guard_headers}
  DEPENDS ${_examples_dir}/gen_guard.cpp ${_guard_export} ${_policy_export} ${_core_headers}
  COMMENT "Exporting a deterministic learner's guard headers on the host"
  VERBATIM)
foreach(_hidden 128 64)
  set(_name fw_guard_h${_hidden})
  if(_hidden EQUAL 128)
    set(_name fw_guard)
  endif()
  ccge_add_firmware(${_name}
    SOURCES ${_examples_dir}/fw_guard.cpp ${CMAKE_CURRENT_BINARY_DIR}/guard_h${_hidden}/exported_guard.hpp
    TEST LINK ccge::core)
  target_include_directories(${_name} PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/guard_h${_hidden})
endforeach()

# Into someone else's firmware: examples/firmware-project, its own CMake project, built against
# ccge as an installed package (cmake --install to a scratch prefix, find_package(ccge), the
# installed toolchain file) and as a subdirectory, with a policy header and a guard header
# generated above, and run under QEMU.
get_filename_component(_toolchain_name ${CMAKE_TOOLCHAIN_FILE} NAME)
foreach(_mode install subdirectory)
  add_test(NAME fw_firmware_project_${_mode}
    COMMAND ${CMAKE_COMMAND} -DMODE=${_mode} -DCCGE_SOURCE_DIR=${PROJECT_SOURCE_DIR}
            -DCCGE_BUILD_DIR=${PROJECT_BINARY_DIR}
            -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/firmware_project_${_mode}
            -DTOOLCHAIN_NAME=${_toolchain_name} -DGENERATOR=${CMAKE_GENERATOR}
            -DPOLICY_HEADER=${CMAKE_CURRENT_BINARY_DIR}/exported_policy.hpp
            -DGUARD_HEADER=${CMAKE_CURRENT_BINARY_DIR}/guard_h64/exported_guard.hpp
            -P ${_examples_dir}/run_firmware_project.cmake)
  set_tests_properties(fw_firmware_project_${_mode} PROPERTIES TIMEOUT 600)
endforeach()
