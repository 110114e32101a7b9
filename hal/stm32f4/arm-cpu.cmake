# The cores' compiler flags, by FSMC_CPU (the preset sets it): cortex-m4 (default: STM32F405,
# single-precision FPU, hard-float ABI) or cortex-m3 (STM32F205: no FPU, soft-float: float
# arithmetic in libgcc's __aeabi_f*). Included by arm-none-eabi.cmake (FSMC_MCU_FLAGS); run as a
# script it prints the flags, for tests/board/no_heap_link.sh:
#   cmake -DFSMC_CPU=cortex-m3 -P hal/stm32f4/arm-cpu.cmake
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
if(CMAKE_SCRIPT_MODE_FILE STREQUAL CMAKE_CURRENT_LIST_FILE)
  execute_process(COMMAND ${CMAKE_COMMAND} -E echo "${FSMC_MCU_FLAGS}")
endif()
