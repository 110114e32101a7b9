// The DroneCAN flight controller's view of the bus at the end of a run: every node its monitor
// watched (node_monitor.hpp), the allocator's table (dna_server.hpp), the ESCs' telemetry as the FC
// received it (esc_monitor.hpp), its node bits. summary.json's `fc_nodes` and fsmc-fc's stats JSON
// (`nodes`) are this report (run_outputs.hpp: fcBusJson).
#pragma once

#include "fsmc/dronecan/dna_server.hpp"
#include "fsmc/dronecan/esc_monitor.hpp"
#include "fsmc/dronecan/node_monitor.hpp"

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace fsmc::sim {

struct FcNodeEntry {
    std::uint8_t nodeId = 0;
    std::string role;  ///< "ahrs", "esc" or "" (required in that role)
    bool required = false;
    bool online = false;  ///< at the end of the run (3 s rule)
    std::uint8_t health = 0, mode = 0;
    std::uint32_t uptimeSec = 0;
    double firstSeenS = 0.0, lastSeenS = 0.0;  ///< [s, the FC's clock]
    std::uint32_t statusCount = 0, restarts = 0, offlineCount = 0;
    std::string info;  ///< GetNodeInfo: "known", "pending", "failed", "unknown"
    std::string name;
    std::array<std::uint8_t, 16> uniqueId{};
    bool allocated = false;  ///< its node ID is in the allocator's table for its unique ID
};

struct FcEscEntry {
    std::uint8_t index = 0;
    bool reported = false;
    std::uint8_t sourceNode = 0;
    std::int32_t rpm = 0;
    float voltage = 0, current = 0, temperature = 0;  ///< V, A, K
    std::uint8_t powerRatingPct = 0;
    std::uint32_t errorCount = 0, statusCount = 0;
};

struct FcBusReport {
    std::vector<FcNodeEntry> nodes;
    std::size_t allocatorEntries = 0;
    std::uint64_t allocationRequests = 0, allocations = 0, answersSent = 0, duplicates = 0;
    std::vector<FcEscEntry> escs;  ///< with motors only
    std::uint16_t nodeBits = 0;    ///< node_bits (vendor code bits 12..14) at the end
    std::uint64_t logMessages = 0, logSuppressed = 0;
};

/// The report of `fc` (a node::DronecanFcNode) at `nowUs`.
template <class Fc>
[[nodiscard]] FcBusReport fcBusReport(const Fc& fc, std::uint64_t nowUs, bool motors) {
    FcBusReport r;
    const auto& dna = fc.allocator();
    for (const dronecan::NodeRecord& n : fc.nodeMonitor().entries()) {
        FcNodeEntry e;
        e.nodeId = n.nodeId;
        e.role = n.role == dronecan::NodeRole::Ahrs ? "ahrs" : n.role == dronecan::NodeRole::Esc ? "esc" : "";
        e.required = n.required;
        e.online = n.onlineAt(nowUs);
        e.health = n.health;
        e.mode = n.mode;
        e.uptimeSec = n.uptimeSec;
        e.firstSeenS = static_cast<double>(n.firstSeenUs) * 1e-6;
        e.lastSeenS = static_cast<double>(n.lastSeenUs) * 1e-6;
        e.statusCount = n.statusCount;
        e.restarts = n.restarts;
        e.offlineCount = n.offlineCount;
        switch (n.info) {
            case dronecan::NodeInfoState::Known: e.info = "known"; break;
            case dronecan::NodeInfoState::Pending: e.info = "pending"; break;
            case dronecan::NodeInfoState::Failed: e.info = "failed"; break;
            case dronecan::NodeInfoState::Unknown: e.info = "unknown"; break;
        }
        e.name.assign(reinterpret_cast<const char*>(n.name.items.data()), n.name.size);
        e.uniqueId = n.uniqueId;
        e.allocated = n.info == dronecan::NodeInfoState::Known && dna.nodeIdOf(n.uniqueId) == n.nodeId;
        r.nodes.push_back(std::move(e));
    }
    r.allocatorEntries = dna.entries().size();
    r.allocationRequests = dna.counters().requests;
    r.allocations = dna.counters().allocations;
    r.answersSent = dna.counters().answersSent;
    r.duplicates = dna.counters().duplicates;
    if (motors) {
        const auto& m = fc.escMonitor();
        for (std::uint8_t i = 0; i < m.escCount(); ++i) {
            const dronecan::EscRecord& s = m.esc(i);
            r.escs.push_back({i, s.reported, s.sourceNode, s.rpm, s.voltage, s.current, s.temperature, s.powerRatingPct,
                              s.errorCount, s.statusCount});
        }
    }
    r.nodeBits = fc.nodeBits();
    r.logMessages = fc.counters().logMessages;
    r.logSuppressed = fc.counters().logSuppressed;
    return r;
}

}  // namespace fsmc::sim
