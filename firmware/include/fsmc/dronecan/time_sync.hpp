// uavcan.protocol.GlobalTimeSync followed as a time synchronisation slave (DroneCAN Specification
// 6, "Time synchronization", the slave's pseudocode). Pure: fed each received GlobalTimeSync with
// its sender, transfer ID, interface and the local (monotonic) time its frame was taken; no clock,
// no I/O.
//
// The master broadcasts GlobalTimeSync periodically (40 ms .. 1.1 s), each carrying the exact
// master time at which its *previous* transmission left (0: none, or more than 1.1 s ago). So two
// messages of one master with consecutive transfer IDs, the second within MAX_BROADCASTING_PERIOD
// (1.1 s) of the first, give the phase between the two clocks: the second's
// previous_transmission_timestamp_usec is the master's time of the first, whose local receive time
// the slave kept. offset = master time - local time; bus time = local time + offset.
//
// Masters: the slave follows the first it hears; a master with a lower node ID takes over at once
// (the specification's priority: the lowest node ID is the active master); a master not heard for
// RECOMMENDED_BROADCASTER_TIMEOUT_MS (2.2 s) is lost, and whichever master is heard next is taken.
// Messages of another master (higher ID, while the followed one is alive) or of the followed one on
// another interface are ignored. The local clock is not adjusted (it stays monotonic): the offset
// is kept beside it, the specification leaving the adjustment to the implementation.
//
// Resolution: the receive time is the node's poll time of the frame (the FC polls every control
// period, 2 ms at DroneCAN's 500 Hz), not a hardware receive stamp: the offset is exact to the
// poll's latency, the same for each message of a steady loop.
#pragma once

#include "fsmc/dronecan/types.hpp"

#include <cstdint>
#include <optional>

namespace fsmc::dronecan {

/// What the slave counted.
struct TimeSyncCounters {
    std::uint64_t messages = 0;        ///< GlobalTimeSync taken
    std::uint64_t adjustments = 0;     ///< offsets measured (the second of a valid pair)
    std::uint64_t masterChanges = 0;   ///< a new master followed (the first one included)
    std::uint64_t ignored = 0;         ///< from another master, or the followed one's other interface
    std::uint64_t restarted = 0;       ///< a pair broken: timestamp 0, a skipped transfer ID, too late
};

class TimeSyncSlave {
public:
    /// T_max: a master's longest broadcast interval [µs] (GlobalTimeSync MAX_BROADCASTING_PERIOD_MS).
    static constexpr std::uint64_t kMaxPeriodUs = std::uint64_t{GlobalTimeSync::kMaxBroadcastingPeriodMs} * 1000u;
    /// T_timeout: a master silent this long is lost [µs] (RECOMMENDED_BROADCASTER_TIMEOUT_MS).
    static constexpr std::uint64_t kTimeoutUs = std::uint64_t{GlobalTimeSync::kRecommendedBroadcasterTimeoutMs} * 1000u;

    /// One received GlobalTimeSync: `source` its node ID (1..127), `transferId` (5 bits),
    /// `iface` the interface it came on, `rxLocalUs` the local time of its frame, `prevTxUs` its
    /// previous_transmission_timestamp_usec (the master's time of its previous message, 0: none).
    void take(std::uint8_t source, std::uint8_t transferId, std::uint8_t iface, std::uint64_t rxLocalUs,
              std::uint64_t prevTxUs) noexcept {
        ++counters_.messages;
        const std::uint64_t since = haveMaster_ ? rxLocalUs - lastRxUs_ : 0;
        const bool switchMaster = haveMaster_ && source < master_;
        const bool timedOut = haveMaster_ && since > kTimeoutUs;
        if (!haveMaster_ || switchMaster || timedOut) {
            if (!haveMaster_ || source != master_) ++counters_.masterChanges;
            update(source, transferId, iface, rxLocalUs);
            return;
        }
        if (source != master_ || iface != iface_) {
            ++counters_.ignored;
            return;
        }
        if (adjust_) {
            const bool invalid = prevTxUs == 0;
            const bool wrongTid = transferId != ((lastTid_ + 1u) & 0x1Fu);
            const bool late = since > kMaxPeriodUs;
            if (invalid || wrongTid || late) {
                adjust_ = false;
                ++counters_.restarted;
            }
        }
        if (adjust_) {
            // The master's time of the previous message minus the local time it was received.
            offsetUs_ = static_cast<std::int64_t>(prevTxUs - lastRxUs_);
            haveOffset_ = true;
            ++counters_.adjustments;
        }
        // Every message is the first of the next pair (the specification alternates adjust and
        // update; this slave measures on each message whose predecessor qualifies, which is the
        // same offset, measured twice as often).
        update(source, transferId, iface, rxLocalUs);
    }

    /// A master followed and heard within kTimeoutUs of `nowLocalUs`, with an offset measured.
    [[nodiscard]] bool synchronized(std::uint64_t nowLocalUs) const noexcept {
        return haveOffset_ && haveMaster_ && nowLocalUs - lastRxUs_ <= kTimeoutUs;
    }
    /// Bus time - local time [µs], once measured (kept after the master is lost: the bus time
    /// then runs on the local clock from the last offset).
    [[nodiscard]] std::optional<std::int64_t> offsetUs() const noexcept {
        return haveOffset_ ? std::optional<std::int64_t>(offsetUs_) : std::nullopt;
    }
    /// The bus time at local time `localUs`: local + offset; the local time before any offset.
    [[nodiscard]] std::uint64_t busTimeUs(std::uint64_t localUs) const noexcept {
        return haveOffset_ ? localUs + static_cast<std::uint64_t>(offsetUs_) : localUs;
    }
    /// The master followed (0: none yet).
    [[nodiscard]] std::uint8_t masterNodeId() const noexcept { return haveMaster_ ? master_ : 0; }
    [[nodiscard]] const TimeSyncCounters& counters() const noexcept { return counters_; }
    /// Forget everything (a restart).
    void reset() noexcept { *this = TimeSyncSlave{}; }

private:
    void update(std::uint8_t source, std::uint8_t transferId, std::uint8_t iface, std::uint64_t rxLocalUs) noexcept {
        master_ = source;
        iface_ = iface;
        lastTid_ = transferId & 0x1Fu;
        lastRxUs_ = rxLocalUs;
        haveMaster_ = true;
        adjust_ = true;
    }

    TimeSyncCounters counters_{};
    std::uint64_t lastRxUs_ = 0;
    std::int64_t offsetUs_ = 0;
    std::uint8_t master_ = 0;
    std::uint8_t iface_ = 0;
    std::uint8_t lastTid_ = 0;
    bool haveMaster_ = false;
    bool adjust_ = false;
    bool haveOffset_ = false;
};

}  // namespace fsmc::dronecan
