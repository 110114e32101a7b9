// Node monitoring (firmware/include/fsmc/dronecan/node_monitor.hpp) and the ESC telemetry monitor
// (esc_monitor.hpp): times in µs, frames byte for byte, counts.
#include "fsmc/dronecan/dna_server.hpp"
#include "fsmc/dronecan/esc_monitor.hpp"
#include "fsmc/dronecan/node_io.hpp"
#include "fsmc/dronecan/node_monitor.hpp"
#include "fsmc/dronecan/transport.hpp"
#include "fsmc/dronecan/types.hpp"
#include "fsmc/hal/host/virtual_can_bus.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

namespace {

using namespace fsmc;
using namespace fsmc::dronecan;
using hal::CanFrame;

std::string show(const CanFrame& f) {
    char buf[16];
    std::snprintf(buf, sizeof buf, "%08X#", f.id);
    std::string s = buf;
    for (std::size_t i = 0; i < f.dlc && i < 8; ++i) {
        std::snprintf(buf, sizeof buf, "%02X", f.data[i]);
        s += buf;
    }
    return s;
}

/// A transfer with its payload (kept alive with it).
struct Held {
    std::array<std::uint8_t, 400> bytes{};
    RxTransfer t{};
};

Held status(std::uint8_t source, std::uint32_t uptime, std::uint8_t health = NodeStatus::kHealthOk,
            std::uint8_t mode = NodeStatus::kModeOperational) {
    NodeStatus s{};
    s.uptime_sec = uptime;
    s.health = health;
    s.mode = mode;
    Held h;
    const EncodeResult r = encode(s, std::span<std::uint8_t>(h.bytes));
    EXPECT_TRUE(r.ok());
    h.t.dataTypeId = NodeStatus::kDataTypeId;
    h.t.source = source;
    h.t.payload = std::span<const std::uint8_t>(h.bytes.data(), r.size);
    return h;
}

Held nodeInfo(std::uint8_t source, const UniqueId& uid, std::string_view name) {
    GetNodeInfo::Response a{};
    a.hardware_version.unique_id = uid;
    a.software_version.major = 1;
    a.software_version.minor = 7;
    EXPECT_TRUE(assignText(a.name, name));
    Held h;
    const EncodeResult r = encode(a, std::span<std::uint8_t>(h.bytes));
    EXPECT_TRUE(r.ok());
    h.t.kind = TransferKind::Response;
    h.t.dataTypeId = GetNodeInfo::kDataTypeId;
    h.t.source = source;
    h.t.destination = 10;
    h.t.payload = std::span<const std::uint8_t>(h.bytes.data(), r.size);
    return h;
}

/// What a fake Io records of request<GetNodeInfo>.
struct FakeIo {
    struct Sent {
        std::uint8_t destination;
        std::uint8_t priority;
        std::uint64_t nowUs;
    };
    std::vector<Sent> sent;
    bool accept = true;
    template <class Svc>
    bool request(const typename Svc::Request&, std::uint8_t destination, std::uint8_t priority, std::uint64_t nowUs) noexcept {
        static_assert(Svc::kDataTypeId == GetNodeInfo::kDataTypeId);
        sent.push_back({destination, priority, nowUs});
        return accept;
    }
};

constexpr UniqueId kUid20{20, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15};

// ---- NodeMonitor ------------------------------------------------------------------------------

TEST(NodeMonitor, AsksANewNodeForItsInfoOnTheBusAndKeepsTheAnswer) {
    hal::host::VirtualCanNetwork net;
    std::vector<CanFrame> wire;
    net.setTap([&](const CanFrame& f) { wire.push_back(f); });
    auto* fcPort = net.attach();
    auto* nodePort = net.attach();
    constexpr std::array<KnownType, 2> fcTypes{{messageType<NodeStatus>(), responseType<GetNodeInfo>()}};
    constexpr std::array<KnownType, 1> nodeTypes{{requestType<GetNodeInfo>()}};
    NodeIo<4, 400, 16> fc{*fcPort, 10, fcTypes};
    NodeIo<4, 400, 16> node{*nodePort, 20, nodeTypes};
    NodeMonitor<8> mon;
    NodeStatus s{};
    s.uptime_sec = 5;
    ASSERT_TRUE(node.publish(s, 16, 0));
    fc.poll(1'000, [&](const RxTransfer& t) { mon.handle(t, 1'000); });
    mon.poll(fc, 1'000);
    // The request: priority 24, GetNodeInfo (1), to node 20 from node 10, transfer ID 0.
    ASSERT_EQ(wire.size(), 2u);  // the NodeStatus, the request
    EXPECT_EQ(show(wire[1]), "1801948A#C0");
    std::vector<RxTransfer> requests;
    node.poll(2'000, [&](const RxTransfer& t) {
        requests.push_back(t);
        GetNodeInfo::Response a{};
        a.hardware_version.unique_id = kUid20;
        EXPECT_TRUE(assignText(a.name, "org.test.ahrs"));
        EXPECT_TRUE(node.respond<GetNodeInfo>(t, a));
    });
    ASSERT_EQ(requests.size(), 1u);
    fc.poll(3'000, [&](const RxTransfer& t) { mon.handle(t, 3'000); });
    const NodeRecord* r = mon.find(20);
    ASSERT_NE(r, nullptr);
    EXPECT_EQ(r->info, NodeInfoState::Known);
    EXPECT_EQ(r->uniqueId, kUid20);
    EXPECT_EQ(textView(r->name), "org.test.ahrs");
    EXPECT_EQ(r->uptimeSec, 5u);
    EXPECT_EQ(r->firstSeenUs, 1'000u);
    EXPECT_EQ(mon.counters().infoRequests, 1u);
    EXPECT_EQ(mon.counters().infoResponses, 1u);
    // Known: no further request.
    EXPECT_EQ(wire.size(), 2u + 8u);  // the answer: 8 frames (its name is 13 bytes)
    mon.poll(fc, 10'000'000);
    EXPECT_EQ(wire.size(), 10u);
}

