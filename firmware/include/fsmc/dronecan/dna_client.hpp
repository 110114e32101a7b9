// The allocatee of DroneCAN's dynamic node ID allocation: a node without a node ID asks an
// allocator for one with anonymous uavcan.protocol.dynamic_node_id.Allocation messages.
//
// The rules are the data type's (dsdl/uavcan/protocol/dynamic_node_id/1.Allocation.uavcan, the
// specification's "Dynamic node ID allocation", 6. Application level functions):
//   A  at start the request timer runs with a random request period Trequest;
//   B  when it expires it restarts (a new Trequest) and a first-stage request goes out: node_id the
//      preferred ID (0: none), first_part_of_unique_id true, unique ID bytes 0..5;
//   C  any Allocation message restarts the request timer (a new Trequest);
//   D  an Allocation from an allocator (not anonymous) whose unique_id, shorter than 16 bytes, is a
//      prefix of ours: after a random follow-up delay Tfollowup (cancelled by any Allocation
//      received meanwhile) the next request goes out: first_part_of_unique_id false, at most 6
//      bytes of our unique ID from the offset of the bytes received (6 -> bytes 6..11, 12 ->
//      bytes 12..15);
//   E  an Allocation from an allocator with all 16 bytes ours and node_id not 0: done, that is
//      the node ID; nothing more is sent or taken.
// Figures (the type's constants): Trequest uniform in [600, 1000] ms (MIN/MAX_REQUEST_PERIOD_MS),
// Tfollowup uniform in [0, 400] ms (MIN/MAX_FOLLOWUP_DELAY_MS), at most 6 bytes of unique ID per
// request (MAX_LENGTH_OF_UNIQUE_ID_IN_REQUEST: the single frame's 7 payload bytes less the byte of
// node_id and the flag), drawn in microseconds. The discriminator of the anonymous frame's
// identifier (14 bits) is drawn anew for every request (the type allows it to stay constant per
// node; a new one per request makes two nodes that collided once unlikely to collide again).
// Requests go out at priority 30, as in the specification's example log.
//
// The client's own PRNG (xorshift32, from the constructor's seed) draws every interval and
// discriminator, so a run is reproducible. Requests go out from poll(), at the first poll at or
// after they are due; the request timer starts at the first poll() or handle() (rule A: the
// constructor has no clock).
//
// Firmware rules: no heap, no exceptions, noexcept, fixed size; every transfer handed to handle()
// is counted (responsesSeen + ignored == transfers handled).
#pragma once

#include "fsmc/dronecan/node_io.hpp"
#include "fsmc/dronecan/transport.hpp"
#include "fsmc/dronecan/types.hpp"

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>

namespace fsmc::dronecan {

/// The priority of dynamic node ID allocation messages, requests and answers (the specification's
/// example: 0x1E in the identifiers' top bits).
inline constexpr std::uint8_t kDnaPriority = 30;
/// Unique ID bytes in one request (MAX_LENGTH_OF_UNIQUE_ID_IN_REQUEST).
inline constexpr std::size_t kDnaBytesPerRequest = DynamicNodeIdAllocation::kMaxLengthOfUniqueIdInRequest;
/// The unique ID's length (uavcan.protocol.HardwareVersion's unique_id).
inline constexpr std::size_t kUniqueIdBytes = 16;
using UniqueId = std::array<std::uint8_t, kUniqueIdBytes>;
static_assert(kDnaBytesPerRequest + 1 <= kFramePayload, "a request is one frame");

/// The type's intervals in µs.
inline constexpr std::uint64_t kDnaMinRequestPeriodUs = 1000u * DynamicNodeIdAllocation::kMinRequestPeriodMs;
inline constexpr std::uint64_t kDnaMaxRequestPeriodUs = 1000u * DynamicNodeIdAllocation::kMaxRequestPeriodMs;
inline constexpr std::uint64_t kDnaMinFollowupDelayUs = 1000u * DynamicNodeIdAllocation::kMinFollowupDelayMs;
inline constexpr std::uint64_t kDnaMaxFollowupDelayUs = 1000u * DynamicNodeIdAllocation::kMaxFollowupDelayMs;
inline constexpr std::uint64_t kDnaFollowupTimeoutUs = 1000u * DynamicNodeIdAllocation::kFollowupTimeoutMs;

/// A small reproducible PRNG (Marsaglia's xorshift32); seed 0 is mapped to a fixed non-zero state.
class XorShift32 {
public:
    constexpr explicit XorShift32(std::uint32_t seed) noexcept : s_(seed != 0 ? seed : 0x9E3779B9u) {}
    constexpr std::uint32_t next() noexcept {
        s_ ^= s_ << 13;
        s_ ^= s_ >> 17;
        s_ ^= s_ << 5;
        return s_;
    }
    /// Uniform in [lo, hi] (hi - lo below 2^32; the modulo's bias is below 1e-4 for the ranges used).
    constexpr std::uint64_t between(std::uint64_t lo, std::uint64_t hi) noexcept {
        return lo + next() % (hi - lo + 1u);
    }

private:
    std::uint32_t s_;
};

struct DnaClientCounters {
    std::uint64_t requests = 0;       ///< first-stage requests sent (rule B)
    std::uint64_t followups = 0;      ///< second- and third-stage requests sent (rule D)
    std::uint64_t responsesSeen = 0;  ///< Allocation messages from an allocator that decoded (matching ours or not)
    std::uint64_t ignored = 0;        ///< other transfers handed in: not an Allocation, anonymous (another
                                      ///< allocatee's request: rule C only), undecodable, or after rule E
    std::uint64_t refused = 0;        ///< requests the bus (publishAnonymous) refused; the request timer retries
};

class DnaClient {
public:
    /// uniqueId: the node's 128-bit unique ID (the one its GetNodeInfo reports); preferredNodeId 0
    /// = no preference (above 127: none either); seed: of the client's own PRNG for the randomized
    /// intervals and discriminators (reproducible runs).
    DnaClient(const std::array<std::uint8_t, 16>& uniqueId, std::uint8_t preferredNodeId, std::uint32_t seed) noexcept
        : uid_(uniqueId), preferred_(preferredNodeId <= kMaxNodeId ? preferredNodeId : 0), rng_(seed) {}

