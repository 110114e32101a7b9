// A hal::ByteLink on a USART with a transmit ring (BasicUsart<Rx, Tx>, Tx > 0): the MAVLink
// telemetry line to a ground station's radio. read() takes what the receive interrupt put into the
// RX ring; write() queues one whole packet into the TX ring or refuses it whole (the TXE interrupt
// and the superloop's pumpTx() send it), so a line too slow for what is sent loses whole packets,
// counted, never a packet's tail: the ground station's parser sees no torn frame. Neither waits.
// And the line's set-up on the board's USART2 (PA2 TX, PA3 RX, AF7), for the telemetry radio.
#pragma once

#include <cstddef>
#include <cstdint>

#include "fsmc/hal/byte_link.hpp"
#include "fsmc/hal/stm32f4/clock.hpp"
#include "fsmc/hal/stm32f4/gpio.hpp"
#include "fsmc/hal/stm32f4/registers.hpp"
#include "fsmc/hal/stm32f4/usart.hpp"

namespace fsmc::hal::stm32f4 {

template <std::size_t RxRing, std::size_t TxRing>
class UsartByteLink final : public hal::ByteLink {
    static_assert(TxRing > 0, "a ByteLink never blocks: its USART needs a transmit ring");

public:
    using Port = BasicUsart<RxRing, TxRing>;

    explicit UsartByteLink(Port& usart) noexcept : usart_(usart) {}

    /// Up to `max` bytes from the RX ring; 0 when nothing is waiting.
    std::size_t read(std::uint8_t* dst, std::size_t max) noexcept override {
        if (dst == nullptr) return 0;
        std::size_t n = 0;
        while (n < max && usart_.readByte(dst[n])) ++n;
        return n;
    }
    /// One packet into the TX ring, whole (returns `size`) or not at all (returns 0: no room,
    /// counted in txDropped).
    std::size_t write(const std::uint8_t* src, std::size_t size) noexcept override {
        return usart_.writePacket(src, size) ? size : 0u;
    }
    /// txBytes: bytes the USART took into DR (sent); txDropped: bytes of refused packets; rxDropped:
    /// bytes the receiver lost (an overrun counts one: at least one byte), the ring's overflows;
    /// errors: bytes with a framing or parity error (dropped: a wrong baud rate or a bad line).
    [[nodiscard]] ByteLinkCounters counters() const noexcept override {
        const UsartCounters u = usart_.counters();
        ByteLinkCounters c;
        c.rxBytes = u.rxBytes;
        c.txBytes = u.txBytes;
        c.txDropped = u.txDropped;
        c.rxDropped = std::uint64_t{u.rxOverruns} + u.rxRingOverflows;
        c.errors = std::uint64_t{u.framingErrors} + u.parityErrors;
        return c;
    }

    /// See BxCan::operator delete: never heap-allocated; keeps the global operator delete out.
    static void operator delete(void*, std::size_t) noexcept {}

    [[nodiscard]] Port& usart() noexcept { return usart_; }
    [[nodiscard]] const Port& usart() const noexcept { return usart_; }

private:
    Port& usart_;
};

/// USART2 as the telemetry line: the GPIOA and USART2 clock gates (RCC AHB1ENR.GPIOAEN,
/// APB1ENR.USART2EN), PA2 (TX) and PA3 (RX, pulled up: an unconnected radio reads idle) on AF7,
/// then `usart` (built on USART2's registers at PCLK1, the APB1 clock) to 8N1 with the receive
/// interrupt. Enable NVIC line irqn::kUsart2 (38) when the interrupts may come. False: the baud rate
/// is not reachable from PCLK1 (the USART stays disabled).
template <class UsartT>
bool startUsart2OnPa2Pa3(RccRegs& rcc, GpioRegs& gpioA, UsartT& usart) noexcept {
    enableClock(rcc, Peripheral::GpioA);
    enableClock(rcc, Peripheral::Usart2);
    configureUsart2PinsPA2PA3(gpioA);
    return usart.init(true);
}

}  // namespace fsmc::hal::stm32f4
