// bxCAN driver, RM0090 §32 (initialisation §32.4.1, dual CAN §32.3.2, transmission §32.7.1,
// filters §32.7.4, reception §32.7.5, error management §32.7.6, bit timing §32.7.7, registers §32.9).
#include "fsmc/hal/stm32f4/bxcan.hpp"

#include <algorithm>

namespace fsmc::hal::stm32f4 {
namespace {

using C = CanRegs;
using fsmc::hal::CanFrame;
using fsmc::hal::IoResult;

template <class Reg>
bool waitFor(const Reg& reg, std::uint32_t mask, std::uint32_t expected, std::uint32_t limit) noexcept {
    for (std::uint32_t i = 0; i < limit; ++i) {
        if ((reg & mask) == expected) return true;
    }
    return false;
}

void bump(std::atomic<std::uint32_t>& counter) noexcept {
    counter.store(counter.load(std::memory_order_relaxed) + 1u, std::memory_order_relaxed);
}

/// PRIMASK saved and set for a scope, restored after (nests; an interrupt handler may take it too).
/// Off ARM (the host tests: one thread) it does nothing.
class IrqLock {
public:
    IrqLock() noexcept {  // NOLINT(modernize-use-equals-default): empty off ARM only
#if defined(__arm__)
        asm volatile("mrs %0, primask\n\tcpsid i" : "=r"(primask_)::"memory");
#endif
    }
    ~IrqLock() {  // NOLINT(modernize-use-equals-default): empty off ARM only
#if defined(__arm__)
        asm volatile("msr primask, %0" ::"r"(primask_) : "memory");
#endif
    }
    IrqLock(const IrqLock&) = delete;
    IrqLock& operator=(const IrqLock&) = delete;

private:
    [[maybe_unused]] std::uint32_t primask_ = 0;
};

constexpr std::uint32_t rqcp(std::size_t box) noexcept { return C::TSR_RQCP0 << (C::TSR_MAILBOX_STRIDE * box); }
constexpr std::uint32_t txok(std::size_t box) noexcept { return C::TSR_TXOK0 << (C::TSR_MAILBOX_STRIDE * box); }
constexpr std::uint32_t alst(std::size_t box) noexcept { return C::TSR_ALST0 << (C::TSR_MAILBOX_STRIDE * box); }
constexpr std::uint32_t terr(std::size_t box) noexcept { return C::TSR_TERR0 << (C::TSR_MAILBOX_STRIDE * box); }
constexpr std::uint32_t abrq(std::size_t box) noexcept { return C::TSR_ABRQ0 << (C::TSR_MAILBOX_STRIDE * box); }
constexpr std::uint32_t tme(std::size_t box) noexcept { return C::TSR_TME0 << box; }

constexpr std::uint32_t packLow(const CanFrame& f) noexcept {
    return static_cast<std::uint32_t>(f.data[0]) | (static_cast<std::uint32_t>(f.data[1]) << 8) |
           (static_cast<std::uint32_t>(f.data[2]) << 16) | (static_cast<std::uint32_t>(f.data[3]) << 24);
}
constexpr std::uint32_t packHigh(const CanFrame& f) noexcept {
    return static_cast<std::uint32_t>(f.data[4]) | (static_cast<std::uint32_t>(f.data[5]) << 8) |
           (static_cast<std::uint32_t>(f.data[6]) << 16) | (static_cast<std::uint32_t>(f.data[7]) << 24);
}

constexpr std::uint32_t bankRange(std::size_t first, std::size_t end) noexcept {
    const std::uint32_t upTo = end >= 32 ? ~0u : ((1u << end) - 1u);
    return upTo & ~((1u << first) - 1u);
}

}  // namespace

BxCan::BxCan(CanRegs& regs, const fsmc::hal::Clock* clock, CanRegs* filterRegs) noexcept
    : regs_(regs), filterRegs_(filterRegs != nullptr ? *filterRegs : regs), clock_(clock) {}

CanInitResult BxCan::init(const BxCanConfig& config) noexcept {
    if (!config.timing.valid()) return CanInitResult::InvalidTiming;
    const bool slave = &filterRegs_ != &regs_;
    const std::size_t split = config.can2StartBank;
    if (split > kBxCanFilterBanks || (!slave && split == 0) || (slave && split == kBxCanFilterBanks)) {
        return CanInitResult::InvalidBankSplit;
    }
    const std::size_t first = slave ? split : 0;
    const std::size_t end = slave ? kBxCanFilterBanks : split;
    const BxCanFilterPlan plan = planBxcanFilters(config.filters);
    if (!plan.valid) return CanInitResult::InvalidFilterId;
    if (plan.banks > end - first) return CanInitResult::TooManyFilters;

    // Out of sleep (the reset state) into initialisation mode.
    modifyBits(regs_.MCR, C::MCR_SLEEP, C::MCR_INRQ);
    if (!waitFor(regs_.MSR, C::MSR_INAK | C::MSR_SLAK, C::MSR_INAK, config.spinLimit)) {
        return CanInitResult::EnterInitTimeout;
    }
    // ABOM: leave bus-off by itself after 128 x 11 recessive bits. NART = 0: retransmit until
    // sent. TXFP = 0: of the pending mailboxes the lowest identifier goes first. RFLM = 0: a full
    // FIFO keeps the newest frame. TTCM, AWUM off. DBF kept (reset value): CAN frozen while the
    // core is halted by a debugger.
    regs_.MCR = C::MCR_INRQ | C::MCR_ABOM | C::MCR_DBF;
    regs_.BTR = config.timing.btr() | (config.loopback ? C::BTR_LBKM : 0u) | (config.silent ? C::BTR_SILM : 0u);
    regs_.IER = 0;

    {  // a re-init forgets what was queued (counted as flushed)
        const IrqLock lock;
        flushQueueLocked();
        mailbox_ = {};
    }

    // Filters, through CAN1's block (FINIT pauses reception on both controllers meanwhile).
    CanRegs& f = filterRegs_;
    modifyBits(f.FMR, C::FMR_CAN2SB_Msk, C::FMR_FINIT | (static_cast<std::uint32_t>(split) << C::FMR_CAN2SB_Pos));
    const std::uint32_t own = bankRange(first, end);
    clearBits(f.FA1R, own);  // a bank is writable only while inactive
    std::uint32_t scale32 = 0, list = 0;
    for (std::size_t b = 0; b < plan.banks; ++b) {
        const BxCanBank& bank = plan.bank[b];
        const std::uint32_t bit = 1u << (first + b);
        if (bank.scale32()) scale32 |= bit;
        if (bank.listMode()) list |= bit;
        f.filter[first + b].FR1 = bank.fr1;
        f.filter[first + b].FR2 = bank.fr2;
    }
    f.FS1R = (f.FS1R & ~own) | scale32;
    f.FM1R = (f.FM1R & ~own) | list;
    clearBits(f.FFA1R, own);  // FIFO 0
    setBits(f.FA1R, bankRange(first, first + plan.banks));
    clearBits(f.FMR, C::FMR_FINIT);
    firstBank_ = first;
    endBank_ = end;
    return CanInitResult::Ok;
}

CanInitResult BxCan::start(std::uint32_t spinLimit, bool enableInterrupts) noexcept {
    clearBits(regs_.MCR, C::MCR_INRQ);
    if (!waitFor(regs_.MSR, C::MSR_INAK, 0u, spinLimit)) return CanInitResult::LeaveInitTimeout;
    if (enableInterrupts) {
        regs_.IER = C::IER_TMEIE | C::IER_FMPIE0 | C::IER_FOVIE0 | C::IER_EWGIE | C::IER_EPVIE | C::IER_BOFIE |
                    C::IER_ERRIE;
    }
    return CanInitResult::Ok;
}

std::uint64_t BxCan::now() const noexcept { return clock_ != nullptr ? clock_->nowMicros() : 0; }

bool BxCan::mailboxPending(std::uint32_t tsr, std::size_t box) const noexcept { return (tsr & tme(box)) == 0; }

IoResult BxCan::send(const CanFrame& frame) noexcept { return enqueue(frame, kNoDeadline); }

IoResult BxCan::sendBy(const CanFrame& frame, std::uint64_t deadlineUs) noexcept {
    if (clock_ == nullptr) {  // no time base for the deadline
        ++counters_.txErrors;
        return IoResult::Error;
    }
    return enqueue(frame, deadlineUs);
}

IoResult BxCan::enqueue(const CanFrame& frame, std::uint64_t deadlineUs) noexcept {
    if (!fsmc::hal::isValid(frame)) {
        ++counters_.txErrors;
        return IoResult::Error;
    }
    const IrqLock lock;
    handleCompletionsLocked();
    const std::uint64_t t = now();
    expireLocked(t);
    if (deadlineUs != kNoDeadline) {
        if (t >= deadlineUs) {  // already too late: never queued
            ++counters_.txTimedOut;
            return IoResult::Error;
        }
    }
    if (txCount_ == kTxQueueSize) {
        refillLocked();  // a completion may have made room in a mailbox
        if (txCount_ == kTxQueueSize) {
            ++counters_.txWouldBlock;
            return IoResult::WouldBlock;
        }
    }
    TxEntry& e = txQueue_[txCount_++];
    e.frame = frame;
    e.frame.timestampUs = 0;
    e.deadlineUs = deadlineUs;
    e.seq = txSeq_++;
    e.key = bxcanArbitrationKey(frame);
    ++counters_.txFrames;
    refillLocked();
    return IoResult::Done;
}

void BxCan::pollTx() noexcept {
    const IrqLock lock;
    serviceTxLocked();
}

void BxCan::onTxInterrupt() noexcept {
    const IrqLock lock;  // a no-op nesting when the TX interrupt is the only user of the queue
    serviceTxLocked();
}

void BxCan::serviceTxLocked() noexcept {
    handleCompletionsLocked();
    expireLocked(now());
    refillLocked();
}

void BxCan::handleCompletionsLocked() noexcept {
    const std::uint32_t tsr = regs_.TSR;
    std::uint32_t clear = 0;
    for (std::size_t box = 0; box < kMailboxes; ++box) {
        if ((tsr & rqcp(box)) == 0) continue;
        MailboxShadow& m = mailbox_[box];
        if ((tsr & txok(box)) != 0) {
            ++txCompleted_;
        } else if (m.flushing) {
            // counted by abortAll()
        } else if (m.aborting) {
            ++counters_.txTimedOut;
        } else {
            ++counters_.txErrors;  // completed unsent without an abort of ours (NART = 0: not expected)
        }
        if ((tsr & alst(box)) != 0) ++txArbitrationLost_;
        if ((tsr & terr(box)) != 0) ++txTransmitErrors_;
        m = MailboxShadow{};
        clear |= rqcp(box);
    }
    // rc_w1: RQCPx = 1 clears RQCPx, TXOKx, ALSTx and TERRx; zeros leave everything else.
    if (clear != 0) regs_.TSR = clear;
}

void BxCan::expireLocked(std::uint64_t t) noexcept {
    for (std::size_t i = 0; i < txCount_;) {
        if (txQueue_[i].deadlineUs <= t) {
            ++counters_.txTimedOut;
            txQueue_[i] = txQueue_[--txCount_];  // unordered storage: the order is (key, seq)
        } else {
            ++i;
        }
    }
    const std::uint32_t tsr = regs_.TSR;
    std::uint32_t abort = 0;
    for (std::size_t box = 0; box < kMailboxes; ++box) {
        MailboxShadow& m = mailbox_[box];
        if (!mailboxPending(tsr, box) || m.aborting || m.flushing || m.deadlineUs > t) continue;
        m.aborting = true;  // counted when the abort completes (RQCP with TXOK = 0)
        abort |= abrq(box);
    }
    if (abort != 0) regs_.TSR = abort;  // ABRQx: rs; zeros leave the other bits
}

void BxCan::refillLocked() noexcept {
    while (txCount_ > 0) {
        std::size_t best = 0;
        for (std::size_t i = 1; i < txCount_; ++i) {
            const TxEntry& a = txQueue_[i];
            const TxEntry& b = txQueue_[best];
            if (a.key < b.key || (a.key == b.key && a.seq < b.seq)) best = i;
        }
        const std::uint32_t tsr = regs_.TSR;
        std::size_t box = kMailboxes;
        for (std::size_t k = 0; k < kMailboxes; ++k) {
            if (!mailboxPending(tsr, k)) {
                if (box == kMailboxes) box = k;
            } else if (mailbox_[k].key <= txQueue_[best].key) {
                return;  // only a strictly higher priority than every pending mailbox may enter
            }
        }
        if (box == kMailboxes) return;

        const TxEntry e = txQueue_[best];
        txQueue_[best] = txQueue_[--txCount_];
        mailbox_[box] = MailboxShadow{e.key, e.deadlineUs, false, false};
        CanTxMailbox& mb = regs_.tx[box];
        mb.TDTR = e.frame.dlc;  // TGT = 0: no time stamp in the payload
        mb.TDLR = packLow(e.frame);
        mb.TDHR = packHigh(e.frame);
        const std::uint32_t idBits = e.frame.extended ? ((e.frame.id << C::IR_EXID_Pos) | C::IR_IDE)
                                                      : (e.frame.id << C::IR_STID_Pos);
        mb.TIR = idBits | C::TIR_TXRQ;  // data frame (RTR = 0); TXRQ last: the mailbox is complete
    }
}

void BxCan::flushQueueLocked() noexcept {
    txAborted_ += static_cast<std::uint32_t>(txCount_);
    counters_.txErrors += txCount_;
    txCount_ = 0;
}

void BxCan::abortAll() noexcept {
    const IrqLock lock;
    handleCompletionsLocked();
    flushQueueLocked();
    const std::uint32_t tsr = regs_.TSR;
    std::uint32_t abort = 0;
    for (std::size_t box = 0; box < kMailboxes; ++box) {
        MailboxShadow& m = mailbox_[box];
        if (!mailboxPending(tsr, box) || m.flushing) continue;
        if (!m.aborting) {  // an abort for its deadline is counted as timed out when it completes
            ++txAborted_;
            ++counters_.txErrors;
            m.flushing = true;
        }
        abort |= abrq(box);
    }
    if (abort != 0) regs_.TSR = abort;
}

IoResult BxCan::receive(CanFrame& frame) noexcept {
    if (!ring_.pop(frame)) return IoResult::WouldBlock;
    ++counters_.rxFrames;
    return IoResult::Done;
}

const fsmc::hal::BusCounters& BxCan::counters() const noexcept {
    const std::uint32_t esr = regs_.ESR;
    lastEsr_.store(esr, std::memory_order_relaxed);
    const IrqLock lock;
    counters_.rxOverflows = static_cast<std::uint64_t>(fifoOverruns_.load(std::memory_order_relaxed)) +
                            ringOverflows_.load(std::memory_order_relaxed);
    counters_.rxErrors = remoteFramesDropped_.load(std::memory_order_relaxed);
    counters_.busOffEntries = busOffEvents_.load(std::memory_order_relaxed);
    using fsmc::hal::BusErrorState;
    counters_.errorState = (esr & C::ESR_BOFF) != 0   ? BusErrorState::BusOff
                           : (esr & C::ESR_EPVF) != 0 ? BusErrorState::Passive
                           : (esr & C::ESR_EWGF) != 0 ? BusErrorState::Warning
                                                      : BusErrorState::Active;
    counters_.txErrorCount = static_cast<std::uint8_t>(esr >> C::ESR_TEC_Pos);
    counters_.rxErrorCount = static_cast<std::uint8_t>(esr >> C::ESR_REC_Pos);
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
    const IrqLock lock;
    s.txCompleted = txCompleted_;
    s.txArbitrationLost = txArbitrationLost_;
    s.txTransmitErrors = txTransmitErrors_;
    s.txAborted = txAborted_;
    return s;
}

}  // namespace fsmc::hal::stm32f4
