// The nodes on a DroneCAN bus as the flight controller sees them (the specification's "Node
// discovery", 6. Application level functions: a node list kept from uavcan.protocol.NodeStatus,
// the details from uavcan.protocol.GetNodeInfo; the role of PX4's node-info retriever and of
// ArduPilot's node tracking).
//
// Per node (up to N): health, mode, sub-mode, vendor status code, uptime, first and last seen,
// NodeStatus count; online until 3 s without a NodeStatus (NodeStatus.OFFLINE_TIMEOUT_MS) or a
// NodeStatus with mode OFFLINE; a NodeStatus whose uptime is below the previous one is a restart
// (counted). GetNodeInfo is requested from every new node, again after it restarted and when it
// comes back online: up to 3 attempts 1 s apart (the allocator's "at least 3 attempts" of the
// specification's dynamic node ID section; 1 s is libuavcan's default service timeout, the one
// docs/dronecan.md gives a requester), one request per poll, at priority 24 (low: below the
// commands and the AHRS). Its answer's name, unique ID and software version are kept. A node that
// did not answer the third request is marked failed and `onInfoFailed(nodeId)` is called (the
// DnaServer's mock entry: DnaServer::noteNodeInfoFailed).
//
// Required nodes: require(nodeId, role) marks the node the FC cannot fly without (the AHRS whose
// ahrs.Solution it takes; each ESC node). faults(now) gives NodeFaults: bits (node_faults::) for
// a required node offline (never seen counts as offline), a required node in health ERROR or
// CRITICAL, any node in ERROR or CRITICAL, the AHRS's or an ESC's fault; and `failsafe`: a
// required node offline or in ERROR/CRITICAL.
//
// Firmware rules: no heap, no exceptions, noexcept, fixed size. Every transfer handed to handle()
// is counted once: statusMessages + infoResponses + notTaken.
#pragma once

#include "fsmc/dronecan/dna_client.hpp"
#include "fsmc/dronecan/node_io.hpp"
#include "fsmc/dronecan/transport.hpp"
#include "fsmc/dronecan/types.hpp"

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

