cmake_minimum_required(VERSION 3.25)
project(ccge VERSION 0.1.0 LANGUAGES C CXX ASM)

# ccge: Critic Confidence Guided Exploration on hardware-sized budgets.
# One source tree, two kinds of build:
#   host builds (presets release, release-native, debug, asan): core, sim, platform/host,
#     tests, benchmarks;
#   Cortex-M builds (presets cortex-m7, cortex-m4, toolchain files in cmake/): core and
#     platform/cortex-m firmware, whose tests run under qemu-system-arm via ctest.

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(CCGE_WERROR "Treat warnings as errors" OFF)
option(CCGE_NATIVE "Host builds: compile with -march=native (not portable)" OFF)
option(CCGE_SANITIZE "Host builds: AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(CCGE_BUILD_BENCHMARKS "Host builds: build the Google Benchmark programs" ON)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(CcgeWarnings)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)

include(GNUInstallDirs)
option(CCGE_INSTALL "Install the core's headers and the ccge CMake package" ${PROJECT_IS_TOP_LEVEL})

add_subdirectory(core)

# The CMake package (find_package(ccge); docs/firmware.md, "Into your own firmware"):
# ccge::core with the core's headers, the QEMU mps2 platform's sources and linker script
# (ccge::fw_platform when cross-compiling for ARM) and the Cortex-M toolchain files.
if(CCGE_INSTALL)
  include(CMakePackageConfigHelpers)
  set(CCGE_INSTALL_CMAKEDIR ${CMAKE_INSTALL_DATADIR}/cmake/ccge)
  set(CCGE_INSTALL_PLATFORMDIR ${CMAKE_INSTALL_DATADIR}/ccge/mps2)
  set(CCGE_INSTALL_TOOLCHAINDIR ${CMAKE_INSTALL_DATADIR}/ccge/cmake)
  install(EXPORT ccgeTargets NAMESPACE ccge:: DESTINATION ${CCGE_INSTALL_CMAKEDIR})
  configure_package_config_file(cmake/ccgeConfig.cmake.in
    ${CMAKE_CURRENT_BINARY_DIR}/ccgeConfig.cmake
    INSTALL_DESTINATION ${CCGE_INSTALL_CMAKEDIR}
    PATH_VARS CCGE_INSTALL_PLATFORMDIR CCGE_INSTALL_TOOLCHAINDIR)
  write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/ccgeConfigVersion.cmake
    COMPATIBILITY SameMinorVersion ARCH_INDEPENDENT)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/ccgeConfig.cmake
                ${CMAKE_CURRENT_BINARY_DIR}/ccgeConfigVersion.cmake cmake/ccgeFwPlatform.cmake
          DESTINATION ${CCGE_INSTALL_CMAKEDIR})
  install(FILES platform/cortex-m/startup.c platform/cortex-m/semihosting.c
                platform/cortex-m/instr_count.c platform/cortex-m/mps2.ld
          DESTINATION ${CCGE_INSTALL_PLATFORMDIR})
  install(DIRECTORY platform/cortex-m/include/ DESTINATION ${CCGE_INSTALL_PLATFORMDIR}/include)
  install(FILES cmake/toolchain-cortex-m7.cmake cmake/toolchain-cortex-m4.cmake
                cmake/cortex-m-common.cmake
          DESTINATION ${CCGE_INSTALL_TOOLCHAINDIR})
endif()

# Inside another project (add_subdirectory, FetchContent): the core and, for ARM, the mps2
# platform target; none of our tools, tests or benchmarks.
if(NOT PROJECT_IS_TOP_LEVEL)
  if(CMAKE_SYSTEM_PROCESSOR MATCHES "^arm")
    include(ccgeFwPlatform)
    ccge_define_fw_platform(${CMAKE_CURRENT_SOURCE_DIR}/platform/cortex-m GLOBAL)
  endif()
  return()
endif()

enable_testing()

if(CMAKE_SYSTEM_NAME STREQUAL "Generic")
  add_subdirectory(platform/cortex-m)
else()
  # The fuzz preset: only the libFuzzer targets and what they need (tests/fuzz, clang).
  option(CCGE_FUZZ "Host builds: only the libFuzzer targets (tests/fuzz; the fuzz preset)" OFF)
  if(CCGE_FUZZ)
    add_subdirectory(tests/fuzz)
    return()
  endif()
  if(CCGE_NATIVE)
    add_compile_options(-march=native)
    # GCC 12 false positives in its own avx512fintrin.h (_mm512_undefined_*, GCC PR105593),
    # reached through Eigen's AVX-512 kernels.
    add_compile_options(-Wno-maybe-uninitialized -Wno-uninitialized)
  endif()
  if(CCGE_SANITIZE)
    add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
    add_link_options(-fsanitize=address,undefined)
  endif()
  add_subdirectory(sim)
  add_subdirectory(platform/host)
  # Before the tests: Ninja starts the edges declared first, and bench_learner.cpp is the
  # longest translation unit; started last it would leave the other cores idle at the end.
  if(CCGE_BUILD_BENCHMARKS)
    add_subdirectory(benchmarks)
  endif()
  add_subdirectory(tests)
endif()
