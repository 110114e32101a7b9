// bxCAN nominal bit timing (RM0090 §32.7.7) and a compile-time solver that finds it for a board's
// APB1 clock: the exact bit rate, the sample point nearest the one asked for.
//
// Sample point: the DroneCAN specification (§8 "Hardware design recommendations", "CAN bus
// parameters") recommends 87.5 % at every bit rate it lists, with a valid range of 75-90 % at
// 1 Mbit/s and 85-90 % at 500, 250 and 125 kbit/s; CiA 301 recommends 87.5 % too. The
// specification says nothing about the resynchronisation jump width: SJW is 1 tq here unless asked
// otherwise (both boards run from a crystal; SJW only has to cover oscillator drift).
#pragma once

#include <cstdint>

#include "fsmc/hal/stm32f2/clock_plan.hpp"
#include "fsmc/hal/stm32f4/clock.hpp"
#include "fsmc/hal/stm32f4/registers.hpp"

namespace fsmc::hal::stm32f4 {

/// Nominal bit timing in time quanta: bit = 1 (sync) + ts1 + ts2 quanta, one quantum = prescaler / pclk1.
struct BxCanBitTiming {
    std::uint16_t prescaler = 0;  ///< BRP + 1, 1..1024 (0: no timing found)
    std::uint8_t ts1 = 0;         ///< propagation + phase segment 1, 1..16 tq
    std::uint8_t ts2 = 0;         ///< phase segment 2, 1..8 tq
    std::uint8_t sjw = 0;         ///< resynchronisation jump width, 1..4 tq, <= ts2

