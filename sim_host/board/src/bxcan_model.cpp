// The bxCAN register-level model (see the header for what it models and what not).
#include "fsmc/sim/bxcan_model.hpp"

#include <algorithm>
#include <cstddef>
#include <stdexcept>

namespace fsmc::sim {
namespace {

using C = fsmc::hal::stm32f4::CanRegs;

// Reset values (RM0090 §32.9.2).
constexpr std::uint32_t kMsrReset = 0x0000'0C02u;  // SAMP | RX | SLAK
constexpr std::uint32_t kTsrReset = 0x1C00'0000u;  // TME0..2
constexpr std::uint32_t kBtrReset = 0x0123'0000u;  // SJW 2 tq, TS2 3 tq, TS1 4 tq, BRP 0
constexpr std::uint32_t kFmrReserved = 0x2A1C'0000u;  // FMR's reserved bits read as at reset

constexpr std::uint32_t kMcrWritable = C::MCR_INRQ | C::MCR_SLEEP | C::MCR_TXFP | C::MCR_RFLM | C::MCR_NART |
                                       C::MCR_AWUM | C::MCR_ABOM | C::MCR_TTCM | C::MCR_DBF;
constexpr std::uint32_t kMsrRcW1 = C::MSR_ERRI | C::MSR_WKUI | C::MSR_SLAKI;
constexpr std::uint32_t kIerWritable = 0x0003'8F7Fu;  // TMEIE..FOVIE1, EWGIE..LECIE, ERRIE, WKUIE, SLKIE
constexpr std::uint32_t kBtrWritable = 0xC37F'03FFu;  // SILM LBKM SJW TS2 TS1 BRP
constexpr std::uint32_t kBankMask = 0x0FFF'FFFFu;     // 28 filter banks
constexpr unsigned kBanks = 28;
constexpr std::uint32_t kBoxStatus = C::TSR_RQCP0 | C::TSR_TXOK0 | C::TSR_ALST0 | C::TSR_TERR0;
constexpr std::uint32_t kBoxAll = kBoxStatus | C::TSR_ABRQ0;

// LEC codes (RM0090 CAN_ESR).
constexpr std::uint32_t kLecAck = 3;
constexpr std::uint32_t kLecBitRecessive = 4;
constexpr std::uint32_t kLecBitDominant = 5;
constexpr std::uint32_t kLecCrc = 6;

// Bits of a frame on the wire outside SOF..CRC: CRC delimiter, ACK slot, ACK delimiter, EOF (7),
// intermission (3).
constexpr unsigned kTailBits = 1 + 1 + 1 + 7 + 3;
// An error: error flag (6), error delimiter (8), intermission (3).
constexpr unsigned kErrorFrameBits = 6 + 8 + 3;
constexpr unsigned kSuspendBits = 8;
constexpr unsigned kRecoveryBits = 128 * 11;

// Offsets in the block (RM0090 §32.9.5's register map).
constexpr std::ptrdiff_t kMcr = 0x000, kMsr = 0x004, kTsr = 0x008, kRf0r = 0x00C, kRf1r = 0x010, kIer = 0x014,
                         kEsr = 0x018, kBtr = 0x01C, kTx = 0x180, kRx = 0x1B0, kRxEnd = 0x1D0, kFmr = 0x200,
                         kFm1r = 0x204, kFs1r = 0x20C, kFfa1r = 0x214, kFa1r = 0x21C, kFilter = 0x240,
                         kFilterEnd = 0x320;

constexpr std::uint64_t kUsPerS = 1'000'000;

/// The arbitration field as a number: lower wins (11 base bits, RTR/SRR, IDE, 18 extension bits, RTR).
std::uint32_t arbitrationKey(std::uint32_t tir) noexcept {
    const std::uint32_t rtr = (tir & C::IR_RTR) != 0 ? 1u : 0u;
    if ((tir & C::IR_IDE) != 0) {
        const std::uint32_t id = tir >> C::IR_EXID_Pos;
        return ((id >> 18) << 21) | (1u << 20) | (1u << 19) | ((id & 0x3FFFFu) << 1) | rtr;
    }
    return ((tir >> C::IR_STID_Pos) << 21) | (rtr << 20);
}

}  // namespace

BxCanModel::BxCanModel(CanRegs& regs, fsmc::hal::CanBus& wire, std::uint32_t pclk1Hz, Controller controller,
                       CanRegs* can1Regs)
    : regs_(regs),
      filters_(controller == Controller::Can1 ? regs : (can1Regs != nullptr ? *can1Regs : regs)),
      wire_(wire),
      pclk1Hz_(pclk1Hz),
      controller_(controller) {
    if (pclk1Hz == 0) throw std::invalid_argument("bxCAN model: pclk1 must be > 0 Hz");
    if (controller == Controller::Can2 && (can1Regs == nullptr || can1Regs == &regs)) {
        throw std::invalid_argument("bxCAN model: a CAN2 model needs CAN1's register block (the shared filters)");
    }
    masterReset();
    // The filters are CAN1's: its model owns them. A CAN2 model alone (no observer on CAN1's
    // block) gives them their reset values itself and reads them as they are written.
    if (controller_ == Controller::Can1 || fsmc::hal::stm32f4::CanRegisterHooks::find(&filters_) == nullptr) {
        filters_.FMR.set(C::FMR_RESET_VALUE);
        filters_.FM1R.set(0);
        filters_.FS1R.set(0);
        filters_.FFA1R.set(0);
        filters_.FA1R.set(0);
    }
    if (!fsmc::hal::stm32f4::CanRegisterHooks::attach(&regs_, &regs_ + 1, this)) {
        throw std::invalid_argument("bxCAN model: CanRegisterHooks is full (at most 4 register blocks)");
    }
}

BxCanModel::~BxCanModel() { fsmc::hal::stm32f4::CanRegisterHooks::detach(this); }

// ------------------------------------------------------------------------------------------ time
std::uint64_t BxCanModel::bitCycles() const noexcept {
    const std::uint32_t btr = regs_.BTR;
    const std::uint64_t brp = (btr >> C::BTR_BRP_Pos) & 0x3FFu;
    const std::uint64_t ts1 = (btr >> C::BTR_TS1_Pos) & 0xFu;
    const std::uint64_t ts2 = (btr >> C::BTR_TS2_Pos) & 0x7u;
    return (brp + 1) * (1 + (ts1 + 1) + (ts2 + 1));
}

std::uint64_t BxCanModel::cyclesToUs(std::uint64_t c) const noexcept {
    return c / pclk1Hz_ * kUsPerS + (c % pclk1Hz_) * kUsPerS / pclk1Hz_;
}

std::uint64_t BxCanModel::nowUs() const noexcept { return cyclesToUs(t_); }

void BxCanModel::step(std::uint64_t nowUs) noexcept {
    std::uint64_t target = nowUs / kUsPerS * pclk1Hz_ + (nowUs % kUsPerS) * pclk1Hz_ / kUsPerS;
    target = std::max(target, t_);
    receiveFromWire();
    for (;;) {
        if (normalRequested_) tryLeaveToNormal();
        if (busOff_ && recoveryArmed_ && mode_ == Mode::Normal && !stuck_ && inFlight_ < 0) {
            const std::uint64_t at = recoveryStart_ + kRecoveryBits * bitCycles();
            if (at <= target) {
                t_ = std::max(t_, at);
                recover(t_);
                continue;
            }
        }
        if (rxOnWire_) {
            if (rxEnd_ > target) break;
            t_ = std::max(t_, rxEnd_);
            wireBusyUntil_ = std::max(wireBusyUntil_, rxEnd_);
            rxOnWire_ = false;
            const fsmc::hal::CanFrame f = incoming_.front().frame;
            incoming_.pop_front();
            takeWireFrame(f);
            continue;
        }
        if (inFlight_ >= 0) {
            if (inFlightEnd_ > target) break;
            t_ = std::max(t_, inFlightEnd_);
            wireBusyUntil_ = std::max(wireBusyUntil_, inFlightEnd_);
            finishAttempt();
            continue;
        }
        // The next frame on the wire: another node's or ours, whichever starts first; when both
        // start together, arbitration: the lower identifier (a standard frame before an extended
        // one with the same 11 base bits).
        const int box = mode_ == Mode::Normal && !busOff_ && (!silent() || loopback()) ? nextMailbox() : -1;
        const std::uint64_t txStart = std::max({t_, wireFree_, wireBusyUntil_});
        if (!incoming_.empty()) {
            arbitrateIncoming();
            const fsmc::hal::CanFrame& in = incoming_.front().frame;
            const std::uint64_t rxStart = std::max({incoming_.front().arrival, wireBusyUntil_, t_});
            bool rxFirst = box < 0 || rxStart < txStart;
            if (box >= 0 && rxStart == txStart) {  // the incoming frame's identifier as a TIR word
                const std::uint32_t inTir = in.extended ? (in.id << C::IR_EXID_Pos) | C::IR_IDE : in.id << C::IR_STID_Pos;
                rxFirst = arbitrationKey(inTir) < arbitrationKey(regs_.tx[static_cast<unsigned>(box)].TIR);
            }
            if (rxFirst) {
                if (rxStart > target) break;
                t_ = rxStart;
                rxOnWire_ = true;
                rxEnd_ = rxStart + frameBits(in.id, in.extended, false, in.dlc, in.data) * bitCycles();
                continue;
            }
        }
        if (box >= 0 && txStart <= target) {
            t_ = txStart;
            startAttempt(static_cast<unsigned>(box));
            continue;
        }
        break;
    }
    t_ = target;
    refreshMsr();
}

// ------------------------------------------------------------------------------------- registers
void BxCanModel::masterReset() noexcept {
    if (busOff_) busOffCycles_ += t_ - busOffSince_;
    inFlight_ = -1;
    mode_ = Mode::Sleep;
    normalRequested_ = false;
    tec_ = rec_ = 0;
    busOff_ = recoveryArmed_ = false;
    fifoCount_ = {};
    full_ = {};
    overrun_ = {};
    regs_.MCR.set(C::MCR_RESET_VALUE);
    regs_.MSR.set(kMsrReset);
    regs_.TSR.set(kTsrReset);
    regs_.RF0R.set(0);
    regs_.RF1R.set(0);
    regs_.IER.set(0);
    regs_.ESR.set(0);
    regs_.BTR.set(kBtrReset);
    for (auto& mb : regs_.tx) mb.TIR.set(mb.TIR & ~C::TIR_TXRQ);
    refreshMsr();
}

void BxCanModel::written(CanReg& reg, std::uint32_t previous) noexcept {
    const std::ptrdiff_t off = reinterpret_cast<const char*>(&reg) - reinterpret_cast<const char*>(&regs_);
    const std::uint32_t v = reg;
    switch (off) {
        case kMcr: writeMcr(previous, v); return;
        case kMsr: regs_.MSR.set(previous & kMsrRcW1 & ~(v & kMsrRcW1)); refreshMsr(); return;
        case kTsr: writeTsr(previous, v); return;
        case kRf0r: writeRfr(0, previous, v); return;
        case kRf1r: writeRfr(1, previous, v); return;
        case kIer: reg.set(v & kIerWritable); return;
        case kEsr: reg.set((previous & ~C::ESR_LEC_Msk) | (v & C::ESR_LEC_Msk)); return;  // LEC only
        case kBtr: reg.set(mode_ == Mode::Init ? (v & kBtrWritable) : previous); return;
        default: break;
    }
    if (off >= kTx && off < kRx) {
        const auto box = static_cast<unsigned>((off - kTx) / 16);
        if ((off - kTx) % 16 == 0) {
            writeTir(box, previous, v);
        } else if ((regs_.tx[box].TIR & C::TIR_TXRQ) != 0) {
            reg.set(previous);  // a pending mailbox is write-protected
        }
        return;
    }
    if (off >= kRx && off < kRxEnd) {
        reg.set(previous);  // the FIFO output mailboxes are read-only
        return;
    }
    if (controller_ != Controller::Can1 || off < kFmr || off >= kFilterEnd) return;  // CAN2: no filters here
    const bool finit = (filters_.FMR & C::FMR_FINIT) != 0;
    switch (off) {
        case kFmr: {
            // CAN2SB changes only in filter initialisation mode.
            const std::uint32_t sb = ((previous | v) & C::FMR_FINIT) != 0 ? (v & C::FMR_CAN2SB_Msk)
                                                                          : (previous & C::FMR_CAN2SB_Msk);
            reg.set(kFmrReserved | sb | (v & C::FMR_FINIT));
            return;
        }
        case kFm1r:
        case kFs1r:
        case kFfa1r: reg.set(finit ? (v & kBankMask) : previous); return;  // FINIT = 1 only
        case kFa1r: reg.set(v & kBankMask); return;
        default: break;
    }
    if (off >= kFilter) {
        const auto bank = static_cast<unsigned>((off - kFilter) / 8);
        // A bank is writable while inactive or in filter initialisation mode.
        if (!finit && (filters_.FA1R & (1u << bank)) != 0) reg.set(previous);
        return;
    }
    reg.set(previous);  // reserved words between the filter registers
}

void BxCanModel::writeMcr(std::uint32_t previous, std::uint32_t v) noexcept {
    (void)previous;
    if ((v & C::MCR_RESET) != 0) {
        masterReset();
        return;
    }
    regs_.MCR.set(v & kMcrWritable);
    const bool inrq = (v & C::MCR_INRQ) != 0;
    const bool sleep = (v & C::MCR_SLEEP) != 0;
    if (inrq && !sleep) {
        normalRequested_ = false;
        if (mode_ != Mode::Init) enterMode(Mode::Init);
    } else if (sleep && !inrq) {
        normalRequested_ = false;
        if (mode_ != Mode::Sleep) enterMode(Mode::Sleep);
    } else if (!inrq && !sleep) {
        if (mode_ != Mode::Normal) {
            normalRequested_ = true;
            tryLeaveToNormal();
        }
    } else {
        normalRequested_ = false;  // both set: no transition (RM0090 figure 336)
    }
    refreshMsr();
}

void BxCanModel::enterMode(Mode m) noexcept {
    if (inFlight_ >= 0) finishAttempt();  // the frame on the wire ends with its outcome
    if (busOff_) recoveryArmed_ = false;  // not in normal mode: CANRX not monitored
    mode_ = m;
    if (m == Mode::Sleep) regs_.MSR.set(regs_.MSR | C::MSR_SLAKI);
    refreshMsr();
}

bool BxCanModel::tryLeaveToNormal() noexcept {
    if (stuck_) return false;  // no 11 recessive bits on a dominant bus
    mode_ = Mode::Normal;
    normalRequested_ = false;
    if (busOff_) {  // ABOM or not: the recovery sequence counts from here (normal mode)
        recoveryArmed_ = true;
        recoveryStart_ = t_;
    }
    wireFree_ = std::max(wireFree_, t_);
    refreshMsr();
    return true;
}

void BxCanModel::refreshMsr() noexcept {
    std::uint32_t msr = regs_.MSR & kMsrRcW1;
    if (mode_ == Mode::Init) msr |= C::MSR_INAK;
    if (mode_ == Mode::Sleep) msr |= C::MSR_SLAK;
    if (inFlight_ >= 0) msr |= C::MSR_TXM;
    if (!stuck_) msr |= C::MSR_SAMP | C::MSR_RX;  // recessive on CANRX
    regs_.MSR.set(msr);
}

void BxCanModel::writeTir(unsigned box, std::uint32_t previous, std::uint32_t v) noexcept {
    if ((previous & C::TIR_TXRQ) != 0) {  // pending: write-protected
        regs_.tx[box].TIR.set(previous);
        return;
    }
    if ((v & C::TIR_TXRQ) != 0) {
        requestSeq_[box] = ++seq_;
        regs_.TSR.set(regs_.TSR & ~(kBoxStatus << (C::TSR_MAILBOX_STRIDE * box)));  // RQCP cleared on request
    }
    refreshTsr();
}

void BxCanModel::writeTsr(std::uint32_t previous, std::uint32_t v) noexcept {
    std::uint32_t tsr = previous;
    for (unsigned box = 0; box < 3; ++box) {
        const unsigned s = C::TSR_MAILBOX_STRIDE * box;
        if ((v & (C::TSR_RQCP0 << s)) != 0) tsr &= ~(kBoxStatus << s);  // clears TXOK, ALST, TERR too
        tsr &= ~(v & ((C::TSR_TXOK0 | C::TSR_ALST0 | C::TSR_TERR0) << s));
    }
    regs_.TSR.set(tsr);
    for (unsigned box = 0; box < 3; ++box) {
        const unsigned s = C::TSR_MAILBOX_STRIDE * box;
        if ((v & (C::TSR_ABRQ0 << s)) == 0 || (regs_.tx[box].TIR & C::TIR_TXRQ) == 0) continue;
        if (inFlight_ == static_cast<int>(box)) {
            regs_.TSR.set(regs_.TSR | (C::TSR_ABRQ0 << s));  // taken when the frame on the wire ends
        } else {
            ++counters_.aborts;
            completeMailbox(box, C::TSR_RQCP0);  // TXOK = 0
        }
    }
    refreshTsr();
}

void BxCanModel::completeMailbox(unsigned box, std::uint32_t statusBits) noexcept {
    const unsigned s = C::TSR_MAILBOX_STRIDE * box;
    regs_.TSR.set((regs_.TSR & ~(kBoxAll << s)) | (statusBits << s));
    regs_.tx[box].TIR.set(regs_.tx[box].TIR & ~C::TIR_TXRQ);
    refreshTsr();
}

void BxCanModel::refreshTsr() noexcept {
    std::uint32_t tsr = regs_.TSR & 0x00FF'FFFFu;
    unsigned pending = 0;
    int lowest = -1;  // the pending mailbox sent last
    int firstEmpty = -1;
    const bool fifo = (regs_.MCR & C::MCR_TXFP) != 0;
    for (unsigned box = 0; box < 3; ++box) {
        const std::uint32_t tir = regs_.tx[box].TIR;
        if ((tir & C::TIR_TXRQ) == 0) {
            tsr |= C::TSR_TME0 << box;
            tsr &= ~(C::TSR_ABRQ0 << (C::TSR_MAILBOX_STRIDE * box));  // cleared when empty
            if (firstEmpty < 0) firstEmpty = static_cast<int>(box);
            continue;
        }
        ++pending;
        if (lowest < 0) {
            lowest = static_cast<int>(box);
        } else {
            const auto l = static_cast<unsigned>(lowest);
            const bool later = fifo ? requestSeq_[box] > requestSeq_[l]
                                    : arbitrationKey(tir) >= arbitrationKey(regs_.tx[l].TIR);
            if (later) lowest = static_cast<int>(box);
        }
    }
    const int code = firstEmpty >= 0 ? firstEmpty : lowest;
    tsr |= static_cast<std::uint32_t>(code) << C::TSR_CODE_Pos;
    if (pending > 1) tsr |= 1u << (C::TSR_LOW_Pos + static_cast<unsigned>(lowest));
    regs_.TSR.set(tsr);
}

void BxCanModel::writeRfr(unsigned f, std::uint32_t previous, std::uint32_t v) noexcept {
    (void)previous;
    if ((v & C::RFR_FULL) != 0) full_[f] = false;
    if ((v & C::RFR_FOVR) != 0) overrun_[f] = false;
    if ((v & C::RFR_RFOM) != 0 && fifoCount_[f] > 0) {
        fifo_[f][0] = fifo_[f][1];
        fifo_[f][1] = fifo_[f][2];
        --fifoCount_[f];
    }
    refreshRfr(f);
}

void BxCanModel::refreshRfr(unsigned f) noexcept {
    CanReg& rfr = f == 0 ? regs_.RF0R : regs_.RF1R;
    rfr.set(fifoCount_[f] | (full_[f] ? C::RFR_FULL : 0u) | (overrun_[f] ? C::RFR_FOVR : 0u));
    if (fifoCount_[f] > 0) {
        const Stored& s = fifo_[f][0];
        regs_.rx[f].RIR.set(s.rir);
        regs_.rx[f].RDTR.set(s.rdtr);
        regs_.rx[f].RDLR.set(s.rdlr);
        regs_.rx[f].RDHR.set(s.rdhr);
    }
}

void BxCanModel::updateEsr(std::uint32_t lec, bool lecSet) noexcept {
    const std::uint32_t old = regs_.ESR;
    std::uint32_t esr = 0;
    if (tec_ >= 96 || rec_ >= 96) esr |= C::ESR_EWGF;
    if (tec_ > 127 || rec_ > 127) esr |= C::ESR_EPVF;
    if (busOff_) esr |= C::ESR_BOFF;
    esr |= lecSet ? (lec << C::ESR_LEC_Pos) : (old & C::ESR_LEC_Msk);
    esr |= std::min(tec_, 255u) << C::ESR_TEC_Pos;
    esr |= std::min(rec_, 255u) << C::ESR_REC_Pos;
    regs_.ESR.set(esr);
    const std::uint32_t ier = regs_.IER;
    const std::uint32_t changed = esr ^ old;  // set or cleared
    const bool erri = ((changed & C::ESR_EWGF) != 0 && (ier & C::IER_EWGIE) != 0) ||
                      ((changed & C::ESR_EPVF) != 0 && (ier & C::IER_EPVIE) != 0) ||
                      ((changed & C::ESR_BOFF) != 0 && (ier & C::IER_BOFIE) != 0) ||
                      (lecSet && lec != 0 && (ier & C::IER_LECIE) != 0);
    if (erri) regs_.MSR.set(regs_.MSR | C::MSR_ERRI);
}

// ---------------------------------------------------------------------------------- transmission
BxCanModel::WireFrame BxCanModel::mailboxFrame(unsigned box) const noexcept {
    const auto& mb = regs_.tx[box];
    WireFrame f;
    const std::uint32_t tir = mb.TIR;
    f.extended = (tir & C::IR_IDE) != 0;
    f.remote = (tir & C::IR_RTR) != 0;
    f.id = f.extended ? (tir >> C::IR_EXID_Pos) : (tir >> C::IR_STID_Pos);
    f.dlc = static_cast<std::uint8_t>(mb.TDTR & C::DTR_DLC_Msk);
    const std::uint32_t lo = mb.TDLR;
    const std::uint32_t hi = mb.TDHR;
    for (unsigned k = 0; k < 8; ++k) f.data[k] = static_cast<std::uint8_t>((k < 4 ? lo : hi) >> (8 * (k % 4)));
    return f;
}

int BxCanModel::nextMailbox() const noexcept {
    const bool fifo = (regs_.MCR & C::MCR_TXFP) != 0;
    int best = -1;
    for (unsigned box = 0; box < 3; ++box) {
        const std::uint32_t tir = regs_.tx[box].TIR;
        if ((tir & C::TIR_TXRQ) == 0) continue;
        if (best < 0) {
            best = static_cast<int>(box);
            continue;
        }
        const auto b = static_cast<unsigned>(best);
        const bool better = fifo ? requestSeq_[box] < requestSeq_[b]
                                 : arbitrationKey(tir) < arbitrationKey(regs_.tx[b].TIR);  // ties: lower box
        if (better) best = static_cast<int>(box);
    }
    return best;
}

unsigned BxCanModel::frameBits(std::uint32_t id, bool extended, bool remote, std::uint8_t dlc,
                               const std::array<std::uint8_t, 8>& data) noexcept {
    std::array<std::uint8_t, 160> bits{};
    unsigned n = 0;
    const auto put = [&](std::uint32_t value, unsigned width) noexcept {
        for (unsigned i = width; i-- > 0;) bits[n++] = static_cast<std::uint8_t>((value >> i) & 1u);
    };
    put(0, 1);  // SOF
    if (extended) {
        put(id >> 18, 11);
        put(1, 1);  // SRR
        put(1, 1);  // IDE
        put(id & 0x3FFFFu, 18);
        put(remote ? 1u : 0u, 1);
        put(0, 2);  // r1, r0
    } else {
        put(id, 11);
        put(remote ? 1u : 0u, 1);
        put(0, 2);  // IDE, r0
    }
    put(dlc & 0xFu, 4);
    if (!remote) {
        for (unsigned k = 0; k < std::min<unsigned>(dlc & 0xFu, 8); ++k) put(data[k], 8);
    }
    std::uint32_t crc = 0;  // CRC-15, x^15 + x^14 + x^10 + x^8 + x^7 + x^4 + x^3 + 1
    for (unsigned i = 0; i < n; ++i) {
        const std::uint32_t next = bits[i] ^ ((crc >> 14) & 1u);
        crc = (crc << 1) & 0x7FFFu;
        if (next != 0) crc ^= 0x4599u;
    }
    put(crc, 15);
    unsigned stuff = 0, run = 0;
    int last = -1;
    for (unsigned i = 0; i < n; ++i) {
        if (bits[i] == last) {
            ++run;
        } else {
            last = bits[i];
            run = 1;
        }
        if (run == 5) {  // a stuff bit of the other level, which starts the next run
            ++stuff;
            last = 1 - last;
            run = 1;
        }
    }
    return n + stuff + kTailBits;
}

void BxCanModel::startAttempt(unsigned box) noexcept {
    const WireFrame f = mailboxFrame(box);
    const unsigned bits = frameBits(f.id, f.extended, f.remote, f.dlc, f.data);
    Outcome o = Outcome::Ok;
    if (!loopback() && stuck_) {
        o = Outcome::StuckError;
    } else if (txBitErrors_ > 0) {
        --txBitErrors_;
        o = Outcome::BitError;
    } else if (arbitrationLosses_ > 0) {
        --arbitrationLosses_;
        o = Outcome::ArbitrationLost;
    } else if (!loopback() && !connected_) {
        o = Outcome::AckError;  // nobody acknowledges (loopback ignores acknowledge errors)
    }
    unsigned duration = bits;
    switch (o) {
        case Outcome::Ok:
        case Outcome::ArbitrationLost: break;  // the winner's frame: taken as long as ours
        case Outcome::BitError: duration = 1 + (f.extended ? 32u : 12u) + kErrorFrameBits; break;  // after arbitration
        case Outcome::StuckError: duration = 2 + 6 + 8; break;  // the first recessive bit, flag, 8 dominant bits
        case Outcome::AckError: duration = bits - kTailBits + 2 + kErrorFrameBits; break;  // after the ACK slot
    }
    ++counters_.txAttempts;
    inFlight_ = static_cast<int>(box);
    inFlightOutcome_ = o;
    inFlightEnd_ = t_ + duration * bitCycles();
    refreshMsr();
}

void BxCanModel::finishAttempt() noexcept {
    const auto box = static_cast<unsigned>(inFlight_);
    const unsigned s = C::TSR_MAILBOX_STRIDE * box;
    inFlight_ = -1;
    const bool nart = (regs_.MCR & C::MCR_NART) != 0;
    const bool aborting = (regs_.TSR & (C::TSR_ABRQ0 << s)) != 0;
    const WireFrame f = mailboxFrame(box);
    std::uint32_t lec = 0;
    switch (inFlightOutcome_) {
        case Outcome::Ok: {
            if (tec_ > 0) --tec_;
            ++counters_.framesSent;
            if (!(loopback() && silent())) {
                if (f.remote) {
                    ++counters_.remoteNotOnWire;
                } else {
                    fsmc::hal::CanFrame cf;
                    cf.id = f.id;
                    cf.extended = f.extended;
                    cf.dlc = std::min<std::uint8_t>(f.dlc, 8);
                    cf.data = f.data;
                    for (unsigned k = cf.dlc; k < 8; ++k) cf.data[k] = 0;
                    if (wire_.send(cf) != fsmc::hal::IoResult::Done) ++counters_.wireRefused;
                }
            }
            completeMailbox(box, C::TSR_RQCP0 | C::TSR_TXOK0);
            updateEsr(0, true);
            if (loopback()) storeFiltered(f);
            break;
        }
        case Outcome::ArbitrationLost: {
            ++counters_.arbitrationLost;
            if (nart || aborting) {
                if (aborting && !nart) ++counters_.aborts;
                completeMailbox(box, C::TSR_RQCP0 | C::TSR_ALST0);
            } else {
                regs_.TSR.set((regs_.TSR & ~((C::TSR_TXOK0 | C::TSR_TERR0) << s)) | (C::TSR_ALST0 << s));
            }
            break;
        }
        case Outcome::BitError:
        case Outcome::StuckError:
        case Outcome::AckError: {
            lec = inFlightOutcome_ == Outcome::BitError    ? kLecBitDominant
                  : inFlightOutcome_ == Outcome::StuckError ? kLecBitRecessive
                                                             : kLecAck;
            ++counters_.txErrors;
            // ISO 11898-1: an error-passive transmitter's acknowledge error leaves TEC unchanged.
            if (!(inFlightOutcome_ == Outcome::AckError && errorPassive())) tec_ += 8;
            if (nart || aborting) {
                if (aborting && !nart) ++counters_.aborts;
                completeMailbox(box, C::TSR_RQCP0 | C::TSR_TERR0);
            } else {
                regs_.TSR.set((regs_.TSR & ~((C::TSR_TXOK0 | C::TSR_ALST0) << s)) | (C::TSR_TERR0 << s));
            }
            if (tec_ > 255 && !busOff_) enterBusOff();
            updateEsr(lec, true);
            break;
        }
    }
    refreshTsr();
    wireFree_ = inFlightEnd_ + (errorPassive() && !busOff_ ? kSuspendBits * bitCycles() : 0);
    refreshMsr();
}

// ------------------------------------------------------------------------------------- reception
void BxCanModel::receiveFromWire() noexcept {
    fsmc::hal::CanFrame cf;
    while (wire_.receive(cf) == fsmc::hal::IoResult::Done) {
        if (!connected_ || stuck_) {  // nothing reaches it: no wire time either
            ++counters_.framesIgnored;
            continue;
        }
        incoming_.push_back(Incoming{cf, t_});
    }
}

/// The other nodes' arbitration: of the frames waiting when the wire frees (arrived by the time
/// the first waiting one could start), the lowest identifier goes first; among equal ones the
/// first to arrive (a node's frames of one transfer keep their order).
void BxCanModel::arbitrateIncoming() noexcept {
    const std::uint64_t start = std::max({incoming_.front().arrival, wireBusyUntil_, t_});
    auto keyOf = [](const fsmc::hal::CanFrame& f) noexcept {
        return arbitrationKey(f.extended ? (f.id << C::IR_EXID_Pos) | C::IR_IDE : f.id << C::IR_STID_Pos);
    };
    std::size_t best = 0;
    for (std::size_t i = 1; i < incoming_.size() && incoming_[i].arrival <= start; ++i) {
        if (keyOf(incoming_[i].frame) < keyOf(incoming_[best].frame)) best = i;
    }
    if (best == 0) return;
    Incoming winner = incoming_[best];
    incoming_.erase(incoming_.begin() + static_cast<std::ptrdiff_t>(best));
    winner.arrival = std::min(winner.arrival, incoming_.front().arrival);
    incoming_.push_front(winner);
}

void BxCanModel::takeWireFrame(const fsmc::hal::CanFrame& cf) noexcept {
    {
        if (loopback() || !connected_ || stuck_) {  // CANRX disregarded, or nothing reaches it
            ++counters_.framesIgnored;
            return;
        }
        if (mode_ == Mode::Sleep) {
            ++counters_.framesIgnored;  // the frame that wakes the controller is lost
            regs_.MSR.set(regs_.MSR | C::MSR_WKUI);
            if ((regs_.MCR & C::MCR_AWUM) != 0) {
                regs_.MCR.set(regs_.MCR & ~C::MCR_SLEEP);
                if ((regs_.MCR & C::MCR_INRQ) == 0) {
                    normalRequested_ = true;
                    tryLeaveToNormal();
                } else {
                    enterMode(Mode::Init);
                }
            }
            refreshMsr();
            return;
        }
        if (mode_ != Mode::Normal || busOff_) {
            ++counters_.framesIgnored;
            return;
        }
        if (rxErrors_ > 0) {
            --rxErrors_;
            ++counters_.rxErrors;
            rec_ = std::min(rec_ + (rxErrorKind_ == RxErrorKind::DominantAfterErrorFlag ? 8u : 1u), 255u);
            updateEsr(kLecCrc, true);
            return;
        }
        WireFrame w;
        w.id = cf.id;
        w.extended = cf.extended;
        w.dlc = std::min<std::uint8_t>(cf.dlc, 8);
        w.data = cf.data;
        receiveGood(w);
    }
}

void BxCanModel::receiveGood(const WireFrame& f) noexcept {
    if (rec_ > 127) {
        rec_ = 120;
    } else if (rec_ > 0) {
        --rec_;
    }
    updateEsr(0, true);
    storeFiltered(f);
}

void BxCanModel::storeFiltered(const WireFrame& f) noexcept {
    const std::uint32_t fmr = filters_.FMR;
    if ((fmr & C::FMR_FINIT) != 0) {  // filter initialisation mode: reception deactivated
        ++counters_.framesIgnored;
        return;
    }
    const unsigned can2sb = std::min<unsigned>((fmr & C::FMR_CAN2SB_Msk) >> C::FMR_CAN2SB_Pos, kBanks);
    const unsigned first = controller_ == Controller::Can1 ? 0 : can2sb;
    const unsigned last = controller_ == Controller::Can1 ? can2sb : kBanks;
    const std::uint32_t rtr = f.remote ? 1u : 0u;
    const std::uint32_t w32 = (f.extended ? ((f.id << 3) | C::IR_IDE) : (f.id << 21)) | (rtr << 1);
    const std::uint32_t w16 = f.extended ? (((f.id >> 18) << 5) | (rtr << 4) | (1u << 3) | ((f.id >> 15) & 7u))
                                         : ((f.id << 5) | (rtr << 4));
    const std::uint32_t fm1r = filters_.FM1R, fs1r = filters_.FS1R, ffa1r = filters_.FFA1R, fa1r = filters_.FA1R;

    std::array<unsigned, 2> nextFmi{0, 0};
    bool found = false;
    unsigned bestFifo = 0, bestFmi = 0, bestRank = 0;  // rank: 2 x 32-bit + list
    for (unsigned bank = first; bank < last; ++bank) {
        const std::uint32_t bit = 1u << bank;
        const bool s32 = (fs1r & bit) != 0;
        const bool list = (fm1r & bit) != 0;
        const unsigned fifo = (ffa1r & bit) != 0 ? 1 : 0;
        const unsigned count = s32 ? (list ? 2 : 1) : (list ? 4 : 2);
        const unsigned base = nextFmi[fifo];
        nextFmi[fifo] += count;  // numbered whether the bank is active or not
        if ((fa1r & bit) == 0) continue;
        const unsigned rank = (s32 ? 2u : 0u) + (list ? 1u : 0u);
        if (found && rank <= bestRank) continue;  // an earlier bank of the same class wins
        const std::uint32_t fr1 = filters_.filter[bank].FR1;
        const std::uint32_t fr2 = filters_.filter[bank].FR2;
        int slot = -1;
        if (s32 && !list) {
            if (((w32 ^ fr1) & fr2 & ~1u) == 0) slot = 0;
        } else if (s32) {
            if (((w32 ^ fr1) & ~1u) == 0) slot = 0;
            else if (((w32 ^ fr2) & ~1u) == 0) slot = 1;
        } else if (!list) {
            if (((w16 ^ fr1) & (fr1 >> 16) & 0xFFFFu) == 0) slot = 0;
            else if (((w16 ^ fr2) & (fr2 >> 16) & 0xFFFFu) == 0) slot = 1;
        } else {
            const std::array<std::uint32_t, 4> ids{fr1 & 0xFFFFu, fr1 >> 16, fr2 & 0xFFFFu, fr2 >> 16};
            for (unsigned k = 0; k < 4 && slot < 0; ++k) {
                if (ids[k] == w16) slot = static_cast<int>(k);
            }
        }
        if (slot < 0) continue;
        found = true;
        bestRank = rank;
        bestFifo = fifo;
        bestFmi = base + static_cast<unsigned>(slot);
    }
    if (!found) {
        ++counters_.framesFiltered;
        return;
    }
    Stored s;
    s.rir = w32;
    s.rdtr = (f.dlc & 0xFu) | (bestFmi << C::RDTR_FMI_Pos);
    for (unsigned k = 0; k < 4; ++k) {
        s.rdlr |= static_cast<std::uint32_t>(f.data[k]) << (8 * k);
        s.rdhr |= static_cast<std::uint32_t>(f.data[k + 4]) << (8 * k);
    }
    const unsigned q = bestFifo;
    if (fifoCount_[q] == 3) {
        overrun_[q] = true;
        ++counters_.fifoOverruns;
        if ((regs_.MCR & C::MCR_RFLM) == 0) fifo_[q][2] = s;  // not locked: the newest is overwritten
    } else {
        fifo_[q][fifoCount_[q]++] = s;
        if (fifoCount_[q] == 3) full_[q] = true;
        ++counters_.framesReceived;
    }
    refreshRfr(q);
}

// ------------------------------------------------------------------------------- fault handling
void BxCanModel::enterBusOff() noexcept {
    busOff_ = true;
    ++counters_.busOffEntries;
    busOffSince_ = t_;
    recoveryArmed_ = (regs_.MCR & C::MCR_ABOM) != 0;
    recoveryStart_ = t_;
}

void BxCanModel::recover(std::uint64_t at) noexcept {
    busOff_ = false;
    recoveryArmed_ = false;
    busOffCycles_ += at - busOffSince_;
    tec_ = rec_ = 0;
    ++counters_.recoveries;
    wireFree_ = std::max(wireFree_, at);
    updateEsr(0, false);
}

void BxCanModel::setStuckDominant(bool stuck) noexcept {
    if (stuck == stuck_) return;  // a level held: nothing changes (the recovery's count goes on)
    stuck_ = stuck;
    if (!stuck) {
        if (busOff_ && recoveryArmed_) recoveryStart_ = t_;  // 128 x 11 recessive bits from now
        if (normalRequested_) tryLeaveToNormal();
    }
    refreshMsr();
}

BxCanModelCounters BxCanModel::counters() const noexcept {
    BxCanModelCounters c = counters_;
    c.busOffTimeUs = cyclesToUs(busOffCycles_ + (busOff_ ? t_ - busOffSince_ : 0));
    return c;
}

BxCanIrqs BxCanModel::pendingIrqs() const noexcept {
    const std::uint32_t ier = regs_.IER;
    const std::uint32_t tsr = regs_.TSR;
    const std::uint32_t rf0 = regs_.RF0R;
    const std::uint32_t rf1 = regs_.RF1R;
    const std::uint32_t msr = regs_.MSR;
    const auto on = [](std::uint32_t a, std::uint32_t b) noexcept { return (a & b) != 0; };
    BxCanIrqs irq;
    irq.tx = on(ier, C::IER_TMEIE) && on(tsr, C::TSR_RQCP0 | (C::TSR_RQCP0 << 8) | (C::TSR_RQCP0 << 16));
    irq.rx0 = (on(ier, C::IER_FMPIE0) && on(rf0, C::RFR_FMP_Msk)) || (on(ier, C::IER_FFIE0) && on(rf0, C::RFR_FULL)) ||
              (on(ier, C::IER_FOVIE0) && on(rf0, C::RFR_FOVR));
    irq.rx1 = (on(ier, C::IER_FMPIE1) && on(rf1, C::RFR_FMP_Msk)) || (on(ier, C::IER_FFIE1) && on(rf1, C::RFR_FULL)) ||
              (on(ier, C::IER_FOVIE1) && on(rf1, C::RFR_FOVR));
    irq.sce = (on(ier, C::IER_ERRIE) && on(msr, C::MSR_ERRI)) || (on(ier, C::IER_WKUIE) && on(msr, C::MSR_WKUI)) ||
              (on(ier, C::IER_SLKIE) && on(msr, C::MSR_SLAKI));
    return irq;
}

}  // namespace fsmc::sim
