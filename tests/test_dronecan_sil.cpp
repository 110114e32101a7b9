// The paper's scenario in DroneCAN mode in one process: the FC as DroneCAN node, the vehicle as
// AHRS and ESC node, every frame on the in-process bus; the bus-load rule; the motors.
#include "fsmc/sim/dronecan_load.hpp"
#include "fsmc/sim/metrics.hpp"
#include "fsmc/sim/run_record.hpp"
#include "fsmc/sim/sil_runner.hpp"

#include "fsmc/sim/config_fields.hpp"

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
        // 5,000 ticks: an ahrs.Solution (5 frames) and an ArrayCommand (2 frames) each, and the
        // three nodes' NodeStatus once a second (the FC's at 1 ... 10 s, the AHRS and ESC nodes' at 1 ... 9 s).
        EXPECT_EQ(r.framesOnWire, 5000u * 7u + 10u + 9u + 9u);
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
        EXPECT_EQ(r.framesOnWire, 5000u * (5u + 1u) + 1000u * 2u + 10u + 9u + 9u + 250u * 12u) << tau;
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
    EXPECT_NEAR(dronecanBusLoad(m), 0.57438, 1e-12);  // 57.4 %
    EXPECT_NEAR(dronecanBusLoad(c), 0.57938, 1e-12);  // 57.9 %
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
    // 1,500 ticks: 1,500 ahrs.Solution (5 frames) + the vehicle's 2 NodeStatus on each bus; the FC's
    // 1,500 ArrayCommand (2 frames) + 3 NodeStatus on each.
    EXPECT_EQ(i1.framesOnWire, a.framesOnWire);
    EXPECT_EQ(i2.framesOnWire, a.framesOnWire);
    EXPECT_EQ(i1.fcReceived, 7504u);  // and the ESC node's 2 NodeStatus
    EXPECT_EQ(i2.fcReceived, 7504u);
    EXPECT_EQ(i1.fcDuplicates, 0u);
    EXPECT_EQ(i2.fcDuplicates, 7500u);  // the copies of ahrs.Solution (NodeStatus is no type the FC takes)
    EXPECT_EQ(i1.fcSent, 3003u);
    EXPECT_EQ(i2.vehicleDuplicates, 3000u);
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
    EXPECT_EQ(i1.fcSent, 750u * 2u + 1u);  // ticks 0 ... 749 and NodeStatus at 1 s: none after the kill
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

}  // namespace
