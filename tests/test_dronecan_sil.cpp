// The paper's scenario in DroneCAN mode in one process: the FC as DroneCAN node, the vehicle as
// AHRS and ESC node, every frame on the in-process bus; the bus-load rule; the motors.
#include "fsmc/sim/dronecan_load.hpp"
#include "fsmc/sim/metrics.hpp"
#include "fsmc/sim/run_record.hpp"
#include "fsmc/sim/sil_runner.hpp"

#include "fsmc/sim/config_fields.hpp"
#include "fsmc/dronecan/dna_server.hpp"
#include "fsmc/sim/lockstep.hpp"
#include "fsmc/sim/motor_model.hpp"
#include "fsmc/sim/run_outputs.hpp"
#include "fsmc/hal/host/virtual_can_bus.hpp"

#include <filesystem>
#include <map>
#include <vector>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <string>

#include <stdexcept>

namespace {

using namespace fsmc::sim;

SilConfig dronecan() {
    SilConfig c = defaultConfig();
    c.transport = Transport::Can;
    c.protocol = Protocol::Dronecan;
    c.fc.controller.dt = 0.002;  // 500 Hz: what the bus carries (below)
    c.substeps = 2;              // the plant still steps 1 ms
    return c;
}

TEST(DronecanSil, PaperScenarioSettlesAsNativeAtTheSameRate) {
    SilConfig native = dronecan();
    native.protocol = Protocol::Fsmc;
    const RunMetrics a = computeMetrics(runSil(native).rows);
    for (Numeric n : {Numeric::Float, Numeric::Q16}) {
        SilConfig c = dronecan();
        c.numeric = n;
        const SilResult r = runSil(c);
        const RunMetrics m = computeMetrics(r.rows);
        EXPECT_TRUE(m.allSettledBy6s);
        for (std::size_t i = 0; i < 3; ++i) {
            ASSERT_TRUE(m.axes[i].settlingTime);
            // float16 on the attitude and the moments moves the settling by at most two ticks here.
            EXPECT_NEAR(*m.axes[i].settlingTime, *a.axes[i].settlingTime, 0.0045) << i;
            EXPECT_LT(m.axes[i].rmsErrorAfter6s, 1.2e-3) << i;
        }
        // 5,000 ticks: an ahrs.Solution (5 frames) and an ArrayCommand (2 frames) each; the three
        // nodes' NodeStatus once a second (1 ... 9 s); the FC's SafetyState and ArmingStatus at
        // 2 Hz (0 ... 9.5 s); its GetNodeInfo request to each of the two nodes (one frame) and
        // their answers (9 frames each).
        EXPECT_EQ(r.framesOnWire, 5000u * 7u + 3u * 9u + 2u * 20u + 2u * (1u + 9u));
        EXPECT_EQ(r.vehicle.commandsApplied, 5000u);
        EXPECT_EQ(r.loopStatus.sensorMisses, 0u);
    }
}

TEST(DronecanSil, WithoutNoiseTheFloat16AttitudeLeavesAResidual) {
    SilConfig c = dronecan();
    c.noiseDbw.reset();
    SilConfig n = c;
    n.protocol = Protocol::Fsmc;
    const RunMetrics d = computeMetrics(runSil(c).rows);
    const RunMetrics f = computeMetrics(runSil(n).rows);
    // float16 resolves the quaternion to ~2.4e-4 near 0.5: the law chatters around a quantised
    // attitude. The native int16 frames (1e-4 rad) leave ten times less.
    for (std::size_t i = 0; i < 3; ++i) {
        EXPECT_GT(d.axes[i].rmsErrorAfter6s, 2.0 * f.axes[i].rmsErrorAfter6s) << i;
        EXPECT_LT(d.axes[i].rmsErrorAfter6s, 1e-3) << i;
    }
}

TEST(DronecanSil, Deterministic) {
    const SilResult a = runSil(dronecan());
    const SilResult b = runSil(dronecan());
    ASSERT_EQ(a.rows.size(), b.rows.size());
    for (std::size_t k = 0; k < a.rows.size(); k += 97) {
        EXPECT_EQ(a.rows[k].euler, b.rows[k].euler) << k;
        EXPECT_EQ(a.rows[k].cmd, b.rows[k].cmd) << k;
    }
}

TEST(DronecanSil, Q16CommandStreamIsTheRecordedOne) {
    // The Q16 node converts the quaternion with integers only (math::eulerFromQuaternionFixed), so
    // its command stream has the same bits everywhere: pil.dronecan_q16 flies the image for the
    // same 2 s in QEMU and must give this hash too.
    std::ifstream f(std::string(FSMC_SOURCE_DIR) + "/tests/golden/dronecan_q16_nonoise_2s.sha256");
    std::string expected;
    f >> expected;
    ASSERT_EQ(expected.size(), 64u) << "tests/golden/dronecan_q16_nonoise_2s.sha256 is missing";
    SilConfig c = dronecan();
    c.noiseDbw.reset();
    c.numeric = Numeric::Q16;
    c.duration = 2.0;
    EXPECT_EQ(runSilRecorded(c, {}, false).commandStreamSha256, expected);
    c.numeric = Numeric::Float;  // the hash sees the stream
    EXPECT_NE(runSilRecorded(c, {}, false).commandStreamSha256, expected);
}

TEST(DronecanSil, MotorsThroughTheFcsMixer) {
    for (double tau : {0.0, 0.04}) {
        SilConfig c = dronecan();
        c.fc.actuators = fsmc::node::Actuators::Motors;
        c.vehicleDronecan.escWaitSafety = false;  // the FC on this branch sends no SafetyState yet
        c.motors.tau = tau;
        const SilResult r = runSil(c);
        EXPECT_TRUE(computeMetrics(r.rows).allSettledBy6s) << tau;
        // Every tick an esc.RawCommand (one frame), the ArrayCommand report at 100 Hz (2 frames),
        // esc.Status of four ESCs at 25 Hz (3 frames each: 250 x 12).
        EXPECT_EQ(r.framesOnWire, 5000u * (5u + 1u) + 1000u * 2u + 3u * 9u + 2u * 20u + 2u * (1u + 9u) + 250u * 12u)
            << tau;
        EXPECT_EQ(r.vehicle.commandsApplied, 5000u);
    }
    // At 0.11 s the roll no longer holds its band by 6 s (settles at 8.39 s; docs/dronecan.md).
    // 0.1 s is at the edge: it failed before the law's minimal forms and holds after them.
    SilConfig slow = dronecan();
    slow.fc.actuators = fsmc::node::Actuators::Motors;
    slow.motors.tau = 0.11;
    slow.vehicleDronecan.escWaitSafety = false;
    EXPECT_FALSE(computeMetrics(runSil(slow).rows).allSettledBy6s);
}

TEST(DronecanSil, BusLoad) {
    EXPECT_EQ(extendedFrameBitsWorst(8), 160u);
    EXPECT_EQ(transferFrameBytes(29), (std::vector<std::size_t>{8, 8, 8, 8, 4}));  // ahrs.Solution
    EXPECT_EQ(transferFrameBytes(7), (std::vector<std::size_t>{8}));
    const SilConfig c = dronecan();
    const auto t = dronecanBusLoadTable(c);
    ASSERT_FALSE(t.empty());
    EXPECT_EQ(t[0].frames, 5u);
    EXPECT_EQ(t[0].payload, 29u);
    EXPECT_NEAR(t[0].share, 500.0 * (4 * 160 + extendedFrameBitsWorst(4)) / 1e6, 1e-12);
    const double load = dronecanBusLoad(c);
    EXPECT_GT(load, 0.5);
    EXPECT_LT(load, 0.6);
    SilConfig m = c;
    m.fc.actuators = fsmc::node::Actuators::Motors;
    EXPECT_LT(dronecanBusLoad(m), 0.6);
    // The rows of the shared bus, exact: esc.Status x4 at 25 Hz, 3 frames (8, 8, 3 bytes) each.
    EXPECT_EQ(transferFrameBytes(14), (std::vector<std::size_t>{8, 8, 3}));
    const auto tm = dronecanBusLoadTable(m);
    const auto find = [&](const std::vector<BusLoadRow>& rows, const std::string& what) {
        for (const auto& r : rows) if (r.what == what) return r;
        ADD_FAILURE() << what;
        return BusLoadRow{};
    };
    const BusLoadRow st = find(tm, "esc.Status x4 (ESC node)");
    EXPECT_EQ(st.frames, 3u);
    EXPECT_EQ(st.bits, 2u * 160u + extendedFrameBitsWorst(3));
    EXPECT_DOUBLE_EQ(st.hz, 100.0);
    EXPECT_NEAR(st.share, 100.0 * static_cast<double>(st.bits) / 1e6, 1e-15);
    EXPECT_NEAR(st.share, 0.043, 1e-15);
    EXPECT_NEAR(find(tm, "safety.ArmingStatus (FC)").share, 2.0 * extendedFrameBitsWorst(2) / 1e6, 1e-15);
    EXPECT_NEAR(find(tm, "ardupilot SafetyState (FC)").share, 2.0 * extendedFrameBitsWorst(2) / 1e6, 1e-15);
    // 1 + 7 + 48 = 56 bytes of LogMessage and the CRC: 58 bytes, 9 frames (eight of 7, one of 2).
    EXPECT_EQ(find(tm, "debug.LogMessage (FC, <= 10/s)").payload, 56u);
    EXPECT_EQ(find(tm, "debug.LogMessage (FC, <= 10/s)").frames, 9u);
    SilConfig tt = m;
    tt.vehicleDronecan.timeMasterNodeId = 30;
    tt.vehicleDronecan.dynamicIds = true;
    // GlobalTimeSync and the master's NodeStatus (one frame each, 1 Hz); during the start ten
    // single-frame requests a second and ten answers of 19 bytes with the CRC (frames of 8, 8, 6).
    EXPECT_NEAR(dronecanBusLoad(tt) - dronecanBusLoad(m),
                (160.0 + 160.0 + 10.0 * 160.0 + 10.0 * (2.0 * 160.0 + extendedFrameBitsWorst(6))) / 1e6, 1e-12);
    EXPECT_NEAR(dronecanBusLoad(m), 0.57478, 1e-12);  // 57.5 %
    EXPECT_NEAR(dronecanBusLoad(c), 0.57978, 1e-12);  // 58.0 %
    // At 1 kHz the ahrs.Solution alone fills three quarters of the bus: refused.
    SilConfig fast = c;
    fast.fc.controller.dt = 0.001;
    fast.substeps = 1;
    EXPECT_GT(dronecanBusLoad(fast), 1.0);
    EXPECT_THROW(validate(fast), std::invalid_argument);
    SilConfig hal = c;
    hal.transport = Transport::Hal;
    EXPECT_THROW(validate(hal), std::invalid_argument);
}

std::string docText() {
    std::ifstream f(std::string(FSMC_SOURCE_DIR) + "/docs/dronecan.md");
    std::stringstream ss;
    ss << f.rdbuf();
    return ss.str();
}

std::string between(const std::string& doc, const std::string& marker) {
    const auto a = doc.find(marker);
    if (a == std::string::npos) return "(no " + marker + ")";
    const auto from = doc.find('\n', a) + 1;
    return doc.substr(from, doc.find("<!-- /bus-load -->", from) - from);
}

// docs/dronecan.md's bus-load tables are the code's (paste `fsmc-sil --protocol dronecan
// [--actuators motors] --print-bus-load`), and so is its parameter table (`fsmc-sil --print-params`).
TEST(DronecanSil, TheDocumentIsTheCode) {
    const std::string doc = docText();
    EXPECT_EQ(between(doc, "<!-- bus-load moments -->"), dronecanBusLoadMarkdown(dronecan()));
    SilConfig m = dronecan();
    m.fc.actuators = fsmc::node::Actuators::Motors;
    EXPECT_EQ(between(doc, "<!-- bus-load motors -->"), dronecanBusLoadMarkdown(m));
    const auto a = doc.find("<!-- live-params");
    const auto b = doc.find("<!-- /live-params -->");
    ASSERT_NE(a, std::string::npos);
    ASSERT_NE(b, std::string::npos);
    const auto table = doc.find('\n', a) + 1;
    EXPECT_EQ(doc.substr(table, b - table), liveParamTableMarkdown())
        << "docs/dronecan.md's parameter table differs from the code's: paste `fsmc-sil --print-params` into it";
}

// ---- redundant interfaces ----------------------------------------------------------------------

TEST(DronecanSilRedundant, TwoBusesWithoutAKillFlyAsOne) {
    // The paper's scenario, 3 s: on two buses every transfer travels twice and is taken once, so
    // the command stream (its digest) and the trajectory are the one-bus run's, bit for bit.
    SilConfig one = dronecan();
    one.duration = 3.0;
    SilConfig two = one;
    two.dronecanInterfaces = 2;
    const SilResult a = runSilRecorded(one, {}, true);
    const SilResult b = runSilRecorded(two, {}, true);
    EXPECT_EQ(a.commandStreamSha256, b.commandStreamSha256);
    ASSERT_FALSE(a.commandStreamSha256.empty());
    ASSERT_EQ(a.rows.size(), b.rows.size());
    for (std::size_t k = 0; k < a.rows.size(); ++k) {
        ASSERT_EQ(a.rows[k].euler, b.rows[k].euler) << k;
        ASSERT_EQ(a.rows[k].cmd, b.rows[k].cmd) << k;
    }
    EXPECT_FALSE(a.redundancy);
    ASSERT_TRUE(b.redundancy);
    const auto& i1 = b.redundancy->interfaces[0];
    const auto& i2 = b.redundancy->interfaces[1];
    // 1,500 ticks (3 s) on each bus: the vehicle's 1,500 ahrs.Solution (5 frames), the AHRS and ESC
    // nodes' 2 NodeStatus each and their answers to the FC's GetNodeInfo (9 frames each); the FC's
    // 1,500 ArrayCommand (2 frames), 2 NodeStatus, 6 SafetyState and 6 ArmingStatus (0 ... 2.5 s)
    // and its 2 GetNodeInfo requests.
    EXPECT_EQ(i1.framesOnWire, a.framesOnWire);
    EXPECT_EQ(i2.framesOnWire, a.framesOnWire);
    EXPECT_EQ(i1.fcReceived, 7500u + 4u + 18u);
    EXPECT_EQ(i2.fcReceived, 7500u + 4u + 18u);
    EXPECT_EQ(i1.fcDuplicates, 0u);
    EXPECT_EQ(i2.fcDuplicates, 7500u + 4u + 18u);  // every copy of bus 2: the FC takes all of them on bus 1
    EXPECT_EQ(i1.fcSent, 3000u + 2u + 12u + 2u);
    // The copies the vehicle's nodes dropped: the ESC node's ArrayCommand, SafetyState and
    // ArmingStatus, each node's GetNodeInfo request.
    EXPECT_EQ(i2.vehicleDuplicates, 3000u + 12u + 2u);
    EXPECT_EQ(i1.fcFailures + i2.fcFailures, 0u);
    EXPECT_FALSE(b.redundancy->failoverS);
}

TEST(DronecanSilRedundant, BusOneKilledMidFlightTheRunContinuesOnBusTwo) {
    // The paper's scenario, 3 s, bus 1 (the one the FC listens to: its first frames came there)
    // killed at 1.5 s, in the middle of the roll's settling.
    SilConfig two = dronecan();
    two.duration = 3.0;
    two.dronecanInterfaces = 2;
    SilConfig kill = two;
    kill.faults.busKill = {1, 1.5};
    const SilResult a = runSil(two);
    const SilResult b = runSil(kill);
    ASSERT_TRUE(b.redundancy);
    const RedundancyReport& r = *b.redundancy;
    // Failover: the ahrs.Solution of the kill's tick comes on bus 2 only, 2 ms after bus 1's last:
    // not more than the 2 ms switch delay, so it is dropped; the next one, 4 ms after, is taken.
    // One sample missed, the FC flying the 2 ms old one for that tick; 2 ms from the kill.
    ASSERT_TRUE(r.failoverS);
    EXPECT_DOUBLE_EQ(*r.failoverS, 0.002);
    EXPECT_EQ(r.samplesMissed, 1u);
    EXPECT_EQ(b.loopStatus.sensorMisses, 0u);  // within sensor_timeout_ticks: no failsafe
    // The FC marks bus 1 failed on the kill's tick (its controller, unacknowledged, is error-passive).
    const auto& i1 = r.interfaces[0];
    ASSERT_TRUE(i1.fcFailedAtS);
    EXPECT_DOUBLE_EQ(*i1.fcFailedAtS, 1.5);
    EXPECT_EQ(i1.fcLastFailure, "error_passive");
    EXPECT_TRUE(i1.fcFailedAtEnd);
    ASSERT_TRUE(i1.killedAtS);
    EXPECT_DOUBLE_EQ(*i1.killedAtS, 1.5);
    // Ticks 0 ... 749, NodeStatus at 1 s, SafetyState and ArmingStatus at 0, 0.5, 1 s (the one of
    // 1.5 s is sent before the kill's tick), the two GetNodeInfo requests: none after the kill.
    EXPECT_EQ(i1.fcSent, 750u * 2u + 1u + 2u * 4u + 2u);
    EXPECT_GT(i1.killedSent, 0u);
    EXPECT_FALSE(r.interfaces[1].fcFailedAtS);
    EXPECT_EQ(b.vehicle.commandsApplied, a.vehicle.commandsApplied - 1);  // the vehicle lost one too
    // The trajectory stays within float16's resolution of the transferred attitude: the quaternion's
    // components near 0.5 ... 1 round to half of 2^-11, 2^-12 = 2.4e-4 (dronecan.md, "What was
    // measured"), the unit the DroneCAN run is already off the native one by. One held sample and one
    // held command move it by far less (measured 1.7e-5 rad, psi).
    ASSERT_EQ(a.rows.size(), b.rows.size());
    double worst = 0.0;
    for (std::size_t k = 0; k < a.rows.size(); ++k) {
        for (int i = 0; i < 3; ++i) worst = std::max(worst, std::abs(a.rows[k].euler(i) - b.rows[k].euler(i)));
        if (k < 750) {
            ASSERT_EQ(a.rows[k].euler, b.rows[k].euler) << k;  // identical until the kill
        }
    }
    EXPECT_LT(worst, std::ldexp(1.0, -12));
    EXPECT_GT(worst, 0.0);  // the kill is seen
}

TEST(DronecanSilRedundant, KeysAreRefusedWhereTheyCannotAct) {
    SilConfig c = dronecan();
    c.dronecanInterfaces = 2;
    EXPECT_NO_THROW(validate(c));
    c.faults.busKill = {2, 1.0};
    EXPECT_NO_THROW(validate(c));
    c.faults.busOff = {{1.0, 2.0}};  // the fsmc protocol's faults stay refused with DroneCAN
    EXPECT_THROW(validate(c), std::invalid_argument);
    SilConfig one = dronecan();
    one.faults.busKill = {1, 1.0};  // the only bus
    EXPECT_THROW(validate(one), std::invalid_argument);
    SilConfig fsmcTwo = defaultConfig();
    fsmcTwo.transport = Transport::Can;
    fsmcTwo.dronecanInterfaces = 2;
    try {
        validate(fsmcTwo);
        ADD_FAILURE() << "the fsmc protocol on two buses was accepted";
    } catch (const std::invalid_argument& e) {
        EXPECT_NE(std::string(e.what()).find("'dronecan.interfaces' 2 needs protocol \"dronecan\""), std::string::npos)
            << e.what();
    }
}


// ---- the simulated nodes (docs/dronecan.md, "The simulated nodes") ---------------------------------

namespace dc = fsmc::dronecan;
namespace hal = fsmc::hal;

/// The vehicle's nodes on a virtual bus with a tool node (ID 10, where the FC sits) that sends
/// what a test asks and keeps every transfer it receives.
struct Bench {
    struct Got {
        std::int64_t k;
        dc::TransferKind kind;
        std::uint16_t type;
        std::uint8_t source;
        std::vector<std::uint8_t> payload;
    };
    static constexpr std::array kToolTypes{
        dc::messageType<dc::NodeStatus>(),       dc::responseType<dc::GetNodeInfo>(),
        dc::messageType<dc::EscStatus>(),        dc::messageType<dc::GlobalTimeSync>(),
        dc::messageType<dc::AhrsSolution>(),
    };
    SilConfig cfg;
    hal::host::SimClock clock;
    hal::host::VirtualCanNetwork net{&clock};
    hal::host::VirtualCanPort* veh = net.attach();
    hal::host::VirtualCanPort* toolPort = net.attach();
    VehicleNode vehicle;
    dc::NodeIo<4, 64> tool;
    std::vector<Got> got;
    std::vector<std::pair<std::int64_t, hal::CanFrame>> wire;
    std::int64_t k = 0;
    explicit Bench(const SilConfig& c) : cfg(c), vehicle(cfg, *veh), tool(*toolPort, 10, kToolTypes) {
        net.setTap([this](const hal::CanFrame& f) { wire.emplace_back(k, f); });
    }
    [[nodiscard]] const DronecanVehicleIo& io() const { return static_cast<const DronecanVehicleIo&>(vehicle.io()); }
    /// One step; `send` runs before the vehicle takes its frames.
    template <class F>
    void step(F&& send) {
        clock.set(stepMicros(cfg, k));
        vehicle.publishSensors();
        send(k);
        (void)vehicle.poll();
        (void)tool.poll(stepMicros(cfg, k), [&](const dc::RxTransfer& t) {
            got.push_back({k, t.kind, t.dataTypeId, t.source, {t.payload.begin(), t.payload.end()}});
        });
        vehicle.step();
        ++k;
    }
    void step() {
        step([](std::int64_t) {});
    }
    template <class Msg>
    [[nodiscard]] std::vector<std::pair<Got, Msg>> messages(std::uint8_t source) const {
        std::vector<std::pair<Got, Msg>> out;
        for (const Got& g : got) {
            if (g.kind != dc::TransferKind::Message || g.type != Msg::kDataTypeId || g.source != source) continue;
            Msg m{};
            EXPECT_EQ(dc::decode(std::span<const std::uint8_t>(g.payload), m), dc::Error::None);
            out.emplace_back(g, m);
        }
        return out;
    }
};

SilConfig withMotors() {
    SilConfig c = dronecan();
    c.fc.actuators = fsmc::node::Actuators::Motors;
    c.noiseDbw.reset();
    c.motors.escTimeout = 0.0;  // the motor model's own timeout off: the ESC node's is the one tested
    return c;
}

TEST(DronecanSimNodes, TwoNodesEachWithItsNodeStatusAndIdentity) {
    SilConfig c = dronecan();
    c.duration = 3.0;
    Bench b(c);
    for (int i = 0; i < 1250; ++i) {
        b.step([&](std::int64_t k) {
            if (k == 100) {
                ASSERT_TRUE(b.tool.request<dc::GetNodeInfo>({}, 20, 24, stepMicros(c, k)));
                ASSERT_TRUE(b.tool.request<dc::GetNodeInfo>({}, 21, 24, stepMicros(c, k)));
            }
        });
    }
    for (std::uint8_t id : {std::uint8_t{20}, std::uint8_t{21}}) {
        const auto st = b.messages<dc::NodeStatus>(id);
        ASSERT_EQ(st.size(), 2u) << int(id);  // at 1 s and 2 s
        EXPECT_EQ(st[0].first.k, 500);
        EXPECT_EQ(st[1].first.k, 1000);
        EXPECT_EQ(st[1].second.uptime_sec, 2u);
        EXPECT_EQ(st[1].second.mode, dc::NodeStatus::kModeOperational);
    }
    std::map<std::uint8_t, dc::GetNodeInfo::Response> info;
    for (const auto& g : b.got) {
        if (g.kind != dc::TransferKind::Response || g.type != dc::GetNodeInfo::kDataTypeId) continue;
        dc::GetNodeInfo::Response r{};
        ASSERT_EQ(dc::decode(std::span<const std::uint8_t>(g.payload), r), dc::Error::None);
        EXPECT_EQ(g.k, 100);
        info[g.source] = r;
    }
    ASSERT_EQ(info.size(), 2u);
    EXPECT_EQ(dc::textView(info[20].name), "org.fsmc.sim.ahrs");
    EXPECT_EQ(dc::textView(info[21].name), "org.fsmc.sim.esc");
    EXPECT_EQ(info[20].hardware_version.unique_id, hostIdentity(20).uniqueId);
    EXPECT_EQ(info[21].hardware_version.unique_id, hostIdentity(21).uniqueId);
    EXPECT_NE(info[20].hardware_version.unique_id, info[21].hardware_version.unique_id);
    // Only the AHRS node sends ahrs.Solution, every tick.
    EXPECT_EQ(b.messages<dc::AhrsSolution>(20).size(), 1250u);
    EXPECT_EQ(b.messages<dc::AhrsSolution>(21).size(), 0u);
    const auto reports = b.io().nodeReports();
    ASSERT_EQ(reports.size(), 2u);
    EXPECT_EQ(reports[0].nodeInfo, 1u);
    EXPECT_EQ(reports[1].nodeInfo, 1u);
    EXPECT_EQ(reports[1].nodeStatus, 2u);
}

TEST(DronecanSimNodes, TheEscNodeBehavesAsApPeriph) {
    SilConfig c = withMotors();
    Bench b(c);
    const MotorModel& m = *b.vehicle.motors();
    using Cmd = std::array<std::int16_t, 4>;
    auto raw = [&](std::initializer_list<std::int16_t> v, std::int64_t k) {
        dc::EscRawCommand e{};
        for (std::int16_t x : v) ASSERT_TRUE(e.cmd.push_back(x));
        ASSERT_TRUE(b.tool.publish(e, 8, stepMicros(c, k)));
    };
    auto safety = [&](std::uint8_t s, std::int64_t k) {
        dc::IndicationSafetyState st{};
        st.status = s;
        ASSERT_TRUE(b.tool.publish(st, 16, stepMicros(c, k)));
    };
    // Safety on (no SafetyState yet): commands are taken and the outputs stay 0.
    for (int i = 0; i < 10; ++i) b.step([&](std::int64_t k) { raw({4000, 4000, 4000, 4000}, k); });
    EXPECT_EQ(m.activeCommand(), (Cmd{0, 0, 0, 0}));
    EXPECT_EQ(b.io().escCounters().gatedCommands, 10u);
    // SAFETY_OFF: the next command drives them.
    b.step([&](std::int64_t k) {
        safety(255, k);
        raw({4000, 4100, 4200, 4300}, k);
    });
    EXPECT_EQ(m.activeCommand(), (Cmd{4000, 4100, 4200, 4300}));
    // Negative values as 0, values beyond its four ESCs ignored.
    b.step([&](std::int64_t k) { raw({-100, 5000, 6000, 7000, 8000, 1}, k); });
    EXPECT_EQ(m.activeCommand(), (Cmd{0, 5000, 6000, 7000}));
    EXPECT_EQ(b.io().escCounters().clampedValues, 1u);
    EXPECT_EQ(b.io().escCounters().ignoredIndices, 2u);
    // A shorter command sets its first ESCs only.
    b.step([&](std::int64_t k) { raw({1000, 2000}, k); });
    EXPECT_EQ(m.activeCommand(), (Cmd{1000, 2000, 6000, 7000}));
    // The last command at step 12 (t = 24 ms): 200 ms later, step 112, the outputs go to 0.
    while (b.k < 112) b.step();
    EXPECT_EQ(m.activeCommand(), (Cmd{1000, 2000, 6000, 7000}));
    EXPECT_EQ(b.io().escCounters().commandTimeouts, 0u);
    b.step();
    EXPECT_EQ(m.activeCommand(), (Cmd{0, 0, 0, 0}));
    EXPECT_EQ(b.io().escCounters().commandTimeouts, 1u);
    // Commands again, then SAFETY_ON: off at once, and gated from then on.
    b.step([&](std::int64_t k) { raw({3000, 3000, 3000, 3000}, k); });
    EXPECT_EQ(m.activeCommand(), (Cmd{3000, 3000, 3000, 3000}));
    b.step([&](std::int64_t k) { safety(0, k); });
    EXPECT_EQ(m.activeCommand(), (Cmd{0, 0, 0, 0}));
    b.step([&](std::int64_t k) { raw({3000, 3000, 3000, 3000}, k); });
    EXPECT_EQ(m.activeCommand(), (Cmd{0, 0, 0, 0}));
    EXPECT_EQ(b.io().escCounters().gatedCommands, 11u);
    EXPECT_EQ(b.io().escCounters().safetyStates, 2u);
    EXPECT_EQ(b.io().escCounters().safetyOffSeen, 1u);
    // ArmingStatus is noted only (AP_Periph's soft-armed flag): the outputs follow the safety.
    b.step([&](std::int64_t k) {
        dc::SafetyArmingStatus a{};
        a.status = 255;
        ASSERT_TRUE(b.tool.publish(a, 16, stepMicros(c, k)));
        raw({3000, 3000, 3000, 3000}, k);
    });
    EXPECT_EQ(m.activeCommand(), (Cmd{0, 0, 0, 0}));
    EXPECT_EQ(b.io().escCounters().armingStatuses, 1u);
}

TEST(DronecanSimNodes, ArrayCommandInBothModes) {
    SilConfig c = dronecan();
    Bench b(c);
    dc::ActuatorArrayCommand a{};
    // FORCE on the configured IDs 0, 1, 2 in N m; UNITLESS on IDs 1, 2, 3 as shares of the limit.
    (void)a.commands.push_back({0, dc::ActuatorCommand::kCommandTypeForce, 0.5f});
    b.step([&](std::int64_t k) { ASSERT_TRUE(b.tool.publish(a, 8, stepMicros(c, k))); });
    EXPECT_DOUBLE_EQ(b.vehicle.rows().back().cmd(0), 0.5);
    a.commands.size = 0;
    (void)a.commands.push_back({1, dc::ActuatorCommand::kCommandTypeUnitless, 0.5f});
    (void)a.commands.push_back({3, dc::ActuatorCommand::kCommandTypeUnitless, -2.0f});  // clamped to -1
    b.step([&](std::int64_t k) { ASSERT_TRUE(b.tool.publish(a, 8, stepMicros(c, k))); });
    const auto lim = fsmc::node::momentLimitsInForce(c.fc);
    EXPECT_DOUBLE_EQ(b.vehicle.rows().back().cmd(0), 0.5 * lim[0]);
    EXPECT_DOUBLE_EQ(b.vehicle.rows().back().cmd(2), -lim[2]);
    EXPECT_EQ(b.io().escCounters().unitlessCommands, 2u);
    // The FC's own UNITLESS stream (dronecan.array_mode unitless) flies as the FORCE one.
    SilConfig u = dronecan();
    u.fc.dronecan.arrayMode = fsmc::node::ArrayMode::Unitless;
    const SilResult ru = runSil(u);
    EXPECT_TRUE(computeMetrics(ru.rows).allSettledBy6s);
    EXPECT_EQ(ru.vehicle.commandsApplied, 5000u);
    EXPECT_EQ(ru.escNode->unitlessCommands, 5000u * 3u);
}

TEST(DronecanSimNodes, EscStatusPerEscFromTheMotorModel) {
    SilConfig c = withMotors();
    c.vehicleDronecan.escWaitSafety = false;
    Bench b(c);
    for (int i = 0; i < 500; ++i) b.step();  // 1 s, no command: the motors hold their hover thrust
    const auto st = b.messages<dc::EscStatus>(21);
    ASSERT_EQ(st.size(), 100u);  // 25 Hz x 4 ESCs: every 20 ticks from tick 0
    EXPECT_EQ(st[0].first.k, 0);
    EXPECT_EQ(st[99].first.k, 480);
    const MotorModel& m = *b.vehicle.motors();
    const auto& mix = c.fc.mixer;
    double power = 0;  // electrical, all four
    std::array<double, 4> loss{};
    for (std::size_t i = 0; i < 4; ++i) {
        const double w = std::sqrt(m.thrust()[i] / mix.thrustCoefficient);
        const double shaft = mix.torqueCoefficient * w * w * w;
        power += shaft / 0.7;
        loss[i] = shaft / 0.7 - shaft;
    }
    const double v = 0.5 * (14.8 + std::sqrt(14.8 * 14.8 - 4 * 0.05 * power));
    for (std::size_t i = 0; i < 4; ++i) {
        const dc::EscStatus& s = st[96 + i].second;
        EXPECT_EQ(s.esc_index, i);
        const double w = std::sqrt(m.thrust()[i] / mix.thrustCoefficient);
        EXPECT_EQ(s.rpm, std::lround(w * 60 / (2 * M_PI))) << i;
        EXPECT_NEAR(s.voltage, v, 0.008);  // float16 at 14 V: steps of 1/128
        EXPECT_NEAR(s.current, mix.torqueCoefficient * w * w * w / 0.7 / v, 0.001);
        // 480 steps (0.96 s) of the loss towards 2 K/W above 25 degC, time constant 60 s; float16
        // at 298 K: steps of 1/4 K.
        EXPECT_NEAR(s.temperature, 298.15 + 2.0 * loss[i] * -std::expm1(-0.96 / 60.0), 0.125) << i;
        EXPECT_GT(s.temperature, 298.15);
        EXPECT_EQ(s.power_rating_pct, std::lround(100.0 * m.activeCommand()[i] / 8191.0));
        EXPECT_EQ(s.error_count, 0u);
    }
    // The default airframe's hover: 1 kg on four rotors, about 4,730 rpm, 14.415 V, 1.9 A and
    // 8.3 W of loss each.
    EXPECT_NEAR(st[96].second.rpm, 4730, 30);
    EXPECT_NEAR(v, 14.415, 0.001);
    EXPECT_NEAR(st[96].second.current, 1.93, 0.02);
    EXPECT_NEAR(loss[0], 8.3, 0.1);
    // The rows carry what was sent, held between the sends.
    const auto& row = b.vehicle.rows().back();
    ASSERT_TRUE(row.hasEsc);
    EXPECT_EQ(row.esc[2][0], static_cast<double>(st[98].second.rpm));
    EXPECT_EQ(row.esc[2][1], static_cast<double>(st[98].second.voltage));
}

TEST(DronecanSimNodes, TimeMasterSendsThePreviousTransmissionTime) {
    SilConfig c = dronecan();
    c.vehicleDronecan.timeMasterNodeId = 30;
    c.vehicleDronecan.timeMasterOffsetUs = 5'000'000;
    Bench b(c);
    for (int i = 0; i < 1501; ++i) b.step();
    const auto ts = b.messages<dc::GlobalTimeSync>(30);
    ASSERT_EQ(ts.size(), 4u);  // at 0, 1, 2, 3 s
    EXPECT_EQ(ts[0].first.k, 0);
    EXPECT_EQ(ts[3].first.k, 1500);
    EXPECT_EQ(ts[0].second.previous_transmission_timestamp_usec, 0u);  // the first
    EXPECT_EQ(ts[1].second.previous_transmission_timestamp_usec, 5'000'000u);
    EXPECT_EQ(ts[2].second.previous_transmission_timestamp_usec, 6'000'000u);
    EXPECT_EQ(ts[3].second.previous_transmission_timestamp_usec, 7'000'000u);
    EXPECT_EQ(b.messages<dc::NodeStatus>(30).size(), 3u);
    // Priority 1 (high, below the highest): the identifier's top five bits.
    for (const auto& [k, f] : b.wire) {
        if (dc::parseId(f.id).dataTypeId == dc::GlobalTimeSync::kDataTypeId) { EXPECT_EQ(f.id >> 24, 1u); }
    }
}

TEST(DronecanSimNodes, AnonymousStartUntilAllocated) {
    SilConfig c = dronecan();
    c.vehicleDronecan.dynamicIds = true;
    c.duration = 6.0;
    Bench b(c);
    // The allocator: h-net's DnaServer on a node of its own (ID 10, where the FC will host it).
    static constexpr std::array kAlloc{dc::messageType<dc::DynamicNodeIdAllocation>(), dc::messageType<dc::NodeStatus>()};
    auto* allocPort = b.net.attach();
    dc::NodeIo<4, 64> allocIo(*allocPort, 10, kAlloc);
    dc::RamDnaStorage<8> storage;
    dc::DnaServer<8> server(10, storage);
    std::map<std::uint8_t, std::int64_t> allocatedAt;
    for (int i = 0; i < 2500; ++i) {
        b.step([&](std::int64_t k) {
            const std::uint64_t now = stepMicros(c, k);
            (void)allocIo.poll(now, [&](const dc::RxTransfer& t) { (void)server.handle(t, now); });
            server.poll(allocIo, now);
        });
        for (const SimNodeReport& r : b.io().nodeReports()) {
            if (r.nodeId != 0 && allocatedAt.count(r.nodeId) == 0) allocatedAt[r.nodeId] = b.k - 1;
        }
    }
    const auto reports = b.io().nodeReports();
    ASSERT_EQ(reports.size(), 2u);
    for (const SimNodeReport& r : reports) {
        EXPECT_TRUE(r.dynamic);
        EXPECT_EQ(r.nodeId, r.preferredId) << r.name;  // the preferred ID was free
        ASSERT_TRUE(r.allocatedAtS) << r.name;
        EXPECT_GE(r.requests, 3u) << r.name;  // a first stage and two follow-ups at least
        const std::int64_t kAlloc = allocatedAt.at(r.preferredId);
        EXPECT_DOUBLE_EQ(*r.allocatedAtS, static_cast<double>(kAlloc) * 0.002) << r.name;
        // Nothing from the node's ID before its allocation, then its NodeStatus 1 s after it.
        for (const auto& [k, f] : b.wire) {
            if (dc::parseId(f.id).source == r.preferredId) { EXPECT_GT(k, kAlloc) << r.name; }
        }
        const auto st = b.messages<dc::NodeStatus>(r.preferredId);
        ASSERT_FALSE(st.empty()) << r.name;
        EXPECT_EQ(st[0].first.k, kAlloc + 500) << r.name;  // due 1 s after the allocation's step
    }
    // The AHRS's first ahrs.Solution comes the step after its allocation (the step's publish).
    const auto sol = b.messages<dc::AhrsSolution>(20);
    ASSERT_FALSE(sol.empty());
    EXPECT_EQ(sol[0].first.k, allocatedAt.at(20) + 1);
    // A first stage and its two follow-ups each; the times are the clients' seeded request timers
    // (the server answers in the step of each request): docs/dronecan.md's figures.
    EXPECT_EQ(reports[0].requests, 3u);
    EXPECT_EQ(reports[1].requests, 3u);
    EXPECT_DOUBLE_EQ(*reports[0].allocatedAtS, 1.824);
    EXPECT_DOUBLE_EQ(*reports[1].allocatedAtS, 0.846);
    // The same in a run, against the FC's allocator: the pre-flight ends the period after the AHRS
    // node's allocation, the flight (and its rows) from there, as with static IDs.
    SilConfig run = dronecan();
    run.vehicleDronecan.dynamicIds = true;
    const SilResult r = runSil(run);
    ASSERT_EQ(r.dronecanNodes.size(), 2u);
    EXPECT_EQ(r.dronecanNodes[0].nodeId, 20u);
    EXPECT_EQ(r.dronecanNodes[1].nodeId, 21u);
    EXPECT_DOUBLE_EQ(*r.dronecanNodes[0].allocatedAtS, 1.824);
    EXPECT_DOUBLE_EQ(*r.dronecanNodes[1].allocatedAtS, 0.846);
    EXPECT_DOUBLE_EQ(r.flightStartS, 1.826);
    const SilResult fixed = runSil(dronecan());
    ASSERT_EQ(r.rows.size(), fixed.rows.size());
    EXPECT_EQ(r.rows.back().euler, fixed.rows.back().euler);  // the same flight
    EXPECT_EQ(r.loopStatus.sensorMisses, 0u);
    // Without an allocator the run says so, one line.
    run.fc.dronecan.allocator = false;
    try {
        (void)runSil(run);
        ADD_FAILURE() << "no error";
    } catch (const std::runtime_error& e) {
        EXPECT_NE(std::string(e.what()).find("no node ID within 10 s"), std::string::npos) << e.what();
    }
}

TEST(DronecanSimNodes, ThePreflightHearsTheSafetyState) {
    SilConfig c = withMotors();
    c.vehicleDronecan.dynamicIds = true;
    Bench b(c);
    auto& io = static_cast<DronecanVehicleIo&>(b.vehicle.io());
    EXPECT_FALSE(io.escSafetyOff());
    EXPECT_FALSE(io.ahrsReady());
    dc::IndicationSafetyState st{};
    st.status = 255;
    ASSERT_TRUE(b.tool.publish(st, 16, 1000));
    io.preflight(2000);
    EXPECT_TRUE(io.escSafetyOff());
    EXPECT_EQ(io.escCounters().safetyOffSeen, 1u);
    // Anonymous until allocated: the first poll only starts the request timer (rule A), and none
    // of the nodes' frames went out.
    EXPECT_EQ(b.wire.size(), 1u);  // the tool's SafetyState
}

TEST(DronecanSimNodes, NodeSilence) {
    SilConfig c = dronecan();
    c.faults.nodeSilence = {SilentNode::Ahrs, 2.0, 0.5};
    const SilResult r = runSil(c);
    // 250 ahrs.Solution (ticks 1000 ... 1249) and the NodeStatus of 2 s not sent.
    ASSERT_EQ(r.dronecanNodes.size(), 2u);
    EXPECT_EQ(r.dronecanNodes[0].silenced, 251u);
    EXPECT_EQ(r.dronecanNodes[1].silenced, 0u);
    // The FC flies the last sample 3 ticks (sensor_timeout_ticks), then 247 ticks without one.
    EXPECT_EQ(r.loopStatus.sensorMisses, 247u);
    const SilResult clean = runSil(dronecan());
    // What was not sent, less the FC's LogMessages on the sensor timeout appearing and clearing (10 frames).
    EXPECT_EQ(clean.framesOnWire - r.framesOnWire, 250u * 5u + 1u - 10u);

    SilConfig m = withMotors();
    m.vehicleDronecan.escWaitSafety = false;
    m.faults.nodeSilence = {SilentNode::Esc, 2.0, 0.5};
    const SilResult e = runSil(m);
    // 13 periods of esc.Status (ticks 1000, 1020, ..., 1240) x 4 and the NodeStatus of 2 s; the
    // ESC node still takes the commands.
    EXPECT_EQ(e.dronecanNodes[1].silenced, 13u * 4u + 1u);
    EXPECT_EQ(e.escNode->escStatusSent, 250u * 4u - 52u);
    EXPECT_EQ(e.vehicle.commandsApplied, 5000u);
    // Refused with the fsmc protocol.
    SilConfig f = defaultConfig();
    f.transport = Transport::Can;
    f.faults.nodeSilence = {SilentNode::Ahrs, 1.0, 1.0};
    EXPECT_THROW(validate(f), std::invalid_argument);
}

TEST(DronecanSimNodes, TrajectoryCsvHasTheEscColumns) {
    SilConfig c = withMotors();
    c.vehicleDronecan.escWaitSafety = false;
    c.duration = 0.1;
    const SilResult r = runSil(c);
    const auto dir = std::filesystem::temp_directory_path() / "fsmc-test-esc-columns";
    writeRunOutputs(dir, c, r);
    std::ifstream f(dir / "trajectory.csv");
    std::string header, first;
    std::getline(f, header);
    std::getline(f, first);
    EXPECT_NE(header.find(",d3,esc0_rpm,esc0_voltage,esc0_current,esc0_temperature,esc1_rpm,"), std::string::npos);
    EXPECT_EQ(header.substr(header.size() - 16), "esc3_temperature");
    EXPECT_EQ(std::count(header.begin(), header.end(), ','), 27 + 16);
    std::stringstream row(first);
    std::string cell;
    for (int i = 0; i < 29; ++i) std::getline(row, cell, ',');
    EXPECT_EQ(std::stod(cell), r.rows[0].esc[0][0]);  // esc0_rpm of the first row
    std::ifstream sj(dir / "summary.json");
    const std::string summary((std::istreambuf_iterator<char>(sj)), std::istreambuf_iterator<char>());
    EXPECT_NE(summary.find("\"dronecan_nodes\""), std::string::npos);
    EXPECT_NE(summary.find("\"org.fsmc.sim.esc\""), std::string::npos);
    std::filesystem::remove_all(dir);
}

TEST(DronecanSimNodes, DistinctIdsAndRatesAreRequired) {
    SilConfig c = dronecan();
    c.vehicleDronecan.escNodeId = c.vehicleDronecan.nodeId;
    EXPECT_THROW(validate(c), std::invalid_argument);
    c = dronecan();
    c.vehicleDronecan.timeMasterNodeId = c.fc.dronecan.nodeId;
    EXPECT_THROW(validate(c), std::invalid_argument);
    c = dronecan();
    c.vehicleDronecan.escStatusHz = 501;
    EXPECT_THROW(validate(c), std::invalid_argument);
    c = dronecan();
    c.vehicleDronecan.dynamicIds = true;
    c.vehicleDronecan.escNodeId = 126;
    EXPECT_THROW(validate(c), std::invalid_argument);
}

}  // namespace