    [[nodiscard]] constexpr bool valid() const noexcept {
        return prescaler >= 1 && prescaler <= 1024 && ts1 >= 1 && ts1 <= 16 && ts2 >= 1 && ts2 <= 8 && sjw >= 1 &&
               sjw <= 4 && sjw <= ts2;
    }
    [[nodiscard]] constexpr std::uint32_t quantaPerBit() const noexcept { return 1u + ts1 + ts2; }
    [[nodiscard]] constexpr std::uint32_t bitRate(std::uint32_t pclk1Hz) const noexcept {
        return valid() ? pclk1Hz / (static_cast<std::uint32_t>(prescaler) * quantaPerBit()) : 0u;
    }
    /// Sample point in 1/1000 of the bit (truncated): (1 + ts1) / (1 + ts1 + ts2).
    [[nodiscard]] constexpr std::uint32_t samplePointPermille() const noexcept {
        return (1000u * (1u + ts1)) / quantaPerBit();
    }
    /// CAN_BTR value (fields hold value - 1), without the LBKM/SILM test-mode bits.
    [[nodiscard]] constexpr std::uint32_t btr() const noexcept {
        return (static_cast<std::uint32_t>(sjw - 1u) << CanRegs::BTR_SJW_Pos) |
               (static_cast<std::uint32_t>(ts2 - 1u) << CanRegs::BTR_TS2_Pos) |
               (static_cast<std::uint32_t>(ts1 - 1u) << CanRegs::BTR_TS1_Pos) |
               (static_cast<std::uint32_t>(prescaler - 1u) << CanRegs::BTR_BRP_Pos);
    }
    friend constexpr bool operator==(const BxCanBitTiming&, const BxCanBitTiming&) noexcept = default;
};

/// The bit timing for `bitRate` from `pclk1Hz`: among the quanta counts per bit (4..25) that give
/// the rate exactly (pclk1 = prescaler x quanta x rate, prescaler 1..1024), the split whose sample
/// point (1 + ts1) / quanta is nearest `samplePointPermille`; on a tie the one with more quanta per
/// bit (finer resynchronisation), then the earlier sample point. SJW = min(sjw, ts2).
/// No exact solution (or bad arguments): a timing whose valid() is false (prescaler 0).
[[nodiscard]] constexpr BxCanBitTiming bxcanTiming(std::uint32_t pclk1Hz, std::uint32_t bitRate,
                                                   std::uint32_t samplePointPermille = 875,
                                                   std::uint8_t sjw = 1) noexcept {
    BxCanBitTiming best{};
    if (bitRate == 0 || pclk1Hz == 0 || sjw == 0 || samplePointPermille > 1000) return best;
    // Distance of a candidate: |1000 (1 + ts1) - target quanta| / quanta; compared as fractions.
    std::uint64_t bestNum = 0, bestDen = 0;
    for (std::uint32_t quanta = 25; quanta >= 4; --quanta) {
        const std::uint64_t perPrescaler = static_cast<std::uint64_t>(bitRate) * quanta;
        if (pclk1Hz % perPrescaler != 0) continue;
        const std::uint64_t prescaler = pclk1Hz / perPrescaler;
        if (prescaler < 1 || prescaler > 1024) continue;
        for (std::uint32_t ts2 = 1; ts2 <= 8; ++ts2) {  // later sample points first: a tie moves it earlier
            const std::uint32_t ts1 = quanta - 1u - ts2;
            if (ts1 < 1 || ts1 > 16) continue;
            const std::int64_t diff = 1000 * static_cast<std::int64_t>(1u + ts1) -
                                      static_cast<std::int64_t>(samplePointPermille) * quanta;
            const std::uint64_t num = static_cast<std::uint64_t>(diff < 0 ? -diff : diff);
            // num / quanta < bestNum / bestDen, or equal within the same quanta with an earlier point.
            const bool better = bestDen == 0 || num * bestDen < bestNum * quanta ||
                                (num * bestDen == bestNum * quanta && quanta == best.quantaPerBit());
            if (!better) continue;
            bestNum = num;
            bestDen = quanta;
            best = BxCanBitTiming{static_cast<std::uint16_t>(prescaler), static_cast<std::uint8_t>(ts1),
                                  static_cast<std::uint8_t>(ts2),
                                  static_cast<std::uint8_t>(sjw < ts2 ? sjw : ts2)};
        }
    }
    return best;
}

/// The bit timing for a board's clock plan (its APB1 clock feeds both bxCAN controllers).
[[nodiscard]] constexpr BxCanBitTiming bitTimingFor(const ClockPlan& plan, std::uint32_t bitRate = 1'000'000,
                                                    std::uint32_t samplePointPermille = 875) noexcept {
    return bxcanTiming(plan.pclk1Hz, bitRate, samplePointPermille);
}

// STM32F405, APB1 = 42 MHz.
/// 1 Mbit/s: BRP 3, 14 tq per bit (1 + 11 + 2), tq = 71.4 ns, sample point 12/14 = 85.7 % (7 tq
/// gives the same point; more quanta win), SJW 1 tq. CAN_BTR = 0x001A0002.
inline constexpr BxCanBitTiming kBitTiming1MbitF405 = bitTimingFor(kStm32f405Plan, 1'000'000);
static_assert(kBitTiming1MbitF405 == BxCanBitTiming{3, 11, 2, 1});
static_assert(kBitTiming1MbitF405.btr() == 0x001A'0002u);
static_assert(kBitTiming1MbitF405.samplePointPermille() == 857);
static_assert(kBitTiming1MbitF405.bitRate(42'000'000) == 1'000'000);
/// 500 kbit/s: BRP 6, 14 tq (1 + 11 + 2), sample point 85.7 %, SJW 1 tq. CAN_BTR = 0x001A0005.
inline constexpr BxCanBitTiming kBitTiming500kF405 = bitTimingFor(kStm32f405Plan, 500'000);
static_assert(kBitTiming500kF405 == BxCanBitTiming{6, 11, 2, 1});
static_assert(kBitTiming500kF405.btr() == 0x001A'0005u);
static_assert(kBitTiming500kF405.samplePointPermille() == 857);

// STM32F205, APB1 = 30 MHz.
/// 1 Mbit/s: BRP 2, 15 tq per bit (1 + 12 + 2), tq = 66.7 ns, sample point 13/15 = 86.7 %, SJW 1 tq.
/// CAN_BTR = 0x001B0001.
inline constexpr BxCanBitTiming kBitTiming1MbitF205 = bitTimingFor(fsmc::hal::stm32f2::kStm32f205Plan, 1'000'000);
static_assert(kBitTiming1MbitF205 == BxCanBitTiming{2, 12, 2, 1});
static_assert(kBitTiming1MbitF205.btr() == 0x001B'0001u);
static_assert(kBitTiming1MbitF205.samplePointPermille() == 866);
/// 500 kbit/s: BRP 4, 15 tq (1 + 12 + 2), sample point 86.7 %, SJW 1 tq. CAN_BTR = 0x001B0003.
inline constexpr BxCanBitTiming kBitTiming500kF205 = bitTimingFor(fsmc::hal::stm32f2::kStm32f205Plan, 500'000);
static_assert(kBitTiming500kF205 == BxCanBitTiming{4, 12, 2, 1});
static_assert(kBitTiming500kF205.btr() == 0x001B'0003u);
static_assert(kBitTiming500kF205.samplePointPermille() == 866);

}  // namespace fsmc::hal::stm32f4
