# CMake toolchain for the STM32 boards: Debian's gcc-arm-none-eabi with newlib-nano.
#   cmake --preset stm32f4 && cmake --build --preset stm32f4     (STM32F405, Cortex-M4F)
#   cmake --preset stm32f2 && cmake --build --preset stm32f2     (STM32F205, Cortex-M3)
set(CMAKE_SYSTEM_NAME Generic)
set(CMAKE_SYSTEM_PROCESSOR arm)
set(CMAKE_TRY_COMPILE_TARGET_TYPE STATIC_LIBRARY)  # no board to run test programs on

set(CMAKE_C_COMPILER arm-none-eabi-gcc)
set(CMAKE_CXX_COMPILER arm-none-eabi-g++)
set(CMAKE_ASM_COMPILER arm-none-eabi-gcc)
set(CMAKE_OBJCOPY arm-none-eabi-objcopy CACHE FILEPATH "objcopy")
set(CMAKE_SIZE arm-none-eabi-size CACHE FILEPATH "size")

# FSMC_CPU (the preset sets it): cortex-m4 (default: STM32F405, single-precision FPU, hard-float
# ABI) or cortex-m3 (STM32F205: no FPU, soft-float: float arithmetic in libgcc's __aeabi_f*).
if(NOT FSMC_CPU)
  set(FSMC_CPU cortex-m4)
endif()
if(FSMC_CPU STREQUAL "cortex-m4")
  set(FSMC_MCU_FLAGS "-mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard")
elseif(FSMC_CPU STREQUAL "cortex-m3")
  set(FSMC_MCU_FLAGS "-mcpu=cortex-m3 -mthumb -mfloat-abi=soft")
else()
  message(FATAL_ERROR "FSMC_CPU=${FSMC_CPU}: expected cortex-m4 or cortex-m3")
endif()
set(CMAKE_C_FLAGS_INIT "${FSMC_MCU_FLAGS} -ffunction-sections -fdata-sections")
set(CMAKE_CXX_FLAGS_INIT "${FSMC_MCU_FLAGS} -ffunction-sections -fdata-sections -fno-exceptions -fno-rtti -fno-threadsafe-statics -fno-use-cxa-atexit")
set(CMAKE_EXE_LINKER_FLAGS_INIT "${FSMC_MCU_FLAGS} --specs=nano.specs -nostartfiles -Wl,--gc-sections")

set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
