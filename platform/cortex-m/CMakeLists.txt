# Cortex-M firmware platform for the QEMU mps2 boards (an500 = M7, an386 = M4):
# startup + vector table, semihosting console/exit, SysTick instruction counting, and
# ccge_add_firmware() to build and register firmware tests (run under QEMU by ctest).

add_library(ccge_fw_platform STATIC startup.c semihosting.c instr_count.c)
target_include_directories(ccge_fw_platform PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
set_target_properties(ccge_fw_platform PROPERTIES C_STANDARD 11 C_STANDARD_REQUIRED ON
                                                  C_EXTENSIONS OFF)
ccge_target_warnings(ccge_fw_platform)

# The platform library must be linked whole-archive: nothing references the vector table,
# and its _sbrk/_exit/abort/__assert_func/_init must win over libc/libnosys (a plain archive
# member is only pulled in when a symbol is still undefined, which may be too late).
# CMake's Generic platform does not define the WHOLE_ARCHIVE link feature; GNU ld has it.
if(NOT CMAKE_LINK_LIBRARY_USING_WHOLE_ARCHIVE_SUPPORTED)
  set(CMAKE_LINK_LIBRARY_USING_WHOLE_ARCHIVE
      "LINKER:--whole-archive" "<LINK_ITEM>" "LINKER:--no-whole-archive")
  set(CMAKE_LINK_LIBRARY_USING_WHOLE_ARCHIVE_SUPPORTED TRUE)
endif()

# ccge_add_firmware(<name> SOURCES <files...> [TEST] [EXPECT_EXIT <code>] [LINK <libs...>])
#   Builds <name>.elf (target <name>) with mps2.ld and the platform library, writes
#   <name>.map and, after each build, <name>.size.txt (arm-none-eabi-size) next to it.
#   TEST: add_test(<name>); ctest runs it under QEMU via CMAKE_CROSSCOMPILING_EMULATOR and
#   the firmware's main() return value is the test's exit status. Timeout 120 s.
#   EXPECT_EXIT <code> (implies TEST): the test passes only if the exit status is <code>,
#   for tests of failure paths (assert, faults) that WILL_FAIL would pass on any failure.
#   Call it from platform/cortex-m or below (the WHOLE_ARCHIVE feature is defined here).
function(ccge_add_firmware name)
  cmake_parse_arguments(PARSE_ARGV 1 FW "TEST" "EXPECT_EXIT" "SOURCES;LINK")
  if(NOT FW_SOURCES)
    message(FATAL_ERROR "ccge_add_firmware(${name}): SOURCES is required")
  endif()
  if(FW_UNPARSED_ARGUMENTS)
    message(FATAL_ERROR "ccge_add_firmware(${name}): unknown arguments ${FW_UNPARSED_ARGUMENTS}")
  endif()
  set(ld_script ${CMAKE_CURRENT_FUNCTION_LIST_DIR}/mps2.ld)

  add_executable(${name} ${FW_SOURCES})
  set_target_properties(${name} PROPERTIES
    SUFFIX .elf
    C_STANDARD 11 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF
    LINK_DEPENDS ${ld_script})
  target_link_libraries(${name} PRIVATE
    "$<LINK_LIBRARY:WHOLE_ARCHIVE,ccge_fw_platform>" ${FW_LINK})
  target_link_options(${name} PRIVATE
    -T${ld_script} "LINKER:-Map=$<TARGET_FILE_DIR:${name}>/${name}.map")
  ccge_target_warnings(${name})

  add_custom_command(TARGET ${name} POST_BUILD
    COMMAND ${CMAKE_COMMAND} -DSIZE=${CMAKE_SIZE} -DELF=$<TARGET_FILE:${name}>
            -DOUT=$<TARGET_FILE_DIR:${name}>/${name}.size.txt
            -P ${CMAKE_CURRENT_FUNCTION_LIST_DIR}/cmake/ccge_fw_size.cmake
    VERBATIM)

  if(DEFINED FW_EXPECT_EXIT)
    # Not a target as COMMAND, so the emulator is spelled out here.
    add_test(NAME ${name}
      COMMAND ${CMAKE_COMMAND} -DEXPECT=${FW_EXPECT_EXIT}
              -P ${CMAKE_CURRENT_FUNCTION_LIST_DIR}/cmake/ccge_fw_expect_exit.cmake
              -- ${CMAKE_CROSSCOMPILING_EMULATOR} $<TARGET_FILE:${name}>)
  elseif(FW_TEST)
    add_test(NAME ${name} COMMAND ${name})
  endif()
  if(FW_TEST OR DEFINED FW_EXPECT_EXIT)
    set_tests_properties(${name} PROPERTIES TIMEOUT 120)
  endif()
endfunction()

# Firmware tests; the core tests are added to tests/CMakeLists.txt as well.
add_subdirectory(tests)
# The SITL images (the learner in the loop with the host's simulator) and their tests.
add_subdirectory(sitl)