namespace fsmc::dronecan {

inline constexpr std::uint64_t kNodeOfflineTimeoutUs = 1000u * NodeStatus::kOfflineTimeoutMs;  ///< 3 s
inline constexpr std::uint64_t kNodeInfoTimeoutUs = 1'000'000;  ///< a GetNodeInfo request's wait
inline constexpr std::uint8_t kNodeInfoAttempts = 3;             ///< requests before a node is marked failed
inline constexpr std::uint8_t kNodeInfoPriority = 24;

/// What the flight controller takes from a node.
enum class NodeRole : std::uint8_t { None = 0, Ahrs = 1, Esc = 2 };
/// Where a node's GetNodeInfo stands.
enum class NodeInfoState : std::uint8_t { Unknown = 0, Pending, Known, Failed };

struct NodeRecord {
    std::uint8_t nodeId = 0;
    NodeRole role = NodeRole::None;
    bool required = false;
    /// require(id, role, now): a required node not seen yet counts as offline only once
    /// kNodeOfflineTimeoutUs have passed since then (a node publishes NodeStatus at least once a
    /// second: one that sent another message first has 3 s to show its NodeStatus).
    bool requiredGrace = false;
    std::uint64_t requiredSinceUs = 0;
    bool seen = false;            ///< a NodeStatus came (first/last seen, the status fields meaningful)
    bool online = false;          ///< as of the last handle()/poll(); faults(now) judges by time itself
    std::uint8_t health = 0;
    std::uint8_t mode = 0;
    std::uint8_t subMode = 0;
    std::uint16_t vendorStatus = 0;
    std::uint32_t uptimeSec = 0;
    std::uint64_t firstSeenUs = 0;
    std::uint64_t lastSeenUs = 0;
    /// The last transfer of any kind from it (its NodeStatus, or one noteTransfer() reported):
    /// a required node is lost when it is silent, not when its NodeStatus alone stops.
    bool heard = false;
    std::uint64_t lastHeardUs = 0;
    std::uint32_t statusCount = 0;
    std::uint32_t restarts = 0;
    std::uint32_t offlineCount = 0;
    NodeInfoState info = NodeInfoState::Unknown;
    std::uint8_t infoAttempts = 0;
    std::uint64_t infoRequestedUs = 0;
    UniqueId uniqueId{};          ///< when info is Known
    BoundedArray<std::uint8_t, 80> name{};
    std::uint8_t softwareMajor = 0;
    std::uint8_t softwareMinor = 0;
    /// Online at `nowUs` by the 3 s rule (and not in mode OFFLINE).
    [[nodiscard]] constexpr bool onlineAt(std::uint64_t nowUs) const noexcept {
        return seen && mode != NodeStatus::kModeOffline && elapsedUs(nowUs, lastSeenUs) <= kNodeOfflineTimeoutUs;
    }
    /// Lost for the flight at `nowUs`: in mode OFFLINE, silent (no transfer of any kind) for more
    /// than 3 s, or never heard past its grace (requiredSinceUs).
    [[nodiscard]] constexpr bool lostAt(std::uint64_t nowUs) const noexcept {
        if (seen && mode == NodeStatus::kModeOffline) return true;
        if (heard) return elapsedUs(nowUs, lastHeardUs) > kNodeOfflineTimeoutUs;
        if (requiredGrace) return elapsedUs(nowUs, requiredSinceUs) > kNodeOfflineTimeoutUs;
        return true;
    }
    [[nodiscard]] constexpr bool unhealthy() const noexcept { return seen && health >= NodeStatus::kHealthError; }
};

namespace node_faults {
inline constexpr std::uint8_t kRequiredOffline = 0x01;    ///< a required node offline, or never seen
inline constexpr std::uint8_t kRequiredUnhealthy = 0x02;  ///< a required node in health ERROR or CRITICAL
inline constexpr std::uint8_t kAnyNodeError = 0x04;       ///< some node (required or not) in ERROR or CRITICAL
inline constexpr std::uint8_t kAhrs = 0x08;               ///< the required AHRS offline or unhealthy
inline constexpr std::uint8_t kEsc = 0x10;                ///< a required ESC node offline or unhealthy
}  // namespace node_faults

struct NodeFaults {
    std::uint8_t bits = 0;     ///< node_faults::
    bool failsafe = false;     ///< a required node lost or in ERROR/CRITICAL
    std::uint8_t nodeId = 0;   ///< the first required node at fault (0: none)
};

struct NodeMonitorCounters {
    // Transfers handed to handle(), each in one of these:
    std::uint64_t statusMessages = 0;  ///< NodeStatus (from a node ID, decoded or not)
    std::uint64_t infoResponses = 0;   ///< GetNodeInfo responses
    std::uint64_t notTaken = 0;
    // Of those:
    std::uint64_t malformed = 0;       ///< did not decode
    std::uint64_t unexpectedInfo = 0;  ///< a response from a node not asked (or not in the table)
    std::uint64_t tableFull = 0;       ///< NodeStatus of a new node with every record in use
    // Events:
    std::uint64_t newNodes = 0;
    std::uint64_t restarts = 0;        ///< uptime went backwards
    std::uint64_t wentOffline = 0;
    std::uint64_t backOnline = 0;
    std::uint64_t infoRequests = 0;    ///< GetNodeInfo requests the bus took
    std::uint64_t infoRefused = 0;     ///< requests the bus refused (an attempt all the same)
    std::uint64_t infoTimeouts = 0;    ///< requests unanswered after 1 s
    std::uint64_t infoFailures = 0;    ///< nodes marked failed after 3 attempts
};

template <std::size_t N = 16>
class NodeMonitor {
    static_assert(N > 0 && N <= kMaxNodeId);

public:
    /// Every received transfer; returns whether the monitor took it (NodeStatus, GetNodeInfo response).
    bool handle(const RxTransfer& t, std::uint64_t nowUs) noexcept {
        if (isMessage<NodeStatus>(t) && t.source != kAnonymousNodeId) {
            ++counters_.statusMessages;
            onStatus(t, nowUs);
            return true;
        }
        if (isResponse<GetNodeInfo>(t)) {
            ++counters_.infoResponses;
            onInfo(t);
            return true;
        }
        ++counters_.notTaken;
        return false;
    }