TEST(NodeMonitor, RetriesGetNodeInfoThreeTimesOneSecondApartThenReportsTheFailure) {
    NodeMonitor<8> mon;
    FakeIo io;
    std::vector<std::uint8_t> failed;
    auto onFailed = [&](std::uint8_t id) noexcept { failed.push_back(id); };
    for (std::uint64_t t = 0; t <= 4'000'000; t += 10'000) {
        if (t % 1'000'000 == 0) {
            const Held h = status(30, static_cast<std::uint32_t>(t / 1'000'000));
            mon.handle(h.t, t);  // 1 Hz NodeStatus: online throughout
        }
        mon.poll(io, t, onFailed);
    }
    ASSERT_EQ(io.sent.size(), 3u);
    EXPECT_EQ(io.sent[0].nowUs, 0u);
    EXPECT_EQ(io.sent[1].nowUs, 1'000'000u);
    EXPECT_EQ(io.sent[2].nowUs, 2'000'000u);
    EXPECT_EQ(io.sent[0].destination, 30);
    EXPECT_EQ(io.sent[0].priority, kNodeInfoPriority);
    ASSERT_EQ(failed.size(), 1u);
    EXPECT_EQ(failed[0], 30);
    EXPECT_EQ(mon.find(30)->info, NodeInfoState::Failed);
    EXPECT_EQ(mon.counters().infoTimeouts, 3u);
    EXPECT_EQ(mon.counters().infoFailures, 1u);
    // A late answer is not taken.
    const Held late = nodeInfo(30, kUid20, "late");
    mon.handle(late.t, 4'100'000);
    EXPECT_EQ(mon.counters().unexpectedInfo, 1u);
    // The failure reaches the allocator as a mock entry.
    RamDnaStorage<4> storage;
    DnaServer<4> server(10, storage);
    for (std::uint8_t id : failed) server.noteNodeInfoFailed(id);
    ASSERT_EQ(server.entries().size(), 1u);
    EXPECT_TRUE(server.entries()[0].mock());
    EXPECT_EQ(server.entries()[0].nodeId, 30);
}

