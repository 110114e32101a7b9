// GPIO alternate-function set-up for this board's CAN1 and USART pins (RM0090 §8.3.2, §8.4).
#pragma once

#include <cstdint>

#include "fsmc/hal/stm32f4/registers.hpp"

namespace fsmc::hal::stm32f4 {

enum class Pull : std::uint32_t { None = 0, Up = 1, Down = 2 };
enum class Speed : std::uint32_t { Low = 0, Medium = 1, Fast = 2, High = 3 };

inline constexpr std::uint32_t kAfUsart1to3 = 7;  ///< AF7: USART1..3
inline constexpr std::uint32_t kAfCan1to2 = 9;    ///< AF9: CAN1/CAN2

/// Pin `pin` (0..15) to alternate function `af` (0..15). The AF number, type, speed and pull are
/// set before MODER, so the pin never drives with a half-done configuration. Other pins keep
/// their bits (PA13/PA14/PA15 and PB3/PB4 are the debug port after reset).
inline void configureAlternateFunction(GpioRegs& port, std::uint32_t pin, std::uint32_t af, Pull pull = Pull::None,
                                       Speed speed = Speed::High, bool openDrain = false) noexcept {
    if (pin > 15 || af > 15) return;
    const std::uint32_t afShift = (pin % 8u) * 4u;
    const std::uint32_t twoBitShift = pin * 2u;
    modifyBits(port.AFR[pin / 8u], 0xFu << afShift, af << afShift);
    modifyBits(port.OTYPER, 1u << pin, (openDrain ? 1u : 0u) << pin);
    modifyBits(port.OSPEEDR, 3u << twoBitShift, static_cast<std::uint32_t>(speed) << twoBitShift);
    modifyBits(port.PUPDR, 3u << twoBitShift, static_cast<std::uint32_t>(pull) << twoBitShift);
    modifyBits(port.MODER, 3u << twoBitShift, 2u << twoBitShift);  // 10: alternate function
}

/// CAN1 on PB8 (RX) / PB9 (TX), AF9; RX pulled up so an unconnected transceiver reads recessive.
inline void configureCan1PinsPB8PB9(GpioRegs& gpioB) noexcept {
    configureAlternateFunction(gpioB, 8, kAfCan1to2, Pull::Up);
    configureAlternateFunction(gpioB, 9, kAfCan1to2);
}
/// CAN2 on PB12 (RX) / PB13 (TX), AF9; RX pulled up.
inline void configureCan2PinsPB12PB13(GpioRegs& gpioB) noexcept {
    configureAlternateFunction(gpioB, 12, kAfCan1to2, Pull::Up);
    configureAlternateFunction(gpioB, 13, kAfCan1to2);
}
/// CAN1 on PA11 (RX) / PA12 (TX), AF9 (the USB OTG FS pins: not both).
inline void configureCan1PinsPA11PA12(GpioRegs& gpioA) noexcept {
    configureAlternateFunction(gpioA, 11, kAfCan1to2, Pull::Up);
    configureAlternateFunction(gpioA, 12, kAfCan1to2);
}
/// USART1 on PA9 (TX) / PA10 (RX), AF7; RX pulled up (idle high).
inline void configureUsart1PinsPA9PA10(GpioRegs& gpioA) noexcept {
    configureAlternateFunction(gpioA, 9, kAfUsart1to3);
    configureAlternateFunction(gpioA, 10, kAfUsart1to3, Pull::Up);
}
/// USART2 on PA2 (TX) / PA3 (RX), AF7.
inline void configureUsart2PinsPA2PA3(GpioRegs& gpioA) noexcept {
    configureAlternateFunction(gpioA, 2, kAfUsart1to3);
    configureAlternateFunction(gpioA, 3, kAfUsart1to3, Pull::Up);
}

}  // namespace fsmc::hal::stm32f4
