// The paper's scenario in DroneCAN mode in one process: the FC as DroneCAN node, the vehicle as
// AHRS and ESC node, every frame on the in-process bus; the bus-load rule; the motors.
#include "fsmc/sim/dronecan_load.hpp"
#include "fsmc/sim/metrics.hpp"
#include "fsmc/sim/run_record.hpp"
#include "fsmc/sim/sil_runner.hpp"

#include "fsmc/sim/config_fields.hpp"

#include <gtest/gtest.h>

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
        // two nodes' NodeStatus once a second (the FC's at 1 ... 10 s, the vehicle's at 1 ... 9 s).
        EXPECT_EQ(r.framesOnWire, 5000u * 7u + 10u + 9u);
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
        c.motors.tau = tau;
        const SilResult r = runSil(c);
        EXPECT_TRUE(computeMetrics(r.rows).allSettledBy6s) << tau;
        // Every tick an esc.RawCommand (one frame), the ArrayCommand report at 100 Hz (2 frames).
        EXPECT_EQ(r.framesOnWire, 5000u * (5u + 1u) + 1000u * 2u + 10u + 9u) << tau;
        EXPECT_EQ(r.vehicle.commandsApplied, 5000u);
    }
    // At 0.11 s the roll no longer holds its band by 6 s (settles at 8.39 s; docs/dronecan.md).
    // 0.1 s is at the edge: it failed before the law's minimal forms and holds after them.
    SilConfig slow = dronecan();
    slow.fc.actuators = fsmc::node::Actuators::Motors;
    slow.motors.tau = 0.11;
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

}  // namespace
