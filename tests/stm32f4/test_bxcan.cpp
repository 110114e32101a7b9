// The bxCAN driver against register fakes (plain CanRegs in RAM, flags pre-set by the test) and,
// for the transmit path, a small register-level model of the TX mailboxes attached through
// CanRegisterHooks: TXRQ takes a mailbox (TME cleared), RQCPx written 1 clears that mailbox's
// status bits, ABRQx is latched, and the test plays the bus (which pending mailbox wins
// arbitration, TXOK or an abort). Every expected register value is written out in full, as
// RM0090 §32.9 defines it.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <initializer_list>
#include <optional>
#include <span>
#include <vector>

#include "fsmc/can/protocol.hpp"
#include "fsmc/dronecan/node_io.hpp"
#include "fsmc/hal/stm32f4/bxcan.hpp"

namespace {

using namespace fsmc::hal::stm32f4;
using fsmc::hal::BusErrorState;
using fsmc::hal::CanFrame;
using fsmc::hal::IdFilter;
using fsmc::hal::IoResult;
using Filters = std::span<const IdFilter>;

// The flight controller's receive identifiers (docs/can-protocol.md): ARM_CMD, ATTITUDE, RATES,
// IMU_GYRO, IMU_ACCEL, MAG, SETPOINT.
constexpr std::array<std::uint32_t, 7> kFcRxIds{0x080, 0x110, 0x111, 0x112, 0x113, 0x114, 0x120};

// What a board would write: its lists fit its controller's banks.
static_assert(bxcanBanksFor(fsmc::can::kFcNodeFilters) == 2);
static_assert(bxcanBanksFor(fsmc::can::kVehicleNodeFilters) == 2);
static_assert(bxcanBanksFor(fsmc::dronecan::kDronecanFilters) == 1);
static_assert(bxcanBanksFor(Filters{}) == 1);
static_assert(bxcanBanksFor(fsmc::can::kFcNodeFilters) <= bxcanCan1Banks());
static_assert(bxcanBanksFor(fsmc::dronecan::kDronecanFilters) <= bxcanCan2Banks());
static_assert(bxcanCan1Banks(20) == 20 && bxcanCan2Banks(20) == 8 && bxcanCan2Banks(28) == 0);
static_assert(bxcanFiltersValid(fsmc::can::kFcNodeFilters) && bxcanFiltersValid(fsmc::dronecan::kDronecanFilters));

CanRegs canAtReset() {
    CanRegs c{};
    c.MCR = CanRegs::MCR_RESET_VALUE;  // SLEEP | DBF
    c.MSR = 0x0000'0C02u;              // SLAK, SAMP, RX
    c.TSR = 0x1C00'0000u;              // three empty mailboxes
    c.BTR = 0x0123'0000u;
    c.FMR = CanRegs::FMR_RESET_VALUE;
    return c;
}

BxCanConfig fcConfig() {
    BxCanConfig cfg;
    cfg.filters = fsmc::can::kFcNodeFilters;
    return cfg;
}

CanFrame frame(std::uint32_t id, std::uint8_t dlc, std::initializer_list<std::uint8_t> bytes, bool extended = false) {
    CanFrame f;
    f.id = id;
    f.extended = extended;
    f.dlc = dlc;
    std::size_t i = 0;
    for (const std::uint8_t b : bytes) f.data[i++] = b;
    return f;
}

struct ManualClock final : fsmc::hal::Clock {
    std::uint64_t t = 0;
    std::uint64_t nowMicros() const noexcept override { return t; }
};

// ============================================================================ bit timing
TEST(BxCanTiming, SolverGivesTheExactRateWithTheSamplePointNearest875) {
    // 42 MHz, 1 Mbit/s: 14 tq (BRP 3) and 7 tq (BRP 6) both give 12/14 = 6/7; more quanta win.
    EXPECT_EQ(bxcanTiming(42'000'000, 1'000'000), (BxCanBitTiming{3, 11, 2, 1}));
    EXPECT_EQ(bxcanTiming(42'000'000, 1'000'000).btr(), 0x001A'0002u);
    EXPECT_EQ(bxcanTiming(42'000'000, 500'000).btr(), 0x001A'0005u);
    // 42 MHz, 250 kbit/s: 8 tq (BRP 21) hits 87.5 % exactly; 24 tq would need TS1 = 20 > 16.
    EXPECT_EQ(bxcanTiming(42'000'000, 250'000), (BxCanBitTiming{21, 6, 1, 1}));
    EXPECT_EQ(bxcanTiming(42'000'000, 250'000).btr(), 0x0005'0014u);
    EXPECT_EQ(bxcanTiming(42'000'000, 250'000).samplePointPermille(), 875u);
    // 16 MHz (the HSI fallback), 1 Mbit/s: 16 tq and 8 tq are both exactly 87.5 %; 16 tq wins.
    EXPECT_EQ(bxcanTiming(16'000'000, 1'000'000), (BxCanBitTiming{1, 13, 2, 1}));
    EXPECT_EQ(bxcanTiming(16'000'000, 1'000'000).btr(), 0x001C'0000u);
    // 30 MHz: 15 tq, 13/15 = 86.7 %.
    EXPECT_EQ(bxcanTiming(30'000'000, 1'000'000).btr(), 0x001B'0001u);
    EXPECT_EQ(bxcanTiming(30'000'000, 500'000).btr(), 0x001B'0003u);
    // Another sample point: 42 MHz, 1 Mbit/s at 75 %: 21 tq (BRP 2), 16/21 = 76.2 %, is nearer
    // than 14 tq's 10/14 or 11/14 (71.4 / 78.6 %).
    EXPECT_EQ(bxcanTiming(42'000'000, 1'000'000, 750), (BxCanBitTiming{2, 15, 5, 1}));
    // Ties: 14 MHz, 1 Mbit/s at 75 %: 14 tq puts 10.5 quanta between 10 and 11 (equally near: the
    // earlier wins), 7 tq gives 5/7 = 10/14 (as near: more quanta win).
    EXPECT_EQ(bxcanTiming(14'000'000, 1'000'000, 750), (BxCanBitTiming{1, 9, 4, 1}));
    // SJW is capped by TS2.
    EXPECT_EQ(bxcanTiming(42'000'000, 1'000'000, 875, 4).sjw, 2u);
}

TEST(BxCanTiming, NoExactRateIsInvalidAndInitRefusesIt) {
    EXPECT_FALSE(bxcanTiming(41'000'000, 1'000'000).valid());  // 41 is prime: no 4..25 tq split
    EXPECT_FALSE(bxcanTiming(42'000'000, 0).valid());
    EXPECT_FALSE(bxcanTiming(42'000'000, 1'000'000, 1001).valid());
    EXPECT_EQ(bxcanTiming(41'000'000, 1'000'000).bitRate(41'000'000), 0u);
    CanRegs regs = canAtReset();
    regs.MSR = CanRegs::MSR_INAK;
    BxCan can(regs);
    BxCanConfig cfg = fcConfig();
    cfg.timing = bxcanTiming(41'000'000, 1'000'000);
    EXPECT_EQ(can.init(cfg), CanInitResult::InvalidTiming);
    EXPECT_EQ(regs.MCR, CanRegs::MCR_RESET_VALUE);  // untouched
}

TEST(BxCanTiming, EachBoardsClockPlanGetsItsTimingInsideTheDroneCanRange) {
    EXPECT_EQ(bitTimingFor(kStm32f405Plan), kBitTiming1MbitF405);
    EXPECT_EQ(bitTimingFor(fsmc::hal::stm32f2::kStm32f205Plan, 500'000), kBitTiming500kF205);
    // DroneCAN specification §8 (CAN bus parameters): 75-90 % at 1 Mbit/s, 85-90 % at 500 kbit/s.
    for (const BxCanBitTiming& t : {kBitTiming1MbitF405, kBitTiming1MbitF205}) {
        EXPECT_GE(t.samplePointPermille(), 750u);
        EXPECT_LE(t.samplePointPermille(), 900u);
    }
    for (const BxCanBitTiming& t : {kBitTiming500kF405, kBitTiming500kF205}) {
        EXPECT_GE(t.samplePointPermille(), 850u);
        EXPECT_LE(t.samplePointPermille(), 900u);
    }
    EXPECT_EQ(kBitTiming1MbitF205.bitRate(30'000'000), 1'000'000u);
    EXPECT_EQ(kBitTiming500kF205.bitRate(30'000'000), 500'000u);
    EXPECT_EQ(kBitTiming500kF405.bitRate(42'000'000), 500'000u);
    EXPECT_EQ(kBitTiming1MbitF205.quantaPerBit(), 15u);
    EXPECT_EQ(kBitTiming1MbitF405.quantaPerBit(), 14u);
}

// ============================================================================ init
TEST(BxCan, InitEntersInitModeSetsMcrAndExactBtrThenStartLeaves) {
    CanRegs regs = canAtReset();
    regs.MSR = CanRegs::MSR_INAK;  // the controller acknowledges initialisation mode
    BxCan can(regs);
    ASSERT_EQ(can.init(fcConfig()), CanInitResult::Ok);
    // SLEEP cleared; INRQ | ABOM (6) | DBF (16); TXFP = NART = RFLM = TTCM = AWUM = 0.
    EXPECT_EQ(regs.MCR, 0x0001'0041u);
    // SJW = 1 (00 << 24), TS2 = 2 (001 << 20), TS1 = 11 (1010 << 16), BRP = 3 (2): 1 Mbit/s at 42 MHz.
    EXPECT_EQ(regs.BTR, 0x001A'0002u);
    EXPECT_EQ(regs.IER, 0u);

    regs.MSR = 0;  // INAK cleared: 11 recessive bits seen, normal mode
    ASSERT_EQ(can.start(), CanInitResult::Ok);
    EXPECT_EQ(regs.MCR, 0x0001'0040u);  // INRQ cleared
    // TMEIE (0) | FMPIE0 (1) | FOVIE0 (3) | EWGIE (8) | EPVIE (9) | BOFIE (10) | ERRIE (15).
    EXPECT_EQ(regs.IER, 0x0000'870Bu);
}

TEST(BxCan, TestModesAndTheF205Timing) {
    CanRegs regs = canAtReset();
    regs.MSR = CanRegs::MSR_INAK;
    BxCan can(regs);
    BxCanConfig cfg = fcConfig();
    cfg.loopback = true;
    cfg.silent = true;
    cfg.timing = kBitTiming1MbitF205;
    ASSERT_EQ(can.init(cfg), CanInitResult::Ok);
    EXPECT_EQ(regs.BTR, 0xC01B'0001u);
    EXPECT_EQ(regs.MCR, 0x0001'0041u);
}

TEST(BxCan, EnterInitTimesOutWhenInakNeverComes) {
    CanRegs regs = canAtReset();
    regs.MSR = 0;
    BxCan can(regs);
    BxCanConfig cfg = fcConfig();
    cfg.spinLimit = 100;
    EXPECT_EQ(can.init(cfg), CanInitResult::EnterInitTimeout);
    EXPECT_EQ(regs.MCR, 0x0001'0001u);  // INRQ requested, SLEEP cleared; nothing else written
    EXPECT_EQ(regs.BTR, 0x0123'0000u);
    EXPECT_EQ(regs.FMR, CanRegs::FMR_RESET_VALUE);

    regs.MSR = CanRegs::MSR_INAK | CanRegs::MSR_SLAK;  // still asleep: not yet in init mode
    EXPECT_EQ(can.init(cfg), CanInitResult::EnterInitTimeout);
}

TEST(BxCan, StartTimesOutWhenInakStaysSet) {
    CanRegs regs = canAtReset();
    regs.MSR = CanRegs::MSR_INAK;
    BxCan can(regs);
    ASSERT_EQ(can.init(fcConfig()), CanInitResult::Ok);
    EXPECT_EQ(can.start(1000), CanInitResult::LeaveInitTimeout);  // e.g. RX held dominant
    EXPECT_EQ(regs.IER, 0u);
}

TEST(BxCan, RejectsBadFiltersBeforeTouchingHardware) {
    CanRegs regs = canAtReset();
    regs.MSR = CanRegs::MSR_INAK;
    BxCan can(regs);
    BxCanConfig cfg;
    const std::array<IdFilter, 2> badStd{{{0x100, 0x7FF, false}, {0x800, 0x7FF, false}}};
    cfg.filters = badStd;
    EXPECT_EQ(can.init(cfg), CanInitResult::InvalidFilterId);
    const std::array<IdFilter, 1> badExt{{{0x2000'0000, 0, true}}};
    cfg.filters = badExt;
    EXPECT_EQ(can.init(cfg), CanInitResult::InvalidFilterId);
    std::array<IdFilter, 57> many{};  // 57 exact standard IDs: 15 banks of four
    for (std::size_t i = 0; i < many.size(); ++i) many[i] = IdFilter{static_cast<std::uint32_t>(i), 0x7FF, false};
    EXPECT_EQ(bxcanBanksFor(many), 15u);
    cfg.filters = many;
    EXPECT_EQ(can.init(cfg), CanInitResult::TooManyFilters);
    EXPECT_EQ(regs.MCR, CanRegs::MCR_RESET_VALUE);
    EXPECT_EQ(regs.FMR, CanRegs::FMR_RESET_VALUE);
    cfg.filters = std::span<const IdFilter>(many).first(56);  // 14 banks: exactly CAN1's
    EXPECT_EQ(can.init(cfg), CanInitResult::Ok);
    EXPECT_EQ(regs.FA1R, 0x3FFFu);
    EXPECT_EQ(regs.FM1R, 0x3FFFu);
    EXPECT_EQ(regs.filter[13].FR2, ((55u << 5) << 16) | (54u << 5));
}

// ============================================================================ filter plan
TEST(BxCanFilters, FcNodeListIsOneListBankAndOneMaskBank) {
    constexpr BxCanFilterPlan plan = planBxcanFilters(fsmc::can::kFcNodeFilters);
    static_assert(plan.valid && plan.banks == 2);
    // Bank 0: the exact ones, ARM_CMD 0x080, MAG 0x114 and SETPOINT 0x120, 16-bit list (STID << 5),
    // the unused slot repeating 0x120.
    EXPECT_EQ(plan.bank[0].mode, BxCanBankMode::List16);
    EXPECT_EQ(plan.bank[0].fr1, 0x2280'1000u);
    EXPECT_EQ(plan.bank[0].fr2, 0x2400'2400u);
    EXPECT_EQ(plan.bank[0].filterOfSlot, (std::array<std::uint8_t, 4>{0, 3, 4, 4}));
    // Bank 1: ATTITUDE/RATES 0x110 and IMU_GYRO/IMU_ACCEL 0x112, mask 0x7FE, 16-bit mask: mask
    // (0x7FE << 5) | RTR | IDE = 0xFFD8, ids 0x110 << 5 = 0x2200 and 0x112 << 5 = 0x2240.
    EXPECT_EQ(plan.bank[1].mode, BxCanBankMode::Mask16);
    EXPECT_EQ(plan.bank[1].fr1, 0xFFD8'2200u);
    EXPECT_EQ(plan.bank[1].fr2, 0xFFD8'2240u);
    EXPECT_EQ(plan.bank[1].filterOfSlot[0], 1);
    EXPECT_EQ(plan.bank[1].filterOfSlot[1], 2);
}

TEST(BxCanFilters, VehicleAndDronecanLists) {
    const BxCanFilterPlan v = planBxcanFilters(fsmc::can::kVehicleNodeFilters);
    ASSERT_EQ(v.banks, 2u);
    EXPECT_EQ(v.bank[0].mode, BxCanBankMode::List16);  // FC_TARGET 0x203 in all four slots
    EXPECT_EQ(v.bank[0].fr1, 0x4060'4060u);
    EXPECT_EQ(v.bank[0].fr2, 0x4060'4060u);
    EXPECT_EQ(v.bank[1].mode, BxCanBankMode::Mask16);  // MOMENT_CMD 0x10x, telemetry 0x30x
    EXPECT_EQ(v.bank[1].fr1, 0xFE18'2000u);
    EXPECT_EQ(v.bank[1].fr2, 0xFE18'6000u);
    EXPECT_EQ(v.bank[1].filterOfSlot[0], 0);
    EXPECT_EQ(v.bank[1].filterOfSlot[1], 2);

    // DroneCAN: every extended data frame. One 32-bit mask bank: id IDE, mask IDE | RTR.
    const BxCanFilterPlan d = planBxcanFilters(fsmc::dronecan::kDronecanFilters);
    ASSERT_EQ(d.banks, 1u);
    EXPECT_EQ(d.bank[0].mode, BxCanBankMode::Mask32);
    EXPECT_EQ(d.bank[0].fr1, 0x0000'0004u);
    EXPECT_EQ(d.bank[0].fr2, 0x0000'0006u);
}

TEST(BxCanFilters, MixedListGroupsAndCountsBanks) {
    const std::array<IdFilter, 7> list{{
        {0x155, 0x7FF, false},            // exact standard
        {0x1234500, 0x1FFFFF00, true},    // masked extended
        {0x0FFFFFFF, 0x1FFFFFFF, true},   // exact extended
        {0x300, 0x7F0, false},            // masked standard
        {0x1ABCDE, 0x1FFFFFFF, true},     // exact extended
        {0x7FF, 0xFFFFFFFF, false},       // exact (mask bits above 11 do not matter)
        {0x00010000, 0x00FF0000, true},   // masked extended
    }};
    EXPECT_EQ(bxcanBanksFor(list), 1u + 1u + 1u + 2u);
    const BxCanFilterPlan p = planBxcanFilters(list);
    ASSERT_EQ(p.banks, 5u);
    EXPECT_EQ(p.bank[0].mode, BxCanBankMode::List16);
    EXPECT_EQ(p.bank[0].fr1, 0xFFE0'2AA0u);  // 0x7FF << 5 | 0x155 << 5
    EXPECT_EQ(p.bank[0].fr2, 0xFFE0'FFE0u);
    EXPECT_EQ(p.bank[1].mode, BxCanBankMode::List32);
    EXPECT_EQ(p.bank[1].fr1, 0x7FFF'FFFCu);  // 0x0FFFFFFF << 3 | IDE
    EXPECT_EQ(p.bank[1].fr2, 0x00D5'E6F4u);  // 0x1ABCDE << 3 | IDE
    EXPECT_EQ(p.bank[2].mode, BxCanBankMode::Mask16);
    EXPECT_EQ(p.bank[2].fr1, 0xFE18'6000u);
    EXPECT_EQ(p.bank[3].mode, BxCanBankMode::Mask32);
    EXPECT_EQ(p.bank[3].fr1, 0x091A'2804u);  // 0x1234500 << 3 | IDE
    EXPECT_EQ(p.bank[3].fr2, 0xFFFF'F806u);  // 0x1FFFFF00 << 3 | IDE | RTR
    EXPECT_EQ(p.bank[4].fr1, 0x0008'0004u);
    EXPECT_EQ(p.bank[4].fr2, 0x07F8'0006u);
    // FMI: bank 0 slots 0-3, bank 1 4-5, bank 2 6-7, bank 3 8, bank 4 9.
    const std::array<int, 11> fmiToIndex{0, 5, 5, 5, 2, 4, 3, 3, 1, 6, -1};
    for (std::uint32_t fmi = 0; fmi < fmiToIndex.size(); ++fmi) {
        EXPECT_EQ(p.filterForFmi(fmi), fmiToIndex[fmi]) << fmi;
    }
    // A list too long for all 28 banks: counted, only 28 filled.
    std::array<IdFilter, 200> big{};
    for (std::size_t i = 0; i < big.size(); ++i) big[i] = IdFilter{static_cast<std::uint32_t>(i), 0x7FF, false};
    const BxCanFilterPlan b = planBxcanFilters(big);
    EXPECT_EQ(b.banks, 50u);
    EXPECT_EQ(b.bank[27].fr2, ((111u << 5) << 16) | (110u << 5));
}

/// The hardware's filtering (RM0090 §32.7.4) over banks [first, end) of the block `regs`: the FMI
/// of the matching filter (32-bit before 16-bit, list before mask, then the lower number; the
/// numbering counts every FIFO 0 bank from `first`, active or not), or nothing.
std::optional<std::uint32_t> hardwareMatch(const CanRegs& regs, const CanFrame& f, std::uint32_t first = 0,
                                           std::uint32_t end = 14) {
    const std::uint32_t img32 = f.extended ? ((f.id << 3) | 0x4u) : (f.id << 21);
    const std::uint32_t img16 = f.extended ? (((f.id >> 18) << 5) | 0x8u | ((f.id >> 15) & 0x7u)) : (f.id << 5);
    std::optional<std::uint32_t> best;
    int bestRank = 99;
    std::uint32_t number = 0;
    for (std::uint32_t bank = first; bank < end; ++bank) {
        const std::uint32_t bit = 1u << bank;
        if ((regs.FFA1R & bit) != 0) continue;  // FIFO 1: numbered there
        const bool list = (regs.FM1R & bit) != 0, wide = (regs.FS1R & bit) != 0;
        const bool active = (regs.FA1R & bit) != 0;
        const std::uint32_t r1 = regs.filter[bank].FR1, r2 = regs.filter[bank].FR2;
        const int rank = (wide ? 0 : 2) + (list ? 0 : 1);
        const auto hit = [&](std::uint32_t n) {
            if (active && rank < bestRank) {
                best = n;
                bestRank = rank;
            }
        };
        if (wide && list) {
            if (img32 == r1) hit(number);
            if (img32 == r2) hit(number + 1);
            number += 2;
        } else if (wide) {
            if ((img32 & r2) == (r1 & r2)) hit(number);
            number += 1;
        } else if (list) {
            const std::array<std::uint32_t, 4> w{r1 & 0xFFFFu, r1 >> 16, r2 & 0xFFFFu, r2 >> 16};
            for (std::uint32_t k = 0; k < 4; ++k) {
                if (img16 == w[k]) hit(number + k);
            }
            number += 4;
        } else {
            const std::array<std::uint32_t, 2> r{r1, r2};
            for (std::uint32_t k = 0; k < 2; ++k) {
                const std::uint32_t id = r[k] & 0xFFFFu, mask = r[k] >> 16;
                if ((img16 & mask) == (id & mask)) hit(number + k);
            }
            number += 2;
        }
    }
    return best;
}

TEST(BxCanFilters, EachNodesBanksTakeExactlyItsFramesAndFmiNamesTheFilter) {
    // The receive lists every backend installs, in the driver's banks: every standard ID and a
    // sample of extended ones are accepted exactly when the list says, and the FMI the hardware
    // would report maps back to a filter of the list that accepts the frame.
    const std::array<std::uint32_t, 6> extIds{0x110u, 0x100u, 0x1ABCDEu, 0x1FFFFFFFu, 0x0u, 0x1401'2345u};
    for (const Filters filters : {Filters(fsmc::can::kFcNodeFilters), Filters(fsmc::can::kVehicleNodeFilters),
                                  Filters(fsmc::dronecan::kDronecanFilters)}) {
        CanRegs regs = canAtReset();
        regs.MSR = CanRegs::MSR_INAK;
        regs.FS1R = 0x0FFF'FFFFu;  // left-over configuration the driver must override
        regs.FM1R = 0x0FFF'FFFFu;
        regs.FFA1R = 0x0FFF'FFFFu;
        BxCan can(regs);
        BxCanConfig cfg;
        cfg.filters = filters;
        ASSERT_EQ(can.init(cfg), CanInitResult::Ok);
        const BxCanFilterPlan plan = planBxcanFilters(filters);
        int accepted = 0;
        const auto check = [&](const CanFrame& f) {
            const std::optional<std::uint32_t> fmi = hardwareMatch(regs, f);
            ASSERT_EQ(fmi.has_value(), fsmc::hal::accepted(filters, f)) << std::hex << f.id;
            if (!fmi) return;
            ++accepted;
            const int index = plan.filterForFmi(*fmi);
            ASSERT_GE(index, 0);
            EXPECT_TRUE(filters[static_cast<std::size_t>(index)].accepts(f)) << std::hex << f.id;
        };
        for (std::uint32_t id = 0; id <= 0x7FF; ++id) check(frame(id, 8, {}));
        for (const std::uint32_t id : extIds) check(frame(id, 8, {}, true));
        if (filters.data() == fsmc::can::kFcNodeFilters.data()) { EXPECT_EQ(accepted, 7); }
        if (filters.data() == fsmc::can::kVehicleNodeFilters.data()) { EXPECT_EQ(accepted, 16 + 1 + 16); }
        if (filters.data() == fsmc::dronecan::kDronecanFilters.data()) { EXPECT_EQ(accepted, 6); }
    }
    for (const std::uint32_t id : kFcRxIds) {
        EXPECT_TRUE(fsmc::hal::accepted(fsmc::can::kFcNodeFilters, frame(id, 8, {}))) << std::hex << id;
    }
}

TEST(BxCanFilters, FcListInCan1sRegistersExactly) {
    CanRegs regs = canAtReset();
    regs.MSR = CanRegs::MSR_INAK;
    regs.FS1R = 0x0FFF'FFFFu;   // left-over configuration the driver must override for CAN1's banks
    regs.FFA1R = 0x0FFF'FFFFu;
    regs.FA1R = 0x0FFF'FFFFu;   // CAN1's banks 0..13 are deactivated; CAN2's 14..27 untouched
    BxCan can(regs);
    ASSERT_EQ(can.init(fcConfig()), CanInitResult::Ok);
    EXPECT_EQ(regs.filter[0].FR1, 0x2280'1000u);  // ARM_CMD, MAG
    EXPECT_EQ(regs.filter[0].FR2, 0x2400'2400u);  // SETPOINT, repeated
    EXPECT_EQ(regs.filter[1].FR1, 0xFFD8'2200u);  // ATTITUDE/RATES
    EXPECT_EQ(regs.filter[1].FR2, 0xFFD8'2240u);  // IMU_GYRO/IMU_ACCEL
    EXPECT_EQ(regs.FM1R, 0x0000'0001u);   // bank 0: identifier list, bank 1: mask
    EXPECT_EQ(regs.FS1R, 0x0FFF'C000u);   // CAN1's banks: dual 16-bit; CAN2's kept
    EXPECT_EQ(regs.FFA1R, 0x0FFF'C000u);  // CAN1's banks: FIFO 0
    EXPECT_EQ(regs.FA1R, 0x0FFF'C003u);   // banks 0 and 1 of CAN1 active
    EXPECT_EQ(regs.FMR, 0x2A1C'0E00u);    // FINIT cleared, CAN2SB = 14 kept
    EXPECT_EQ(can.firstBank(), 0u);
    EXPECT_EQ(can.endBank(), 14u);
}

TEST(BxCanFilters, EmptyListAcceptsEverything) {
    CanRegs regs = canAtReset();
    regs.MSR = CanRegs::MSR_INAK;
    regs.filter[0].FR1 = 0x1234u;
    regs.FM1R = 0x1u;
    BxCan can(regs);
    ASSERT_EQ(can.init(BxCanConfig{}), CanInitResult::Ok);
    EXPECT_EQ(regs.filter[0].FR1, 0u);
    EXPECT_EQ(regs.filter[0].FR2, 0u);
    EXPECT_EQ(regs.FS1R, 0x1u);  // 32-bit
    EXPECT_EQ(regs.FM1R, 0x0u);  // mask mode, mask 0
    EXPECT_EQ(regs.FA1R, 0x1u);
    EXPECT_TRUE(hardwareMatch(regs, frame(0x7FF, 0, {})).has_value());
    EXPECT_TRUE(hardwareMatch(regs, frame(0x1FFF'FFFF, 0, {}, true)).has_value());
    EXPECT_EQ(planBxcanFilters(Filters{}).filterForFmi(0), -1);  // no filter of a list matched
}

// ============================================================================ CAN2
TEST(BxCanDual, Can2WritesItsBanksThroughCan1sBlock) {
    CanRegs can1 = canAtReset(), can2 = canAtReset();
    can1.MSR = CanRegs::MSR_INAK;
    can2.MSR = CanRegs::MSR_INAK;
    BxCan first(can1);
    BxCan second(can2, nullptr, &can1);
    BxCanConfig c1 = fcConfig();
    c1.can2StartBank = 20;  // CAN1 0..19, CAN2 20..27
    BxCanConfig c2;
    c2.filters = fsmc::dronecan::kDronecanFilters;
    c2.can2StartBank = 20;
    c2.timing = kBitTiming500kF405;
    ASSERT_EQ(first.init(c1), CanInitResult::Ok);
    ASSERT_EQ(second.init(c2), CanInitResult::Ok);
    EXPECT_EQ(second.firstBank(), 20u);
    EXPECT_EQ(second.endBank(), 28u);
    // CAN2's bank 20 in CAN1's filter registers; CAN1's banks 0, 1 untouched by CAN2's init.
    EXPECT_EQ(can1.filter[20].FR1, 0x4u);
    EXPECT_EQ(can1.filter[20].FR2, 0x6u);
    EXPECT_EQ(can1.filter[0].FR1, 0x2280'1000u);
    EXPECT_EQ(can1.FA1R, 0x0010'0003u);
    EXPECT_EQ(can1.FS1R, 0x0010'0000u);
    EXPECT_EQ(can1.FM1R, 0x0000'0001u);
    EXPECT_EQ(can1.FMR, 0x2A1C'1400u);  // CAN2SB = 20, FINIT cleared
    // Each controller's own MCR/BTR; CAN2's block has no filter writes.
    EXPECT_EQ(can1.BTR, 0x001A'0002u);
    EXPECT_EQ(can2.BTR, 0x001A'0005u);
    EXPECT_EQ(can2.MCR, 0x0001'0041u);
    EXPECT_EQ(can2.FMR, CanRegs::FMR_RESET_VALUE);
    EXPECT_EQ(can2.FA1R, 0u);
    EXPECT_EQ(can2.filter[20].FR2, 0u);
    // The hardware's view of CAN2's banks: extended frames only.
    EXPECT_TRUE(hardwareMatch(can1, frame(0x1ABCDE, 8, {}, true), 20, 28).has_value());
    EXPECT_FALSE(hardwareMatch(can1, frame(0x080, 8, {}), 20, 28).has_value());
    // Re-initialising CAN1 leaves CAN2's bank alone.
    ASSERT_EQ(first.init(c1), CanInitResult::Ok);
    EXPECT_EQ(can1.FA1R, 0x0010'0003u);
    EXPECT_EQ(can1.FS1R, 0x0010'0000u);
}

TEST(BxCanDual, BankSplitLimitsEachController) {
    CanRegs can1 = canAtReset(), can2 = canAtReset();
    can1.MSR = CanRegs::MSR_INAK;
    can2.MSR = CanRegs::MSR_INAK;
    BxCan first(can1);
    BxCan second(can2, nullptr, &can1);
    BxCanConfig cfg = fcConfig();  // 2 banks
    cfg.can2StartBank = 0;
    EXPECT_EQ(first.init(cfg), CanInitResult::InvalidBankSplit);  // CAN1 with no bank
    cfg.can2StartBank = 28;
    EXPECT_EQ(second.init(cfg), CanInitResult::InvalidBankSplit);  // CAN2 with no bank
    cfg.can2StartBank = 29;
    EXPECT_EQ(first.init(cfg), CanInitResult::InvalidBankSplit);
    EXPECT_EQ(can1.MCR, CanRegs::MCR_RESET_VALUE);
    cfg.can2StartBank = 27;  // CAN2: one bank
    EXPECT_EQ(second.init(cfg), CanInitResult::TooManyFilters);
    cfg.can2StartBank = 26;  // two
    EXPECT_EQ(second.init(cfg), CanInitResult::Ok);
    EXPECT_EQ(can1.FA1R, 0x0C00'0000u);
    EXPECT_EQ(can1.FMR, 0x2A1C'1A00u);
    // CAN1 alone may own all 28 banks: 112 exact standard IDs.
    std::array<IdFilter, 112> ids{};
    for (std::size_t i = 0; i < ids.size(); ++i) ids[i] = IdFilter{static_cast<std::uint32_t>(0x100 + i), 0x7FF, false};
    BxCanConfig all;
    all.filters = ids;
    all.can2StartBank = 28;
    EXPECT_EQ(first.init(all), CanInitResult::Ok);
    EXPECT_EQ(can1.FA1R, 0x0FFF'FFFFu);
    EXPECT_EQ(can1.FMR, 0x2A1C'1C00u);
    all.can2StartBank = 14;
    EXPECT_EQ(first.init(all), CanInitResult::TooManyFilters);
}

// ============================================================================ transmit
/// The TX side of a bxCAN as RM0090 §32.7.1 and §32.9.2 describe it, on a CanRegs block.
class TxModel final : public CanRegisterObserver {  // NOLINT(cppcoreguidelines-virtual-class-destructor): final, never deleted through the base (its destructor is protected)
public:
    explicit TxModel(CanRegs& regs) : regs_(regs) {
        CanRegisterHooks::attach(&regs, &regs + 1, this);
    }
    ~TxModel() { CanRegisterHooks::detach(this); }
    TxModel(const TxModel&) = delete;
    TxModel& operator=(const TxModel&) = delete;

    void written(CanReg& reg, std::uint32_t previous) noexcept override {
        const std::uint32_t v = reg;
        if (&reg == &regs_.TSR) {
            tsrWrites.push_back(v);
            std::uint32_t tsr = previous;
            for (std::size_t b = 0; b < 3; ++b) {
                const unsigned s = 8u * static_cast<unsigned>(b);
                if ((v & (CanRegs::TSR_RQCP0 << s)) != 0) tsr &= ~(0xFu << s);  // RQCP, TXOK, ALST, TERR
                if ((v & (CanRegs::TSR_ABRQ0 << s)) != 0 && (tsr & (CanRegs::TSR_TME0 << b)) == 0) {
                    tsr |= CanRegs::TSR_ABRQ0 << s;
                }
            }
            reg.set(tsr);
            return;
        }
        for (std::size_t b = 0; b < 3; ++b) {
            if (&reg == &regs_.tx[b].TIR && (v & CanRegs::TIR_TXRQ) != 0) {
                const unsigned s = 8u * static_cast<unsigned>(b);
                // TXRQ: the mailbox leaves empty; its RQCP/TXOK/ALST/TERR are cleared.
                regs_.TSR.set(regs_.TSR & ~(CanRegs::TSR_TME0 << b) & ~(0xFu << s));
                loads.push_back(static_cast<int>(b));
            }
        }
    }

    [[nodiscard]] bool pending(std::size_t b) const { return (regs_.TSR & (CanRegs::TSR_TME0 << b)) == 0; }
    [[nodiscard]] bool abortRequested(std::size_t b) const {
        return (regs_.TSR & (CanRegs::TSR_ABRQ0 << (8u * static_cast<unsigned>(b)))) != 0;
    }
    [[nodiscard]] CanFrame content(std::size_t b) const {
        const CanTxMailbox& mb = regs_.tx[b];
        CanFrame f;
        f.extended = (mb.TIR & CanRegs::IR_IDE) != 0;
        f.id = f.extended ? (mb.TIR >> 3) : (mb.TIR >> 21);
        f.dlc = static_cast<std::uint8_t>(mb.TDTR & 0xFu);
        for (std::size_t k = 0; k < 8; ++k) {
            f.data[k] = static_cast<std::uint8_t>((k < 4 ? mb.TDLR : mb.TDHR) >> (8 * (k % 4)));
        }
        return f;
    }
    /// The mailbox with TXFP = 0 sends next: the lowest identifier, then the lower mailbox number.
    [[nodiscard]] std::optional<std::size_t> arbitrationWinner() const {
        std::optional<std::size_t> win;
        for (std::size_t b = 0; b < 3; ++b) {
            if (!pending(b)) continue;
            if (!win || bxcanArbitrationKey(content(b)) < bxcanArbitrationKey(content(*win))) win = b;
        }
        return win;
    }
    /// Mailbox `b` completes: sent (TXOK) or aborted (TXOK = 0), with extra status bits.
    void complete(std::size_t b, bool ok, std::uint32_t extra = 0) {
        const unsigned s = 8u * static_cast<unsigned>(b);
        std::uint32_t tsr = regs_.TSR & ~(CanRegs::TSR_ABRQ0 << s);
        tsr |= (CanRegs::TSR_TME0 << b) | (CanRegs::TSR_RQCP0 << s) | (ok ? CanRegs::TSR_TXOK0 << s : 0u) | (extra << s);
        regs_.TSR.set(tsr);
    }
    /// One frame on the wire: the arbitration winner completes with TXOK, then the TX interrupt.
    std::optional<CanFrame> step(BxCan& can) {
        const std::optional<std::size_t> b = arbitrationWinner();
        if (!b) return std::nullopt;
        const CanFrame f = content(*b);
        complete(*b, true);
        can.onTxInterrupt();
        return f;
    }

    std::vector<std::uint32_t> tsrWrites;
    std::vector<int> loads;

private:
    CanRegs& regs_;
};

TEST(BxCanTx, FramesGoIntoMailboxesWithTheExactLayout) {
    CanRegs regs = canAtReset();
    TxModel model(regs);
    BxCan can(regs);
    const CanFrame ext = frame(0x1ABC'DE12, 3, {0xA1, 0xB2, 0xC3}, true);
    ASSERT_EQ(can.send(ext), IoResult::Done);
    EXPECT_EQ(regs.tx[0].TIR, 0xD5E6'F095u);  // EXID << 3 | IDE | TXRQ
    EXPECT_EQ(regs.tx[0].TDTR, 3u);
    EXPECT_EQ(regs.tx[0].TDLR, 0x00C3'B2A1u);
    EXPECT_EQ(regs.tx[0].TDHR, 0u);
    // 0x100 (standard) has a higher priority than 0x1ABCDE12 (base 0x6AF): it takes mailbox 1.
    const CanFrame f = frame(0x100, 8, {0x11, 0x22, 0x33, 0x44, 0x55, 0x66, 0x77, 0x88});
    ASSERT_EQ(can.send(f), IoResult::Done);
    EXPECT_EQ(regs.tx[1].TIR, 0x2000'0001u);   // STID 0x100 << 21, IDE = RTR = 0, TXRQ
    EXPECT_EQ(regs.tx[1].TDTR, 0x0000'0008u);  // DLC 8, TGT 0
    EXPECT_EQ(regs.tx[1].TDLR, 0x4433'2211u);  // byte 0 in bits 7:0
    EXPECT_EQ(regs.tx[1].TDHR, 0x8877'6655u);
    EXPECT_EQ(regs.TSR, 0x1000'0000u);  // TME2 only
    EXPECT_EQ(model.loads, (std::vector<int>{0, 1}));
    EXPECT_TRUE(model.tsrWrites.empty());
    EXPECT_EQ(can.counters().txFrames, 2u);
    EXPECT_EQ(can.txQueued(), 0u);
}

TEST(BxCanTx, ArbitrationKeyIsCanPriority) {
    // Standard beats extended with the same 11 base bits; a lower base beats either.
    const CanFrame std123 = frame(0x123, 0, {});
    const CanFrame ext123 = frame((0x123u << 18) | 0x5u, 0, {}, true);
    const CanFrame ext122 = frame((0x122u << 18) | 0x3FFFFu, 0, {}, true);
    EXPECT_EQ(bxcanArbitrationKey(std123), 0x123u << 19);
    EXPECT_EQ(bxcanArbitrationKey(ext123), (0x123u << 19) | (1u << 18) | 0x5u);
    EXPECT_LT(bxcanArbitrationKey(std123), bxcanArbitrationKey(ext123));
    EXPECT_LT(bxcanArbitrationKey(ext122), bxcanArbitrationKey(std123));
    EXPECT_LT(bxcanArbitrationKey(frame(0x124, 0, {})), bxcanArbitrationKey(frame(0x125u << 18, 0, {}, true)));
}

TEST(BxCanTx, OnlyAStrictlyHigherPriorityEntersAMailbox) {
    CanRegs regs = canAtReset();
    TxModel model(regs);
    BxCan can(regs);
    // A 0x300 -> mailbox 0; B 0x200 and C 0x100 are each higher than all pending -> 1, 2;
    // D 0x250 and E 0x050 wait in the queue (no mailbox free).
    for (const std::uint32_t id : {0x300u, 0x200u, 0x100u, 0x250u, 0x050u}) {
        ASSERT_EQ(can.send(frame(id, 1, {static_cast<std::uint8_t>(id >> 4)})), IoResult::Done);
    }
    EXPECT_EQ(model.loads, (std::vector<int>{0, 1, 2}));
    EXPECT_EQ(can.txQueued(), 2u);
    std::vector<std::uint32_t> wire;
    while (const std::optional<CanFrame> f = model.step(can)) wire.push_back(f->id);
    // C; E enters mailbox 2 (above A and B) and goes; D must wait for B (0x200 < 0x250), then A.
    EXPECT_EQ(wire, (std::vector<std::uint32_t>{0x100, 0x050, 0x200, 0x250, 0x300}));
    EXPECT_EQ(model.loads, (std::vector<int>{0, 1, 2, 2, 1}));
    // Each completion cleared exactly its RQCP (rc_w1).
    EXPECT_EQ(model.tsrWrites, (std::vector<std::uint32_t>{1u << 16, 1u << 16, 1u << 8, 1u << 8, 1u << 0}));
    const BxCanStatus s = can.status();
    EXPECT_EQ(s.txCompleted, 5u);
    EXPECT_EQ(can.counters().txFrames, 5u);
    EXPECT_EQ(regs.TSR, 0x1C00'0000u);
}

TEST(BxCanTx, FramesOfOneIdentifierNeverOvertakeEachOther) {
    // A DroneCAN multi-frame transfer: six frames of one 29-bit identifier, interleaved with
    // higher- and lower-priority standard frames. On the wire: each identifier's frames in the
    // order sent, and never two frames of one identifier in the mailboxes at once (TXFP = 0 would
    // send the lower mailbox number first).
    CanRegs regs = canAtReset();
    TxModel model(regs);
    BxCan can(regs);
    constexpr std::uint32_t kTransferId = 0x1401'2345u;
    std::vector<CanFrame> sent;
    for (std::uint8_t k = 0; k < 6; ++k) {
        sent.push_back(frame(kTransferId, 8, {k, 0, 0, 0, 0, 0, 0, static_cast<std::uint8_t>(0x80 | k)}, true));
        sent.push_back(frame(k % 2 == 0 ? 0x7F0u : 0x010u, 1, {k}));
    }
    std::vector<CanFrame> wire;
    std::size_t next = 0;
    for (int round = 0; round < 40; ++round) {
        if (next < sent.size()) {
            ASSERT_EQ(can.send(sent[next++]), IoResult::Done);
        }
        if (next < sent.size() && round % 3 == 0) {
            ASSERT_EQ(can.send(sent[next++]), IoResult::Done);
        }
        int sameId = 0;
        for (std::size_t b = 0; b < 3; ++b) sameId += model.pending(b) && model.content(b).id == kTransferId ? 1 : 0;
        ASSERT_LE(sameId, 1);
        if (round % 2 == 1) {
            if (const std::optional<CanFrame> f = model.step(can)) wire.push_back(*f);
        }
    }
    while (const std::optional<CanFrame> f = model.step(can)) wire.push_back(*f);
    ASSERT_EQ(wire.size(), sent.size());
    for (const std::uint32_t id : {kTransferId, 0x7F0u, 0x010u}) {
        std::vector<CanFrame> a, b;
        for (const CanFrame& f : sent) {
            if (f.id == id) a.push_back(f);
        }
        for (const CanFrame& f : wire) {
            if (f.id == id) b.push_back(f);
        }
        EXPECT_EQ(a, b) << std::hex << id;
    }
}

TEST(BxCanTx, QueueFullIsWouldBlockAndCounted) {
    CanRegs regs = canAtReset();
    TxModel model(regs);
    BxCan can(regs);
    // Rising identifiers: only the first enters a mailbox, the next 32 fill the queue.
    for (std::uint32_t i = 0; i < 1 + BxCan::kTxQueueSize; ++i) {
        ASSERT_EQ(can.send(frame(0x100 + i, 0, {})), IoResult::Done) << i;
    }
    EXPECT_EQ(can.txQueued(), BxCan::kTxQueueSize);
    EXPECT_EQ(can.send(frame(0x001, 0, {})), IoResult::WouldBlock);  // even a higher priority
    EXPECT_EQ(can.counters().txWouldBlock, 1u);
    EXPECT_EQ(can.counters().txFrames, 33u);
    std::vector<std::uint32_t> wire;
    while (const std::optional<CanFrame> f = model.step(can)) wire.push_back(f->id);
    ASSERT_EQ(wire.size(), 33u);
    for (std::uint32_t i = 0; i < 33; ++i) EXPECT_EQ(wire[i], 0x100 + i);
}

TEST(BxCanTx, UnknownPendingMailboxesAreTreatedAsHighestPriority) {
    // A plain fake with all three mailboxes busy (not loaded by this driver): frames are queued.
    CanRegs regs = canAtReset();
    regs.TSR = 0;
    BxCan can(regs);
    EXPECT_EQ(can.send(frame(0x000, 1, {1})), IoResult::Done);
    EXPECT_EQ(can.txQueued(), 1u);
    EXPECT_EQ(regs.tx[0].TIR, 0u);
    EXPECT_EQ(regs.tx[1].TIR, 0u);
    EXPECT_EQ(regs.tx[2].TIR, 0u);
}

TEST(BxCanTx, InvalidFrameIsAnError) {
    CanRegs regs = canAtReset();
    BxCan can(regs);
    EXPECT_EQ(can.send(frame(0x800, 1, {1})), IoResult::Error);
    EXPECT_EQ(can.send(frame(0x100, 9, {})), IoResult::Error);
    EXPECT_EQ(can.send(frame(0x2000'0000, 1, {1}, true)), IoResult::Error);
    EXPECT_EQ(regs.tx[0].TIR, 0u);
    EXPECT_EQ(can.counters().txErrors, 3u);
    EXPECT_EQ(can.counters().txFrames, 0u);
}

TEST(BxCanTx, DeadlinesDropQueuedFramesAndAbortMailboxes) {
    CanRegs regs = canAtReset();
    TxModel model(regs);
    ManualClock clock;
    clock.t = 1'000;
    BxCan can(regs, &clock);
    ASSERT_EQ(can.sendBy(frame(0x100, 1, {1}), 5'000), IoResult::Done);  // mailbox 0
    ASSERT_EQ(can.sendBy(frame(0x200, 1, {2}), 3'000), IoResult::Done);  // queued behind it
    ASSERT_EQ(can.send(frame(0x300, 1, {3})), IoResult::Done);           // queued, no deadline
    EXPECT_EQ(can.txQueued(), 2u);

    clock.t = 2'999;
    can.pollTx();
    EXPECT_EQ(can.txQueued(), 2u);
    EXPECT_EQ(can.counters().txTimedOut, 0u);
    clock.t = 3'000;  // 0x200's deadline: dropped from the queue
    can.pollTx();
    EXPECT_EQ(can.txQueued(), 1u);
    EXPECT_EQ(can.counters().txTimedOut, 1u);
    EXPECT_TRUE(model.tsrWrites.empty());

    clock.t = 5'000;  // 0x100's deadline, still in mailbox 0 (e.g. the bus is busy): ABRQ0
    can.pollTx();
    EXPECT_EQ(model.tsrWrites, (std::vector<std::uint32_t>{CanRegs::TSR_ABRQ0}));
    EXPECT_TRUE(model.abortRequested(0));
    EXPECT_EQ(can.counters().txTimedOut, 1u);  // counted when the abort completes
    can.pollTx();                              // no second abort request
    EXPECT_EQ(model.tsrWrites.size(), 1u);

    model.complete(0, false);  // aborted: RQCP0, TXOK0 = 0, TME0
    can.onTxInterrupt();
    EXPECT_EQ(can.counters().txTimedOut, 2u);
    EXPECT_EQ(model.tsrWrites.back(), CanRegs::TSR_RQCP0);
    // 0x300 (no deadline) now goes out.
    EXPECT_EQ(model.content(0).id, 0x300u);
    EXPECT_TRUE(model.pending(0));
    EXPECT_EQ(can.status().txCompleted, 0u);
}

TEST(BxCanTx, AFrameSentDespiteItsAbortIsNotTimedOut) {
    CanRegs regs = canAtReset();
    TxModel model(regs);
    ManualClock clock;
    BxCan can(regs, &clock);
    ASSERT_EQ(can.sendBy(frame(0x100, 0, {}), 100), IoResult::Done);
    clock.t = 100;
    can.pollTx();
    EXPECT_TRUE(model.abortRequested(0));
    model.complete(0, true, CanRegs::TSR_ALST0);  // it won the bus first (after one lost arbitration)
    can.onTxInterrupt();
    EXPECT_EQ(can.counters().txTimedOut, 0u);
    EXPECT_EQ(can.status().txCompleted, 1u);
    EXPECT_EQ(can.status().txArbitrationLost, 1u);
}

TEST(BxCanTx, SendByNeedsAClockAndAFutureDeadline) {
    CanRegs regs = canAtReset();
    TxModel model(regs);
    BxCan noClock(regs);
    EXPECT_EQ(noClock.sendBy(frame(0x100, 0, {}), 1'000), IoResult::Error);
    EXPECT_EQ(noClock.counters().txErrors, 1u);
    EXPECT_TRUE(model.loads.empty());

    ManualClock clock;
    clock.t = 500;
    BxCan can(regs, &clock);
    EXPECT_EQ(can.sendBy(frame(0x100, 0, {}), 500), IoResult::Error);  // already due
    EXPECT_EQ(can.counters().txTimedOut, 1u);
    EXPECT_EQ(can.counters().txFrames, 0u);
    EXPECT_TRUE(model.loads.empty());
    EXPECT_EQ(can.sendBy(frame(0x100, 0, {}), 501), IoResult::Done);
    EXPECT_EQ(model.loads, (std::vector<int>{0}));
}

TEST(BxCanTx, BusOffKeepsFramesUntilTheirDeadline) {
    CanRegs regs = canAtReset();
    TxModel model(regs);
    ManualClock clock;
    BxCan can(regs, &clock);
    ASSERT_EQ(can.send(frame(0x100, 0, {})), IoResult::Done);             // mailbox 0, no deadline
    ASSERT_EQ(can.sendBy(frame(0x1401'2345, 0, {}, true), 10'000), IoResult::Done);  // queued
    ASSERT_EQ(can.send(frame(0x7FF, 0, {})), IoResult::Done);             // queued, no deadline
    regs.ESR = CanRegs::ESR_BOFF | CanRegs::ESR_EPVF | CanRegs::ESR_EWGF | (248u << 16) | (127u << 24);
    can.onStatusChangeErrorInterrupt();
    EXPECT_EQ(can.counters().errorState, BusErrorState::BusOff);
    EXPECT_EQ(can.counters().busOffEntries, 1u);
    clock.t = 9'999;
    can.pollTx();
    EXPECT_EQ(can.txQueued(), 2u);  // kept through bus-off
    clock.t = 10'000;
    can.pollTx();
    EXPECT_EQ(can.txQueued(), 1u);  // the DroneCAN frame's deadline dropped it
    EXPECT_EQ(can.counters().txTimedOut, 1u);
    EXPECT_TRUE(model.tsrWrites.empty());  // mailbox 0 (no deadline) is not aborted
    // Recovered (ABOM): the rest goes out.
    regs.ESR = 0;
    std::vector<std::uint32_t> wire;
    while (const std::optional<CanFrame> f = model.step(can)) wire.push_back(f->id);
    EXPECT_EQ(wire, (std::vector<std::uint32_t>{0x100, 0x7FF}));
    EXPECT_EQ(can.counters().errorState, BusErrorState::Active);
}

TEST(BxCanTx, AbortAllFlushesTheQueueAndTheMailboxes) {
    CanRegs regs = canAtReset();
    TxModel model(regs);
    ManualClock clock;
    BxCan can(regs, &clock);
    for (const std::uint32_t id : {0x300u, 0x200u, 0x400u, 0x500u}) ASSERT_EQ(can.send(frame(id, 0, {})), IoResult::Done);
    EXPECT_EQ(model.loads, (std::vector<int>{0, 1}));
    EXPECT_EQ(can.txQueued(), 2u);
    can.abortAll();
    EXPECT_EQ(can.txQueued(), 0u);
    EXPECT_EQ(model.tsrWrites, (std::vector<std::uint32_t>{CanRegs::TSR_ABRQ0 | (CanRegs::TSR_ABRQ0 << 8)}));
    EXPECT_EQ(can.status().txAborted, 4u);
    EXPECT_EQ(can.counters().txErrors, 4u);
    model.complete(0, false);
    model.complete(1, false);
    can.onTxInterrupt();
    EXPECT_EQ(can.counters().txErrors, 4u);  // not counted twice
    EXPECT_EQ(can.counters().txTimedOut, 0u);
    EXPECT_EQ(regs.TSR, 0x1C00'0000u);
    EXPECT_EQ(model.tsrWrites.back(), CanRegs::TSR_RQCP0 | (CanRegs::TSR_RQCP0 << 8));
    // The interface works again afterwards.
    ASSERT_EQ(can.send(frame(0x123, 0, {})), IoResult::Done);
    EXPECT_EQ(model.content(0).id, 0x123u);
}

TEST(BxCanTx, ReinitForgetsTheQueueAndCountsIt) {
    CanRegs regs = canAtReset();
    regs.MSR = CanRegs::MSR_INAK;
    TxModel model(regs);
    BxCan can(regs);
    ASSERT_EQ(can.init(fcConfig()), CanInitResult::Ok);
    for (const std::uint32_t id : {0x100u, 0x200u, 0x300u}) ASSERT_EQ(can.send(frame(id, 0, {})), IoResult::Done);
    EXPECT_EQ(can.txQueued(), 2u);
    ASSERT_EQ(can.init(fcConfig()), CanInitResult::Ok);
    EXPECT_EQ(can.txQueued(), 0u);
    EXPECT_EQ(can.status().txAborted, 2u);
    EXPECT_EQ(can.counters().txErrors, 2u);
}

TEST(BxCanTx, FramesRoundTripExactlyThroughTheMailboxLayout) {
    const std::array<CanFrame, 6> frames{
        frame(0x100, 8, {0x01, 0x80, 0xFF, 0x7F, 0x00, 0x55, 0xA5, 0x3C}),
        frame(0x110, 0, {}),
        frame(0x111, 5, {9, 8, 7, 6, 5}),
        frame(0x7FF, 1, {0xEE}),
        frame(0x000, 8, {1, 2, 3, 4, 5, 6, 7, 8}),
        frame(0x1FFF'FFFF, 4, {0xDE, 0xAD, 0xBE, 0xEF}, true),
    };
    CanRegs regs = canAtReset();
    TxModel model(regs);
    BxCan can(regs);
    for (const CanFrame& f : frames) {
        ASSERT_EQ(can.send(f), IoResult::Done);
        const std::size_t b = static_cast<std::size_t>(model.loads.back());
        // The wire: RIxR has TIxR's layout without TXRQ; DLC/data registers likewise.
        regs.rx[0].RIR = regs.tx[b].TIR & ~CanRegs::TIR_TXRQ;
        regs.rx[0].RDTR = regs.tx[b].TDTR;
        regs.rx[0].RDLR = regs.tx[b].TDLR;
        regs.rx[0].RDHR = regs.tx[b].TDHR;
        model.complete(b, true);
        can.onTxInterrupt();
        regs.RF0R = 1;
        can.onRxFifo0Interrupt();
        CanFrame got;
        ASSERT_EQ(can.receive(got), IoResult::Done);
        EXPECT_EQ(got, f) << "id 0x" << std::hex << f.id;
        EXPECT_EQ(got.extended, f.extended);
    }
    EXPECT_EQ(can.counters().txFrames, frames.size());
    EXPECT_EQ(can.counters().rxFrames, frames.size());
    EXPECT_EQ(can.status().txCompleted, frames.size());
}

TEST(BxCanTx, CompletionStatusBitsAreCounted) {
    CanRegs regs = canAtReset();
    TxModel model(regs);
    BxCan can(regs);
    ASSERT_EQ(can.send(frame(0x300, 0, {})), IoResult::Done);
    ASSERT_EQ(can.send(frame(0x200, 0, {})), IoResult::Done);
    model.complete(0, true, CanRegs::TSR_TERR0);
    model.complete(1, true, CanRegs::TSR_ALST0);
    can.onTxInterrupt();
    EXPECT_EQ(model.tsrWrites, (std::vector<std::uint32_t>{CanRegs::TSR_RQCP0 | (CanRegs::TSR_RQCP0 << 8)}));
    const BxCanStatus s = can.status();
    EXPECT_EQ(s.txCompleted, 2u);
    EXPECT_EQ(s.txTransmitErrors, 1u);
    EXPECT_EQ(s.txArbitrationLost, 1u);
    EXPECT_EQ(regs.TSR, 0x1C00'0000u);
}

// ============================================================================ receive
TEST(BxCanRx, InterruptReadsFifoMailboxIntoRingAndReleasesIt) {
    CanRegs regs = canAtReset();
    BxCan can(regs);
    regs.rx[0].RIR = 0x2200'0000u;   // STID 0x110
    regs.rx[0].RDTR = 0x1234'0108u;  // TIME 0x1234, FMI 1, DLC 8
    regs.rx[0].RDLR = 0x0403'0201u;
    regs.rx[0].RDHR = 0x0807'0605u;
    regs.RF0R = 1;  // FMP0 = 1
    can.onRxFifo0Interrupt();
    EXPECT_EQ(regs.RF0R, 0x20u);  // RFOM0 written, nothing else

    CanFrame got;
    ASSERT_EQ(can.receive(got), IoResult::Done);
    EXPECT_EQ(got, frame(0x110, 8, {1, 2, 3, 4, 5, 6, 7, 8}));
    EXPECT_EQ(got.timestampUs, 0u);
    EXPECT_EQ(can.receive(got), IoResult::WouldBlock);
    EXPECT_EQ(can.counters().rxFrames, 1u);
}

TEST(BxCanRx, IgnoresBytesPastDlcAndClampsDlc) {
    CanRegs regs = canAtReset();
    BxCan can(regs);
    regs.rx[0].RIR = 0x1000'0000u;  // 0x080
    regs.rx[0].RDTR = 2;
    regs.rx[0].RDLR = 0xFFFF'0201u;
    regs.rx[0].RDHR = 0xFFFF'FFFFu;
    regs.RF0R = 1;
    can.onRxFifo0Interrupt();
    regs.rx[0].RDTR = 0xF;  // DLC 9..15 means 8 bytes on classic CAN
    regs.RF0R = 1;
    can.onRxFifo0Interrupt();
    CanFrame got;
    ASSERT_EQ(can.receive(got), IoResult::Done);
    EXPECT_EQ(got, frame(0x080, 2, {1, 2}));
    ASSERT_EQ(can.receive(got), IoResult::Done);
    EXPECT_EQ(got.dlc, 8);
    EXPECT_EQ(got.data[7], 0xFF);
}

TEST(BxCanRx, HardwareFifoOverrunIsCountedAndCleared) {
    CanRegs regs = canAtReset();
    BxCan can(regs);
    regs.rx[0].RIR = 0x2220'0000u;  // 0x111
    regs.rx[0].RDTR = 1;
    regs.RF0R = CanRegs::RFR_FOVR | CanRegs::RFR_FULL | 3u;
    can.onRxFifo0Interrupt();
    EXPECT_EQ(regs.RF0R, 0x20u);  // last write: RFOM0 (FOVR0 | FULL0 cleared by writing 1 before)
    EXPECT_EQ(can.rxPending(), 3u);  // FMP0 = 3: three releases
    EXPECT_EQ(can.status().fifoOverruns, 1u);
    EXPECT_EQ(can.counters().rxOverflows, 1u);
}

TEST(BxCanRx, FullRingCountsRxOverflows) {
    CanRegs regs = canAtReset();
    BxCan can(regs);
    regs.rx[0].RIR = 0x2200'0000u;
    regs.rx[0].RDTR = 0;
    for (int i = 0; i < 11; ++i) {  // 33 frames into a ring of 32
        regs.RF0R = 3;
        can.onRxFifo0Interrupt();
    }
    EXPECT_EQ(can.rxPending(), BxCan::kRxRingSize);
    EXPECT_EQ(can.counters().rxOverflows, 1u);
    EXPECT_EQ(can.status().ringOverflows, 1u);
    EXPECT_EQ(can.status().fifoOverruns, 0u);
}

TEST(BxCanRx, RemoteFramesAreDroppedAndCounted) {
    CanRegs regs = canAtReset();
    BxCan can(regs);
    regs.rx[0].RIR = 0x2200'0000u | CanRegs::IR_RTR;
    regs.RF0R = 1;
    can.onRxFifo0Interrupt();
    CanFrame got;
    EXPECT_EQ(can.receive(got), IoResult::WouldBlock);
    EXPECT_EQ(regs.RF0R, 0x20u);
    EXPECT_EQ(can.counters().rxErrors, 1u);
    EXPECT_EQ(can.status().remoteFramesDropped, 1u);
}

TEST(BxCanRx, TimestampsFromTheGivenClock) {
    ManualClock clock;
    clock.t = 123'456;
    CanRegs regs = canAtReset();
    BxCan can(regs, &clock);
    regs.rx[0].RIR = 0x2200'0000u;
    regs.RF0R = 1;
    can.onRxFifo0Interrupt();
    CanFrame got;
    ASSERT_EQ(can.receive(got), IoResult::Done);
    EXPECT_EQ(got.timestampUs, 123'456u);
}

// ============================================================================ errors
TEST(BxCanErrors, BusOffEntriesAreCountedOncePerEntry) {
    CanRegs regs = canAtReset();
    BxCan can(regs);
    const std::uint32_t warning = CanRegs::ESR_EWGF | (96u << 16);
    const std::uint32_t busOff = CanRegs::ESR_BOFF | CanRegs::ESR_EPVF | CanRegs::ESR_EWGF | (255u << 16) |
                                 (3u << CanRegs::ESR_LEC_Pos);

    regs.ESR = warning;
    regs.MSR = CanRegs::MSR_ERRI;
    can.onStatusChangeErrorInterrupt();
    EXPECT_EQ(can.status().busOffEvents, 0u);

    regs.ESR = busOff;
    regs.MSR = 0;
    can.onStatusChangeErrorInterrupt();
    EXPECT_EQ(regs.MSR, CanRegs::MSR_ERRI);  // ERRI written back (rc_w1)
    EXPECT_EQ(can.status().busOffEvents, 1u);
    EXPECT_TRUE(can.status().busOff());
    EXPECT_TRUE(can.status().errorPassive());
    EXPECT_EQ(can.status().transmitErrorCount(), 255u);
    EXPECT_EQ(can.status().lastErrorCode(), 3u);  // form error

    can.onStatusChangeErrorInterrupt();  // still bus-off: not a new entry
    EXPECT_EQ(can.status().busOffEvents, 1u);

    regs.ESR = warning;  // recovered (ABOM), errors again: warning first
    can.onStatusChangeErrorInterrupt();
    EXPECT_FALSE(can.status().busOff());
    regs.ESR = busOff;
    can.onStatusChangeErrorInterrupt();
    EXPECT_EQ(can.status().busOffEvents, 2u);
    EXPECT_EQ(can.counters().busOffEntries, 2u);
}

TEST(BxCanErrors, CountersMirrorTheErrorStateAndCounters) {
    CanRegs regs = canAtReset();
    BxCan can(regs);
    EXPECT_EQ(can.counters().errorState, BusErrorState::Active);
    regs.ESR = (5u << 24) | (17u << 16);
    EXPECT_EQ(can.counters().errorState, BusErrorState::Active);
    EXPECT_EQ(can.counters().txErrorCount, 17u);
    EXPECT_EQ(can.counters().rxErrorCount, 5u);
    regs.ESR = CanRegs::ESR_EWGF | (100u << 24) | (3u << 16);  // REC at the warning limit
    EXPECT_EQ(can.counters().errorState, BusErrorState::Warning);
    EXPECT_EQ(can.counters().rxErrorCount, 100u);
    regs.ESR = CanRegs::ESR_EPVF | CanRegs::ESR_EWGF | (127u << 24) | (130u << 16);
    EXPECT_EQ(can.counters().errorState, BusErrorState::Passive);
    EXPECT_EQ(can.counters().txErrorCount, 130u);
    EXPECT_EQ(can.counters().rxErrorCount, 127u);
    regs.ESR = CanRegs::ESR_BOFF | CanRegs::ESR_EPVF | CanRegs::ESR_EWGF | (127u << 24) | (248u << 16);
    EXPECT_EQ(can.counters().errorState, BusErrorState::BusOff);
    EXPECT_EQ(can.counters().txErrorCount, 248u);
    EXPECT_EQ(can.status().lastEsr, static_cast<std::uint32_t>(regs.ESR));
    EXPECT_EQ(can.counters().busOffEntries, 0u);  // entries come from the status interrupt
}

}  // namespace
