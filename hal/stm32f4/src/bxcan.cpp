// bxCAN driver, RM0090 §32 (initialisation §32.4.1, transmission §32.7.1, filters §32.7.4,
// reception §32.7.5, error management §32.7.6, registers §32.9).
#include "fsmc/hal/stm32f4/bxcan.hpp"

#include <algorithm>

namespace fsmc::hal::stm32f4 {
namespace {

using C = CanRegs;
using fsmc::hal::CanFrame;
using fsmc::hal::IoResult;

constexpr std::uint32_t kMaxStdId = 0x7FFu;
constexpr std::uint32_t kCan1BankMask = (1u << BxCan::kFilterBanks) - 1u;

template <class Reg>
bool waitFor(const Reg& reg, std::uint32_t mask, std::uint32_t expected,
             std::uint32_t limit) noexcept {
    for (std::uint32_t i = 0; i < limit; ++i) {
        if ((reg & mask) == expected) return true;
    }
    return false;
}

void bump(std::atomic<std::uint32_t>& counter) noexcept {
    counter.store(counter.load(std::memory_order_relaxed) + 1u, std::memory_order_relaxed);
}

/// 16-bit filter word for a standard data frame: STID[10:0] in 15:5, RTR (4) = 0, IDE (3) = 0,
/// EXID[17:15] (2:0) = 0.
constexpr std::uint32_t filter16(std::uint32_t stdId) noexcept { return (stdId & kMaxStdId) << 5; }
/// 16-bit mask word: the identifier bits of `mask`, plus RTR and IDE, which must match (0).
constexpr std::uint32_t mask16(std::uint32_t mask) noexcept { return ((mask & kMaxStdId) << 5) | 0x10u | 0x08u; }
/// 32-bit filter word for a standard data frame: STID in 31:21, IDE = RTR = 0.
constexpr std::uint32_t filter32(std::uint32_t stdId) noexcept { return (stdId & kMaxStdId) << C::IR_STID_Pos; }
constexpr std::uint32_t kMaxExtId = 0x1FFF'FFFFu;
/// 32-bit filter word for an extended data frame: EXID[28:0] in 31:3, IDE (2) = 1, RTR (1) = 0.
constexpr std::uint32_t filter32Ext(std::uint32_t extId) noexcept { return ((extId & kMaxExtId) << 3) | 0x4u; }
/// 32-bit mask word for an extended data frame: the identifier bits of `mask`, IDE and RTR must match.
constexpr std::uint32_t mask32Ext(std::uint32_t mask) noexcept { return ((mask & kMaxExtId) << 3) | 0x4u | 0x2u; }

constexpr std::uint32_t packLow(const CanFrame& f) noexcept {
    return static_cast<std::uint32_t>(f.data[0]) | (static_cast<std::uint32_t>(f.data[1]) << 8) |
           (static_cast<std::uint32_t>(f.data[2]) << 16) | (static_cast<std::uint32_t>(f.data[3]) << 24);
}
constexpr std::uint32_t packHigh(const CanFrame& f) noexcept {
    return static_cast<std::uint32_t>(f.data[4]) | (static_cast<std::uint32_t>(f.data[5]) << 8) |
           (static_cast<std::uint32_t>(f.data[6]) << 16) | (static_cast<std::uint32_t>(f.data[7]) << 24);
}

std::size_t divCeil(std::size_t a, std::size_t b) noexcept { return (a + b - 1) / b; }

}  // namespace

BxCan::BxCan(CanRegs& regs, const fsmc::hal::Clock* clock) noexcept : regs_(regs), clock_(clock) {}

CanInitResult BxCan::init(const BxCanConfig& config) noexcept {
    if (!config.timing.valid()) return CanInitResult::InvalidTiming;
    for (const std::uint32_t id : config.acceptIds) {
        if (id > kMaxStdId) return CanInitResult::InvalidFilterId;
    }
    std::size_t standard = 0, extended = 0;
    for (const fsmc::hal::IdFilter& f : config.acceptFilters) {
        if (f.id > (f.extended ? kMaxExtId : kMaxStdId)) return CanInitResult::InvalidFilterId;
        ++(f.extended ? extended : standard);
    }
    const std::size_t perBank = config.scale == FilterScale::List16 ? 4 : 2;
    if (divCeil(config.acceptIds.size(), perBank) + divCeil(standard, 2) + extended > kFilterBanks) {
        return CanInitResult::TooManyFilters;
    }

    // Out of sleep (the reset state) into initialisation mode.
    modifyBits(regs_.MCR, C::MCR_SLEEP, C::MCR_INRQ);
    if (!waitFor(regs_.MSR, C::MSR_INAK | C::MSR_SLAK, C::MSR_INAK, config.spinLimit)) {
        return CanInitResult::EnterInitTimeout;
    }
    // ABOM: leave bus-off by itself after 128 x 11 recessive bits. NART = 0: retransmit until
    // sent. RFLM = 0: a full FIFO keeps the newest frame. TTCM, AWUM off. DBF kept (reset value):
    // CAN frozen while the core is halted by a debugger.
    regs_.MCR = C::MCR_INRQ | C::MCR_ABOM | C::MCR_DBF | (config.transmitInRequestOrder ? C::MCR_TXFP : 0u);
    regs_.BTR = config.timing.btr() | (config.loopback ? C::BTR_LBKM : 0u) | (config.silent ? C::BTR_SILM : 0u);
    regs_.IER = 0;
    return programFilters(config);
}

CanInitResult BxCan::programFilters(const BxCanConfig& config) noexcept {
    const std::span<const std::uint32_t> ids = config.acceptIds;
    const std::span<const fsmc::hal::IdFilter> filters = config.acceptFilters;

    setBits(regs_.FMR, C::FMR_FINIT);  // filter initialisation mode (CAN2SB kept)
    clearBits(regs_.FA1R, kCan1BankMask);  // a bank is writable only while inactive

    std::uint32_t bank = 0;
    const auto select = [&](bool scale32, bool listMode) noexcept {
        const std::uint32_t bit = 1u << bank;
        if (scale32) setBits(regs_.FS1R, bit); else clearBits(regs_.FS1R, bit);
        if (listMode) setBits(regs_.FM1R, bit); else clearBits(regs_.FM1R, bit);
        clearBits(regs_.FFA1R, bit);  // FIFO 0
    };

    if (config.scale == FilterScale::List16) {
        for (std::size_t i = 0; i < ids.size(); i += 4, ++bank) {
            // An unused slot repeats the bank's last identifier (a list entry always matches something).
            const auto at = [&](std::size_t k) noexcept { return ids[std::min(i + k, ids.size() - 1)]; };
            select(false, true);
            regs_.filter[bank].FR1 = (filter16(at(1)) << 16) | filter16(at(0));
            regs_.filter[bank].FR2 = (filter16(at(3)) << 16) | filter16(at(2));
        }
    } else {
        for (std::size_t i = 0; i < ids.size(); i += 2, ++bank) {
            select(true, true);
            regs_.filter[bank].FR1 = filter32(ids[i]);
            regs_.filter[bank].FR2 = filter32(ids[std::min(i + 1, ids.size() - 1)]);
        }
    }
    // Standard filters in pairs (an odd one repeats in its bank's second slot), then one bank per
    // extended filter.
    const fsmc::hal::IdFilter* pending = nullptr;
    const auto putPair = [&](const fsmc::hal::IdFilter& a, const fsmc::hal::IdFilter& b) noexcept {
        select(false, false);  // two 16-bit identifier/mask filters
        regs_.filter[bank].FR1 = (mask16(a.mask) << 16) | filter16(a.id);
        regs_.filter[bank].FR2 = (mask16(b.mask) << 16) | filter16(b.id);
        ++bank;
    };
    for (const fsmc::hal::IdFilter& f : filters) {
        if (f.extended) continue;
        if (pending == nullptr) {
            pending = &f;
        } else {
            putPair(*pending, f);
            pending = nullptr;
        }
    }
    if (pending != nullptr) putPair(*pending, *pending);
    for (const fsmc::hal::IdFilter& f : filters) {
        if (!f.extended) continue;
        select(true, false);  // one 32-bit identifier/mask filter
        regs_.filter[bank].FR1 = filter32Ext(f.id);
        regs_.filter[bank].FR2 = mask32Ext(f.mask);
        ++bank;
    }
    if (bank == 0) {  // nothing listed: one 32-bit mask filter with mask 0 accepts everything
        select(true, false);
        regs_.filter[0].FR1 = 0;
        regs_.filter[0].FR2 = 0;
        bank = 1;
    }

    setBits(regs_.FA1R, (1u << bank) - 1u);
    clearBits(regs_.FMR, C::FMR_FINIT);
    return CanInitResult::Ok;
}

CanInitResult BxCan::start(std::uint32_t spinLimit, bool enableInterrupts) noexcept {
    clearBits(regs_.MCR, C::MCR_INRQ);
    if (!waitFor(regs_.MSR, C::MSR_INAK, 0u, spinLimit)) return CanInitResult::LeaveInitTimeout;
    if (enableInterrupts) {
        regs_.IER = C::IER_FMPIE0 | C::IER_FOVIE0 | C::IER_EWGIE | C::IER_EPVIE | C::IER_BOFIE | C::IER_ERRIE;
    }
    return CanInitResult::Ok;
}

IoResult BxCan::send(const CanFrame& frame) noexcept {
    if (!fsmc::hal::isValid(frame)) {
        ++counters_.txErrors;
        return IoResult::Error;
    }
    const std::uint32_t tsr = regs_.TSR;
    std::size_t box = kMailboxes;
    for (std::size_t i = 0; i < kMailboxes; ++i) {
        if ((tsr & (C::TSR_TME0 << i)) != 0) {
            box = i;
            break;
        }
    }
    if (box == kMailboxes) {
        ++counters_.txWouldBlock;
        return IoResult::WouldBlock;
    }
    CanTxMailbox& mb = regs_.tx[box];
    mb.TDTR = frame.dlc;  // TGT = 0: no time stamp in the payload
    mb.TDLR = packLow(frame);
    mb.TDHR = packHigh(frame);
    const std::uint32_t idBits = frame.extended ? ((frame.id << C::IR_EXID_Pos) | C::IR_IDE) : (frame.id << C::IR_STID_Pos);
    mb.TIR = idBits | C::TIR_TXRQ;  // data frame (RTR = 0); TXRQ last: the mailbox is complete
    ++counters_.txFrames;
    return IoResult::Done;
}

IoResult BxCan::receive(CanFrame& frame) noexcept {
    if (!ring_.pop(frame)) return IoResult::WouldBlock;
    ++counters_.rxFrames;
    return IoResult::Done;
}

const fsmc::hal::BusCounters& BxCan::counters() const noexcept {
    counters_.rxOverflows = static_cast<std::uint64_t>(fifoOverruns_.load(std::memory_order_relaxed)) +
                            ringOverflows_.load(std::memory_order_relaxed);
    counters_.rxErrors = remoteFramesDropped_.load(std::memory_order_relaxed);
    return counters_;
}

void BxCan::onRxFifo0Interrupt() noexcept {
    const std::uint32_t rf0r = regs_.RF0R;
    if ((rf0r & C::RFR_FOVR) != 0) bump(fifoOverruns_);
    if ((rf0r & (C::RFR_FOVR | C::RFR_FULL)) != 0) regs_.RF0R = rf0r & (C::RFR_FOVR | C::RFR_FULL);  // rc_w1

    const std::uint32_t pending = std::min<std::uint32_t>(rf0r & C::RFR_FMP_Msk, kFifoDepth);
    for (std::uint32_t n = 0; n < pending; ++n) {
        const CanRxFifoMailbox& mb = regs_.rx[0];
        const std::uint32_t rir = mb.RIR;
        const std::uint32_t rdtr = mb.RDTR;
        const std::uint32_t rdlr = mb.RDLR;
        const std::uint32_t rdhr = mb.RDHR;
        regs_.RF0R = C::RFR_RFOM;  // release: the next frame moves to the output mailbox

        if ((rir & C::IR_RTR) != 0) {
            bump(remoteFramesDropped_);
            continue;
        }
        CanFrame f;
        f.extended = (rir & C::IR_IDE) != 0;
        f.id = f.extended ? (rir >> C::IR_EXID_Pos) : (rir >> C::IR_STID_Pos);
        f.dlc = static_cast<std::uint8_t>(std::min<std::uint32_t>(rdtr & C::DTR_DLC_Msk, CanFrame::kMaxData));
        for (std::uint8_t k = 0; k < f.dlc; ++k) {  // bytes past the DLC stay 0
            const std::uint32_t word = k < 4 ? rdlr : rdhr;
            f.data[k] = static_cast<std::uint8_t>(word >> (8u * (k % 4u)));
        }
        f.timestampUs = clock_ != nullptr ? clock_->nowMicros() : 0;
        if (!ring_.push(f)) bump(ringOverflows_);
    }
}

void BxCan::onStatusChangeErrorInterrupt() noexcept {
    const std::uint32_t esr = regs_.ESR;
    lastEsr_.store(esr, std::memory_order_relaxed);
    const bool off = (esr & C::ESR_BOFF) != 0;
    if (off && !busOffSeen_) bump(busOffEvents_);
    busOffSeen_ = off;
    regs_.MSR = C::MSR_ERRI;  // rc_w1: clears ERRI only (INAK/SLAK are read-only, 0 leaves WKUI/SLAKI)
}

BxCanStatus BxCan::status() const noexcept {
    BxCanStatus s;
    s.busOffEvents = busOffEvents_.load(std::memory_order_relaxed);
    s.fifoOverruns = fifoOverruns_.load(std::memory_order_relaxed);
    s.ringOverflows = ringOverflows_.load(std::memory_order_relaxed);
    s.remoteFramesDropped = remoteFramesDropped_.load(std::memory_order_relaxed);
    s.lastEsr = lastEsr_.load(std::memory_order_relaxed);
    return s;
}

}  // namespace fsmc::hal::stm32f4
