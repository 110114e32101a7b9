// bxCAN (CAN1 or CAN2) as a hal::CanBus, for both of the project's protocols (the fsmc protocol's
// 11-bit identifiers, DroneCAN's 29-bit ones).
//
//  - Filters: the node's own receive list (std::span<const hal::IdFilter>, the list SocketCAN and
//    the virtual bus install) put into banks by planBxcanFilters (bxcan_filters.hpp); a board can
//    static_assert(bxcanBanksFor(list) <= its controller's banks). The empty list accepts every frame.
//  - Two controllers: CAN1 owns the filter registers; CAN2's banks are CAN1's from FMR.CAN2SB up,
//    written through CAN1's register block (the `filterRegs` constructor argument).
//  - Transmit: a software queue of kTxQueueSize frames in CAN arbitration order (identifier,
//    standard before extended on equal 11 base bits, FIFO among equal identifiers) feeds the three
//    mailboxes (MCR.TXFP = 0). A frame enters a mailbox only if it has strictly higher priority
//    than every frame pending in the mailboxes (libuavcan's rule): the mailboxes hold decreasing
//    priorities, the hardware sends the most urgent, a frame that becomes the most urgent takes a
//    free mailbox at once (with all three busy it waits for the next completion, at most one frame
//    on the wire), lower-priority frames stay in the queue instead of blocking mailboxes, and two
//    frames of one identifier (a DroneCAN multi-frame transfer) are never pending together, so they
//    never overtake each other. Refilled from send()/sendBy(), pollTx() and the TX interrupt.
//  - Deadlines (sendBy): a frame still queued at its deadline is dropped, one pending in a mailbox
//    is aborted (TSR.ABRQx); both count in BusCounters::txTimedOut. The deadline is on the clock
//    given to the constructor; deadlines are checked whenever the driver runs (send, the TX
//    interrupt, pollTx()), so a loop that sends nothing for a while should call pollTx().
//  - Bus-off: the controller recovers by itself (MCR.ABOM: after 128 x 11 recessive bits). Queued
//    frames and the mailboxes are kept through bus-off: they go out after the recovery unless their
//    deadline passes first (then they are dropped or aborted as above), so a DroneCAN transfer's
//    deadline removes stale frames and nothing older than its deadline is sent after a long
//    bus-off. send() without a deadline keeps a frame until it is sent or abortAll() is called.
//  - Receive: FIFO 0 interrupt into a ring; FIFO overruns, ring overflows and remote frames counted.
//  - Errors: the status-change/error interrupt counts bus-off entries; counters() mirrors ESR's
//    state and TEC/REC into BusCounters (errorState, txErrorCount, rxErrorCount, busOffEntries).
//
// Contexts: send/sendBy/pollTx/abortAll/receive/counters from the main loop (one context);
// onTxInterrupt, onRxFifo0Interrupt and onStatusChangeErrorInterrupt from their IRQs (or all from
// the loop when interrupts are off, never both). The TX queue is shared by the loop and the TX
// interrupt: the loop side masks interrupts (PRIMASK, saved and restored) while it touches it.
#pragma once

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <span>

#include "fsmc/hal/can.hpp"
#include "fsmc/hal/clock.hpp"
#include "fsmc/hal/stm32f4/bxcan_filters.hpp"
#include "fsmc/hal/stm32f4/bxcan_timing.hpp"
#include "fsmc/hal/stm32f4/registers.hpp"
#include "fsmc/hal/stm32f4/spsc_ring.hpp"