    /// Offline nodes marked, the GetNodeInfo request that is due sent (one per call).
    template <class Io>
    void poll(Io& io, std::uint64_t nowUs) noexcept {
        poll(io, nowUs, [](std::uint8_t) noexcept {});
    }
    /// As poll(io, now); `onInfoFailed(std::uint8_t nodeId)` for a node that did not answer its
    /// third GetNodeInfo request.
    template <class Io, class F>
    void poll(Io& io, std::uint64_t nowUs, F&& onInfoFailed) noexcept {
        for (std::size_t i = 0; i < size_; ++i) {
            NodeRecord& r = records_[i];
            if (r.online && !r.onlineAt(nowUs)) {
                r.online = false;
                ++r.offlineCount;
                ++counters_.wentOffline;
            }
        }
        for (std::size_t k = 0; k < size_; ++k) {
            NodeRecord& r = records_[(next_ + k) % size_];
            if (r.info != NodeInfoState::Pending || !r.online) continue;
            if (r.infoAttempts > 0 && elapsedUs(nowUs, r.infoRequestedUs) < kNodeInfoTimeoutUs) continue;
            if (r.infoAttempts > 0) ++counters_.infoTimeouts;
            if (r.infoAttempts >= kNodeInfoAttempts) {
                r.info = NodeInfoState::Failed;
                ++counters_.infoFailures;
                onInfoFailed(r.nodeId);
                continue;
            }
            ++r.infoAttempts;
            r.infoRequestedUs = nowUs;
            if (io.template request<GetNodeInfo>(GetNodeInfo::Request{}, r.nodeId, kNodeInfoPriority, nowUs)) {
                ++counters_.infoRequests;
            } else {
                ++counters_.infoRefused;
            }
            next_ = ((next_ + k) % size_ + 1) % size_;  // round robin: the next node first next time
            return;
        }
    }

    /// Marks `nodeId` required in `role`; false for an ID outside 1..127 or a full table. Not
    /// seen yet, it is offline at once.
    bool require(std::uint8_t nodeId, NodeRole role) noexcept {
        NodeRecord* r = findOrAdd(nodeId);
        if (r == nullptr) return false;
        r->required = true;
        r->role = role;
        return true;
    }
    /// The same at `nowUs`: not seen yet, it is offline only kNodeOfflineTimeoutUs later (the FC
    /// requires the node whose ahrs.Solution it takes, which may come before its NodeStatus).
    bool require(std::uint8_t nodeId, NodeRole role, std::uint64_t nowUs) noexcept {
        if (!require(nodeId, role)) return false;
        NodeRecord* r = findOrAdd(nodeId);
        if (r == nullptr) return false;  // cannot happen: require() found or added it
        if (!r->requiredGrace) {
            r->requiredGrace = true;
            r->requiredSinceUs = nowUs;
        }
        return true;
    }

    /// A transfer from `nodeId` at `nowUs` other than its NodeStatus (the FC's samples from the
    /// AHRS, the ESCs' Status): it is not silent. A node without a record is not added.
    void noteTransfer(std::uint8_t nodeId, std::uint64_t nowUs) noexcept {
        NodeRecord* r = findMutable(nodeId);
        if (r == nullptr) return;
        if (!r->heard || nowUs > r->lastHeardUs) r->lastHeardUs = nowUs;
        r->heard = true;
    }

