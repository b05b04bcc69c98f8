# Cortex-M7 with single-precision FPU (STM32F7 class), emulated as QEMU mps2-an500.
set(CCGE_ARM_CPU_FLAGS "-mcpu=cortex-m7 -mfpu=fpv5-sp-d16 -mfloat-abi=hard")
set(CCGE_QEMU_MACHINE mps2-an500)
include(${CMAKE_CURRENT_LIST_DIR}/cortex-m-common.cmake)