TEST(NodeMonitor, OfflineAfterThreeSecondsOfSilenceAndAskedAgainWhenBack) {
    NodeMonitor<8> mon;
    FakeIo io;
    const Held s1 = status(40, 100);
    mon.handle(s1.t, 1'000'000);
    mon.poll(io, 1'000'000);
    const Held info = nodeInfo(40, kUid20, "esc");
    mon.handle(info.t, 1'001'000);
    EXPECT_EQ(mon.find(40)->info, NodeInfoState::Known);
    mon.poll(io, 4'000'000);  // exactly 3 s: still online
    EXPECT_TRUE(mon.find(40)->online);
    EXPECT_TRUE(mon.find(40)->onlineAt(4'000'000));
    mon.poll(io, 4'000'001);
    EXPECT_FALSE(mon.find(40)->online);
    EXPECT_EQ(mon.counters().wentOffline, 1u);
    EXPECT_EQ(mon.find(40)->offlineCount, 1u);
    const Held s2 = status(40, 105);
    mon.handle(s2.t, 6'000'000);
    EXPECT_TRUE(mon.find(40)->online);
    EXPECT_EQ(mon.counters().backOnline, 1u);
    EXPECT_EQ(mon.find(40)->info, NodeInfoState::Pending);
    mon.poll(io, 6'000'000);
    ASSERT_EQ(io.sent.size(), 2u);
    EXPECT_EQ(io.sent[1].nowUs, 6'000'000u);
    // A node announcing mode OFFLINE is offline at once.
    const Held bye = status(40, 106, NodeStatus::kHealthOk, NodeStatus::kModeOffline);
    mon.handle(bye.t, 6'500'000);
    EXPECT_FALSE(mon.find(40)->onlineAt(6'500'000));
}

TEST(NodeMonitor, UptimeGoingBackwardsIsARestart) {
    NodeMonitor<8> mon;
    FakeIo io;
    const Held a = status(50, 10);
    mon.handle(a.t, 0);
    mon.poll(io, 0);
    const Held info = nodeInfo(50, kUid20, "n");
    mon.handle(info.t, 10);
    const Held b = status(50, 11);
    mon.handle(b.t, 1'000'000);
    EXPECT_EQ(mon.find(50)->restarts, 0u);
    const Held c = status(50, 0);
    mon.handle(c.t, 2'000'000);
    EXPECT_EQ(mon.find(50)->restarts, 1u);
    EXPECT_EQ(mon.counters().restarts, 1u);
    EXPECT_EQ(mon.find(50)->info, NodeInfoState::Pending);
    mon.poll(io, 2'000'000);
    EXPECT_EQ(io.sent.size(), 2u);
    EXPECT_EQ(mon.find(50)->statusCount, 3u);
    EXPECT_EQ(mon.find(50)->firstSeenUs, 0u);
    EXPECT_EQ(mon.find(50)->lastSeenUs, 2'000'000u);
}

TEST(NodeMonitor, ARequiredNodeNotSeenYetHasThreeSecondsFromBeingRequired) {
    NodeMonitor<8> mon;
    ASSERT_TRUE(mon.require(20, NodeRole::Ahrs, 5'000'000));
    EXPECT_EQ(mon.faults(5'000'000).bits, 0);
    EXPECT_EQ(mon.faults(8'000'000).bits, 0);  // 3 s exactly: not yet
    NodeFaults f = mon.faults(8'000'001);
    EXPECT_EQ(f.bits, node_faults::kRequiredOffline | node_faults::kAhrs);
    EXPECT_TRUE(f.failsafe);
    // A second require() does not move the grace.
    ASSERT_TRUE(mon.require(20, NodeRole::Ahrs, 7'000'000));
    EXPECT_TRUE(mon.faults(8'000'001).failsafe);
    // Its NodeStatus: online from then on, judged by the last NodeStatus.
    const Held a = status(20, 1);
    mon.handle(a.t, 8'500'000);
    EXPECT_EQ(mon.faults(8'500'000).bits, 0);
    EXPECT_EQ(mon.faults(11'500'000).bits, 0);
    EXPECT_TRUE(mon.faults(11'500'001).failsafe);
}

