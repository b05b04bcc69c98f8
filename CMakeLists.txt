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

enable_testing()

add_subdirectory(core)

if(CMAKE_SYSTEM_NAME STREQUAL "Generic")
  add_subdirectory(platform/cortex-m)
else()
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
  add_subdirectory(tests)
  if(CCGE_BUILD_BENCHMARKS)
    add_subdirectory(benchmarks)
  endif()
endif()
