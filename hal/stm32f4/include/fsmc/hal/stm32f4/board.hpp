// The STM32F405's peripherals at their real addresses. Board code only: host tests use fakes.
#pragma once

#if !defined(__arm__)
#error "fsmc/hal/stm32f4/board.hpp names real MMIO addresses; include it only in the ARM build"
#endif

#include "fsmc/hal/stm32f4/registers.hpp"

namespace fsmc::hal::stm32f4 {

inline RccRegs& rcc() noexcept { return *reinterpret_cast<RccRegs*>(addr::kRcc); }
inline FlashRegs& flash() noexcept { return *reinterpret_cast<FlashRegs*>(addr::kFlash); }
inline UsartRegs& usart1() noexcept { return *reinterpret_cast<UsartRegs*>(addr::kUsart1); }
inline UsartRegs& usart2() noexcept { return *reinterpret_cast<UsartRegs*>(addr::kUsart2); }
inline CanRegs& can1() noexcept { return *reinterpret_cast<CanRegs*>(addr::kCan1); }
/// CAN2: its own registers; its filter banks are CAN1's (FMR.CAN2SB splits them), so its filters are
/// written through can1().
inline CanRegs& can2() noexcept { return *reinterpret_cast<CanRegs*>(addr::kCan2); }
inline IwdgRegs& iwdg() noexcept { return *reinterpret_cast<IwdgRegs*>(addr::kIwdg); }
inline GpioRegs& gpioA() noexcept { return *reinterpret_cast<GpioRegs*>(addr::kGpioA); }
inline GpioRegs& gpioB() noexcept { return *reinterpret_cast<GpioRegs*>(addr::kGpioB); }
inline SysTickRegs& sysTick() noexcept { return *reinterpret_cast<SysTickRegs*>(addr::kSysTick); }
inline NvicRegs& nvic() noexcept { return *reinterpret_cast<NvicRegs*>(addr::kNvic); }

}  // namespace fsmc::hal::stm32f4