TEST(NodeMonitor, RequiredNodesLostOrInErrorNeedTheFailsafe) {
    NodeMonitor<8> mon;
    ASSERT_TRUE(mon.require(20, NodeRole::Ahrs));
    ASSERT_TRUE(mon.require(30, NodeRole::Esc));
    EXPECT_FALSE(mon.require(0, NodeRole::Esc));
    // Never seen: offline.
    NodeFaults f = mon.faults(0);
    EXPECT_EQ(f.bits, node_faults::kRequiredOffline | node_faults::kAhrs | node_faults::kEsc);
    EXPECT_TRUE(f.failsafe);
    EXPECT_EQ(f.nodeId, 20);
    const Held a = status(20, 1), e = status(30, 1);
    mon.handle(a.t, 1'000'000);
    mon.handle(e.t, 1'000'000);
    f = mon.faults(1'000'000);
    EXPECT_EQ(f.bits, 0);
    EXPECT_FALSE(f.failsafe);
    // A node nobody requires in ERROR: reported, no fail-safe; WARNING: nothing.
    const Held w = status(60, 1, NodeStatus::kHealthWarning);
    mon.handle(w.t, 1'100'000);
    EXPECT_EQ(mon.faults(1'100'000).bits, 0);
    const Held x = status(60, 2, NodeStatus::kHealthError);
    mon.handle(x.t, 1'200'000);
    f = mon.faults(1'200'000);
    EXPECT_EQ(f.bits, node_faults::kAnyNodeError);
    EXPECT_FALSE(f.failsafe);
    // The ESC node in CRITICAL.
    const Held ec = status(30, 2, NodeStatus::kHealthCritical);
    mon.handle(ec.t, 1'300'000);
    f = mon.faults(1'300'000);
    EXPECT_EQ(f.bits, node_faults::kRequiredUnhealthy | node_faults::kAnyNodeError | node_faults::kEsc);
    EXPECT_TRUE(f.failsafe);
    EXPECT_EQ(f.nodeId, 30);
    // The AHRS silent for more than 3 s (its last NodeStatus at 1.0 s).
    f = mon.faults(4'000'000);
    EXPECT_EQ(f.bits & node_faults::kAhrs, 0);
    f = mon.faults(4'000'001);
    EXPECT_EQ(f.bits & (node_faults::kAhrs | node_faults::kRequiredOffline),
              node_faults::kAhrs | node_faults::kRequiredOffline);
    EXPECT_EQ(f.nodeId, 20);
}

TEST(NodeMonitor, CountsEveryTransferAndAFullTable) {
    NodeMonitor<2> mon;
    const Held a = status(1, 1), b = status(2, 1), c = status(3, 1);
    EXPECT_TRUE(mon.handle(a.t, 0));
    EXPECT_TRUE(mon.handle(b.t, 0));
    EXPECT_TRUE(mon.handle(c.t, 0));
    EXPECT_EQ(mon.counters().tableFull, 1u);
    EXPECT_EQ(mon.entries().size(), 2u);
    Held bad = status(2, 1);
    bad.t.payload = bad.t.payload.first(3);
    EXPECT_TRUE(mon.handle(bad.t, 1));
    EXPECT_EQ(mon.counters().malformed, 1u);
    RxTransfer other{};
    other.dataTypeId = 1000;
    other.source = 5;
    EXPECT_FALSE(mon.handle(other, 2));
    const NodeMonitorCounters& k = mon.counters();
    EXPECT_EQ(k.statusMessages + k.infoResponses + k.notTaken, 5u);
    EXPECT_EQ(k.newNodes, 2u);
}

