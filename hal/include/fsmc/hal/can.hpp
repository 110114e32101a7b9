// CAN bus abstraction: a value-type frame, a three-way I/O result and per-bus counters.
// Every backend (in-process virtual bus, Linux SocketCAN, STM32F4 bxCAN) implements CanBus.
#pragma once

#include <array>
#include <cstdint>
#include <span>

namespace fsmc::hal {

/// One classic CAN 2.0 frame (no CAN FD: the STM32F4's bxCAN has none).
struct CanFrame {
    static constexpr std::uint8_t kMaxData = 8;

    std::uint32_t id = 0;              ///< 11-bit (standard) or 29-bit (extended) identifier
    bool extended = false;             ///< true for a 29-bit identifier
    std::uint8_t dlc = 0;              ///< data length, 0..8
    std::array<std::uint8_t, kMaxData> data{};
    std::uint64_t timestampUs = 0;     ///< receive time stamp [µs] on the bus's clock; 0 if unknown

    friend constexpr bool operator==(const CanFrame& a, const CanFrame& b) noexcept {
        // The time stamp is metadata of the reception, not part of the frame on the wire.
        return a.id == b.id && a.extended == b.extended && a.dlc == b.dlc && a.data == b.data;
    }
};

/// Result of one send or receive: error < 0, would-block 0, done 1 (as ArduPilot's CANIface).
enum class IoResult : std::int8_t { Error = -1, WouldBlock = 0, Done = 1 };

/// A CAN controller's fault-confinement state (ISO 11898-1 §12.1.4): error-active below 96 on both
/// error counters (the bxCAN's warning limit), error-warning at 96, error-passive at 128, bus-off
/// when the transmit error counter passes 255. A bus without a controller of its own (the
/// virtual bus, SLCAN, SocketCAN without error frames) stays Active.
enum class BusErrorState : std::uint8_t { Active = 0, Warning = 1, Passive = 2, BusOff = 3 };

/// Counters every bus keeps; nothing is dropped without being counted.
struct BusCounters {
    std::uint64_t txFrames = 0;      ///< frames accepted for transmission
    std::uint64_t txWouldBlock = 0;  ///< sends refused because the TX queue was full
    std::uint64_t txErrors = 0;      ///< sends that failed (invalid frame, bus fault)
    std::uint64_t rxFrames = 0;      ///< frames handed to the caller
    std::uint64_t rxOverflows = 0;   ///< frames lost because the RX queue was full
    std::uint64_t rxErrors = 0;      ///< receive failures
    std::uint64_t txTimedOut = 0;    ///< accepted frames dropped unsent at their deadline (sendBy)
    std::uint64_t busOffEntries = 0; ///< times the controller went bus-off
    BusErrorState errorState = BusErrorState::Active;  ///< the controller's state now
    std::uint8_t txErrorCount = 0;   ///< its transmit error counter (TEC) now, 0..255
    std::uint8_t rxErrorCount = 0;   ///< its receive error counter (REC) now, 0..255 (127 while passive on bxCAN)
};

/// A CAN interface. Non-blocking: neither call waits.
class CanBus {
public:
    virtual ~CanBus() = default;
    /// Queue `frame` for transmission.
    virtual IoResult send(const CanFrame& frame) noexcept = 0;
    /// Queue `frame`, to be on the wire by `deadlineUs` (µs on the clock the bus was given, the
    /// node's): a bus that queues frames (bxCAN) drops one still waiting then, or aborts it in its
    /// mailbox, and counts it (BusCounters::txTimedOut). A bus that sends at once ignores it.
    virtual IoResult sendBy(const CanFrame& frame, std::uint64_t deadlineUs) noexcept {
        (void)deadlineUs;
        return send(frame);
    }
    /// Take the oldest received frame into `frame`; WouldBlock when none is waiting.
    virtual IoResult receive(CanFrame& frame) noexcept = 0;
    [[nodiscard]] virtual const BusCounters& counters() const noexcept = 0;

protected:
    CanBus() = default;
    CanBus(const CanBus&) = default;
    CanBus& operator=(const CanBus&) = default;
};

/// An acceptance filter: a frame passes when it has the filter's format (standard or extended)
/// and (frame.id & mask) == (id & mask). A node declares the frames it takes as a list of these
/// once (firmware/include/fsmc/can/protocol.hpp) and every backend installs the same list: the
/// kernel's CAN_RAW_FILTER (SocketCAN), the bxCAN filter banks, the virtual bus's ports.
struct IdFilter {
    std::uint32_t id = 0;
    std::uint32_t mask = 0x7FF;  ///< 1 bits must match; 0x7FF (standard) / 0x1FFFFFFF (extended): exact
    bool extended = false;
    [[nodiscard]] constexpr bool accepts(const CanFrame& f) const noexcept {
        return f.extended == extended && (f.id & mask) == (id & mask);
    }
    friend constexpr bool operator==(const IdFilter&, const IdFilter&) noexcept = default;
};

/// True when some filter of `filters` accepts `f`; an empty list accepts every frame.
[[nodiscard]] constexpr bool accepted(std::span<const IdFilter> filters, const CanFrame& f) noexcept {
    if (filters.empty()) return true;
    for (const IdFilter& x : filters) {
        if (x.accepts(f)) return true;
    }
    return false;
}

/// A frame is valid on a classic CAN bus when its DLC and identifier fit.
[[nodiscard]] constexpr bool isValid(const CanFrame& f) noexcept {
    return f.dlc <= CanFrame::kMaxData && f.id <= (f.extended ? 0x1FFFFFFFu : 0x7FFu);
}

}  // namespace fsmc::hal
