// The bxCAN register-level model (sim_host/board) against RM0090 §32: raw register writes only (the
// main body), and at the end the board's current bxCAN driver (hal/stm32f4/src/bxcan.cpp) through
// init, start, send and receive against the model across the in-process bus.
#include "fsmc/sim/bxcan_model.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <span>
#include <stdexcept>
#include <utility>
#include <vector>

#include "fsmc/hal/host/virtual_can_bus.hpp"
#include "fsmc/hal/stm32f4/bxcan.hpp"

namespace {

using fsmc::hal::CanFrame;
using fsmc::hal::IdFilter;
using fsmc::hal::IoResult;
using fsmc::hal::host::VirtualCanNetwork;
using fsmc::hal::host::VirtualCanPort;
using fsmc::hal::stm32f4::CanRegs;
using fsmc::hal::stm32f4::clearBits;
using fsmc::hal::stm32f4::setBits;
using fsmc::sim::BxCanIrqs;
using fsmc::sim::BxCanModel;
using C = CanRegs;

constexpr std::uint32_t kPclk1 = 42'000'000;
// 1 Mbit/s at 42 MHz: BRP = 2 (3 tq of 1/42 MHz), TS1 = 11 tq, TS2 = 2 tq: 14 tq = 1 µs per bit.
constexpr std::uint32_t kBtr1M = 0x001A'0002u;
// 500 kbit/s: BRP = 5 (6 tq): 2 µs per bit.
constexpr std::uint32_t kBtr500k = 0x001A'0005u;

CanFrame frame(std::uint32_t id, bool extended = false, std::uint8_t dlc = 0, std::uint8_t tag = 0) {
    CanFrame f;
    f.id = id;
    f.extended = extended;
    f.dlc = dlc;
    if (dlc > 0) f.data[0] = tag;
    return f;
}

struct Rig {
    VirtualCanNetwork net;
    VirtualCanPort& wire = *net.attach();
    VirtualCanPort& other = *net.attach();
    CanRegs regs{};
    BxCanModel model{regs, wire, kPclk1};
    std::uint64_t t = 0;