    /// The faults at `nowUs` (judged by time, not by the last poll).
    [[nodiscard]] NodeFaults faults(std::uint64_t nowUs) const noexcept {
        NodeFaults f{};
        for (std::size_t i = 0; i < size_; ++i) {
            const NodeRecord& r = records_[i];
            if (r.unhealthy()) f.bits |= node_faults::kAnyNodeError;
            if (!r.required) continue;
            const bool lost = r.lostAt(nowUs);
            const bool bad = !lost && r.unhealthy();
            if (lost) f.bits |= node_faults::kRequiredOffline;
            if (bad) f.bits |= node_faults::kRequiredUnhealthy;
            if (lost || bad) {
                if (r.role == NodeRole::Ahrs) f.bits |= node_faults::kAhrs;
                if (r.role == NodeRole::Esc) f.bits |= node_faults::kEsc;
                if (f.nodeId == 0) f.nodeId = r.nodeId;
                f.failsafe = true;
            }
        }
        return f;
    }

    [[nodiscard]] std::span<const NodeRecord> entries() const noexcept { return {records_.data(), size_}; }
    [[nodiscard]] const NodeRecord* find(std::uint8_t nodeId) const noexcept {
        for (std::size_t i = 0; i < size_; ++i) {
            if (records_[i].nodeId == nodeId) return &records_[i];
        }
        return nullptr;
    }
    [[nodiscard]] const NodeMonitorCounters& counters() const noexcept { return counters_; }
    [[nodiscard]] static constexpr std::size_t capacity() noexcept { return N; }

private:
    void onStatus(const RxTransfer& t, std::uint64_t nowUs) noexcept {
        NodeStatus s{};
        if (decode(t.payload, s) != Error::None) {
            ++counters_.malformed;
            return;
        }
        NodeRecord* r = findOrAdd(t.source);
        if (r == nullptr) {
            ++counters_.tableFull;
            return;
        }
        if (!r->seen) {
            r->seen = true;
            r->firstSeenUs = nowUs;
            ++counters_.newNodes;
            askInfo(*r);
        } else {
            if (s.uptime_sec < r->uptimeSec) {
                ++r->restarts;
                ++counters_.restarts;
                askInfo(*r);
            }
            if (!r->onlineAt(nowUs) || !r->online) {
                ++counters_.backOnline;
                askInfo(*r);
            }
        }
        r->online = s.mode != NodeStatus::kModeOffline;
        r->health = s.health;
        r->mode = s.mode;
        r->subMode = s.sub_mode;
        r->vendorStatus = s.vendor_specific_status_code;
        r->uptimeSec = s.uptime_sec;
        r->lastSeenUs = nowUs;
        if (!r->heard || nowUs > r->lastHeardUs) r->lastHeardUs = nowUs;
        r->heard = true;
        ++r->statusCount;
    }

    void onInfo(const RxTransfer& t) noexcept {
        NodeRecord* r = findMutable(t.source);
        if (r == nullptr || r->info != NodeInfoState::Pending || r->infoAttempts == 0) {
            ++counters_.unexpectedInfo;
            return;
        }
        GetNodeInfo::Response a{};
        if (decode(t.payload, a) != Error::None) {
            ++counters_.malformed;
            return;  // the request times out and is repeated
        }
        r->info = NodeInfoState::Known;
        r->uniqueId = a.hardware_version.unique_id;
        r->name = a.name;
        r->softwareMajor = a.software_version.major;
        r->softwareMinor = a.software_version.minor;
    }

    static void askInfo(NodeRecord& r) noexcept {
        r.info = NodeInfoState::Pending;
        r.infoAttempts = 0;
    }

    [[nodiscard]] NodeRecord* findMutable(std::uint8_t nodeId) noexcept {
        for (std::size_t i = 0; i < size_; ++i) {
            if (records_[i].nodeId == nodeId) return &records_[i];
        }
        return nullptr;
    }
    [[nodiscard]] NodeRecord* findOrAdd(std::uint8_t nodeId) noexcept {
        if (nodeId < kMinNodeId || nodeId > kMaxNodeId) return nullptr;
        if (NodeRecord* r = findMutable(nodeId)) return r;
        if (size_ >= N) return nullptr;
        records_[size_] = NodeRecord{};
        records_[size_].nodeId = nodeId;
        return &records_[size_++];
    }

    std::array<NodeRecord, N> records_{};
    std::size_t size_ = 0;
    std::size_t next_ = 0;
    NodeMonitorCounters counters_{};
};

}  // namespace fsmc::dronecan
