// BasicUsart's members (usart.hpp), RM0090 §30.3 and §30.6: the definitions of every ring size.
// Usart (BasicUsart<1024>) is instantiated once, in usart.cpp; another size where it is used.
#pragma once

#include "fsmc/hal/stm32f4/usart.hpp"

namespace fsmc::hal::stm32f4 {
namespace usart_detail {

inline void bump(std::atomic<std::uint32_t>& counter, std::uint32_t by = 1u) noexcept {
    // Single writer (the interrupt, or the loop in polled mode): no read-modify-write atomic needed.
    counter.store(counter.load(std::memory_order_relaxed) + by, std::memory_order_relaxed);
}

}  // namespace usart_detail

template <std::size_t R, std::size_t T>
BasicUsart<R, T>::BasicUsart(UsartRegs& regs, std::uint32_t pclkHz, std::uint32_t baud) noexcept
    : regs_(regs), brr_(brrFor(pclkHz, baud)) {}

template <std::size_t R, std::size_t T>
bool BasicUsart<R, T>::init(bool rxInterrupt) noexcept {
    using U = UsartRegs;
    regs_.CR1 = 0;  // UE = 0: the other registers may be changed
    if (brr_ < 16u || brr_ > 0xFFFFu) return false;
    regs_.CR2 = 0;  // STOP = 00: 1 stop bit; no clock output
    regs_.CR3 = 0;  // no flow control, no DMA, no error interrupt
    regs_.BRR = brr_;
    rxInterrupt_ = rxInterrupt;
    // M = 0 (8 data bits), PCE = 0 (no parity), OVER8 = 0 (oversampling by 16). TXEIE stays off
    // until a packet is queued (a transmit ring): TXE is set while the line is idle.
    regs_.CR1 = U::CR1_UE | U::CR1_TE | U::CR1_RE | (rxInterrupt ? U::CR1_RXNEIE : 0u);
    return true;
}

template <std::size_t R, std::size_t T>
bool BasicUsart<R, T>::writeByte(std::uint8_t byte) noexcept
    requires(!kHasTxRing)
{
    if ((regs_.SR & UsartRegs::SR_TXE) == 0) return false;
    regs_.DR = byte;
    ++txBytes_;
    return true;
}

template <std::size_t R, std::size_t T>
std::size_t BasicUsart<R, T>::writeBlocking(const std::uint8_t* data, std::size_t size,
                                            std::uint32_t spinLimitPerByte) noexcept
    requires(!kHasTxRing)
{
    if (data == nullptr) return 0;
    for (std::size_t i = 0; i < size; ++i) {
        bool written = false;
        for (std::uint32_t spin = 0; spin < spinLimitPerByte && !written; ++spin) written = writeByte(data[i]);
        if (!written) {
            ++txTimeouts_;
            return i;
        }
    }
    return size;
}

template <std::size_t R, std::size_t T>
std::size_t BasicUsart<R, T>::writeBlocking(std::string_view text, std::uint32_t spinLimitPerByte) noexcept
    requires(!kHasTxRing)
{
    return writeBlocking(reinterpret_cast<const std::uint8_t*>(text.data()), text.size(), spinLimitPerByte);
}

template <std::size_t R, std::size_t T>
bool BasicUsart<R, T>::writePacket(const std::uint8_t* data, std::size_t size) noexcept
    requires(kHasTxRing)
{
    if (size == 0) return true;
    if (data == nullptr || size > T - tx_.ring.size()) {
        tx_.dropped += static_cast<std::uint32_t>(size);
        return false;
    }
    for (std::size_t i = 0; i < size; ++i) (void)tx_.ring.push(data[i]);  // room checked above
    ++tx_.packets;
    // After the bytes: an interrupt that finds the ring empty clears TXEIE, never after this set.
    // A read-modify-write the interrupt may split: it only ever clears TXEIE (with the ring
    // empty), and this writes it set again, so at worst one TXE interrupt finds nothing to send.
    regs_.CR1 = regs_.CR1 | UsartRegs::CR1_TXEIE;
    return true;
}

template <std::size_t R, std::size_t T>
std::uint32_t BasicUsart<R, T>::pumpTx(std::uint32_t maxBytes) noexcept
    requires(kHasTxRing)
{
    std::uint32_t n = 0;
    std::uint8_t byte = 0;
    // TXE first: a byte is taken from the ring only when DR can hold it.
    while (n < maxBytes && (regs_.SR & UsartRegs::SR_TXE) != 0 && tx_.ring.pop(byte)) {
        regs_.DR = byte;
        ++n;
    }
    if (n != 0) usart_detail::bump(tx_.sent, n);
    return n;
}

template <std::size_t R, std::size_t T>
std::uint32_t BasicUsart<R, T>::onInterrupt() noexcept
    requires(kHasTxRing)
{
    const std::uint32_t taken = onRxInterrupt();
    if ((regs_.CR1 & UsartRegs::CR1_TXEIE) != 0) {
        (void)pumpTx();
        if (tx_.ring.empty()) regs_.CR1 = regs_.CR1 & ~UsartRegs::CR1_TXEIE;
    }
    return taken;
}

template <std::size_t R, std::size_t T>
bool BasicUsart<R, T>::waitTransmitComplete(std::uint32_t spinLimit) noexcept {
    for (std::uint32_t spin = 0; spin < spinLimit; ++spin) {
        if ((regs_.SR & UsartRegs::SR_TC) != 0) return true;
    }
    return false;
}

template <std::size_t R, std::size_t T>
auto BasicUsart<R, T>::take(std::uint8_t& byte) noexcept -> RxTake {
    using U = UsartRegs;
    using usart_detail::bump;
    const std::uint32_t sr = regs_.SR;
    if ((sr & (U::SR_RXNE | U::SR_ORE)) == 0) return RxTake::None;
    // Reading DR after SR clears RXNE and the error flags ORE, NF, FE, PE (RM0090 §30.6.1).
    byte = static_cast<std::uint8_t>(regs_.DR & 0xFFu);
    if ((sr & U::SR_ORE) != 0) bump(rxOverruns_);  // DR holds the byte before the lost one(s): kept
    if ((sr & U::SR_NF) != 0) bump(noiseErrors_);  // sampled with noise, but a whole byte: kept
    if ((sr & U::SR_FE) != 0) {
        bump(framingErrors_);
        return RxTake::Dropped;
    }
    if ((sr & U::SR_PE) != 0) {
        bump(parityErrors_);
        return RxTake::Dropped;
    }
    // ORE without RXNE: DR was already read, nothing new (and ORE is now cleared).
    return (sr & U::SR_RXNE) != 0 ? RxTake::Byte : RxTake::None;
}

template <std::size_t R, std::size_t T>
std::uint32_t BasicUsart<R, T>::onRxInterrupt(std::uint32_t maxBytes) noexcept {
    std::uint32_t taken = 0;
    while (taken < maxBytes) {
        std::uint8_t byte = 0;
        const RxTake t = take(byte);
        if (t == RxTake::None) break;
        ++taken;
        if (t == RxTake::Byte && !ring_.push(byte)) usart_detail::bump(rxRingOverflows_);
    }
    return taken;
}

template <std::size_t R, std::size_t T>
bool BasicUsart<R, T>::readByte(std::uint8_t& byte) noexcept {
    const bool got = rxInterrupt_ ? ring_.pop(byte) : take(byte) == RxTake::Byte;
    if (got) ++rxBytes_;
    return got;
}

template <std::size_t R, std::size_t T>
UsartCounters BasicUsart<R, T>::counters() const noexcept {
    UsartCounters c;
    c.rxBytes = rxBytes_;
    c.rxOverruns = rxOverruns_.load(std::memory_order_relaxed);
    c.rxRingOverflows = rxRingOverflows_.load(std::memory_order_relaxed);
    c.framingErrors = framingErrors_.load(std::memory_order_relaxed);
    c.parityErrors = parityErrors_.load(std::memory_order_relaxed);
    c.noiseErrors = noiseErrors_.load(std::memory_order_relaxed);
    c.txBytes = txBytes_;
    c.txTimeouts = txTimeouts_;
    if constexpr (kHasTxRing) {
        c.txBytes = tx_.sent.load(std::memory_order_relaxed);
        c.txDropped = tx_.dropped;
        c.txPackets = tx_.packets;
    }
    return c;
}

}  // namespace fsmc::hal::stm32f4
