// USART: 8N1, oversampling by 16; polled transmit, polled or interrupt-driven receive into a ring.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "fsmc/hal/stm32f4/registers.hpp"
#include "fsmc/hal/stm32f4/spsc_ring.hpp"

namespace fsmc::hal::stm32f4 {

struct UsartCounters {
    std::uint32_t rxBytes = 0;          ///< bytes handed to the caller by readByte()
    std::uint32_t rxOverruns = 0;       ///< SR.ORE seen: the hardware lost at least one byte
    std::uint32_t rxRingOverflows = 0;  ///< bytes dropped because the RX ring was full
    std::uint32_t framingErrors = 0;    ///< SR.FE: byte dropped
    std::uint32_t parityErrors = 0;     ///< SR.PE: byte dropped (parity is off in 8N1; kept for completeness)
    std::uint32_t noiseErrors = 0;      ///< SR.NF: byte kept
    std::uint32_t txBytes = 0;          ///< bytes written to DR
    std::uint32_t txTimeouts = 0;       ///< writeBlocking() gave up on a byte after its spin limit
};

class Usart {
public:
    /// The RX ring [bytes]: a DroneCAN node's burst of frames between two superloop passes (the
    /// AHRS's five-frame ahrs.Solution and two nodes' nine-frame GetNodeInfo answers, 23 frames of
    /// up to 27 SLCAN characters) must fit while the control tick runs.
    static constexpr std::size_t kRxRingSize = 1024;
    static constexpr std::uint32_t kDefaultSpinLimit = 100'000;

    /// BRR for oversampling by 16: USARTDIV x 16 = pclk / baud, rounded to nearest, halves up
    /// (mantissa in bits 15:4, fraction in 3:0). 0 if baud is 0. 32-bit arithmetic only.
    [[nodiscard]] static constexpr std::uint32_t brrFor(std::uint32_t pclkHz, std::uint32_t baud) noexcept {
        if (baud == 0) return 0;
        const std::uint32_t quotient = pclkHz / baud;
        const std::uint32_t remainder = pclkHz % baud;
        return quotient + (remainder >= baud - baud / 2u ? 1u : 0u);  // == (pclk + baud / 2) / baud
    }

    Usart(UsartRegs& regs, std::uint32_t pclkHz, std::uint32_t baud) noexcept;

    /// Disables the USART, programs 8 data bits, no parity, 1 stop bit, BRR, then enables
    /// TE | RE | UE (| RXNEIE with rxInterrupt; enable the IRQ in the NVIC afterwards).
    /// False, and the USART left disabled, if the baud rate is not reachable (BRR < 16 or > 0xFFFF).
    bool init(bool rxInterrupt = false) noexcept;

    /// Non-blocking: false (nothing written) if TXE is clear.
    bool writeByte(std::uint8_t byte) noexcept;

    /// Each byte waits at most spinLimitPerByte polls of TXE; returns the number of bytes written
    /// (fewer than `size` after a timeout, which is counted).
    std::size_t writeBlocking(const std::uint8_t* data, std::size_t size,
                              std::uint32_t spinLimitPerByte = kDefaultSpinLimit) noexcept;
    std::size_t writeBlocking(std::string_view text, std::uint32_t spinLimitPerByte = kDefaultSpinLimit) noexcept;

    /// Waits (bounded) until the last byte has left the shift register (SR.TC).
    bool waitTransmitComplete(std::uint32_t spinLimit = kDefaultSpinLimit) noexcept;

    /// Interrupt mode: takes the oldest byte from the RX ring. Polled mode: reads DR if RXNE.
    /// False when nothing is waiting.
    bool readByte(std::uint8_t& byte) noexcept;

    /// USARTx_IRQHandler body (RXNE / ORE): every byte that is waiting into the ring, SR then DR
    /// again until RXNE stays clear, at most `maxBytes` (an emulator's serial backend may hand
    /// the next byte over as DR is read; QEMU does not re-pend an interrupt whose line stayed
    /// high through the handler). Overrun, framing, noise counted; a byte that finds the ring
    /// full is counted and dropped. Returns the bytes taken from DR (dropped ones included).
    std::uint32_t onRxInterrupt(std::uint32_t maxBytes = kRxRingSize) noexcept;

    [[nodiscard]] UsartCounters counters() const noexcept;
    [[nodiscard]] std::uint32_t brr() const noexcept { return brr_; }
    [[nodiscard]] std::size_t rxPending() const noexcept { return ring_.size(); }

private:
    enum class RxTake : std::uint8_t { None, Byte, Dropped };
    /// Reads SR then DR (the sequence that clears ORE/FE/NF/PE): Byte (a good byte in `byte`),
    /// Dropped (a byte with a framing or parity error), None (nothing was waiting).
    RxTake take(std::uint8_t& byte) noexcept;

    UsartRegs& regs_;
    std::uint32_t brr_;
    bool rxInterrupt_ = false;
    SpscRing<std::uint8_t, kRxRingSize> ring_{};
    // Written from the RX interrupt, read from the loop.
    std::atomic<std::uint32_t> rxOverruns_{0};
    std::atomic<std::uint32_t> rxRingOverflows_{0};
    std::atomic<std::uint32_t> framingErrors_{0};
    std::atomic<std::uint32_t> parityErrors_{0};
    std::atomic<std::uint32_t> noiseErrors_{0};
    // Loop only.
    std::uint32_t rxBytes_ = 0;
    std::uint32_t txBytes_ = 0;
    std::uint32_t txTimeouts_ = 0;
};

}  // namespace fsmc::hal::stm32f4