    void stepTo(std::uint64_t us) {
        t = us;
        model.step(t);
    }
};

/// One 32-bit mask filter with mask 0 in bank 0, FIFO 0: every frame.
void acceptAll(CanRegs& f) {
    setBits(f.FMR, C::FMR_FINIT);
    f.FS1R = 1;
    f.FM1R = 0;
    f.FFA1R = 0;
    f.filter[0].FR1 = 0;
    f.filter[0].FR2 = 0;
    f.FA1R = 1;
    clearBits(f.FMR, C::FMR_FINIT);
}

/// Out of sleep into initialisation, BTR, filters, then normal mode with `mcr`'s option bits.
void toNormal(CanRegs& r, std::uint32_t btr = kBtr1M, std::uint32_t mcr = 0) {
    r.MCR = C::MCR_INRQ;
    r.BTR = btr;
    r.MCR = C::MCR_INRQ | mcr;
    acceptAll(r);
    r.MCR = mcr;
}

void load(CanRegs& r, unsigned box, std::uint32_t id, bool extended = false, std::uint32_t dlc = 0,
          std::uint32_t low = 0, bool remote = false) {
    auto& mb = r.tx[box];
    mb.TDTR = dlc;
    mb.TDLR = low;
    mb.TDHR = 0;
    mb.TIR = (extended ? ((id << C::IR_EXID_Pos) | C::IR_IDE) : (id << C::IR_STID_Pos)) | (remote ? C::IR_RTR : 0u) |
             C::TIR_TXRQ;
}

/// The data tags (first byte) of the frames waiting at `port`, in wire order.
std::vector<int> tags(VirtualCanPort& port) {
    std::vector<int> out;
    CanFrame f;
    while (port.receive(f) == IoResult::Done) out.push_back(f.data[0]);
    return out;
}

struct Got {
    int fifo = -1;
    std::uint32_t rir = 0, rdtr = 0, rdlr = 0;
};

/// Send `f` from the other node, step, take the frame from whichever FIFO has it (RFOM).
Got deliver(Rig& r, const CanFrame& f) {
    r.other.send(f);
    r.stepTo(r.t + 200);  // a frame's wire time (at most 160 us at 1 Mbit/s)
    for (unsigned q = 0; q < 2; ++q) {
        auto& rfr = q == 0 ? r.regs.RF0R : r.regs.RF1R;
        if ((rfr & C::RFR_FMP_Msk) == 0) continue;
        Got g{static_cast<int>(q), r.regs.rx[q].RIR, r.regs.rx[q].RDTR, r.regs.rx[q].RDLR};
        rfr = C::RFR_RFOM;
        return g;
    }
    return {};
}

// ============================================================================ modes
TEST(BxCanModel, ResetValuesAreRm0090s) {
    Rig r;
    EXPECT_EQ(r.regs.MCR, 0x0001'0002u);
    EXPECT_EQ(r.regs.MSR, 0x0000'0C02u);
    EXPECT_EQ(r.regs.TSR, 0x1C00'0000u);
    EXPECT_EQ(r.regs.RF0R, 0u);
    EXPECT_EQ(r.regs.RF1R, 0u);
    EXPECT_EQ(r.regs.IER, 0u);
    EXPECT_EQ(r.regs.ESR, 0u);
    EXPECT_EQ(r.regs.BTR, 0x0123'0000u);
    EXPECT_EQ(r.regs.FMR, 0x2A1C'0E01u);
    EXPECT_EQ(r.regs.FA1R, 0u);
    EXPECT_FALSE(r.model.pendingIrqs().any());
    // BTR at reset: BRP 0, TS1 4 tq, TS2 3 tq: 1 + 4 + 3 = 8 pclk1 cycles per bit.
    EXPECT_EQ(r.model.bitCycles(), 8u);
}

TEST(BxCanModel, BadConstructionIsRefused) {
    VirtualCanNetwork net;
    VirtualCanPort& p = *net.attach();
    CanRegs a{}, b{};
    EXPECT_THROW(BxCanModel(a, p, 0), std::invalid_argument);
    EXPECT_THROW(BxCanModel(b, p, kPclk1, BxCanModel::Controller::Can2, nullptr), std::invalid_argument);
}

TEST(BxCanModel, SleepAndInitRequestsAreAnsweredInMsr) {
    Rig r;
    r.regs.MCR = C::MCR_INRQ | C::MCR_SLEEP;  // both: no transition, still asleep
    EXPECT_EQ(r.regs.MSR, 0x0000'0C02u);
    r.regs.MCR = C::MCR_INRQ;  // sleep -> initialisation at once
    EXPECT_EQ(r.regs.MSR, 0x0000'0C01u);
    r.regs.MCR = 0;  // -> normal: 11 recessive bits, at once on a healthy bus
    EXPECT_EQ(r.regs.MSR, 0x0000'0C00u);
    r.regs.IER = C::IER_SLKIE;
    r.regs.MCR = C::MCR_SLEEP;  // normal -> sleep: SLAK and SLAKI
    EXPECT_EQ(r.regs.MSR, 0x0000'0C12u);
    EXPECT_TRUE(r.model.pendingIrqs().sce);
    r.regs.MSR = 0xFFFF'FFFFu;  // rc_w1 clears ERRI/WKUI/SLAKI; INAK, SLAK, RX, SAMP are read-only
    EXPECT_EQ(r.regs.MSR, 0x0000'0C02u);
    EXPECT_FALSE(r.model.pendingIrqs().sce);
}

TEST(BxCanModel, LeavingInitNeedsElevenRecessiveBits) {
    Rig r;
    r.regs.MCR = C::MCR_INRQ;
    r.model.setStuckDominant(true);
    EXPECT_EQ(r.regs.MSR, 0x0000'0001u);  // INAK; RX and SAMP read dominant
    r.regs.MCR = 0;
    r.stepTo(100'000);
    EXPECT_EQ(r.regs.MSR & C::MSR_INAK, C::MSR_INAK);  // never while stuck
    r.model.setStuckDominant(false);
    EXPECT_EQ(r.regs.MSR, 0x0000'0C00u);
}

TEST(BxCanModel, BtrIsWritableOnlyInInitialisationMode) {
    Rig r;
    r.regs.BTR = kBtr1M;  // sleep
    EXPECT_EQ(r.regs.BTR, 0x0123'0000u);
    r.regs.MCR = C::MCR_INRQ;
    r.regs.BTR = 0xFFFF'FFFFu;  // reserved bits read 0
    EXPECT_EQ(r.regs.BTR, 0xC37F'03FFu);
    r.regs.BTR = kBtr1M;
    EXPECT_EQ(r.model.bitCycles(), 42u);  // 3 x 14 cycles: 1 µs
    r.regs.MCR = 0;
    r.regs.BTR = kBtr500k;  // normal mode: refused
    EXPECT_EQ(r.regs.BTR, kBtr1M);
}

TEST(BxCanModel, MasterResetRestoresTheResetStateButNotTheFilters) {
    Rig r;
    toNormal(r.regs, kBtr500k, C::MCR_ABOM | C::MCR_TXFP);
    r.regs.IER = C::IER_TMEIE;
    load(r.regs, 0, 0x10);
    r.regs.MCR = C::MCR_RESET;
    EXPECT_EQ(r.regs.MCR, 0x0001'0002u);
    EXPECT_EQ(r.regs.MSR, 0x0000'0C02u);
    EXPECT_EQ(r.regs.TSR, 0x1C00'0000u);
    EXPECT_EQ(r.regs.BTR, 0x0123'0000u);
    EXPECT_EQ(r.regs.IER, 0u);
    EXPECT_EQ(r.regs.FA1R, 1u);
    EXPECT_EQ(r.regs.FS1R, 1u);
}

// ============================================================================ frame time
TEST(BxCanModel, FrameLengthCountsTheStuffBitsOfTheBitStream) {
    const std::array<std::uint8_t, 8> zero{};
    // Standard identifier 0, DLC 0: SOF..DLC are 19 zeros, their CRC-15 is 0: 34 zeros, a stuff bit
    // after every fifth (6), plus CRC delimiter, ACK slot and delimiter, EOF and intermission (13).
    EXPECT_EQ(BxCanModel::frameBits(0, false, false, 0, zero), 34u + 6u + 13u);
    // Every standard 8-byte frame lies between 47 + 64 bits (no stuffing) and ISO's worst case
    // 47 + 64 + floor((34 + 64 - 1) / 4); an extended one between 67 + 64 and 67 + 64 + floor(117 / 4).
    std::array<std::uint8_t, 8> d{};
    std::uint32_t x = 12345;
    for (int i = 0; i < 2000; ++i) {
        for (auto& b : d) {
            x = x * 1103515245u + 12345u;
            b = static_cast<std::uint8_t>(x >> 24);
        }
        const unsigned s = BxCanModel::frameBits(x & 0x7FFu, false, false, 8, d);
        EXPECT_GE(s, 111u);
        EXPECT_LE(s, 135u);
        const unsigned e = BxCanModel::frameBits(x & 0x1FFF'FFFFu, true, false, 8, d);
        EXPECT_GE(e, 131u);
        EXPECT_LE(e, 160u);
    }
    // A remote frame carries no data whatever its DLC.
    EXPECT_EQ(BxCanModel::frameBits(0, false, true, 8, d), BxCanModel::frameBits(0, false, true, 8, zero));
}

TEST(BxCanModel, AFrameTakesItsWireTime) {
    for (const auto& [btr, usPerBit] : {std::pair{kBtr1M, 1u}, std::pair{kBtr500k, 2u}}) {
        Rig r;
        toNormal(r.regs, btr);
        r.stepTo(1000);
        load(r.regs, 0, 0x000);
        r.stepTo(1000 + 53 * usPerBit - 1);
        EXPECT_EQ(r.other.pending(), 0u);
        EXPECT_EQ(r.regs.MSR & C::MSR_TXM, C::MSR_TXM);  // transmitting
        EXPECT_EQ(r.regs.TSR, 0x1900'0000u);  // TME1 | TME2, CODE 1
        r.stepTo(1000 + 53 * usPerBit);
        EXPECT_EQ(r.other.pending(), 1u);
        EXPECT_EQ(r.regs.TSR, 0x1C00'0003u);  // RQCP0 | TXOK0, all empty
        EXPECT_EQ(r.regs.MSR & C::MSR_TXM, 0u);
        // Two more back to back: each 53 bits after the previous one.
        load(r.regs, 0, 0x000);
        load(r.regs, 1, 0x000);
        r.stepTo(r.t + 106 * usPerBit - 1);
        EXPECT_EQ(r.other.pending(), 2u);
        r.stepTo(r.t + 1);
        EXPECT_EQ(r.other.pending(), 3u);
        EXPECT_EQ(r.model.counters().framesSent, 3u);
    }
}

// ============================================================================ transmit
TEST(BxCanModel, LowestIdentifierGoesFirstThenLowerMailbox) {
    Rig r;
    toNormal(r.regs);
    load(r.regs, 0, (0x100u << 18) | 5u, true, 1, 0xA0);  // extended, base 0x100: after standard 0x100
    load(r.regs, 1, 0x100, false, 1, 0xA1);
    load(r.regs, 2, 0x080, false, 1, 0xA2);
    EXPECT_EQ(r.regs.TSR, 0x2000'0000u);  // all pending: CODE = mailbox 0 (lowest priority), LOW0
    r.stepTo(10'000);
    EXPECT_EQ(tags(r.other), (std::vector<int>{0xA2, 0xA1, 0xA0}));
    EXPECT_EQ(r.regs.TSR, 0x1C03'0303u);
    r.regs.TSR = C::TSR_RQCP0 << 8;  // rc_w1: RQCP1 clears TXOK1 too
    EXPECT_EQ(r.regs.TSR, 0x1C03'0003u);
    load(r.regs, 0, 0x7);  // a request clears its mailbox's status
    EXPECT_EQ(r.regs.TSR, 0x1903'0000u);
    r.stepTo(20'000);

    // Equal identifiers: the lower mailbox first, whatever the request order.
    load(r.regs, 2, 0x100, false, 1, 2);
    load(r.regs, 0, 0x100, false, 1, 0);
    load(r.regs, 1, 0x100, false, 1, 1);
    EXPECT_EQ(r.regs.TSR & 0xFF00'0000u, 0x8200'0000u);  // CODE 2, LOW2
    r.stepTo(30'000);
    EXPECT_EQ(tags(r.other), (std::vector<int>{0, 0, 1, 2}));  // 0x7's frame (no data), then 0x100's
}

TEST(BxCanModel, TxfpSendsInRequestOrder) {
    Rig r;
    toNormal(r.regs, kBtr1M, C::MCR_TXFP);
    load(r.regs, 2, 0x100, false, 1, 0xA2);
    load(r.regs, 0, 0x300, false, 1, 0xA0);
    load(r.regs, 1, 0x050, false, 1, 0xA1);
    EXPECT_EQ(r.regs.TSR, 0x4100'0000u);  // CODE 1, LOW1: requested last
    r.stepTo(10'000);
    EXPECT_EQ(tags(r.other), (std::vector<int>{0xA2, 0xA0, 0xA1}));
}

TEST(BxCanModel, PendingMailboxesAreWriteProtected) {
    Rig r;
    r.regs.MCR = C::MCR_INRQ;  // initialisation: nothing is sent
    load(r.regs, 0, 0x123, false, 2, 0xBEEF);
    r.regs.tx[0].TDLR = 0xDEAD;
    r.regs.tx[0].TIR = 0;
    EXPECT_EQ(r.regs.tx[0].TDLR, 0xBEEFu);
    EXPECT_EQ(r.regs.tx[0].TIR, (0x123u << 21) | C::TIR_TXRQ);
    r.regs.rx[0].RIR = 5;  // the FIFO output mailbox is read-only
    EXPECT_EQ(r.regs.rx[0].RIR, 0u);
    r.regs.ESR = 0xFFFF'FFFFu;  // only LEC is writable
    EXPECT_EQ(r.regs.ESR, 0x0000'0070u);
}

TEST(BxCanModel, AbortRemovesAPendingRequestButNotTheFrameOnTheWire) {
    Rig r;
    toNormal(r.regs);
    r.stepTo(1000);
    load(r.regs, 0, 0x100);
    load(r.regs, 1, 0x200);
    r.stepTo(1010);  // 0x100 on the wire
    EXPECT_EQ(r.regs.TSR, 0x5200'0000u);  // TME2, CODE 2 (the empty one), LOW1
    r.regs.TSR = C::TSR_ABRQ0 | (C::TSR_ABRQ0 << 8) | (C::TSR_ABRQ0 << 16);  // mailbox 2 is empty: no effect
    EXPECT_EQ(r.regs.TSR, 0x1900'0180u);  // mailbox 1 aborted (RQCP1, TXOK1 = 0, TME1); ABRQ0 waits
    const std::array<std::uint8_t, 8> zero{};
    const unsigned bits = BxCanModel::frameBits(0x100, false, false, 0, zero);
    r.stepTo(1000 + bits - 1);
    EXPECT_EQ(r.regs.TSR & C::TSR_ABRQ0, C::TSR_ABRQ0);
    r.stepTo(1000 + bits);
    EXPECT_EQ(r.regs.TSR, 0x1C00'0103u);  // mailbox 0 completed and sent, ABRQ0 cleared
    CanFrame got;
    ASSERT_EQ(r.other.receive(got), IoResult::Done);
    EXPECT_EQ(got.id, 0x100u);
    EXPECT_EQ(r.other.pending(), 0u);
    EXPECT_EQ(r.model.counters().aborts, 1u);

    // A frame failing on the wire with ABRQ set: not retransmitted.
    r.stepTo(2000);
    r.model.injectTransmitBitErrors(1);
    load(r.regs, 0, 0x000);
    r.stepTo(2005);
    r.regs.TSR = C::TSR_ABRQ0;
    r.stepTo(2030);  // the failed attempt: 1 + 12 + 6 + 8 + 3 bits
    EXPECT_EQ(r.regs.TSR & 0x1C00'00FFu, 0x1C00'0009u);  // RQCP0 | TERR0
    r.stepTo(5000);
    EXPECT_EQ(r.other.pending(), 0u);
    EXPECT_EQ(r.model.counters().aborts, 2u);
    EXPECT_EQ(r.model.counters().txAttempts, 2u);
}

TEST(BxCanModel, AutomaticRetransmissionAfterAnErrorAndNart) {
    {
        Rig r;
        toNormal(r.regs);
        r.stepTo(1000);
        r.model.injectTransmitBitErrors(1);
        load(r.regs, 0, 0x000);
        r.stepTo(1029);
        EXPECT_EQ(r.regs.TSR, 0x1900'0000u);
        r.stepTo(1030);  // bit error after the arbitration field: 1 + 12 bits, flag 6, delimiter 8, IFS 3
        EXPECT_EQ(r.regs.TSR, 0x1900'0008u);  // TERR0, still pending
        EXPECT_EQ(r.regs.ESR, 0x0008'0050u);  // TEC 8, LEC 5 (bit dominant)
        r.stepTo(1082);
        EXPECT_EQ(r.other.pending(), 0u);
        r.stepTo(1083);  // the retransmission: 53 bits
        EXPECT_EQ(r.other.pending(), 1u);
        EXPECT_EQ(r.regs.TSR, 0x1C00'0003u);
        EXPECT_EQ(r.regs.ESR, 0x0007'0000u);  // TEC 8 - 1, LEC cleared by the good frame
        EXPECT_EQ(r.model.counters().txAttempts, 2u);
        EXPECT_EQ(r.model.counters().txErrors, 1u);
    }
    {
        Rig r;
        toNormal(r.regs, kBtr1M, C::MCR_NART);
        r.stepTo(1000);
        r.model.injectTransmitBitErrors(1);
        load(r.regs, 0, 0x000);
        r.stepTo(1030);
        EXPECT_EQ(r.regs.TSR, 0x1C00'0009u);  // one attempt: RQCP0 | TERR0, TXOK0 = 0, empty
        EXPECT_EQ(r.regs.ESR, 0x0008'0050u);
        r.stepTo(5000);
        EXPECT_EQ(r.other.pending(), 0u);
        EXPECT_EQ(r.model.counters().txAttempts, 1u);
        // Lost arbitration: ALST, no error counted.
        r.model.injectArbitrationLoss(1);
        load(r.regs, 1, 0x000);
        r.stepTo(6000);
        EXPECT_EQ(r.regs.TSR, 0x1C00'0509u);  // RQCP1 | ALST1
        EXPECT_EQ(r.regs.ESR >> C::ESR_TEC_Pos, 8u);
        EXPECT_EQ(r.model.counters().arbitrationLost, 1u);
    }
}

// ============================================================================ receive
TEST(BxCanModel, FilterBanksListMaskScalesFifosAndMatchIndex) {
    Rig r;
    toNormal(r.regs);
    auto& f = r.regs;
    const std::uint32_t x = (0x2AAu << 18) | (5u << 15) | 0x1234u;  // an extended identifier
    setBits(f.FMR, C::FMR_FINIT);
    f.FA1R = 0;
    // Bank 0, 16-bit list, FIFO 0: STID 0x123, 0x124, the extended x (STID 0x2AA, IDE, EXID[17:15] 5), 0x7FF.
    f.filter[0].FR1 = 0x2480'2460u;
    f.filter[0].FR2 = 0xFFE0'554Du;
    // Bank 1, 16-bit mask, FIFO 1: 0x300..0x30F (data frames: RTR, IDE must be 0), exactly 0x7FF.
    f.filter[1].FR1 = 0xFE18'6000u;
    f.filter[1].FR2 = 0xFFFF'FFE0u;
    // Bank 2, 32-bit mask 0/0 (everything), FIFO 0, inactive at first.
    f.filter[2].FR1 = 0;
    f.filter[2].FR2 = 0;
    // Bank 3, 32-bit list, FIFO 0: extended 0x1ABCDEF, standard 0x055.
    f.filter[3].FR1 = (0x1ABCDEFu << 3) | C::IR_IDE;
    f.filter[3].FR2 = 0x0AA0'0000u;
    // Bank 4, 32-bit mask, FIFO 1: extended identifiers 0x1000000..0x1FFFFFF (EXID[28:24] = 00001).
    f.filter[4].FR1 = 0x0800'0004u;
    f.filter[4].FR2 = 0xF800'0006u;
    f.FS1R = 0x1C;
    f.FM1R = 0x09;
    f.FFA1R = 0x12;
    f.FA1R = 0x1B;
    clearBits(f.FMR, C::FMR_FINIT);
    // Match indices, per FIFO over every bank in order, active or not: FIFO 0: bank 0 -> 0..3,
    // bank 2 -> 4, bank 3 -> 5, 6; FIFO 1: bank 1 -> 0, 1, bank 4 -> 2.
    struct Case {
        CanFrame f;
        int fifo;
        std::uint32_t fmi;
    };
    const Case cases[] = {
        {frame(0x123, false, 3, 0x11), 0, 0}, {frame(0x124), 0, 1},          {frame(x, true), 0, 2},
        {frame(x ^ 1u, true), 0, 2},          {frame(x ^ (1u << 15), true), -1, 0},
        {frame(0x7FF), 0, 3},  // bank 0's list wins over bank 1's mask (same scale)
        {frame(0x30A), 1, 0},                 {frame(0x055), 0, 6},          {frame(0x1ABCDEF, true), 0, 5},
        {frame(0x1234567, true), 1, 2},       {frame(0x125), -1, 0},         {frame(0x40F), -1, 0},
    };
    for (const Case& c : cases) {
        const Got g = deliver(r, c.f);
        SCOPED_TRACE(c.f.id);
        EXPECT_EQ(g.fifo, c.fifo);
        if (c.fifo < 0) continue;
        EXPECT_EQ(g.rdtr, (c.fmi << 8) | c.f.dlc);
        EXPECT_EQ(g.rir, c.f.extended ? ((c.f.id << 3) | C::IR_IDE) : (c.f.id << 21));
    }
    EXPECT_EQ(deliver(r, frame(0x123, false, 3, 0x11)).rdlr, 0x11u);
    EXPECT_EQ(r.regs.rx[0].RDHR, 0u);
    EXPECT_EQ(r.model.counters().framesFiltered, 3u);
    // Bank 2 active (FA1R may change outside FINIT): a 32-bit filter wins over a 16-bit one, a
    // 32-bit list over a 32-bit mask.
    f.FA1R = 0x1F;
    EXPECT_EQ(deliver(r, frame(0x40F)).rdtr, 4u << 8);
    const Got g30a = deliver(r, frame(0x30A));
    EXPECT_EQ(g30a.fifo, 0);
    EXPECT_EQ(g30a.rdtr, 4u << 8);
    EXPECT_EQ(deliver(r, frame(0x055)).rdtr, 6u << 8);
    EXPECT_EQ(deliver(r, frame(0x123)).rdtr, 4u << 8);  // bank 2's 32-bit mask over bank 0's 16-bit list
}

TEST(BxCanModel, FilterRegistersAreWritableOnlyAsRm0090Allows) {
    Rig r;
    auto& f = r.regs;
    f.FMR = 0xFFFF'FFFFu;  // reserved bits keep their reset pattern
    EXPECT_EQ(f.FMR, 0x2A1C'3F01u);
    f.FMR = 0x0000'0E00u;  // leaves filter init mode; CAN2SB may change with FINIT set before
    EXPECT_EQ(f.FMR, 0x2A1C'0E00u);
    f.FMR = 0x0000'0500u;  // CAN2SB outside filter init mode: unchanged
    EXPECT_EQ(f.FMR, 0x2A1C'0E00u);
    f.FM1R = 1;
    f.FS1R = 1;
    f.FFA1R = 1;
    EXPECT_EQ(f.FM1R | f.FS1R | f.FFA1R, 0u);
    f.FA1R = 0xFFFF'FFFFu;
    EXPECT_EQ(f.FA1R, 0x0FFF'FFFFu);
    f.filter[0].FR1 = 0x1234;  // active bank outside filter init mode: refused
    EXPECT_EQ(f.filter[0].FR1, 0u);
    f.FA1R = 0;
    f.filter[0].FR1 = 0x1234;  // inactive: accepted
    EXPECT_EQ(f.filter[0].FR1, 0x1234u);
}

TEST(BxCanModel, Can2UsesTheBanksFromCan2sbInCan1sBlock) {
    VirtualCanNetwork net;
    VirtualCanPort& p1 = *net.attach();
    VirtualCanPort& p2 = *net.attach();
    VirtualCanPort& other = *net.attach();
    CanRegs can1{}, can2{};
    BxCanModel m1(can1, p1, kPclk1);
    BxCanModel m2(can2, p2, kPclk1, BxCanModel::Controller::Can2, &can1);
    EXPECT_EQ(can2.MSR, 0x0000'0C02u);
    for (CanRegs* r : {&can1, &can2}) {
        r->MCR = C::MCR_INRQ;
        r->BTR = kBtr1M;
        r->MCR = 0;
    }
    can1.FMR = 0x0000'0201u;  // FINIT, CAN2SB = 2
    can1.FS1R = 0x0F;
    can1.FM1R = 0x0F;
    can1.FFA1R = 0x04;  // bank 2 to FIFO 1
    for (unsigned bank = 0; bank < 4; ++bank) {
        const std::uint32_t id = std::array<std::uint32_t, 4>{0x100, 0x110, 0x200, 0x300}[bank];
        can1.filter[bank].FR1 = id << 21;
        can1.filter[bank].FR2 = id << 21;
    }
    can1.FA1R = 0x0D;
    can1.FMR = 0x0000'0200u;
    for (std::uint32_t id : {0x100u, 0x200u, 0x300u}) other.send(frame(id));
    m1.step(1000);  // three frames' wire time
    m2.step(1000);
    EXPECT_EQ(can1.RF0R, 1u);
    EXPECT_EQ(can1.RF1R, 0u);
    EXPECT_EQ(can1.rx[0].RIR, 0x100u << 21);
    EXPECT_EQ(can1.rx[0].RDTR, 0u);
    EXPECT_EQ(m1.counters().framesFiltered, 2u);
    EXPECT_EQ(can2.RF1R, 1u);
    EXPECT_EQ(can2.rx[1].RIR, 0x200u << 21);
    EXPECT_EQ(can2.RF0R, 1u);
    EXPECT_EQ(can2.rx[0].RIR, 0x300u << 21);
    EXPECT_EQ(can2.rx[0].RDTR, 0u);  // CAN2's filters are numbered from its first bank
}

TEST(BxCanModel, Can2AloneResetsCan1sFilterRegisters) {
    VirtualCanNetwork net;
    VirtualCanPort& p2 = *net.attach();
    CanRegs can1{}, can2{};
    can1.FMR.set(0);
    can1.FA1R.set(0xFF);
    BxCanModel m2(can2, p2, kPclk1, BxCanModel::Controller::Can2, &can1);
    EXPECT_EQ(can1.FMR, 0x2A1C'0E01u);  // CAN2SB 14 at reset
    EXPECT_EQ(can1.FA1R, 0u);
}

TEST(BxCanModel, FifoHoldsThreeThenOverrunsByRflm) {
    for (const bool locked : {false, true}) {
        Rig r;
        toNormal(r.regs, kBtr1M, locked ? C::MCR_RFLM : 0u);
        const std::uint32_t expectRf[] = {1, 2, 0x0B, 0x1B};
        for (unsigned k = 0; k < 4; ++k) {
            r.other.send(frame(0x10 + k, false, 1, static_cast<std::uint8_t>(k)));
            r.stepTo(r.t + 200);
            EXPECT_EQ(r.regs.RF0R, expectRf[k]);
        }
        EXPECT_EQ(r.model.counters().fifoOverruns, 1u);
        std::vector<std::uint32_t> ids;
        for (unsigned k = 0; k < 3; ++k) {
            ids.push_back(r.regs.rx[0].RIR >> 21);
            r.regs.RF0R = C::RFR_RFOM;
        }
        // Locked: the new frame is dropped; not locked: the newest stored one is overwritten.
        EXPECT_EQ(ids, locked ? (std::vector<std::uint32_t>{0x10, 0x11, 0x12})
                              : (std::vector<std::uint32_t>{0x10, 0x11, 0x13}));
        EXPECT_EQ(r.regs.RF0R, 0x18u);  // empty, FULL and FOVR until cleared
        r.regs.RF0R = C::RFR_FULL | C::RFR_FOVR | C::RFR_RFOM;
        EXPECT_EQ(r.regs.RF0R, 0u);
    }
}

TEST(BxCanModel, OtherNodesFramesWaitingForTheWireArbitrate) {
    Rig r;
    toNormal(r.regs);
    // A long frame on the wire (0x300, 8 bytes), then three frames waiting behind it: a low-priority
    // extended one first, a higher-priority standard one, and one more of 0x300's node: when the
    // wire frees, the lowest identifier wins; equal ones keep their order.
    r.other.send(frame(0x300, false, 8, 1));
    r.stepTo(r.t + 1);
    r.other.send(frame(0x18000000, true, 1, 2));
    r.other.send(frame(0x100, false, 1, 3));
    r.other.send(frame(0x300, false, 1, 4));
    std::vector<std::uint32_t> ids;
    for (int k = 0; k < 4; ++k) {
        r.stepTo(r.t + 200);
        ASSERT_NE(r.regs.RF0R & C::RFR_FMP_Msk, 0u) << k;
        const std::uint32_t rir = r.regs.rx[0].RIR;
        ids.push_back((rir & C::IR_IDE) != 0 ? rir >> C::IR_EXID_Pos : rir >> C::IR_STID_Pos);
        r.regs.RF0R = C::RFR_RFOM;
    }
    EXPECT_EQ(ids, (std::vector<std::uint32_t>{0x300, 0x100, 0x300, 0x18000000}));
}

TEST(BxCanModel, LoopbackAndSilentModes) {
    {
        Rig r;
        toNormal(r.regs, kBtr1M | C::BTR_LBKM);
        r.model.setConnected(false);  // loopback ignores the acknowledge
        load(r.regs, 0, 0x321, false, 2, 0xBEEF);
        r.stepTo(1000);
        EXPECT_EQ(r.regs.RF0R, 1u);
        EXPECT_EQ(r.regs.rx[0].RIR, 0x321u << 21);
        EXPECT_EQ(r.regs.rx[0].RDTR, 2u);
        EXPECT_EQ(r.regs.rx[0].RDLR, 0xBEEFu);
        EXPECT_EQ(r.regs.TSR, 0x1C00'0003u);
        EXPECT_EQ(r.other.pending(), 1u);  // CANTX still drives the wire
        r.other.send(frame(0x5));  // CANRX is disregarded
        r.stepTo(2000);
        EXPECT_EQ(r.regs.RF0R, 1u);
        EXPECT_EQ(r.model.counters().framesIgnored, 1u);
    }
    {
        Rig r;
        toNormal(r.regs, kBtr1M | C::BTR_LBKM | C::BTR_SILM);
        load(r.regs, 0, 0x321);
        r.stepTo(1000);
        EXPECT_EQ(r.regs.RF0R, 1u);
        EXPECT_EQ(r.other.pending(), 0u);  // nothing on the wire
    }
    {
        Rig r;
        toNormal(r.regs, kBtr1M | C::BTR_SILM);
        load(r.regs, 0, 0x321);
        r.other.send(frame(0x44));
        r.stepTo(1000);
        EXPECT_EQ(r.regs.TSR & C::TSR_TME0, 0u);  // no transmission starts
        EXPECT_EQ(r.other.pending(), 0u);
        EXPECT_EQ(r.regs.RF0R, 1u);  // but it receives
        EXPECT_EQ(r.regs.rx[0].RIR, 0x44u << 21);
    }
}

TEST(BxCanModel, ARemoteFrameIsSentButNotHandedToTheWire) {
    Rig r;
    toNormal(r.regs, kBtr1M | C::BTR_LBKM);
    load(r.regs, 0, 0x66, false, 4, 0, true);
    r.stepTo(1000);
    EXPECT_EQ(r.regs.rx[0].RIR, (0x66u << 21) | C::IR_RTR);
    EXPECT_EQ(r.regs.rx[0].RDTR, 4u);
    EXPECT_EQ(r.other.pending(), 0u);
    EXPECT_EQ(r.model.counters().remoteNotOnWire, 1u);
}

TEST(BxCanModel, SleepingControllerWakesOnBusActivityWithAwum) {
    for (const bool awum : {false, true}) {
        Rig r;
        toNormal(r.regs, kBtr1M, awum ? C::MCR_AWUM : 0u);
        r.regs.MCR = C::MCR_SLEEP | (awum ? C::MCR_AWUM : 0u);
        r.regs.MSR = C::MSR_SLAKI;
        r.regs.IER = C::IER_WKUIE;
        r.other.send(frame(0x1));
        r.stepTo(100);
        EXPECT_TRUE(r.model.pendingIrqs().sce);
        EXPECT_EQ(r.regs.RF0R, 0u);  // the waking frame is lost
        EXPECT_EQ(r.regs.MSR, awum ? 0x0000'0C08u : 0x0000'0C0Au);
        EXPECT_EQ(r.regs.MCR & C::MCR_SLEEP, awum ? 0u : C::MCR_SLEEP);
        r.other.send(frame(0x2));
        r.stepTo(200);
        EXPECT_EQ(r.regs.RF0R, awum ? 1u : 0u);
    }
}

TEST(BxCanModel, AWireThatRefusesAFrameIsCounted) {
    struct RefusingBus final : fsmc::hal::CanBus {
        IoResult send(const CanFrame&) noexcept override { return IoResult::WouldBlock; }
        IoResult receive(CanFrame&) noexcept override { return IoResult::WouldBlock; }
        const fsmc::hal::BusCounters& counters() const noexcept override { return c; }
        fsmc::hal::BusCounters c;
    } bus;
    CanRegs regs{};
    BxCanModel model(regs, bus, kPclk1);
    toNormal(regs);
    load(regs, 0, 0x1);
    model.step(1000);
    EXPECT_EQ(regs.TSR, 0x1C00'0003u);  // the controller saw its acknowledge
    EXPECT_EQ(model.counters().framesSent, 1u);
    EXPECT_EQ(model.counters().wireRefused, 1u);
}

// ============================================================================ interrupt lines
TEST(BxCanModel, InterruptLinesFollowIerAndTheFlags) {
    Rig r;
    toNormal(r.regs);
    load(r.regs, 0, 0x10);
    r.stepTo(1000);
    EXPECT_FALSE(r.model.pendingIrqs().tx);  // RQCP0 set, TMEIE off
    r.regs.IER = C::IER_TMEIE;
    EXPECT_TRUE(r.model.pendingIrqs().tx);
    r.regs.TSR = C::TSR_RQCP0;
    EXPECT_FALSE(r.model.pendingIrqs().tx);

    r.regs.IER = C::IER_FMPIE0 | C::IER_FMPIE1;
    r.other.send(frame(0x20));
    r.stepTo(1100);
    BxCanIrqs irq = r.model.pendingIrqs();
    EXPECT_TRUE(irq.rx0);
    EXPECT_FALSE(irq.rx1);
    r.regs.RF0R = C::RFR_RFOM;
    EXPECT_FALSE(r.model.pendingIrqs().any());
    setBits(r.regs.FMR, C::FMR_FINIT);
    r.regs.FFA1R = 1;  // bank 0 to FIFO 1
    clearBits(r.regs.FMR, C::FMR_FINIT);
    r.other.send(frame(0x21));
    r.stepTo(1200);
    irq = r.model.pendingIrqs();
    EXPECT_FALSE(irq.rx0);
    EXPECT_TRUE(irq.rx1);
    for (int k = 0; k < 3; ++k) r.other.send(frame(0x22));
    r.stepTo(1800);  // FIFO 1: three, FULL, then FOVR (one frame's wire time each)
    EXPECT_EQ(r.regs.RF1R, 0x1Bu);
    r.regs.IER = C::IER_FFIE1;
    EXPECT_TRUE(r.model.pendingIrqs().rx1);
    r.regs.RF1R = C::RFR_FULL;
    EXPECT_FALSE(r.model.pendingIrqs().rx1);
    r.regs.IER = C::IER_FOVIE1;
    EXPECT_TRUE(r.model.pendingIrqs().rx1);
    r.regs.RF1R = C::RFR_FOVR;
    EXPECT_FALSE(r.model.pendingIrqs().rx1);

    // ERRI: LEC != 0 with LECIE; SCE needs ERRIE as well.
    r.regs.IER = C::IER_LECIE;
    r.model.injectTransmitBitErrors(1);
    load(r.regs, 0, 0x10);
    r.stepTo(2000);
    EXPECT_EQ(r.regs.MSR & C::MSR_ERRI, C::MSR_ERRI);
    EXPECT_FALSE(r.model.pendingIrqs().sce);
    r.regs.IER = C::IER_LECIE | C::IER_ERRIE;
    EXPECT_TRUE(r.model.pendingIrqs().sce);
    r.regs.MSR = C::MSR_ERRI;
    EXPECT_FALSE(r.model.pendingIrqs().sce);
    r.regs.IER = C::IER_ERRIE;  // LECIE off: a bit error (TEC below 96) raises nothing
    r.model.injectTransmitBitErrors(1);
    load(r.regs, 0, 0x10);
    r.stepTo(3000);
    EXPECT_EQ(r.regs.MSR & C::MSR_ERRI, 0u);
}

TEST(BxCanModel, ErrorWarningInterruptAtTec96) {
    for (const std::uint32_t errors : {11u, 12u}) {
        Rig r;
        toNormal(r.regs);
        r.regs.IER = C::IER_EWGIE | C::IER_ERRIE;
        r.model.injectTransmitBitErrors(errors);
        load(r.regs, 0, 0x10);
        r.stepTo(10'000);
        EXPECT_EQ(r.model.transmitErrorCounter(), 8 * errors - 1);
        EXPECT_EQ(r.regs.ESR & C::ESR_EWGF, 0u);  // below 96 again after the good frame
        EXPECT_EQ(r.model.pendingIrqs().sce, errors == 12);  // EWGF was set at TEC 96
    }
}

// ============================================================================ fault confinement
TEST(BxCanModel, StuckDominantBusGoesBusOffAndAbomRecovers) {
    Rig r;
    toNormal(r.regs, kBtr1M, C::MCR_ABOM);
    r.regs.IER = C::IER_BOFIE | C::IER_ERRIE;
    r.stepTo(1000);
    r.model.setStuckDominant(true);
    load(r.regs, 0, 0x000);
    // An attempt per 16 bits; error passive from attempt 16 (TEC 128): 8 bits of suspend more.
    // Attempt 12 ends at 1000 + 12 x 16: TEC 96; attempt 32 at 1000 + 15 x 16 + 16 x 24 + 16.
    std::uint64_t ewgAt = 0, epvAt = 0;
    for (std::uint64_t t = 1001; t <= 1639; ++t) {
        r.stepTo(t);
        if (ewgAt == 0 && (r.regs.ESR & C::ESR_EWGF) != 0) ewgAt = t;
        if (epvAt == 0 && (r.regs.ESR & C::ESR_EPVF) != 0) epvAt = t;
    }
    EXPECT_EQ(ewgAt, 1192u);
    EXPECT_EQ(epvAt, 1256u);
    EXPECT_EQ(r.regs.ESR & C::ESR_BOFF, 0u);
    EXPECT_EQ(r.model.transmitErrorCounter(), 248u);
    r.stepTo(1640);
    EXPECT_EQ(r.regs.ESR, 0x00FF'0047u);  // TEC shown 255, LEC 4 (bit recessive), BOFF EPVF EWGF
    EXPECT_TRUE(r.model.pendingIrqs().sce);
    r.regs.MSR = C::MSR_ERRI;
    EXPECT_FALSE(r.model.pendingIrqs().sce);
    EXPECT_EQ(r.regs.TSR & C::TSR_TME0, 0u);  // still pending
    EXPECT_EQ(r.regs.MSR & (C::MSR_RX | C::MSR_SAMP), 0u);
    r.stepTo(100'000);  // no recovery while stuck, no more attempts
    EXPECT_EQ(r.regs.ESR & C::ESR_BOFF, C::ESR_BOFF);
    auto c = r.model.counters();
    EXPECT_EQ(c.txAttempts, 32u);
    EXPECT_EQ(c.txErrors, 32u);
    EXPECT_EQ(c.busOffEntries, 1u);
    EXPECT_EQ(c.recoveries, 0u);
    r.model.setStuckDominant(false);
    r.stepTo(100'000 + 1407);  // 128 x 11 recessive bits: 1408 µs
    EXPECT_EQ(r.regs.ESR & C::ESR_BOFF, C::ESR_BOFF);
    r.stepTo(100'000 + 1408);
    EXPECT_EQ(r.regs.ESR, 0x0000'0040u);  // counters 0, flags cleared, LEC kept
    EXPECT_TRUE(r.model.pendingIrqs().sce);  // BOFF cleared: a change, ERRI again
    c = r.model.counters();
    EXPECT_EQ(c.recoveries, 1u);
    EXPECT_EQ(c.busOffTimeUs, 100'000u + 1408u - 1640u);
    r.stepTo(100'000 + 1408 + 53);  // the pending frame goes
    EXPECT_EQ(r.other.pending(), 1u);
    EXPECT_EQ(r.regs.TSR, 0x1C00'0003u);
    EXPECT_EQ(r.regs.ESR, 0u);
}

TEST(BxCanModel, WithoutAbomRecoveryStartsWhenSoftwareLeavesInit) {
    Rig r;
    toNormal(r.regs);
    r.stepTo(1000);
    r.model.setStuckDominant(true);
    load(r.regs, 0, 0x000);
    r.stepTo(1640);
    ASSERT_EQ(r.regs.ESR & C::ESR_BOFF, C::ESR_BOFF);
    r.model.setStuckDominant(false);
    r.stepTo(50'000);
    EXPECT_EQ(r.regs.ESR & C::ESR_BOFF, C::ESR_BOFF);  // waits for software
    r.regs.MCR = C::MCR_INRQ;
    r.stepTo(60'000);  // initialisation mode does not monitor CANRX: still bus-off
    EXPECT_EQ(r.regs.ESR & C::ESR_BOFF, C::ESR_BOFF);
    r.regs.MCR = 0;
    EXPECT_EQ(r.regs.MSR & C::MSR_INAK, 0u);
    r.stepTo(60'000 + 1407);
    EXPECT_EQ(r.regs.ESR & C::ESR_BOFF, C::ESR_BOFF);
    r.stepTo(60'000 + 1408);
    EXPECT_EQ(r.regs.ESR & (C::ESR_BOFF | C::ESR_EPVF | C::ESR_EWGF), 0u);
    EXPECT_EQ(r.model.transmitErrorCounter(), 0u);
    r.stepTo(60'000 + 1408 + 53);
    EXPECT_EQ(r.other.pending(), 1u);
}

TEST(BxCanModel, KilledBusLeavesALoneTransmitterErrorPassiveNotBusOff) {
    Rig r;
    toNormal(r.regs);
    r.stepTo(1000);
    r.model.setConnected(false);
    load(r.regs, 0, 0x000);
    r.other.send(frame(0x9));  // not received while disconnected
    // An acknowledge error: the frame up to its ACK slot, then the error frame: 53 + 6 bits.
    r.stepTo(1000 + 58);
    EXPECT_EQ(r.model.transmitErrorCounter(), 0u);
    r.stepTo(1000 + 59);
    EXPECT_EQ(r.regs.ESR, 0x0008'0030u);  // TEC 8, LEC 3
    r.stepTo(200'000);
    // ISO 11898-1: an error-passive transmitter's acknowledge error does not count.
    EXPECT_EQ(r.regs.ESR, 0x0080'0033u);  // TEC 128, EPVF, EWGF, LEC 3
    EXPECT_GT(r.model.counters().txErrors, 1000u);
    EXPECT_EQ(r.model.counters().busOffEntries, 0u);
    EXPECT_EQ(r.regs.RF0R, 0u);
    r.model.setConnected(true);
    r.stepTo(200'200);
    EXPECT_EQ(r.other.pending(), 1u);
    EXPECT_EQ(r.regs.ESR, 0x007F'0001u);  // TEC 127: error-passive no more, still warning
}

TEST(BxCanModel, ReceiveErrorCounter) {
    Rig r;
    toNormal(r.regs);
    r.model.injectReceiveErrors(95);
    const auto receiveOne = [&] {
        r.other.send(frame(0x33));
        r.stepTo(r.t + 200);
    };
    for (int k = 0; k < 95; ++k) receiveOne();
    EXPECT_EQ(r.regs.ESR, 0x5F00'0060u);  // REC 95, LEC 6 (CRC)
    r.model.injectReceiveErrors(33);
    receiveOne();
    EXPECT_EQ(r.regs.ESR & C::ESR_EWGF, C::ESR_EWGF);  // REC 96
    for (int k = 0; k < 32; ++k) receiveOne();
    EXPECT_EQ(r.regs.ESR, 0x8000'0063u);  // REC 128: error passive
    EXPECT_EQ(r.regs.RF0R, 0u);  // damaged frames are not stored
    receiveOne();  // a good frame: back to 120
    EXPECT_EQ(r.regs.ESR, 0x7800'0001u);
    EXPECT_EQ(r.regs.RF0R, 1u);
    receiveOne();
    EXPECT_EQ(r.model.receiveErrorCounter(), 119u);
    r.model.injectReceiveErrors(1, BxCanModel::RxErrorKind::DominantAfterErrorFlag);
    receiveOne();
    EXPECT_EQ(r.model.receiveErrorCounter(), 127u);
    EXPECT_EQ(r.model.counters().rxErrors, 129u);
}

// ============================================================================ the board's driver
// The current driver's API, in this one place (it is being reworked): bring-up, send, receive,
// its interrupt handlers, its status.
class CurrentDriver {
public:
    explicit CurrentDriver(CanRegs& regs) : can_(regs) {}
    bool bringUp(std::span<const IdFilter> filters) {
        fsmc::hal::stm32f4::BxCanConfig cfg;  // 1 Mbit/s at 42 MHz
        cfg.filters = filters;
        return can_.init(cfg) == fsmc::hal::stm32f4::CanInitResult::Ok &&
               can_.start() == fsmc::hal::stm32f4::CanInitResult::Ok;
    }
    bool send(const CanFrame& f) { return can_.send(f) == IoResult::Done; }
    bool receive(CanFrame& f) { return can_.receive(f) == IoResult::Done; }
    void service(const BxCanIrqs& irq) {
        if (irq.tx) can_.onTxInterrupt();
        if (irq.rx0) can_.onRxFifo0Interrupt();
        if (irq.sce) can_.onStatusChangeErrorInterrupt();
    }
    std::uint32_t busOffEvents() const { return can_.status().busOffEvents; }

private:
    fsmc::hal::stm32f4::BxCan can_;
};

/// Step the model by 1 µs up to `untilUs`, calling the driver's handlers while a line is pending.
void run(Rig& r, CurrentDriver& d, std::uint64_t untilUs) {
    while (r.t < untilUs) {
        r.stepTo(r.t + 1);
        for (int i = 0; i < 8 && r.model.pendingIrqs().any(); ++i) d.service(r.model.pendingIrqs());
        ASSERT_FALSE(r.model.pendingIrqs().any());
    }
}

TEST(BxCanModelDriver, CurrentDriverInitStartSendReceiveAgainstTheModel) {
    Rig r;
    CurrentDriver d(r.regs);
    const IdFilter filters[] = {IdFilter{0x123, 0x7FF, false}, IdFilter{0x1800'0000, 0x1F00'0000, true}};
    ASSERT_TRUE(d.bringUp(filters));
    EXPECT_EQ(r.regs.MSR & (C::MSR_INAK | C::MSR_SLAK), 0u);  // normal mode
    EXPECT_EQ(r.model.bitCycles(), 42u);

    CanFrame out = frame(0x321, false, 2, 0x5A);
    out.data[1] = 0xA5;
    ASSERT_TRUE(d.send(out));
    run(r, d, 200);
    CanFrame got;
    ASSERT_EQ(r.other.receive(got), IoResult::Done);
    EXPECT_EQ(got, out);

    r.other.send(frame(0x124));
    r.other.send(frame(0x123, false, 1, 7));
    r.other.send(frame(0x1800'1234, true, 1, 8));
    run(r, d, 400);
    ASSERT_TRUE(d.receive(got));
    EXPECT_EQ(got, frame(0x123, false, 1, 7));
    ASSERT_TRUE(d.receive(got));
    EXPECT_EQ(got, frame(0x1800'1234, true, 1, 8));
    EXPECT_FALSE(d.receive(got));
    EXPECT_EQ(r.model.counters().framesFiltered, 1u);

    // A stuck bus: bus-off, seen by the driver's status interrupt; ABOM recovers once released.
    r.model.setStuckDominant(true);
    ASSERT_TRUE(d.send(frame(0x55)));
    run(r, d, 2000);
    EXPECT_EQ(d.busOffEvents(), 1u);
    r.model.setStuckDominant(false);
    run(r, d, 2000 + 1408 + 100);
    ASSERT_EQ(r.other.receive(got), IoResult::Done);
    EXPECT_EQ(got.id, 0x55u);
    EXPECT_EQ(r.model.counters().recoveries, 1u);
}

}  // namespace
