// What the board's superloop (main.cpp) and the protocol headers (protocols/<protocol>.hpp) share:
// the loop's tick clock, cycle statistics, the painted stack and its high-water mark, and the
// text helpers of the FSMC-STATS line. Included by main.cpp's one translation unit only, so its
// contents have internal linkage there, as if written in main.cpp.
#pragma once

#include "fsmc/hal/clock.hpp"

#include <cstdint>

extern "C" std::uint32_t _sstack, _estack;

namespace fsmc::board {
namespace {  // NOLINT(cert-dcl59-cpp,google-build-namespaces): one translation unit (main.cpp)

/// The SLCAN link's node clock: one control period per tick (the PIL runs lock-step on the
/// sensor: the host's step is the board's period, whatever QEMU's speed).
class TickClock : public hal::Clock {
public:
    [[nodiscard]] std::uint64_t nowMicros() const noexcept override { return now_; }
    void advance(std::uint64_t us) noexcept { now_ += us; }
    /// After each tick: the clock moves on one period.
    void ticked(std::uint64_t periodUs) noexcept { advance(periodUs); }
    /// The superloop's schedule (TickSchedule) reads this: the same clock.
    [[nodiscard]] std::uint64_t scheduleMicros() const noexcept { return now_; }

private:
    std::uint64_t now_ = 0;
};

/// The SLCAN link's node clock for a protocol whose node must run without sensor traffic
/// (DroneCAN: NodeStatus, SafetyState and ArmingStatus on their timers, the transfer-ID timeout):
/// while samples come, one control period per tick, exactly as TickClock (the PIL's lock-step, so
/// the Q16 image's command stream keeps its bits); after kSilenceUs of the cycle counter
/// (SysTickCycles) without a tick it follows the cycle counter, and the next tick carries on from
/// the time it reached. The superloop's schedule reads scheduleMicros(), the lock-step time alone:
/// the line still ticks only on samples (no fail-safe ticks of its own, as with TickClock), while
/// the node's poll() sees its time go on. The first kSilenceUs of a silence are not counted (the
/// clock lags the cycle counter by that much after one): a PIL host slower than that between two
/// steps would otherwise move the node's clock, which the lock-step must not see.
template <class Cycles>
class SilenceClock : public hal::Clock {
public:
    static constexpr std::uint64_t kSilenceUs = 500'000;

    SilenceClock(const Cycles& cycles, std::uint32_t sysclkHz) noexcept
        : cycles_(cycles), cyclesPerUs_(sysclkHz / 1'000'000u == 0 ? 1u : sysclkHz / 1'000'000u) {}
    [[nodiscard]] std::uint64_t nowMicros() const noexcept override {
        // The cycle counter read back below the last tick's (its 64-bit extension read across a
        // SysTick wrap) is no silence: an unsigned difference would be "2^64 us".
        const std::uint64_t free = freeUs();
        const std::uint64_t idle = free > lastTickFreeUs_ ? free - lastTickFreeUs_ : 0u;
        return tickUs_ + (idle > kSilenceUs ? idle - kSilenceUs : 0u);
    }
    /// After each tick: one period on from now (the silence, if any, kept).
    void ticked(std::uint64_t periodUs) noexcept {
        tickUs_ = nowMicros() + periodUs;
        lastTickFreeUs_ = freeUs();
    }
    [[nodiscard]] std::uint64_t scheduleMicros() const noexcept { return tickUs_; }

private:
    [[nodiscard]] std::uint64_t freeUs() const noexcept { return cycles_.cycles64() / cyclesPerUs_; }

    const Cycles& cycles_;
    std::uint32_t cyclesPerUs_;
    std::uint64_t tickUs_ = 0;
    std::uint64_t lastTickFreeUs_ = 0;  ///< the cycle counter's time of the last tick [µs]
};

/// The bxCAN link's node clock: free-running microseconds from the superloop's cycle counter
/// (SysTickCycles), so the sensor timeout, the transfers' deadlines and the bus's time run on
/// while no frame comes. Safe from the link's interrupts (the driver stamps and expires frames).
template <class Cycles>
class CycleClock : public hal::Clock {
public:
    CycleClock(const Cycles& cycles, std::uint32_t sysclkHz) noexcept
        : cycles_(cycles), cyclesPerUs_(sysclkHz / 1'000'000u == 0 ? 1u : sysclkHz / 1'000'000u) {}
    [[nodiscard]] std::uint64_t nowMicros() const noexcept override { return cycles_.cycles64() / cyclesPerUs_; }
    /// The clock does not move with the tick.
    void ticked(std::uint64_t /*periodUs*/) noexcept {}
    /// The superloop's schedule (TickSchedule) reads this: the same clock.
    [[nodiscard]] std::uint64_t scheduleMicros() const noexcept { return nowMicros(); }

private:
    const Cycles& cycles_;
    std::uint32_t cyclesPerUs_;
};

/// When the superloop ticks: when a complete sensor sample has come, or when one and a half
/// control periods have passed on the node's clock since the last tick without one (the ticks
/// that find the sensor timed out and command the fail-safe; a sample late by less than half a
/// period is ticked once, on arrival, not twice). With TickClock the clock moves only with the
/// tick, so it ticks on samples alone (the PIL's lock-step); with CycleClock also on time.
class TickSchedule {
public:
    [[nodiscard]] bool due(std::uint32_t samples, std::uint64_t nowUs, std::uint64_t periodUs) const noexcept {
        return samples > 0 || nowUs - lastUs_ >= periodUs + periodUs / 2u;
    }
    /// After the tick and the clock's ticked(): the time it ended.
    void ticked(std::uint64_t nowUs) noexcept { lastUs_ = nowUs; }

private:
    std::uint64_t lastUs_ = 0;
};

struct CycleStats {
    std::uint64_t n = 0, sum = 0;
    std::uint32_t min = 0xFFFFFFFFu, max = 0;
    void add(std::uint32_t c) noexcept {
        ++n;
        sum += c;
        if (c < min) min = c;
        if (c > max) max = c;
    }
};

constexpr std::uint32_t kStackPaint = 0xA5A5A5A5u;

/// Fill the unused part of the stack with a pattern (from its bottom to just below the caller's
/// frame), so its high-water mark can be read at the end. Call it from appMain itself: it paints
/// up to its own frame.
[[gnu::noinline, maybe_unused]] void paintStack() noexcept {
    std::uint32_t* p = &_sstack;
    std::uint32_t* const limit = reinterpret_cast<std::uint32_t*>(__builtin_frame_address(0)) - 64;
    while (p < limit) *p++ = kStackPaint;
}

#if FSMC_SEMIHOSTING  // the FSMC-STATS line's helpers (a flight build has no console)
std::uint32_t stackHighWater() noexcept {
    const std::uint32_t* p = &_sstack;
    while (p < &_estack && *p == kStackPaint) ++p;
    return static_cast<std::uint32_t>(reinterpret_cast<std::uintptr_t>(&_estack) - reinterpret_cast<std::uintptr_t>(p));
}

/// Decimal text of an unsigned value into `out` (no printf on the board).
char* appendUint(char* out, std::uint64_t v) noexcept {
    char tmp[24];
    int n = 0;
    do {
        tmp[n++] = static_cast<char>('0' + v % 10);
        v /= 10;
    } while (v != 0);
    while (n > 0) *out++ = tmp[--n];
    return out;
}
char* appendText(char* out, const char* s) noexcept {
    while (*s != '\0') *out++ = *s++;
    return out;
}
#endif

}  // namespace
}  // namespace fsmc::board
