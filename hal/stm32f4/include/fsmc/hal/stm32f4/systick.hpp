// SysTick: a 24-bit down counter on the processor clock, free-running or as a periodic tick, and a
// hal::Clock built on the periodic tick.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>

#include "fsmc/hal/clock.hpp"
#include "fsmc/hal/stm32f4/registers.hpp"

namespace fsmc::hal::stm32f4 {

/// Free-running: reload 0xFFFFFF, no interrupt, counting down at the core clock (wraps every
/// 2^24 cycles: 99.9 ms at 168 MHz). Read the counter with sysTickNow().
inline void startSysTickFreeRunning(SysTickRegs& st) noexcept {
    st.CTRL = 0;
    st.LOAD = SysTickRegs::kMaxReload;
    st.VAL = 0;  // any write clears the counter and COUNTFLAG
    st.CTRL = SysTickRegs::CTRL_CLKSOURCE | SysTickRegs::CTRL_ENABLE;
}

/// Reload value for `rateHz` interrupts per second at `coreHz`: coreHz / rateHz - 1, or 0 when the
/// period does not fit 24 bits (or is shorter than 2 cycles).
[[nodiscard]] constexpr std::uint32_t sysTickReloadFor(std::uint32_t coreHz, std::uint32_t rateHz) noexcept {
    if (rateHz == 0) return 0;
    const std::uint32_t ticks = coreHz / rateHz;
    if (ticks < 2 || ticks - 1 > SysTickRegs::kMaxReload) return 0;
    return ticks - 1;
}

/// Periodic tick with its interrupt (SysTick_Handler). False, and SysTick untouched, if the period
/// does not fit.
inline bool startSysTickPeriodic(SysTickRegs& st, std::uint32_t coreHz, std::uint32_t rateHz) noexcept {
    const std::uint32_t reload = sysTickReloadFor(coreHz, rateHz);
    if (reload == 0) return false;
    st.CTRL = 0;
    st.LOAD = reload;
    st.VAL = 0;
    st.CTRL = SysTickRegs::CTRL_CLKSOURCE | SysTickRegs::CTRL_TICKINT | SysTickRegs::CTRL_ENABLE;
    return true;
}

[[nodiscard]] inline std::uint32_t sysTickNow(const SysTickRegs& st) noexcept { return st.VAL & SysTickRegs::kMaxReload; }

/// Cycles from counter value `start` to the later value `end` of the down counter whose reload is
/// `reload` (period reload + 1). Correct across at most one wrap.
[[nodiscard]] constexpr std::uint32_t elapsedTicks(std::uint32_t start, std::uint32_t end,
                                                   std::uint32_t reload = SysTickRegs::kMaxReload) noexcept {
    start &= SysTickRegs::kMaxReload;
    end &= SysTickRegs::kMaxReload;
    return start >= end ? start - end : start + (reload + 1u) - end;
}

/// A SysTick that counts like the free-running one (the same elapsedTicks() arithmetic, with
/// `Reload` as the reload) but interrupts once per period of 2^k cycles: a wake-up for a core
/// that sleeps in WFI, and a 32-bit cycle count across periods. Call onWrap() from
/// SysTick_Handler. now() may be called from thread mode with interrupts enabled (a wrap whose
/// interrupt is pending while they are masked is not counted until it is taken).
template <std::uint32_t Reload>
class SysTickCycles {
    static_assert(Reload >= 1 && Reload <= SysTickRegs::kMaxReload, "SysTick's reload is 24 bits");
    static_assert(((Reload + 1u) & Reload) == 0, "the period must be a power of two");

public:
    static constexpr std::uint32_t kReload = Reload;
    static constexpr std::uint32_t kPeriod = Reload + 1u;

    explicit SysTickCycles(SysTickRegs& regs) noexcept : regs_(regs) {}

    /// Periodic with its interrupt: LOAD = Reload, counter cleared, processor clock.
    void start() noexcept {
        regs_.CTRL = 0;
        regs_.LOAD = Reload;
        regs_.VAL = 0;
        regs_.CTRL = SysTickRegs::CTRL_CLKSOURCE | SysTickRegs::CTRL_TICKINT | SysTickRegs::CTRL_ENABLE;
    }

    /// SysTick_Handler: one period has passed.
    void onWrap() noexcept { wraps_.store(wraps_.load(std::memory_order_relaxed) + 1u, std::memory_order_release); }

    [[nodiscard]] std::uint32_t wraps() const noexcept { return wraps_.load(std::memory_order_acquire); }

