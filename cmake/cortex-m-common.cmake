# Shared part of the Cortex-M toolchain files. The including file sets CCGE_ARM_CPU_FLAGS
# and CCGE_QEMU_MACHINE before including this one.
set(CMAKE_SYSTEM_NAME Generic)
set(CMAKE_SYSTEM_PROCESSOR arm)
set(CMAKE_TRY_COMPILE_TARGET_TYPE STATIC_LIBRARY)

set(CMAKE_C_COMPILER arm-none-eabi-gcc)
set(CMAKE_CXX_COMPILER arm-none-eabi-g++)
set(CMAKE_ASM_COMPILER arm-none-eabi-gcc)
set(CMAKE_SIZE arm-none-eabi-size CACHE FILEPATH "arm-none-eabi-size")
set(CMAKE_OBJDUMP arm-none-eabi-objdump CACHE FILEPATH "arm-none-eabi-objdump")

set(_ccge_arm_common "${CCGE_ARM_CPU_FLAGS} -mthumb -ffunction-sections -fdata-sections")
set(CMAKE_C_FLAGS_INIT "${_ccge_arm_common}")
set(CMAKE_CXX_FLAGS_INIT
  "${_ccge_arm_common} -fno-exceptions -fno-rtti -fno-threadsafe-statics -fno-use-cxa-atexit")
set(CMAKE_ASM_FLAGS_INIT "${_ccge_arm_common}")
set(CMAKE_EXE_LINKER_FLAGS_INIT
  "--specs=nano.specs --specs=nosys.specs -nostartfiles -Wl,--gc-sections")

# Headers and libraries come from the ARM sysroot, but Eigen's CMake package is found on
# the host (it is header-only and target-independent).
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE BOTH)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE BOTH)

# add_test() runs firmware images under QEMU; semihosting carries output and the exit code.
set(CMAKE_CROSSCOMPILING_EMULATOR
  qemu-system-arm;-M;${CCGE_QEMU_MACHINE};-nographic;-monitor;none;-serial;null;
  -semihosting-config;enable=on,target=native;-icount;shift=0,align=off,sleep=off;-kernel)
