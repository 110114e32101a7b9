// bxCAN (CAN1) as a hal::CanBus: three TX mailboxes, RX FIFO 0 drained by its interrupt into a ring,
// acceptance filters for a list of standard identifiers, automatic bus-off recovery.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <span>

#include "fsmc/hal/can.hpp"
#include "fsmc/hal/clock.hpp"
#include "fsmc/hal/stm32f4/registers.hpp"
#include "fsmc/hal/stm32f4/spsc_ring.hpp"

namespace fsmc::hal::stm32f4 {

/// Nominal bit timing in time quanta: bit = 1 (sync) + ts1 + ts2 quanta, one quantum = prescaler / pclk1.
struct BxCanBitTiming {
    std::uint16_t prescaler;  ///< BRP + 1, 1..1024
    std::uint8_t ts1;         ///< propagation + phase segment 1, 1..16 tq
    std::uint8_t ts2;         ///< phase segment 2, 1..8 tq
    std::uint8_t sjw;         ///< resynchronisation jump width, 1..4 tq, <= ts2

    [[nodiscard]] constexpr bool valid() const noexcept {
        return prescaler >= 1 && prescaler <= 1024 && ts1 >= 1 && ts1 <= 16 && ts2 >= 1 && ts2 <= 8 && sjw >= 1 &&
               sjw <= 4 && sjw <= ts2;
    }
    [[nodiscard]] constexpr std::uint32_t quantaPerBit() const noexcept { return 1u + ts1 + ts2; }
    [[nodiscard]] constexpr std::uint32_t bitRate(std::uint32_t pclk1Hz) const noexcept {
        return pclk1Hz / (static_cast<std::uint32_t>(prescaler) * quantaPerBit());
    }
    /// Sample point in 1/1000 of the bit: (1 + ts1) / (1 + ts1 + ts2).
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
};

/// 1 Mbit/s from PCLK1 = 42 MHz: tq = 3 / 42 MHz = 71.4 ns, 14 tq per bit (1 + 11 + 2),
/// sample point 12/14 = 85.7 %, SJW 1 tq. CAN_BTR = 0x001A0002.
inline constexpr BxCanBitTiming kBitTiming1Mbit42MHz{3, 11, 2, 1};
static_assert(kBitTiming1Mbit42MHz.valid());
static_assert(kBitTiming1Mbit42MHz.bitRate(42'000'000) == 1'000'000);
static_assert(42'000'000 % (3 * 14) == 0, "exact: no bit-rate error");
static_assert(kBitTiming1Mbit42MHz.samplePointPermille() == 857);
static_assert(kBitTiming1Mbit42MHz.btr() == 0x001A'0002u);

/// How a list of standard identifiers is put into filter banks (all assigned to FIFO 0).
enum class FilterScale : std::uint8_t {
    List16,  ///< four 16-bit identifier-list filters per bank (STID, RTR = 0, IDE = 0 matched exactly)
    List32,  ///< two 32-bit identifier-list filters per bank
};

struct BxCanConfig {
    BxCanBitTiming timing = kBitTiming1Mbit42MHz;
    /// Standard identifiers to accept. Empty together with acceptFilters: accept every frame.
    std::span<const std::uint32_t> acceptIds{};
    FilterScale scale = FilterScale::List16;
    /// Acceptance filters (a node's list from fsmc/can/protocol.hpp, e.g. can::kFcNodeFilters),
    /// after the list banks: standard ones as 16-bit identifier/mask pairs (two per bank),
    /// extended ones in a 32-bit identifier/mask bank each. Data frames only (RTR must be 0).
    std::span<const fsmc::hal::IdFilter> acceptFilters{};
    /// false: the mailbox with the lowest identifier goes first (CAN priority; MCR.TXFP = 0).
    /// true: mailboxes go in request order (MCR.TXFP = 1).
    bool transmitInRequestOrder = false;
    bool loopback = false;  ///< BTR.LBKM (test mode)
    bool silent = false;    ///< BTR.SILM (test mode)
    std::uint32_t spinLimit = 100000;
};

enum class CanInitResult : std::uint8_t {
    Ok,
    InvalidTiming,     ///< timing.valid() is false
    TooManyFilters,    ///< the identifiers need more than the 14 filter banks of CAN1
    InvalidFilterId,   ///< a standard identifier above 0x7FF or an extended one above 0x1FFFFFFF
    EnterInitTimeout,  ///< MSR.INAK not set (or SLAK not cleared) within spinLimit polls
    LeaveInitTimeout,  ///< MSR.INAK not cleared within spinLimit polls (no 11 recessive bits seen)
};

/// Driver-specific status beyond hal::BusCounters.
struct BxCanStatus {
    std::uint32_t busOffEvents = 0;      ///< entries into bus-off seen (ESR.BOFF rising)
    std::uint32_t fifoOverruns = 0;      ///< RF0R.FOVR0: the hardware FIFO dropped a frame
    std::uint32_t ringOverflows = 0;     ///< frames dropped because the software ring was full
    std::uint32_t remoteFramesDropped = 0;  ///< RTR frames (CanFrame has no RTR flag), counted as rxErrors
    std::uint32_t lastEsr = 0;           ///< CAN_ESR as last read by the status interrupt/poll
    [[nodiscard]] bool busOff() const noexcept { return (lastEsr & CanRegs::ESR_BOFF) != 0; }
    [[nodiscard]] bool errorPassive() const noexcept { return (lastEsr & CanRegs::ESR_EPVF) != 0; }
    [[nodiscard]] std::uint8_t transmitErrorCount() const noexcept { return static_cast<std::uint8_t>(lastEsr >> CanRegs::ESR_TEC_Pos); }
    [[nodiscard]] std::uint8_t receiveErrorCount() const noexcept { return static_cast<std::uint8_t>(lastEsr >> CanRegs::ESR_REC_Pos); }
    [[nodiscard]] std::uint8_t lastErrorCode() const noexcept {
        return static_cast<std::uint8_t>((lastEsr & CanRegs::ESR_LEC_Msk) >> CanRegs::ESR_LEC_Pos);
    }
};

class BxCan final : public fsmc::hal::CanBus {
public:
    static constexpr std::size_t kRxRingSize = 32;
    static constexpr std::size_t kMailboxes = 3;
    static constexpr std::size_t kFilterBanks = 14;  ///< CAN1's banks 0..13 (FMR.CAN2SB at its reset value 14)
    static constexpr std::size_t kFifoDepth = 3;

    /// `clock`, if given, stamps received frames (timestampUs) in the RX interrupt.
    explicit BxCan(CanRegs& regs, const fsmc::hal::Clock* clock = nullptr) noexcept;

    /// Wakes the controller, enters initialisation mode (bounded wait for INAK), sets MCR
    /// (ABOM = 1: automatic bus-off recovery; automatic retransmission; FIFO not locked),
    /// BTR and the filters. Stays in initialisation mode: call start() next.
    CanInitResult init(const BxCanConfig& config) noexcept;

    /// Leaves initialisation mode (bounded wait for INAK = 0: 11 recessive bits on RX) and, with
    /// enableInterrupts, sets IER = FMPIE0 | FOVIE0 (CAN1_RX0) and EWGIE | EPVIE | BOFIE | ERRIE
    /// (CAN1_SCE); enable both IRQs in the NVIC afterwards.
    CanInitResult start(std::uint32_t spinLimit = 100000, bool enableInterrupts = true) noexcept;

    /// Loads the lowest-numbered empty mailbox (TSR.TMEx) and requests transmission;
    /// WouldBlock when all three are busy, Error for an invalid frame.
    fsmc::hal::IoResult send(const fsmc::hal::CanFrame& frame) noexcept override;

    /// Takes the oldest frame from the RX ring; WouldBlock when empty.
    fsmc::hal::IoResult receive(fsmc::hal::CanFrame& frame) noexcept override;

    [[nodiscard]] const fsmc::hal::BusCounters& counters() const noexcept override;

    /// CAN1_RX0_IRQHandler body: counts and clears FOVR0, then moves the frames FMP0 reports
    /// (at most 3) into the ring, releasing each with RFOM0. Without interrupts, call it from the
    /// loop instead (never from both).
    void onRxFifo0Interrupt() noexcept;

    /// CAN1_SCE_IRQHandler body: reads ESR, counts a bus-off entry when BOFF rises, clears MSR.ERRI.
    /// With EWGIE and EPVIE on, every path into bus-off passes through an interrupt with BOFF = 0
    /// (after ABOM's recovery the error counters restart at 0), so each entry is counted once.
    /// Without interrupts, call it from the loop instead.
    void onStatusChangeErrorInterrupt() noexcept;

    [[nodiscard]] BxCanStatus status() const noexcept;
    [[nodiscard]] std::size_t rxPending() const noexcept { return ring_.size(); }

    /// CanBus's virtual destructor makes the compiler emit a deleting destructor, which calls
    /// operator delete. A BxCan is never allocated on the heap; this no-op keeps the global
    /// operator delete (newlib's free, _sbrk) out of the firmware link.
    static void operator delete(void*, std::size_t) noexcept {}

private:
    CanInitResult programFilters(const BxCanConfig& config) noexcept;

    CanRegs& regs_;
    const fsmc::hal::Clock* clock_;
    SpscRing<fsmc::hal::CanFrame, kRxRingSize> ring_{};
    mutable fsmc::hal::BusCounters counters_{};  // rx side refreshed from the ISR counters in counters()
    // Written by the interrupts only.
    std::atomic<std::uint32_t> fifoOverruns_{0};
    std::atomic<std::uint32_t> ringOverflows_{0};
    std::atomic<std::uint32_t> remoteFramesDropped_{0};
    std::atomic<std::uint32_t> busOffEvents_{0};
    std::atomic<std::uint32_t> lastEsr_{0};
    bool busOffSeen_ = false;  // SCE context only
};

}  // namespace fsmc::hal::stm32f4