    /// Cycles since start(), modulo 2^32 (a difference of two is right for up to 2^32 cycles:
    /// 25 s at 168 MHz).
    [[nodiscard]] std::uint32_t now() const noexcept {
        std::uint32_t before = 0;
        std::uint32_t value = 0;
        std::uint32_t after = 0;
        do {  // a wrap between the reads: VAL may belong to either period, read again
            before = wraps_.load(std::memory_order_acquire);
            value = regs_.VAL & SysTickRegs::kMaxReload;
            after = wraps_.load(std::memory_order_acquire);
        } while (before != after);
        const std::uint32_t intoPeriod = value > Reload ? 0u : Reload - value;
        return before * kPeriod + intoPeriod;
    }
    /// Cycles since start() without the 32-bit wrap (2^32 periods: 77 days at 168 MHz). The same
    /// reads as now(): safe from thread mode and from an interrupt of lower priority than SysTick.
    [[nodiscard]] std::uint64_t cycles64() const noexcept {
        std::uint32_t before = 0;
        std::uint32_t value = 0;
        std::uint32_t after = 0;
        do {
            before = wraps_.load(std::memory_order_acquire);
            value = regs_.VAL & SysTickRegs::kMaxReload;
            after = wraps_.load(std::memory_order_acquire);
        } while (before != after);
        const std::uint32_t intoPeriod = value > Reload ? 0u : Reload - value;
        return static_cast<std::uint64_t>(before) * kPeriod + intoPeriod;
    }

private:
    SysTickRegs& regs_;
    std::atomic<std::uint32_t> wraps_{0};
};

/// Monotonic microseconds from a periodic SysTick: call onTick() from SysTick_Handler.
/// nowMicros() may be called from thread mode or any interrupt of lower priority than SysTick.
/// The tick count is 32-bit: it wraps after 2^32 ticks (49.7 days at 1 kHz).
class SysTickClock final : public fsmc::hal::Clock {
public:
    SysTickClock(SysTickRegs& regs, std::uint32_t coreHz, std::uint32_t tickHz = 1000) noexcept
        : regs_(regs),
          coreHz_(coreHz),
          tickHz_(tickHz),
          reload_(sysTickReloadFor(coreHz, tickHz)),
          usPerTick_(tickHz != 0 && 1'000'000u % tickHz == 0 ? 1'000'000u / tickHz : 0u),
          cyclesPerUs_(coreHz % 1'000'000u == 0 ? coreHz / 1'000'000u : 0u) {}

    /// False if tickHz does not fit at coreHz.
    bool start() noexcept { return startSysTickPeriodic(regs_, coreHz_, tickHz_); }

    /// SysTick_Handler: one period has elapsed.
    void onTick() noexcept { ticks_.store(ticks_.load(std::memory_order_relaxed) + 1u, std::memory_order_release); }

    [[nodiscard]] std::uint32_t ticks() const noexcept { return ticks_.load(std::memory_order_acquire); }

    [[nodiscard]] std::uint64_t nowMicros() const noexcept override {
        if (reload_ == 0) return 0;  // unusable rate (also guards the divisions below)
        std::uint32_t before = 0;
        std::uint32_t value = 0;
        std::uint32_t after = 0;
        do {  // a tick between the two reads means VAL may belong to either period: read again
            before = ticks_.load(std::memory_order_acquire);
            value = regs_.VAL & SysTickRegs::kMaxReload;
            after = ticks_.load(std::memory_order_acquire);
        } while (before != after);
        const std::uint32_t intoPeriod = value > reload_ ? 0u : reload_ - value;
        if (usPerTick_ != 0 && cyclesPerUs_ != 0) {  // whole MHz and whole us per tick: no 64-bit division
            return static_cast<std::uint64_t>(before) * usPerTick_ + intoPeriod / cyclesPerUs_;
        }
        return static_cast<std::uint64_t>(before) * 1'000'000u / tickHz_ +
               static_cast<std::uint64_t>(intoPeriod) * 1'000'000u / coreHz_;
    }

    /// See BxCan::operator delete: never heap-allocated; keeps the global operator delete out.
    static void operator delete(void*, std::size_t) noexcept {}

private:
    SysTickRegs& regs_;
    std::uint32_t coreHz_;
    std::uint32_t tickHz_;
    std::uint32_t reload_;
    std::uint32_t usPerTick_;
    std::uint32_t cyclesPerUs_;
    std::atomic<std::uint32_t> ticks_{0};
};

}  // namespace fsmc::hal::stm32f4
