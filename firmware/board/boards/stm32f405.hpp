// The STM32F405 board (Cortex-M4F, 168 MHz): what main.cpp needs to know of it. The preset picks
// the board (FSMC_BOARD=stm32f405: this header, linker/stm32f405.ld, the Cortex-M4F flags).
#pragma once

#include "fsmc/hal/stm32f4/clock.hpp"
#include "fsmc/hal/stm32f4/drivers.hpp"  // hal::drivers: the F4's

namespace fsmc::board::target {

inline constexpr const char* kName = "stm32f405";
inline constexpr hal::stm32f4::ClockPlan kClockPlan = hal::stm32f4::kStm32f405Plan;

}  // namespace fsmc::board::target

/// The QEMU machine that models the board, as fsmc-pil reads it from the image.
#define FSMC_BOARD_QEMU_MACHINE "netduinoplus2"
