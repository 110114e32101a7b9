// System clock tree: from the HSE crystal through the main PLL to the board's plan (STM32F405:
// 168 MHz, kStm32f405Plan here; STM32F205: 120 MHz, hal/stm32f2/), or HSI 16 MHz on failure. The
// F2 and F4 share the RCC and FLASH_ACR layouts (RM0033, RM0090); only the numbers differ.
#pragma once

#include <cstdint>

#include "fsmc/hal/stm32f4/registers.hpp"

namespace fsmc::hal::stm32f4 {

/// Why configureClocks() stayed on the HSI.
enum class ClockFault : std::uint8_t {
    None = 0,       ///< running at the plan's frequency from HSE
    BadHse,         ///< hseHz not a whole number of MHz in 2..63 MHz (PLLM = hse / 1 MHz)
    HseTimeout,     ///< HSERDY not set within spinLimit polls (no crystal; QEMU does not model RCC)
    PllTimeout,     ///< PLLRDY not set within spinLimit polls
    FlashLatency,   ///< FLASH_ACR did not read back the plan's wait states
    SwitchTimeout,  ///< CFGR.SWS did not report the PLL within spinLimit polls
};

struct ClockResult {
    std::uint32_t sysclkHz;
    std::uint32_t hclkHz;
    std::uint32_t pclk1Hz;  ///< APB1: CAN1, USART2 (timers on APB1 run at 2x when PPRE1 != 1)
    std::uint32_t pclk2Hz;  ///< APB2: USART1
    bool fromHse;
    ClockFault fault = ClockFault::None;
    std::uint32_t spins = 0;  ///< status-register polls spent waiting, in total (bounded by 3 x spinLimit + 2)
};

inline constexpr std::uint32_t kHsiHz = 16'000'000;

/// A clock plan: the main PLL from HSE / M = 1 MHz, the flash wait states for that HCLK, and the
/// APB prescalers that keep each bus under its maximum.
struct ClockPlan {
    std::uint32_t sysclkHz;         ///< = HCLK (AHB /1)
    std::uint32_t pclk1Hz;          ///< APB1
    std::uint32_t pclk2Hz;          ///< APB2
    std::uint32_t pllN;             ///< VCO = 1 MHz x N
    std::uint32_t pllP;             ///< SYSCLK = VCO / P (2, 4, 6 or 8)
    std::uint32_t pllQ;             ///< USB/SDIO = VCO / Q = 48 MHz
    std::uint32_t flashWaitStates;  ///< FLASH_ACR.LATENCY for HCLK at 2.7-3.6 V
    std::uint32_t ppre1;            ///< RccRegs::CFGR_PPRE1_DIVx
    std::uint32_t ppre2;            ///< RccRegs::CFGR_PPRE2_DIVx
};

/// STM32F405 (RM0090): 168 MHz (VCO 336 MHz, /2; USB 336 / 7 = 48 MHz), 5 wait states
/// (150 < HCLK <= 168 MHz), APB1 /4 = 42 MHz (max 42), APB2 /2 = 84 MHz (max 84). The
/// regulator's reset state is already scale 1, which 168 MHz needs.
inline constexpr ClockPlan kStm32f405Plan{168'000'000, 42'000'000, 84'000'000, 336, 2, 7, 5,
                                          RccRegs::CFGR_PPRE1_DIV4, RccRegs::CFGR_PPRE2_DIV2};

/// PLLCFGR for `hseHz` (M = hse / 1 MHz, the plan's N, P, Q, source HSE), keeping the register's
/// reserved bits from `current`. Returns 0 if hseHz is not usable.
[[nodiscard]] std::uint32_t pllcfgrFor(std::uint32_t hseHz, std::uint32_t current,
                                       const ClockPlan& plan = kStm32f405Plan) noexcept;

/// Sets up the clock tree to `plan` (the F405's: SYSCLK = HCLK = 168 MHz, PCLK1 = 42 MHz,
/// PCLK2 = 84 MHz, flash 5 wait states), with prefetch and both caches. Every wait on a ready flag
/// polls at most spinLimit times; on any timeout it turns the HSE/PLL off again, stays on (or
/// returns to) the HSI at 16 MHz with all bus prescalers /1 and reports the fault. Call once after
/// reset, while the core still runs on the HSI with the PLL off (the reset state).
[[nodiscard]] ClockResult configureClocks(RccRegs& rcc, FlashRegs& flash, std::uint32_t hseHz = 8'000'000,
                                          std::uint32_t spinLimit = 100000,
                                          const ClockPlan& plan = kStm32f405Plan) noexcept;

/// Peripheral clock gates used by this board.
enum class Peripheral : std::uint8_t { GpioA, GpioB, Usart1, Usart2, Can1, Can2 };

/// Sets the peripheral's enable bit (RMW) and reads the register back, which gives the two AHB/APB
/// cycles RM0090 asks for before the peripheral's registers are touched.
void enableClock(RccRegs& rcc, Peripheral p) noexcept;

}  // namespace fsmc::hal::stm32f4
