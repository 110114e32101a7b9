// USART driver, RM0090 §30.3 and §30.6.
#include "fsmc/hal/stm32f4/usart.hpp"

namespace fsmc::hal::stm32f4 {
namespace {

using U = UsartRegs;

void bump(std::atomic<std::uint32_t>& counter) noexcept {
    // Single writer (the interrupt, or the loop in polled mode): no read-modify-write atomic needed.
    counter.store(counter.load(std::memory_order_relaxed) + 1u, std::memory_order_relaxed);
}

}  // namespace

Usart::Usart(UsartRegs& regs, std::uint32_t pclkHz, std::uint32_t baud) noexcept
    : regs_(regs), brr_(brrFor(pclkHz, baud)) {}

bool Usart::init(bool rxInterrupt) noexcept {
    regs_.CR1 = 0;  // UE = 0: the other registers may be changed
    if (brr_ < 16u || brr_ > 0xFFFFu) return false;
    regs_.CR2 = 0;  // STOP = 00: 1 stop bit; no clock output
    regs_.CR3 = 0;  // no flow control, no DMA, no error interrupt
    regs_.BRR = brr_;
    rxInterrupt_ = rxInterrupt;
    // M = 0 (8 data bits), PCE = 0 (no parity), OVER8 = 0 (oversampling by 16).
    regs_.CR1 = U::CR1_UE | U::CR1_TE | U::CR1_RE | (rxInterrupt ? U::CR1_RXNEIE : 0u);
    return true;
}

bool Usart::writeByte(std::uint8_t byte) noexcept {
    if ((regs_.SR & U::SR_TXE) == 0) return false;
    regs_.DR = byte;
    ++txBytes_;
    return true;
}

std::size_t Usart::writeBlocking(const std::uint8_t* data, std::size_t size, std::uint32_t spinLimitPerByte) noexcept {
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

std::size_t Usart::writeBlocking(std::string_view text, std::uint32_t spinLimitPerByte) noexcept {
    return writeBlocking(reinterpret_cast<const std::uint8_t*>(text.data()), text.size(), spinLimitPerByte);
}

bool Usart::waitTransmitComplete(std::uint32_t spinLimit) noexcept {
    for (std::uint32_t spin = 0; spin < spinLimit; ++spin) {
        if ((regs_.SR & U::SR_TC) != 0) return true;
    }
    return false;
}

Usart::RxTake Usart::take(std::uint8_t& byte) noexcept {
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

std::uint32_t Usart::onRxInterrupt(std::uint32_t maxBytes) noexcept {
    std::uint32_t taken = 0;
    while (taken < maxBytes) {
        std::uint8_t byte = 0;
        const RxTake t = take(byte);
        if (t == RxTake::None) break;
        ++taken;
        if (t == RxTake::Byte && !ring_.push(byte)) bump(rxRingOverflows_);
    }
    return taken;
}

bool Usart::readByte(std::uint8_t& byte) noexcept {
    const bool got = rxInterrupt_ ? ring_.pop(byte) : take(byte) == RxTake::Byte;
    if (got) ++rxBytes_;
    return got;
}

UsartCounters Usart::counters() const noexcept {
    UsartCounters c;
    c.rxBytes = rxBytes_;
    c.rxOverruns = rxOverruns_.load(std::memory_order_relaxed);
    c.rxRingOverflows = rxRingOverflows_.load(std::memory_order_relaxed);
    c.framingErrors = framingErrors_.load(std::memory_order_relaxed);
    c.parityErrors = parityErrors_.load(std::memory_order_relaxed);
    c.noiseErrors = noiseErrors_.load(std::memory_order_relaxed);
    c.txBytes = txBytes_;
    c.txTimeouts = txTimeouts_;
    return c;
}

}  // namespace fsmc::hal::stm32f4
