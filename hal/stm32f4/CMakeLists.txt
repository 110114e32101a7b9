# STM32F4 backend (register-level drivers), fsmc_hal_stm32f4, built for the board; the STM32F205
# uses the same drivers with its own clock plan (hal/stm32f2/). Their host tests compile the same
# sources against register fakes (tests/stm32f4).
file(GLOB FSMC_STM32F4_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(fsmc_hal_stm32f4 STATIC ${FSMC_STM32F4_SOURCES})
target_include_directories(fsmc_hal_stm32f4 PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                           ${CMAKE_CURRENT_SOURCE_DIR}/../stm32f2/include)  # the F205's clock plan
target_link_libraries(fsmc_hal_stm32f4 PUBLIC fsmc_hal)
target_compile_options(fsmc_hal_stm32f4 PRIVATE ${FSMC_FIRMWARE_WARNINGS} -Wno-psabi)
