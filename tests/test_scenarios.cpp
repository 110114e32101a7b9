// Scenarios beyond the paper's single step: the setpoint schedule (config.json `setpoints`) over
// every transport, the per-step metrics (summary.json `segments`), and what each manoeuvre must
// show for the three laws: a heading change across +-pi the short way, an initial spin recovered,
// a pitch target near the limit held.
#include "fsmc/sim/config_fields.hpp"
#include "fsmc/sim/metrics.hpp"
#include "fsmc/sim/sil_config.hpp"
#include "fsmc/sim/sil_runner.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

namespace {

using namespace fsmc::sim;
using fsmc::control::ControllerKind;

SilConfig scheduled(Transport transport, Protocol protocol = Protocol::Fsmc) {
    SilConfig c = defaultConfig();
    c.transport = transport;
    c.protocol = protocol;
    if (protocol == Protocol::Dronecan) c.fc.controller.dt = 0.002;
    c.duration = 7.0;
    c.setpoints = {TimedTarget{3.0, {-0.2, 0.1, 0.5}}};
    return c;
}

// The FC flies the new target from the tick at t = 3 s on, whichever way it arrives (set in the
// law, a SETPOINT frame, an fsmc.AttitudeTarget transfer), and the rows before it are the
// unscheduled run's bit for bit.
TEST(Setpoints, EveryTransportRetargetsAtTheScheduledTick) {
    for (const auto& [transport, protocol] : {std::pair{Transport::Hal, Protocol::Fsmc}, std::pair{Transport::Can, Protocol::Fsmc},
                                              std::pair{Transport::Can, Protocol::Dronecan}}) {
        SCOPED_TRACE(std::string(nameOf(transport)) + "/" + std::string(nameOf(protocol)));
        const SilConfig c = scheduled(transport, protocol);
        SilConfig plain = c;
        plain.setpoints.clear();
        const SilResult r = runSil(c);
        const SilResult p = runSil(plain);
        ASSERT_EQ(r.rows.size(), p.rows.size());
        const std::size_t at = static_cast<std::size_t>(std::llround(3.0 / c.dt()));
        for (std::size_t k = 0; k < at; ++k) {
            ASSERT_EQ(r.rows[k].euler, p.rows[k].euler) << k;
            ASSERT_EQ(r.rows[k].ref, p.rows[k].ref) << k;
        }
        EXPECT_NEAR(r.rows[at].ref(2), 0.5, 1e-7);  // DroneCAN's float32 target
        EXPECT_NE(r.rows[at + 1].cmd, p.rows[at + 1].cmd);
        const auto segs = segmentMetrics(r.rows);
        ASSERT_EQ(segs.size(), 2u);
        EXPECT_NEAR(segs[1].t0, 3.0, 1e-9);
        EXPECT_NEAR(segs[1].axes[2].step, 0.5 - 1.2, 1e-7);
        for (const SegmentAxisMetrics& ax : segs[1].axes) {
            ASSERT_TRUE(ax.settlingTime.has_value());
            EXPECT_LT(*ax.settlingTime, 4.0);
        }
        // The run's own metrics follow the last target.
        EXPECT_NEAR(computeMetrics(r.rows).axes[0].target, -0.2, 1e-7);
    }
}

TrajectoryRow row(double t, double phi, double ref) {
    TrajectoryRow r;
    for (Eigen::Vector3d* v : {&r.rates, &r.s, &r.sdot, &r.eta, &r.cmd, &r.applied, &r.d}) v->setZero();
    r.t = t;
    r.euler = Eigen::Vector3d(phi, 0.0, 0.0);
    r.ref = Eigen::Vector3d(ref, 0.0, 0.0);
    return r;
}

TEST(Segments, StepSettlingAndOvershootPerSegment) {
    // Segment 1 (ref 1 from an initial 0): band 0.02, last outside at t = 2. Segment 2 (ref 0.5):
    // step -0.5, band 0.01; the angle dips to 0.45 (overshoot 0.1) and never re-enters.
    const std::vector<TrajectoryRow> rows{row(0, 0.0, 1), row(1, 1.1, 1), row(2, 0.97, 1), row(3, 1.01, 1),
                                          row(4, 0.8, 0.5), row(5, 0.45, 0.5), row(6, 0.52, 0.5)};
    const auto s = segmentMetrics(rows);
    ASSERT_EQ(s.size(), 2u);
    EXPECT_EQ(s[0].t0, 0.0);
    EXPECT_EQ(s[0].t1, 4.0);
    EXPECT_EQ(s[0].axes[0].step, 1.0);
    EXPECT_EQ(s[0].axes[0].band, 0.02);
    EXPECT_EQ(*s[0].axes[0].settlingTime, 3.0);
    EXPECT_NEAR(*s[0].axes[0].overshoot, 0.1, 1e-12);
    EXPECT_EQ(s[0].axes[0].peakError, 1.0);
    EXPECT_EQ(s[1].t0, 4.0);
    EXPECT_EQ(s[1].t1, 7.0);  // the last row + dt
    EXPECT_EQ(s[1].axes[0].step, -0.5);
    EXPECT_FALSE(s[1].axes[0].settlingTime.has_value());
    EXPECT_NEAR(*s[1].axes[0].overshoot, 0.1, 1e-12);
    // An axis that did not step: band 1e-3, no overshoot, settled from the segment's start.
    EXPECT_FALSE(s[1].axes[1].overshoot.has_value());
    EXPECT_EQ(*s[1].axes[1].settlingTime, 0.0);
    // The frame-free view per segment (roll only here: the tilt is |phi - phi0|, no yaw): its band is
    // 2 % of the error at the step; its settling counts from the step.
    EXPECT_NEAR(s[0].tilt.initial, 1.0, 1e-12);
    EXPECT_NEAR(s[0].tilt.band, 0.02, 1e-12);
    EXPECT_NEAR(*s[0].tilt.settlingTime, 3.0, 1e-12);
    EXPECT_NEAR(s[1].tilt.initial, 0.3, 1e-12);
    EXPECT_FALSE(s[1].tilt.settlingTime.has_value());
    EXPECT_EQ(*s[1].yaw.settlingTime, 0.0);
    EXPECT_NEAR(s[1].yaw.band, 1e-3, 1e-15);
}

TEST(Segments, HeadingStepsTheShortWayAcrossPi) {
    TrajectoryRow a = row(0, 0, 0), b = row(1, 0, 0);
    a.euler(2) = 3.0;
    a.ref(2) = -3.0;
    b.euler(2) = 3.0 + 0.3;  // past -3.0 (= 3.2832) by 0.017
    b.ref(2) = -3.0;
    const auto s = segmentMetrics({a, b});
    ASSERT_EQ(s.size(), 1u);
    EXPECT_NEAR(s[0].axes[2].step, 2 * M_PI - 6.0, 1e-12);
    EXPECT_NEAR(*s[0].axes[2].overshoot, (0.3 - (2 * M_PI - 6.0)) / (2 * M_PI - 6.0), 1e-9);
}

SilConfig manoeuvre(ControllerKind kind) {
    SilConfig c = defaultConfig();
    c.controller().kind = kind;
    c.noiseDbw.reset();
    return c;
}

// From psi = 3.0 to -3.0 rad every law turns the 0.283 rad through +-pi, not 6 rad back: the
// heading never leaves [3.0, 3.0 + 0.283 (1 + 60 %)] unwrapped, and settles.
TEST(Manoeuvres, HeadingAcrossPiTakesTheShortWay) {
    for (const ControllerKind kind : {ControllerKind::Fsmc, ControllerKind::Smc, ControllerKind::Pid}) {
        SCOPED_TRACE(std::string(nameOf(kind)));
        SilConfig c = manoeuvre(kind);
        c.plant.initialAttitude = {0.0, 0.0, 3.0};
        c.fc.controller.target = {0.0, 0.0, -3.0};
        const SilResult r = runSil(c);
        double lo = 1e9, hi = -1e9;
        for (const TrajectoryRow& row : r.rows) {
            lo = std::min(lo, row.euler(2));
            hi = std::max(hi, row.euler(2));
        }
        EXPECT_GE(lo, 3.0 - 1e-6);
        EXPECT_LE(hi, 3.0 + 1.6 * (2 * M_PI - 6.0));
        const auto s = segmentMetrics(r.rows);
        ASSERT_EQ(s.size(), 1u);
        ASSERT_TRUE(s[0].axes[2].settlingTime.has_value());
        EXPECT_LT(*s[0].axes[2].settlingTime, 10.0);
    }
}

// 2 rad/s on every axis at t = 0: each law stops the spin and brings the attitude back to level
// within 1e-3 rad. The FSMC in 1.94 s (measured), the SMC in 4.25 s; the PID's yaw does not return
// within 10 s (its weak yaw loop, README), so only its roll and pitch are held to it.
TEST(Manoeuvres, InitialSpinIsRecovered) {
    for (const auto& [kind, within] : {std::pair{ControllerKind::Fsmc, 2.5}, std::pair{ControllerKind::Smc, 5.0},
                                       std::pair{ControllerKind::Pid, 3.5}}) {
        SCOPED_TRACE(std::string(nameOf(kind)));
        SilConfig c = manoeuvre(kind);
        c.plant.initialRates = {2.0, 2.0, 2.0};
        c.fc.controller.target = {0.0, 0.0, 0.0};
        const auto s = segmentMetrics(runSil(c).rows);
        ASSERT_EQ(s.size(), 1u);
        for (std::size_t a = 0; a < (kind == ControllerKind::Pid ? 2u : 3u); ++a) {
            ASSERT_TRUE(s[0].axes[a].settlingTime.has_value()) << a;
            EXPECT_LT(*s[0].axes[a].settlingTime, within) << a;
            EXPECT_GT(s[0].axes[a].peakError, 0.05) << a;  // it did spin
        }
    }
}

// One actuator authority for every law, in one place: with actuators "airframe" the loop holds the
// FSMC, the SMC and the PID alike to what the rotors give at hover (1.7336, 1.7336, 0.15691 N m),
// counts each clamped tick, and the commands the vehicle gets never exceed it. The initial spin
// asks every law for more than that.
TEST(Manoeuvres, EveryLawIsHeldToTheAirframesLimitsByTheLoop) {
    for (const ControllerKind kind : {ControllerKind::Fsmc, ControllerKind::Smc, ControllerKind::Pid}) {
        SCOPED_TRACE(std::string(nameOf(kind)));
        SilConfig c = manoeuvre(kind);
        c.fc.actuators = fsmc::node::Actuators::Airframe;
        c.controller().etaConst = {20.0, 20.0, 20.0};  // the SMC as tuned: it too must ask for more
        c.plant.initialRates = {4.0, 4.0, 4.0};
        c.fc.controller.target = {0.0, 0.0, 0.0};
        const SilResult r = runSil(c);
        const auto limit = fsmc::node::momentLimitsInForce(c.fc);
        std::array<std::uint64_t, 3> atLimit{};
        for (const TrajectoryRow& row : r.rows) {
            for (Eigen::Index a = 0; a < 3; ++a) {
                const auto i = static_cast<std::size_t>(a);
                ASSERT_LE(std::abs(row.cmd(a)), limit[i] + 1e-4) << a;
                if (std::abs(row.cmd(a)) > limit[i] - 1e-4) ++atLimit[i];
            }
        }
        EXPECT_GT(r.loopStatus.saturatedAxis[2], 10u);  // yaw's 0.157 N m is the tight one
        for (std::size_t a = 0; a < 3; ++a) EXPECT_LE(r.loopStatus.saturatedAxis[a], atLimit[a]) << a;
    }
}

// Pitch 1.3 rad (74.5 deg, the limit 80 deg) with the paper's bank and heading: sec(theta) is 3.7,
// the coupling of the Euler rates strongest. The FSMC settles all three axes, no tick pitch-limited.
TEST(Manoeuvres, PitchNearTheLimitIsHeld) {
    SilConfig c = manoeuvre(ControllerKind::Fsmc);
    c.fc.controller.target = {0.3, 1.3, 1.2};
    const SilResult r = runSil(c);
    EXPECT_EQ(r.loopStatus.pitchLimitedTicks, 0u);
    const RunMetrics m = computeMetrics(r.rows);
    for (const AxisMetrics& ax : m.axes) {
        ASSERT_TRUE(ax.settlingTime.has_value());
        EXPECT_LT(*ax.settlingTime, 6.0);
    }
}

}  // namespace
