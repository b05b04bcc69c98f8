# An out-of-tree firmware project that uses ccge as a package: the trained policy and its guard
# come in as the headers `ccge export` writes (exported/policy.hpp, exported/guard.hpp), the
# networks and the guard from ccge::core, and, for QEMU's mps2 boards, the startup, console and
# linker script from ccge::fw_platform. README.md says how to build and run it.
cmake_minimum_required(VERSION 3.25)
project(ccge_firmware_example LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)

set(CCGE_EXPORTED_DIR "${CMAKE_CURRENT_SOURCE_DIR}/exported" CACHE PATH
    "Directory with policy.hpp and guard.hpp from ccge export")
set(CCGE_SOURCE_DIR "" CACHE PATH
    "A ccge source tree to build with add_subdirectory (empty: find_package(ccge))")

if(CCGE_SOURCE_DIR)
  add_subdirectory(${CCGE_SOURCE_DIR} ${CMAKE_BINARY_DIR}/ccge EXCLUDE_FROM_ALL)
else()
  find_package(ccge 0.1 REQUIRED)
endif()

foreach(header policy.hpp guard.hpp)
  if(NOT EXISTS ${CCGE_EXPORTED_DIR}/${header})
    message(FATAL_ERROR "${CCGE_EXPORTED_DIR}/${header} is missing: put the headers `ccge export` "
                        "writes there, or point CCGE_EXPORTED_DIR at them")
  endif()
endforeach()

add_executable(flight src/flight.cpp)
set_target_properties(flight PROPERTIES SUFFIX .elf)
target_include_directories(flight PRIVATE ${CCGE_EXPORTED_DIR})
target_link_libraries(flight PRIVATE ccge::core ccge::fw_platform)
target_compile_options(flight PRIVATE -Wall -Wextra -Wdouble-promotion -Werror)

# Runs the image under QEMU (the toolchain file's CMAKE_CROSSCOMPILING_EMULATOR); main()'s
# return value is the test's exit status.
enable_testing()
add_test(NAME flight COMMAND flight)
set_tests_properties(flight PROPERTIES TIMEOUT 60)