namespace fsmc::hal::stm32f4 {

struct BxCanConfig {
    BxCanBitTiming timing = kBitTiming1MbitF405;  ///< e.g. bitTimingFor(board clock plan, rate)
    /// The node's receive list (can::kFcNodeFilters, dronecan::kDronecanFilters, ...); empty:
    /// accept every frame. The span is read by init() only.
    std::span<const fsmc::hal::IdFilter> filters{};
    /// FMR.CAN2SB: CAN1 owns banks 0..can2StartBank-1, CAN2 can2StartBank..27 (reset value 14).
    /// Both controllers' configs must give the same value (each init writes it).
    std::uint8_t can2StartBank = 14;
    bool loopback = false;  ///< BTR.LBKM (test mode)
    bool silent = false;    ///< BTR.SILM (test mode)
    std::uint32_t spinLimit = 100000;
};

enum class CanInitResult : std::uint8_t {
    Ok,
    InvalidTiming,     ///< timing.valid() is false (e.g. bxcanTiming found no exact rate)
    InvalidBankSplit,  ///< can2StartBank leaves this controller no bank (CAN1: 0; CAN2: 28) or is above 28
    TooManyFilters,    ///< bxcanBanksFor(filters) exceeds this controller's banks
    InvalidFilterId,   ///< a standard identifier above 0x7FF or an extended one above 0x1FFFFFFF
    EnterInitTimeout,  ///< MSR.INAK not set (or SLAK not cleared) within spinLimit polls
    LeaveInitTimeout,  ///< MSR.INAK not cleared within spinLimit polls (no 11 recessive bits seen)
};

/// Driver-specific status beyond hal::BusCounters.
struct BxCanStatus {
    std::uint32_t busOffEvents = 0;         ///< entries into bus-off seen (ESR.BOFF rising)
    std::uint32_t fifoOverruns = 0;         ///< RF0R.FOVR0: the hardware FIFO dropped a frame
    std::uint32_t ringOverflows = 0;        ///< frames dropped because the software ring was full
    std::uint32_t remoteFramesDropped = 0;  ///< RTR frames (CanFrame has no RTR flag), counted as rxErrors
    std::uint32_t txCompleted = 0;          ///< mailboxes that reported TXOK (frames on the wire)
    std::uint32_t txArbitrationLost = 0;    ///< completions with ALST seen (then retransmitted)
    std::uint32_t txTransmitErrors = 0;     ///< completions with TERR seen
    std::uint32_t txAborted = 0;            ///< frames flushed by abortAll() (queued or in a mailbox)
    std::uint32_t lastEsr = 0;              ///< CAN_ESR as last read (status interrupt or counters())
    [[nodiscard]] bool busOff() const noexcept { return (lastEsr & CanRegs::ESR_BOFF) != 0; }
    [[nodiscard]] bool errorPassive() const noexcept { return (lastEsr & CanRegs::ESR_EPVF) != 0; }
    [[nodiscard]] std::uint8_t transmitErrorCount() const noexcept { return static_cast<std::uint8_t>(lastEsr >> CanRegs::ESR_TEC_Pos); }
    [[nodiscard]] std::uint8_t receiveErrorCount() const noexcept { return static_cast<std::uint8_t>(lastEsr >> CanRegs::ESR_REC_Pos); }
    [[nodiscard]] std::uint8_t lastErrorCode() const noexcept {
        return static_cast<std::uint8_t>((lastEsr & CanRegs::ESR_LEC_Msk) >> CanRegs::ESR_LEC_Pos);
    }
};

/// CAN arbitration key: lower wins. The 11 base bits, then IDE (a standard data frame beats an
/// extended one with the same base bits: SRR/IDE recessive), then the 18 extension bits.
[[nodiscard]] constexpr std::uint32_t bxcanArbitrationKey(const fsmc::hal::CanFrame& f) noexcept {
    return f.extended ? (((f.id >> 18) & 0x7FFu) << 19) | (1u << 18) | (f.id & 0x3FFFFu) : (f.id & 0x7FFu) << 19;
}

class BxCan final : public fsmc::hal::CanBus {
public:
    static constexpr std::size_t kRxRingSize = 32;
    static constexpr std::size_t kTxQueueSize = 32;
    static constexpr std::size_t kMailboxes = 3;
    static constexpr std::size_t kFifoDepth = 3;
    static constexpr std::uint64_t kNoDeadline = ~std::uint64_t{0};

    /// `regs`: this controller's block (board.hpp: can1() or can2()). `filterRegs`: CAN1's block,
    /// which holds the filter banks of both; nullptr means `regs` (CAN1 itself). For CAN2 pass
    /// can1() (CAN1's clock must be on for its filter registers). `clock`: stamps received frames
    /// and is the time base of sendBy's deadlines.
    explicit BxCan(CanRegs& regs, const fsmc::hal::Clock* clock = nullptr, CanRegs* filterRegs = nullptr) noexcept;

    /// Checks the config (timing, bank split, filters) before touching the hardware; then wakes the
    /// controller, enters initialisation mode (bounded wait for INAK), sets MCR (ABOM = 1:
    /// automatic bus-off recovery; automatic retransmission; TXFP = 0: mailbox order by
    /// identifier; FIFO not locked), BTR and this controller's filter banks (FMR.FINIT around it:
    /// reception on both controllers pauses meanwhile). Stays in initialisation mode: call start() next.
    CanInitResult init(const BxCanConfig& config) noexcept;

    /// Leaves initialisation mode (bounded wait for INAK = 0: 11 recessive bits on RX) and, with
    /// enableInterrupts, sets IER = TMEIE (CANx_TX) | FMPIE0 | FOVIE0 (CANx_RX0) | EWGIE | EPVIE |
    /// BOFIE | ERRIE (CANx_SCE) = 0x870B; enable the three IRQs in the NVIC afterwards.
    CanInitResult start(std::uint32_t spinLimit = 100000, bool enableInterrupts = true) noexcept;

    /// Queues `frame` without a deadline and loads the mailboxes. WouldBlock (counted) when the
    /// queue is full, Error (counted in txErrors) for an invalid frame.
    fsmc::hal::IoResult send(const fsmc::hal::CanFrame& frame) noexcept override;

    /// As send(), dropped or aborted (txTimedOut) if not on the wire by `deadlineUs` on the
    /// driver's clock. Error without a clock (no time base), and for a deadline already past
    /// (counted in txTimedOut: the frame is never queued).
    fsmc::hal::IoResult sendBy(const fsmc::hal::CanFrame& frame, std::uint64_t deadlineUs) noexcept override;

