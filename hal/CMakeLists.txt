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

  # Linux backend: SocketCAN (vcan0, can0), SLCAN lines, the host's clocks and real-time pacing.
  add_library(fsmc_hal_linux STATIC linux/src/socketcan_bus.cpp linux/src/slcan_bus.cpp linux/src/rt_pacer.cpp
      linux/src/rt_setup.cpp)
  target_include_directories(fsmc_hal_linux PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/linux/include)
  target_link_libraries(fsmc_hal_linux PUBLIC fsmc_hal fsmc_firmware)  # SLCAN codec
  target_compile_options(fsmc_hal_linux PRIVATE ${FSMC_FIRMWARE_WARNINGS} ${FSMC_HAL_FLAGS})  # hal/: the firmware rules
endif()

# STM32F4 backend (register-level drivers), built for the board; the STM32F205 uses the same drivers
# with its own clock plan (stm32f2/). Their host tests compile the same
# sources against register fakes (tests/stm32f4).
if(CMAKE_SYSTEM_NAME STREQUAL "Generic")
  file(GLOB FSMC_STM32F4_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/stm32f4/src/*.cpp)
  add_library(fsmc_hal_stm32f4 STATIC ${FSMC_STM32F4_SOURCES})
  target_include_directories(fsmc_hal_stm32f4 PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/stm32f4/include
                             ${CMAKE_CURRENT_SOURCE_DIR}/stm32f2/include)  # the F205's clock plan
  target_link_libraries(fsmc_hal_stm32f4 PUBLIC fsmc_hal)
  target_compile_options(fsmc_hal_stm32f4 PRIVATE ${FSMC_FIRMWARE_WARNINGS} -Wno-psabi)
endif()
