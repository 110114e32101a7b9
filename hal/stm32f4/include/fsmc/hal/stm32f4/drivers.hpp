// The drivers the board layer (firmware/board/) uses, under the name it uses them by:
// fsmc::hal::drivers. A board header (firmware/board/boards/<board>.hpp) includes its HAL's
// drivers.hpp; main.cpp and the protocol headers then name no HAL. Another HAL's drivers.hpp gives
// the same names (Usart, BasicUsart, UsartByteLink, startUsart2OnPa2Pa3, SysTickCycles, Iwdg,
// configureClocks, the board's instances, ...).
// Board-only: board.hpp refuses to compile off ARM.
#pragma once

#include "fsmc/hal/stm32f4/board.hpp"
#include "fsmc/hal/stm32f4/clock.hpp"
#include "fsmc/hal/stm32f4/cortex_m.hpp"
#include "fsmc/hal/stm32f4/gpio.hpp"
#include "fsmc/hal/stm32f4/iwdg.hpp"
#include "fsmc/hal/stm32f4/nvic.hpp"
#include "fsmc/hal/stm32f4/systick.hpp"
#include "fsmc/hal/stm32f4/usart.hpp"
#include "fsmc/hal/stm32f4/usart_link.hpp"

namespace fsmc::hal {
namespace drivers = stm32f4;
}  // namespace fsmc::hal
