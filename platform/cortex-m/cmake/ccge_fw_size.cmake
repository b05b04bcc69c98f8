# Post-build step of ccge_add_firmware:
#   cmake -DSIZE=<arm-none-eabi-size> -DELF=<x.elf> -DOUT=<x.size.txt> -P ccge_fw_size.cmake
# Writes the Berkeley-format size table to OUT and prints a one-line flash/RAM summary.
execute_process(COMMAND "${SIZE}" "${ELF}" OUTPUT_FILE "${OUT}" RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "${SIZE} ${ELF} failed: ${rc}")
endif()
file(STRINGS "${OUT}" lines)
list(GET lines 1 row)
string(REGEX MATCH "^[ \t]*([0-9]+)[ \t]+([0-9]+)[ \t]+([0-9]+)" _ "${row}")
math(EXPR flash "${CMAKE_MATCH_1} + ${CMAKE_MATCH_2}")
math(EXPR ram "${CMAKE_MATCH_2} + ${CMAKE_MATCH_3}")
get_filename_component(elf_name "${ELF}" NAME)
message(STATUS "${elf_name}: flash ${flash} B (text+data), RAM ${ram} B (data+bss, incl. stack)")