    /// Every received uavcan.protocol.dynamic_node_id.Allocation transfer (from a NodeIo with node ID 0).
    /// Any other transfer is counted as ignored.
    void handle(const RxTransfer& t, std::uint64_t nowUs) noexcept {
        if (allocated_ || !isMessage<DynamicNodeIdAllocation>(t)) {
            ++counters_.ignored;  // rule E: no longer subscribed; or not an Allocation
            return;
        }
        // Rule C: any Allocation restarts the request timer; rule D.1: and ends a follow-up's wait.
        started_ = true;
        requestAtUs_ = nowUs + rng_.between(kDnaMinRequestPeriodUs, kDnaMaxRequestPeriodUs);
        followupPending_ = false;
        DynamicNodeIdAllocation m{};
        if (t.source == kAnonymousNodeId || decode(t.payload, m) != Error::None) {
            ++counters_.ignored;
            return;
        }
        ++counters_.responsesSeen;
        const std::size_t n = m.unique_id.size;
        if (n == 0 || n > kUniqueIdBytes) return;  // an empty answer confirms nothing
        for (std::size_t i = 0; i < n; ++i) {
            if (m.unique_id.items[i] != uid_[i]) return;  // another allocatee's exchange
        }
        if (n < kUniqueIdBytes) {  // rule D
            followupPending_ = true;
            followupOffset_ = static_cast<std::uint8_t>(n);
            followupAtUs_ = nowUs + rng_.between(kDnaMinFollowupDelayUs, kDnaMaxFollowupDelayUs);
            return;
        }
        if (m.node_id != 0) allocated_ = m.node_id;  // rule E
    }

    /// Sends the request that is due, if any (io.publishAnonymous). Call often (every tick).
    template <class Io>
    void poll(Io& io, std::uint64_t nowUs) noexcept {
        if (allocated_) return;
        if (!started_) {  // rule A
            started_ = true;
            requestAtUs_ = nowUs + rng_.between(kDnaMinRequestPeriodUs, kDnaMaxRequestPeriodUs);
            return;
        }
        if (followupPending_ && nowUs >= followupAtUs_) {  // rule D.2
            followupPending_ = false;
            if (send(io, followupOffset_, nowUs)) {
                ++counters_.followups;
            } else {
                ++counters_.refused;
            }
        }
        if (nowUs >= requestAtUs_) {  // rule B
            requestAtUs_ = nowUs + rng_.between(kDnaMinRequestPeriodUs, kDnaMaxRequestPeriodUs);
            if (send(io, 0, nowUs)) {
                ++counters_.requests;
            } else {
                ++counters_.refused;
            }
        }
    }

    [[nodiscard]] std::optional<std::uint8_t> allocated() const noexcept { return allocated_; }
    [[nodiscard]] const DnaClientCounters& counters() const noexcept { return counters_; }

    /// When the next first-stage request is due [µs] (after the first poll or handle).
    [[nodiscard]] std::uint64_t requestDueUs() const noexcept { return requestAtUs_; }
    /// When the pending follow-up is due, or nullopt when none waits.
    [[nodiscard]] std::optional<std::uint64_t> followupDueUs() const noexcept {
        return followupPending_ ? std::optional<std::uint64_t>(followupAtUs_) : std::nullopt;
    }
    [[nodiscard]] const std::array<std::uint8_t, 16>& uniqueId() const noexcept { return uid_; }
    [[nodiscard]] std::uint8_t preferredNodeId() const noexcept { return preferred_; }

private:
    /// The request carrying unique ID bytes from `offset` (0: the first stage).
    template <class Io>
    bool send(Io& io, std::uint8_t offset, std::uint64_t nowUs) noexcept {
        DynamicNodeIdAllocation m{};
        m.node_id = preferred_;
        m.first_part_of_unique_id = offset == 0;
        const std::size_t left = kUniqueIdBytes - offset;
        const std::size_t n = left < kDnaBytesPerRequest ? left : kDnaBytesPerRequest;
        for (std::size_t i = 0; i < n; ++i) m.unique_id.items[i] = uid_[offset + i];
        m.unique_id.size = n;
        const auto discriminator = static_cast<std::uint16_t>(rng_.next() & kMaxDiscriminator);
        return io.publishAnonymous(m, kDnaPriority, discriminator, nowUs);
    }

    std::array<std::uint8_t, 16> uid_;
    std::uint8_t preferred_;
    XorShift32 rng_;
    bool started_ = false;
    std::uint64_t requestAtUs_ = 0;
    bool followupPending_ = false;
    std::uint8_t followupOffset_ = 0;
    std::uint64_t followupAtUs_ = 0;
    std::optional<std::uint8_t> allocated_{};
    DnaClientCounters counters_{};
};

}  // namespace fsmc::dronecan