TEST(NodeMonitor, TwoNodesSharingAnIdShowAsRestartsAndTheAllocatorFindsTheDuplicate) {
    // Nodes A and B both use ID 30 (uptimes 100 s and 5 s): their NodeStatus interleave, the
    // uptime goes backwards (a "restart"), the monitor asks again, and the second unique ID
    // answering for 30 differs from the entry the first answer made.
    NodeMonitor<8> mon;
    FakeIo io;
    RamDnaStorage<8> storage;
    DnaServer<8> server(10, storage);
    const UniqueId uidA{0xA}, uidB{0xB};
    auto both = [&](const RxTransfer& t, std::uint64_t now) {
        mon.handle(t, now);
        server.handle(t, now);
    };
    const Held a1 = status(30, 100);
    both(a1.t, 0);
    mon.poll(io, 0);
    const Held infoA = nodeInfo(30, uidA, "node.a");
    both(infoA.t, 5'000);
    EXPECT_EQ(server.nodeIdOf(uidA), std::optional<std::uint8_t>(30));
    EXPECT_FALSE(server.duplicateDetected());
    const Held b1 = status(30, 5);
    both(b1.t, 500'000);
    EXPECT_EQ(mon.find(30)->restarts, 1u);
    mon.poll(io, 500'000);
    ASSERT_EQ(io.sent.size(), 2u);
    const Held infoB = nodeInfo(30, uidB, "node.b");
    both(infoB.t, 505'000);
    EXPECT_TRUE(server.duplicateDetected());
    EXPECT_EQ(server.duplicateNodeId(), std::optional<std::uint8_t>(30));
    EXPECT_EQ(server.counters().duplicates, 1u);
    EXPECT_EQ(textView(mon.find(30)->name), "node.b");
}

// ---- EscMonitor -------------------------------------------------------------------------------

Held escStatus(std::uint8_t index, std::int32_t rpm, std::uint8_t source = 20) {
    EscStatus s{};
    s.esc_index = index;
    s.rpm = rpm;
    s.voltage = 16.5f;
    s.current = 4.25f;
    s.temperature = 310.0f;
    s.power_rating_pct = 45;
    s.error_count = 3;
    Held h;
    const EncodeResult r = encode(s, std::span<std::uint8_t>(h.bytes));
    EXPECT_TRUE(r.ok());
    h.t.dataTypeId = EscStatus::kDataTypeId;
    h.t.source = source;
    h.t.payload = std::span<const std::uint8_t>(h.bytes.data(), r.size);
    return h;
}

EscMonitorConfig escConfig() {
    EscMonitorConfig c{};
    c.escCount = 4;
    c.rpmAtFull = 10'000.0f;  // 8191 -> 10,000 rpm; tolerance 15 %: 1,500 rpm
    return c;
}

TEST(EscMonitor, KeepsTheLatestTelemetryPerEsc) {
    EscMonitor m(escConfig());
    EXPECT_FLOAT_EQ(m.config().rpmTolerance, 1'500.0f);
    m.noteCommand(2, 4096, 0);
    const Held s = escStatus(2, 5'000);
    EXPECT_TRUE(m.handle(s.t, 20'000));
    const EscRecord& e = m.esc(2);
    EXPECT_TRUE(e.reported);
    EXPECT_EQ(e.rpm, 5'000);
    EXPECT_FLOAT_EQ(e.voltage, 16.5f);  // float16: 16.5 and 4.25 exact
    EXPECT_FLOAT_EQ(e.current, 4.25f);
    EXPECT_FLOAT_EQ(e.temperature, 310.0f);
    EXPECT_EQ(e.powerRatingPct, 45);
    EXPECT_EQ(e.errorCount, 3u);
    EXPECT_EQ(e.sourceNode, 20);
    EXPECT_EQ(e.ageUs(70'000), 50'000u);
    EXPECT_NEAR(e.expectedRpm, 10'000.0f * 4096.0f / 8191.0f, 0.01f);  // 5000.6 rpm
    EXPECT_FALSE(m.faults(20'000).any());
}

TEST(EscMonitor, AMotorThatStopsReportingIsSilentAfterHalfASecond) {
    EscMonitor m(escConfig());
    for (std::uint8_t i = 0; i < 4; ++i) m.noteCommand(i, 0, 0);
    for (std::uint8_t i = 0; i < 3; ++i) {  // ESC 3 never reports
        const Held s = escStatus(i, 0);
        m.handle(s.t, 100'000);
    }
    EXPECT_EQ(m.faults(500'000).silent, 0);     // 0.5 s after ESC 3's first command: not yet
    EXPECT_EQ(m.faults(500'001).silent, 0x08);
    EXPECT_EQ(m.faults(600'000).silent, 0x08);
    EXPECT_EQ(m.faults(600'001).silent, 0x0F);  // the others' last Status at 0.1 s
    // No command, no report: nothing expected of it.
    EscMonitor idle(escConfig());
    EXPECT_FALSE(idle.faults(10'000'000).any());
}

TEST(EscMonitor, RpmNotFollowingTheCommandForTheHoldTimeIsAFault) {
    EscMonitor m(escConfig());
    m.noteCommand(1, 4096, 0);  // expected 5,000.6 rpm
    std::uint64_t t = 0;
    auto at = [&](std::int32_t rpm, std::uint64_t when) {
        const Held s = escStatus(1, rpm);
        m.handle(s.t, when);
        t = when;
    };
    at(3'600, 10'000);  // 1,400.6 below: within 1,500
    EXPECT_FALSE(m.esc(1).deviating);
    at(3'400, 20'000);  // 1,600.6 below: beyond, from 20 ms
    EXPECT_TRUE(m.esc(1).deviating);
    at(3'400, 300'000);
    EXPECT_EQ(m.faults(319'999).rpm, 0);
    EXPECT_EQ(m.faults(320'000).rpm, 0x02);  // 0.3 s after 20 ms
    at(4'900, 330'000);                      // back within: cleared at once
    EXPECT_EQ(m.faults(330'000).rpm, 0);
    // A motor spinning with the command at 0 (tolerance 1,500 rpm).
    m.noteCommand(1, 0, 400'000);
    at(2'000, 410'000);
    at(2'000, 710'000);
    EXPECT_EQ(m.faults(710'000).rpm, 0x02);
    EXPECT_EQ(m.faults(710'000).silent, 0);
    // Silent takes over from a stale rpm fault.
    EXPECT_EQ(m.faults(1'210'001).silent, 0x02);
    EXPECT_EQ(m.faults(1'210'001).rpm, 0);
}

TEST(EscMonitor, CountsEveryTransferAndCommand) {
    EscMonitorConfig c = escConfig();
    c.rpmAtFull = 0.0f;  // no rpm check
    EscMonitor m(c);
    m.noteCommand(0, 8191, 0);
    m.noteCommand(4, 100, 0);  // not watched
    const Held s = escStatus(0, 0), far = escStatus(7, 0);
    m.handle(s.t, 1'000'000);
    m.handle(far.t, 1'000'000);
    Held bad = escStatus(0, 0);
    bad.t.payload = bad.t.payload.first(2);
    m.handle(bad.t, 1'000'000);
    RxTransfer other{};
    other.dataTypeId = NodeStatus::kDataTypeId;
    other.source = 3;
    EXPECT_FALSE(m.handle(other, 1'000'000));
    const EscMonitorCounters& k = m.counters();
    EXPECT_EQ(k.statusMessages, 3u);
    EXPECT_EQ(k.badIndex, 1u);
    EXPECT_EQ(k.malformed, 1u);
    EXPECT_EQ(k.notTaken, 1u);
    EXPECT_EQ(k.commands, 1u);
    EXPECT_EQ(k.badCommandIndex, 1u);
    EXPECT_EQ(m.faults(1'000'000).rpm, 0);  // 0 rpm at full command, but the check is off
    EXPECT_FALSE(m.esc(7).reported);  // not watched: an empty record, not another ESC's
    EXPECT_FALSE(m.esc(200).reported);
    EscMonitorConfig many = escConfig();
    many.escCount = 12;
    EXPECT_EQ(EscMonitor(many).escCount(), 8);
}

}  // namespace
