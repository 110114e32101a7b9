// Clock tree bring-up, RM0090 §7.2 and §3.5.1 (flash wait states), with bounded waits throughout.
#include "fsmc/hal/stm32f4/clock.hpp"

namespace fsmc::hal::stm32f4 {
namespace {

using R = RccRegs;
using F = FlashRegs;

constexpr std::uint32_t kOneMHz = 1'000'000;
constexpr std::uint32_t kPllFieldsMask = R::PLLCFGR_PLLM_Msk | R::PLLCFGR_PLLN_Msk | R::PLLCFGR_PLLP_Msk |
                                         R::PLLCFGR_PLLSRC_HSE | R::PLLCFGR_PLLQ_Msk;
constexpr std::uint32_t kPrescalerMask = R::CFGR_HPRE_Msk | R::CFGR_PPRE1_Msk | R::CFGR_PPRE2_Msk;
constexpr std::uint32_t kCaches = F::ACR_PRFTEN | F::ACR_ICEN | F::ACR_DCEN;

/// Polls `(reg & mask) == expected` at most `limit` times; every poll is counted in `spins`.
bool waitFor(const volatile std::uint32_t& reg, std::uint32_t mask, std::uint32_t expected, std::uint32_t limit,
             std::uint32_t& spins) noexcept {
    for (std::uint32_t i = 0; i < limit; ++i) {
        ++spins;
        if ((reg & mask) == expected) return true;
    }
    return false;
}

ClockResult fallBackToHsi(RccRegs& rcc, FlashRegs& flash, ClockFault fault, std::uint32_t limit,
                          std::uint32_t spins) noexcept {
    setBits(rcc.CR, R::CR_HSION);  // on since reset; the core has been running on it
    modifyBits(rcc.CFGR, R::CFGR_SW_Msk, R::CFGR_SW_HSI);
    if (waitFor(rcc.CFGR, R::CFGR_SWS_Msk, R::CFGR_SWS_HSI, limit, spins)) {
        // Only once the switch is confirmed: the PLL and HSE may be stopped, the buses run
        // undivided at 16 MHz and the flash needs no wait state (RM0090 table 10).
        clearBits(rcc.CR, R::CR_PLLON | R::CR_HSEON);
        modifyBits(rcc.CFGR, kPrescalerMask, R::CFGR_HPRE_DIV1 | R::CFGR_PPRE1_DIV1 | R::CFGR_PPRE2_DIV1);
        flash.ACR = 0u | kCaches;
    }
    return ClockResult{kHsiHz, kHsiHz, kHsiHz, kHsiHz, false, fault, spins};
}

}  // namespace

std::uint32_t pllcfgrFor(std::uint32_t hseHz, std::uint32_t current, const ClockPlan& plan) noexcept {
    // HSE crystals are 4..26 MHz (datasheet); M = hse / 1 MHz gives the recommended 1 MHz VCO input
    // (less PLL jitter than 2 MHz) and fits PLLM's 2..63.
    if (hseHz % kOneMHz != 0) return 0;
    const std::uint32_t m = hseHz / kOneMHz;
    if (m < 4 || m > 26) return 0;
    const std::uint32_t pCode = plan.pllP / 2 - 1;  // 00: /2
    return (current & ~kPllFieldsMask) | (m << R::PLLCFGR_PLLM_Pos) | (plan.pllN << R::PLLCFGR_PLLN_Pos) |
           (pCode << R::PLLCFGR_PLLP_Pos) | R::PLLCFGR_PLLSRC_HSE | (plan.pllQ << R::PLLCFGR_PLLQ_Pos);
}

ClockResult configureClocks(RccRegs& rcc, FlashRegs& flash, std::uint32_t hseHz, std::uint32_t spinLimit,
                            const ClockPlan& plan) noexcept {
    std::uint32_t spins = 0;

    const std::uint32_t pllcfgr = pllcfgrFor(hseHz, rcc.PLLCFGR, plan);
    if (pllcfgr == 0) return fallBackToHsi(rcc, flash, ClockFault::BadHse, spinLimit, spins);

    // 1. Crystal oscillator.
    setBits(rcc.CR, R::CR_HSEON);
    if (!waitFor(rcc.CR, R::CR_HSERDY, R::CR_HSERDY, spinLimit, spins)) {
        clearBits(rcc.CR, R::CR_HSEON);
        return fallBackToHsi(rcc, flash, ClockFault::HseTimeout, spinLimit, spins);
    }

    // 2. Main PLL (PLLCFGR is writable only while the PLL is off, which it is after reset).
    rcc.PLLCFGR = pllcfgr;
    setBits(rcc.CR, R::CR_PLLON);
    if (!waitFor(rcc.CR, R::CR_PLLRDY, R::CR_PLLRDY, spinLimit, spins)) {
        clearBits(rcc.CR, R::CR_PLLON | R::CR_HSEON);
        return fallBackToHsi(rcc, flash, ClockFault::PllTimeout, spinLimit, spins);
    }

    // 3. Flash: wait states BEFORE raising the frequency, checked by reading back (RM0090 §3.5.1).
    flash.ACR = plan.flashWaitStates | kCaches;
    if ((flash.ACR & F::ACR_LATENCY_Msk) != plan.flashWaitStates) {
        clearBits(rcc.CR, R::CR_PLLON | R::CR_HSEON);
        return fallBackToHsi(rcc, flash, ClockFault::FlashLatency, spinLimit, spins);
    }

    // 4. Bus prescalers before the switch, so neither APB ever exceeds its maximum.
    modifyBits(rcc.CFGR, kPrescalerMask, R::CFGR_HPRE_DIV1 | plan.ppre1 | plan.ppre2);

    // 5. Switch SYSCLK to the PLL and wait until the switch is reported.
    modifyBits(rcc.CFGR, R::CFGR_SW_Msk, R::CFGR_SW_PLL);
    if (!waitFor(rcc.CFGR, R::CFGR_SWS_Msk, R::CFGR_SWS_PLL, spinLimit, spins)) {
        return fallBackToHsi(rcc, flash, ClockFault::SwitchTimeout, spinLimit, spins);
    }
    return ClockResult{plan.sysclkHz, plan.sysclkHz, plan.pclk1Hz, plan.pclk2Hz, true, ClockFault::None, spins};
}

void enableClock(RccRegs& rcc, Peripheral p) noexcept {
    volatile std::uint32_t* reg = nullptr;
    std::uint32_t bit = 0;
    switch (p) {
        case Peripheral::GpioA: reg = &rcc.AHB1ENR; bit = R::AHB1ENR_GPIOAEN; break;
        case Peripheral::GpioB: reg = &rcc.AHB1ENR; bit = R::AHB1ENR_GPIOBEN; break;
        case Peripheral::Usart1: reg = &rcc.APB2ENR; bit = R::APB2ENR_USART1EN; break;
        case Peripheral::Usart2: reg = &rcc.APB1ENR; bit = R::APB1ENR_USART2EN; break;
        case Peripheral::Can1: reg = &rcc.APB1ENR; bit = R::APB1ENR_CAN1EN; break;
        case Peripheral::Can2: reg = &rcc.APB1ENR; bit = R::APB1ENR_CAN2EN; break;  // CAN2 also needs CAN1's (its filters)
    }
    if (reg == nullptr) return;
    setBits(*reg, bit);
    const std::uint32_t readBack = *reg;  // the enable takes effect before the next access
    static_cast<void>(readBack);
}

}  // namespace fsmc::hal::stm32f4
