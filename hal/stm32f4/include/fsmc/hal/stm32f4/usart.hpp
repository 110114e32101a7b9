// USART: 8N1, oversampling by 16; polled or interrupt-driven receive into a ring; transmit polled
// (writeByte, writeBlocking) or, with a transmit ring, never blocking: writePacket() queues a whole
// packet, the TXE interrupt and pumpTx() move it to DR (RM0090 §30.3, §30.6).
//
// BasicUsart<RxRing, TxRing>: the ring sizes are the caller's (powers of two). Usart is the SLCAN
// line's, BasicUsart<1024> (no transmit ring: the SLCAN bus writes each frame out as it sends it);
// the MAVLink telemetry line has both (firmware/board/board_config.hpp: kTelemetry*RingBytes).
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <string_view>
#include <type_traits>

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
    std::uint32_t txDropped = 0;        ///< transmit ring: bytes of the packets writePacket() refused (no room)
    std::uint32_t txPackets = 0;        ///< transmit ring: packets writePacket() queued
};

template <std::size_t RxRingSize, std::size_t TxRingSize = 0>
class BasicUsart {
public:
    /// The RX ring [bytes].
    static constexpr std::size_t kRxRingSize = RxRingSize;
    /// The TX ring [bytes]; 0: none (polled transmit).
    static constexpr std::size_t kTxRingSize = TxRingSize;
    static constexpr bool kHasTxRing = TxRingSize > 0;
    static constexpr std::uint32_t kDefaultSpinLimit = 100'000;

    /// BRR for oversampling by 16: USARTDIV x 16 = pclk / baud, rounded to nearest, halves up
    /// (mantissa in bits 15:4, fraction in 3:0). 0 if baud is 0. 32-bit arithmetic only.
    [[nodiscard]] static constexpr std::uint32_t brrFor(std::uint32_t pclkHz, std::uint32_t baud) noexcept {
        if (baud == 0) return 0;
        const std::uint32_t quotient = pclkHz / baud;
        const std::uint32_t remainder = pclkHz % baud;
        return quotient + (remainder >= baud - baud / 2u ? 1u : 0u);  // == (pclk + baud / 2) / baud
    }
    /// The baud rate BRR gives at `pclkHz` (pclk / BRR, rounded down): what the line really runs at.
    [[nodiscard]] static constexpr std::uint32_t baudOf(std::uint32_t pclkHz, std::uint32_t brr) noexcept {
        return brr == 0 ? 0 : pclkHz / brr;
    }

    BasicUsart(UsartRegs& regs, std::uint32_t pclkHz, std::uint32_t baud) noexcept;

    /// Disables the USART, programs 8 data bits, no parity, 1 stop bit, BRR, then enables
    /// TE | RE | UE (| RXNEIE with rxInterrupt; enable the IRQ in the NVIC afterwards).
    /// False, and the USART left disabled, if the baud rate is not reachable (BRR < 16 or > 0xFFFF).
    bool init(bool rxInterrupt = false) noexcept;

    /// Non-blocking: false (nothing written) if TXE is clear. Polled transmit only.
    bool writeByte(std::uint8_t byte) noexcept
        requires(!kHasTxRing);

    /// Each byte waits at most spinLimitPerByte polls of TXE; returns the number of bytes written
    /// (fewer than `size` after a timeout, which is counted). Polled transmit only.
    std::size_t writeBlocking(const std::uint8_t* data, std::size_t size,
                              std::uint32_t spinLimitPerByte = kDefaultSpinLimit) noexcept
        requires(!kHasTxRing);
    std::size_t writeBlocking(std::string_view text, std::uint32_t spinLimitPerByte = kDefaultSpinLimit) noexcept
        requires(!kHasTxRing);

    /// Transmit ring: the whole packet into the ring and the TXE interrupt on, or nothing (false:
    /// it does not fit; its bytes are counted in txDropped). Never waits. Called from the loop
    /// (the ring's one producer).
    bool writePacket(const std::uint8_t* data, std::size_t size) noexcept
        requires(kHasTxRing);

    /// Transmit ring: bytes from the ring to DR while TXE is set, at most `maxBytes` (default: one
    /// ring's worth); returns how many. The ring has one consumer at a time: the interrupt (onInterrupt) or this, called
    /// with the interrupts masked. It is the superloop's drain where TXE raises no interrupt (QEMU
    /// 7.2's USART model raises its line for RXNE only, and keeps TXE set: there this moves the
    /// whole ring at once); on the board the interrupt does the work and this finds TXE mostly clear.
    std::uint32_t pumpTx(std::uint32_t maxBytes = static_cast<std::uint32_t>(kTxRingSize)) noexcept
        requires(kHasTxRing);

    /// Bytes queued in the transmit ring, not yet in DR.
    [[nodiscard]] std::size_t txPending() const noexcept
        requires(kHasTxRing)
    {
        return tx_.ring.size();
    }
    /// CR1.TXEIE is set: a TXE interrupt will move the queued bytes (and wake a WFI).
    [[nodiscard]] bool txInterruptArmed() const noexcept
        requires(kHasTxRing)
    {
        return (regs_.CR1 & UsartRegs::CR1_TXEIE) != 0;
    }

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

    /// USARTx_IRQHandler body with a transmit ring: the receive (onRxInterrupt), then, with TXEIE
    /// set, the ring into DR while TXE is set (pumpTx) and TXEIE cleared once the ring is empty
    /// (the loop sets it again with the next packet). Returns the bytes taken from DR.
    std::uint32_t onInterrupt() noexcept
        requires(kHasTxRing);

    [[nodiscard]] UsartCounters counters() const noexcept;
    [[nodiscard]] std::uint32_t brr() const noexcept { return brr_; }
    [[nodiscard]] std::size_t rxPending() const noexcept { return ring_.size(); }

private:
    enum class RxTake : std::uint8_t { None, Byte, Dropped };
    /// Reads SR then DR (the sequence that clears ORE/FE/NF/PE): Byte (a good byte in `byte`),
    /// Dropped (a byte with a framing or parity error), None (nothing was waiting).
    RxTake take(std::uint8_t& byte) noexcept;

    /// The transmit ring's state (TxRingSize > 0).
    struct TxState {
        SpscRing<std::uint8_t, (TxRingSize > 0 ? TxRingSize : 2)> ring{};
        std::atomic<std::uint32_t> sent{0};  ///< bytes to DR: the interrupt or the masked loop
        std::uint32_t dropped = 0;           ///< loop only
        std::uint32_t packets = 0;           ///< loop only
    };
    struct NoTx {};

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
    [[no_unique_address]] std::conditional_t<kHasTxRing, TxState, NoTx> tx_{};
};

/// The SLCAN line's USART (USART1): a 1 KiB receive ring, polled transmit. The RX ring holds a
/// DroneCAN node's burst of frames between two superloop passes (the AHRS's five-frame
/// ahrs.Solution and two nodes' nine-frame GetNodeInfo answers, 23 frames of up to 27 SLCAN
/// characters) while the control tick runs.
using Usart = BasicUsart<1024>;
// Compiled once, in usart.cpp (the images call it out of line, as before the template).
extern template class BasicUsart<1024>;

}  // namespace fsmc::hal::stm32f4

#include "fsmc/hal/stm32f4/usart_impl.hpp"  // the members' definitions (every ring size)
