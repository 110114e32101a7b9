# Interfaces: header-only, used by firmware and every backend.
add_library(fsmc_hal INTERFACE)
target_include_directories(fsmc_hal INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_compile_features(fsmc_hal INTERFACE cxx_std_20)

if(FSMC_BUILD_HOST)
  # Host backend: in-process virtual CAN bus, simulated sensor, simulation clock.
  add_library(fsmc_hal_host STATIC
      host/src/virtual_can_bus.cpp)
  target_include_directories(fsmc_hal_host PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/host/include)
  target_link_libraries(fsmc_hal_host PUBLIC fsmc_hal)
  target_compile_options(fsmc_hal_host PRIVATE ${FSMC_FIRMWARE_WARNINGS} ${FSMC_HAL_FLAGS})

  # Linux backend: SocketCAN (vcan0, can0), SLCAN lines, the host's clocks and real-time pacing,
  # a ground station's UDP link (UdpLink).
  add_library(fsmc_hal_linux STATIC linux/src/socketcan_bus.cpp linux/src/slcan_bus.cpp linux/src/rt_pacer.cpp
      linux/src/rt_setup.cpp linux/src/udp_link.cpp)
  target_include_directories(fsmc_hal_linux PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/linux/include)
  target_link_libraries(fsmc_hal_linux PUBLIC fsmc_hal fsmc_firmware)  # SLCAN codec
  target_compile_options(fsmc_hal_linux PRIVATE ${FSMC_FIRMWARE_WARNINGS} ${FSMC_HAL_FLAGS})  # hal/: the firmware rules
endif()

# The board's drivers (board trees only): hal/<name>/CMakeLists.txt defines the library the preset
# names, FSMC_BOARD_HAL=fsmc_hal_<name> (default fsmc_hal_stm32f4: the STM32F405's and the
# STM32F205's).
if(CMAKE_SYSTEM_NAME STREQUAL "Generic")
  string(REGEX REPLACE "^fsmc_hal_" "" _hal_dir "${FSMC_BOARD_HAL}")
  if(NOT EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${_hal_dir}/CMakeLists.txt)
    message(FATAL_ERROR "FSMC_BOARD_HAL=${FSMC_BOARD_HAL}: no hal/${_hal_dir}/CMakeLists.txt")
  endif()
  add_subdirectory(${_hal_dir})
endif()
