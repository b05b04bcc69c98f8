# ccge_define_fw_platform(<platform dir> [GLOBAL]): the target ccge::fw_platform, for firmware
# projects that use ccge as a package (find_package(ccge), add_subdirectory, FetchContent).
# <platform dir> holds startup.c, semihosting.c, instr_count.c, mps2.ld and include/ccge_fw/.
#
# An INTERFACE target whose sources are compiled into each executable that links it: the
# QEMU mps2 (AN500 Cortex-M7, AN386 Cortex-M4) startup and vector table, the newlib hooks
# (no heap), fault reporting, the semihosting console and exit code, and SysTick instruction
# counting, linked with mps2.ld. Compiled as part of the executable, these definitions win
# over libc's and libnosys' without whole-archive linking. The semihosting calls halt a board
# without a debugger attached: this platform is for QEMU and test images; a product brings
# its own startup and linker script and needs only ccge::core.
function(ccge_define_fw_platform platform_dir)
  if(TARGET ccge::fw_platform)
    return()
  endif()
  if(ARGN STREQUAL "GLOBAL")
    add_library(ccge::fw_platform INTERFACE IMPORTED GLOBAL)
  else()
    add_library(ccge::fw_platform INTERFACE IMPORTED)
  endif()
  target_sources(ccge::fw_platform INTERFACE
    ${platform_dir}/startup.c ${platform_dir}/semihosting.c ${platform_dir}/instr_count.c)
  target_include_directories(ccge::fw_platform INTERFACE ${platform_dir}/include)
  target_link_options(ccge::fw_platform INTERFACE -T${platform_dir}/mps2.ld)
  set_property(TARGET ccge::fw_platform PROPERTY INTERFACE_LINK_DEPENDS ${platform_dir}/mps2.ld)
endfunction()
