# Test driver for ccge_add_firmware(... EXPECT_EXIT <code>):
#   cmake -DEXPECT=<code> -P ccge_fw_expect_exit.cmake -- <emulator args...> <firmware.elf>
# Passes iff the command exits with exactly <code> (ctest's WILL_FAIL accepts any failure).
set(cmd)
set(seen_separator FALSE)
math(EXPR last "${CMAKE_ARGC} - 1")
foreach(i RANGE ${last})
  if(seen_separator)
    list(APPEND cmd "${CMAKE_ARGV${i}}")
  elseif(CMAKE_ARGV${i} STREQUAL "--")
    set(seen_separator TRUE)
  endif()
endforeach()
execute_process(COMMAND ${cmd} RESULT_VARIABLE rc)
if(NOT rc STREQUAL "${EXPECT}")
  message(FATAL_ERROR "exit status ${rc}, expected ${EXPECT}")
endif()
message(STATUS "exit status ${rc} as expected")