    /// Expires deadlines and refills the mailboxes: call it from the loop when it may not send
    /// for a while (the TX interrupt also does it, but only when a mailbox completes).
    void pollTx() noexcept;

    /// Drops every queued frame and aborts every pending mailbox (the node has given up on this
    /// interface); counted in txErrors and status().txAborted.
    void abortAll() noexcept;

    /// Takes the oldest frame from the RX ring; WouldBlock when empty.
    fsmc::hal::IoResult receive(fsmc::hal::CanFrame& frame) noexcept override;

    /// The counters, with errorState, txErrorCount and rxErrorCount read from ESR now.
    [[nodiscard]] const fsmc::hal::BusCounters& counters() const noexcept override;

    /// CANx_TX_IRQHandler body: for each mailbox with RQCP set, TXOK (sent), an abort this driver
    /// requested (txTimedOut or flushed), or else an error (txErrors); ALST/TERR counted; RQCP
    /// cleared by writing 1 (which clears TXOK/ALST/TERR too); then deadlines and refill.
    void onTxInterrupt() noexcept;

    /// CANx_RX0_IRQHandler body: counts and clears FOVR0, then moves the frames FMP0 reports
    /// (at most 3) into the ring, releasing each with RFOM0.
    void onRxFifo0Interrupt() noexcept;

    /// CANx_SCE_IRQHandler body: reads ESR, counts a bus-off entry when BOFF rises, clears MSR.ERRI.
    /// With EWGIE and EPVIE on, every path into bus-off passes through an interrupt with BOFF = 0
    /// (after ABOM's recovery the error counters restart at 0), so each entry is counted once.
    void onStatusChangeErrorInterrupt() noexcept;

    [[nodiscard]] BxCanStatus status() const noexcept;
    [[nodiscard]] std::size_t rxPending() const noexcept { return ring_.size(); }
    /// Frames in the software queue (not yet in a mailbox).
    [[nodiscard]] std::size_t txQueued() const noexcept { return txCount_; }
    /// First and one-past-last filter bank of this controller (after init()).
    [[nodiscard]] std::size_t firstBank() const noexcept { return firstBank_; }
    [[nodiscard]] std::size_t endBank() const noexcept { return endBank_; }

    /// CanBus's virtual destructor makes the compiler emit a deleting destructor, which calls
    /// operator delete. A BxCan is never allocated on the heap; this no-op keeps the global
    /// operator delete (newlib's free, _sbrk) out of the firmware link.
    static void operator delete(void*, std::size_t) noexcept {}

private:
    struct TxEntry {
        fsmc::hal::CanFrame frame;
        std::uint64_t deadlineUs = kNoDeadline;
        std::uint64_t seq = 0;  // FIFO order among equal identifiers
        std::uint32_t key = 0;
    };
    struct MailboxShadow {
        std::uint32_t key = 0;
        std::uint64_t deadlineUs = kNoDeadline;
        bool aborting = false;  // ABRQ requested for the deadline
        bool flushing = false;  // ABRQ requested by abortAll()
    };

    fsmc::hal::IoResult enqueue(const fsmc::hal::CanFrame& frame, std::uint64_t deadlineUs) noexcept;
    void serviceTxLocked() noexcept;  // expire + refill; interrupts masked or in the TX ISR
    void handleCompletionsLocked() noexcept;
    void expireLocked(std::uint64_t now) noexcept;
    void refillLocked() noexcept;
    /// The software queue dropped unsent (a re-init, abortAll): counted as aborted and as errors.
    void flushQueueLocked() noexcept;
    [[nodiscard]] std::uint64_t now() const noexcept;
    [[nodiscard]] bool mailboxPending(std::uint32_t tsr, std::size_t box) const noexcept;

    CanRegs& regs_;
    CanRegs& filterRegs_;
    const fsmc::hal::Clock* clock_;
    std::size_t firstBank_ = 0;
    std::size_t endBank_ = 0;
    SpscRing<fsmc::hal::CanFrame, kRxRingSize> ring_{};
    mutable fsmc::hal::BusCounters counters_{};  // rx/error side refreshed in counters()

    // TX state: the loop (interrupts masked) and the TX interrupt.
    std::array<TxEntry, kTxQueueSize> txQueue_{};  // [0, txCount_) used, unordered
    std::size_t txCount_ = 0;
    std::uint64_t txSeq_ = 0;
    std::array<MailboxShadow, kMailboxes> mailbox_{};
    std::uint32_t txCompleted_ = 0;
    std::uint32_t txArbitrationLost_ = 0;
    std::uint32_t txTransmitErrors_ = 0;
    std::uint32_t txAborted_ = 0;

    // Written by the RX and SCE interrupts only.
    std::atomic<std::uint32_t> fifoOverruns_{0};
    std::atomic<std::uint32_t> ringOverflows_{0};
    std::atomic<std::uint32_t> remoteFramesDropped_{0};
    std::atomic<std::uint32_t> busOffEvents_{0};
    mutable std::atomic<std::uint32_t> lastEsr_{0};
    bool busOffSeen_ = false;  // SCE context only
};

}  // namespace fsmc::hal::stm32f4
