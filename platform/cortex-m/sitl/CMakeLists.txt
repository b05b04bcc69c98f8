# The SITL images: the learning flight controller in the loop with the host's simulator
# (fw_sitl, run by the host's `ccge sitl` and the SITL smoke test), and the interrupt-level
# hand-over test (fw_sitl_handover, run by ctest under QEMU). Both link with sitl.ld, the
# STM32H743 memory model whose 512 KB learner region refuses a learner that does not fit.

set(_sitl_ld ${CMAKE_CURRENT_SOURCE_DIR}/sitl.ld)
if(CCGE_QEMU_MACHINE STREQUAL "mps2-an500")
  set(_sitl_cpu 7)
elseif(CCGE_QEMU_MACHINE STREQUAL "mps2-an386")
  set(_sitl_cpu 4)
else()
  set(_sitl_cpu 0)
endif()

# ccge_add_sitl_firmware(<name> SOURCES <files...> [TEST]): as ccge_add_firmware (../CMakeLists.txt),
# with sitl.ld instead of mps2.ld.
function(ccge_add_sitl_firmware name)
  cmake_parse_arguments(PARSE_ARGV 1 FW "TEST" "" "SOURCES")
  add_executable(${name} ${FW_SOURCES})
  set_target_properties(${name} PROPERTIES SUFFIX .elf LINK_DEPENDS ${_sitl_ld})
  target_link_libraries(${name} PRIVATE
    "$<LINK_LIBRARY:WHOLE_ARCHIVE,ccge_fw_platform>" ccge::core)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE CCGE_SITL_CPU=${_sitl_cpu})
  target_link_options(${name} PRIVATE
    -T${_sitl_ld} "LINKER:-Map=$<TARGET_FILE_DIR:${name}>/${name}.map")
  ccge_target_warnings(${name})
  add_custom_command(TARGET ${name} POST_BUILD
    COMMAND ${CMAKE_COMMAND} -DSIZE=${CMAKE_SIZE} -DELF=$<TARGET_FILE:${name}>
            -DOUT=$<TARGET_FILE_DIR:${name}>/${name}.size.txt
            -P ${PROJECT_SOURCE_DIR}/platform/cortex-m/cmake/ccge_fw_size.cmake
    VERBATIM)
  if(FW_TEST)
    add_test(NAME ${name} COMMAND ${name})
    set_tests_properties(${name} PROPERTIES TIMEOUT 300)
  endif()
endfunction()

# The SITL image (not a ctest of its own here: it needs the host on its UART; the host build's
# sitl_smoke test runs it).
ccge_add_sitl_firmware(fw_sitl SOURCES fw_sitl.cpp)

# Interrupt-level hand-over: a timer at an odd, varying period runs the control step over and
# over while the main loop updates; no transition torn, lost uncounted, or taken twice.
ccge_add_sitl_firmware(fw_sitl_handover SOURCES fw_sitl_handover.cpp TEST)
