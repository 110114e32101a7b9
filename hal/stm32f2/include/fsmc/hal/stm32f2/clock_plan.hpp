// The STM32F205's clock tree (RM0033 §5.2, datasheet DS6329): what differs from the F405. The RCC,
// FLASH_ACR, USART, bxCAN, IWDG, GPIO and SysTick register maps are the F4's, so the board uses
// hal/stm32f4's drivers and only this plan is its own.
#pragma once

#include "fsmc/hal/stm32f4/clock.hpp"

namespace fsmc::hal::stm32f2 {

/// 120 MHz: VCO = 1 MHz x 240 = 240 MHz (F2: 192..432 MHz), SYSCLK = 240 / 2, USB/SDIO = 240 / 5 =
/// 48 MHz; 3 wait states (90 < HCLK <= 120 MHz at 2.7-3.6 V, RM0033 table 3); APB1 /4 = 30 MHz
/// (max 30), APB2 /2 = 60 MHz (max 60). The F2 has no voltage scaling to set.
inline constexpr stm32f4::ClockPlan kStm32f205Plan{120'000'000, 30'000'000, 60'000'000, 240, 2, 5, 3,
                                                   stm32f4::RccRegs::CFGR_PPRE1_DIV4,
                                                   stm32f4::RccRegs::CFGR_PPRE2_DIV2};

}  // namespace fsmc::hal::stm32f2
