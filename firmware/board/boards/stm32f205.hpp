// The STM32F205 board (Cortex-M3, no FPU, 120 MHz): what main.cpp needs to know of it. The preset
// picks the board (FSMC_BOARD=stm32f205: this header, linker/stm32f205.ld, the Cortex-M3 soft-float
// flags); the drivers are hal/stm32f4's, the clock plan hal/stm32f2's.
#pragma once

#include "fsmc/hal/stm32f2/clock_plan.hpp"
#include "fsmc/hal/stm32f4/drivers.hpp"  // hal::drivers: the F4's

namespace fsmc::board::target {

inline constexpr const char* kName = "stm32f205";
inline constexpr hal::stm32f4::ClockPlan kClockPlan = hal::stm32f2::kStm32f205Plan;

}  // namespace fsmc::board::target

/// The QEMU machine that models the board, as fsmc-pil reads it from the image.
#define FSMC_BOARD_QEMU_MACHINE "netduino2"
