// The simulated motors (sim_host/core/include/fsmc/sim/motor_model.hpp): the exact first-order lag,
// the ESC timeout, the limits and the thrust curve, and the moments they produce.
#include "fsmc/sim/motor_model.hpp"
#include "fsmc/sim/metrics.hpp"
#include "fsmc/sim/sil_runner.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace {

using fsmc::control::kEscRawMax;
using fsmc::control::MixerConfig;
using fsmc::sim::MotorModel;
using fsmc::sim::MotorModelConfig;
using Raw = std::array<std::int16_t, 4>;

constexpr Raw kFull{kEscRawMax, kEscRawMax, kEscRawMax, kEscRawMax};

TEST(MotorModel, StepResponseAtTauIsOneMinusInverseE) {
    MotorModelConfig c{};
    c.tau = 0.02;
    c.escTimeout = 0;  // never
    for (int steps : {1, 7, 20, 1000}) {
        MotorModel m(c);
        m.command(kFull);
        const double dt = c.tau / steps;
        for (int k = 0; k < steps; ++k) m.step(dt);
        for (double f : m.thrust()) EXPECT_NEAR(f / c.mixer.maxThrust, 1.0 - std::exp(-1.0), 1e-9) << steps;
        // And on to 3 tau.
        for (int k = 0; k < 2 * steps; ++k) m.step(dt);
        EXPECT_NEAR(m.thrust()[0] / c.mixer.maxThrust, 1.0 - std::exp(-3.0), 1e-9) << steps;
    }
}

TEST(MotorModel, MeanThrustIsTheIntegralOverTheStep) {
    MotorModelConfig c{};
    c.tau = 0.02;
    MotorModel m(c), fine(c);
    m.command(kFull);
    fine.command(kFull);
    const double dt = 0.005;
    for (int k = 0; k < 10; ++k) {
        m.step(dt);
        double sum = 0;  // the midpoint rule on 2000 substeps
        for (int j = 0; j < 2000; ++j) {
            fine.step(dt / 4000);
            sum += fine.thrust()[0];
            fine.step(dt / 4000);
        }
        EXPECT_NEAR(m.meanThrust()[0], sum / 2000, 1e-8) << k;  // the midpoint rule errs by h^2 f'' / 24 ~ 4e-9
    }
    // Exactly: a step from 0 to F over dt = tau has the mean F / e.
    MotorModel one(c);
    one.command(kFull);
    one.step(c.tau);
    EXPECT_NEAR(one.meanThrust()[0], c.mixer.maxThrust * std::exp(-1.0), 1e-12);
    // No lag: the mean is the target.
    c.tau = 0;
    MotorModel none(c);
    none.command(kFull);
    none.step(0.001);
    EXPECT_DOUBLE_EQ(none.meanThrust()[2], c.mixer.maxThrust);
}

TEST(MotorModel, SettleStartsInSteadyState) {
    MotorModelConfig c{};
    MotorModel m(c);
    m.settle(Raw{4000, 4100, 4200, 4300});
    EXPECT_DOUBLE_EQ(m.thrust()[3], m.targetThrust(4300));
    m.step(0.001);
    EXPECT_NEAR(m.thrust()[3], m.targetThrust(4300), 1e-12);
    EXPECT_NEAR(m.meanThrust()[0], m.targetThrust(4000), 1e-12);
}

TEST(MotorModel, ZeroTauIsInstantaneous) {
    MotorModelConfig c{};
    c.tau = 0;
    MotorModel m(c);
    m.command(Raw{4096, 0, kEscRawMax, 100});
    m.step(0.001);
    for (std::size_t i = 0; i < 4; ++i) EXPECT_DOUBLE_EQ(m.thrust()[i], m.targetThrust(m.activeCommand()[i]));
    EXPECT_DOUBLE_EQ(m.thrust()[2], c.mixer.maxThrust);
    EXPECT_DOUBLE_EQ(m.thrust()[1], 0.0);
}

TEST(MotorModel, ThrustCurveAndLimits) {
    MotorModelConfig c{};
    c.tau = 0;
    MotorModel m(c);
    EXPECT_DOUBLE_EQ(m.targetThrust(0), 0.0);
    EXPECT_DOUBLE_EQ(m.targetThrust(kEscRawMax), c.mixer.maxThrust);
    // Half command: t = 0.35 * 0.5 + 0.65 * 0.25 = 0.3375 (MOT_THST_EXPO 0.65).
    const double cmd = 4096 / double(kEscRawMax);
    const double t = 0.35 * cmd + 0.65 * cmd * cmd;
    EXPECT_NEAR(m.targetThrust(4096), t * c.mixer.maxThrust, 1e-12);
    EXPECT_NEAR(t, 0.3375, 1e-4);
    // Out-of-range raw values are limited to 0 .. 8191.
    m.command(Raw{-500, 32767, 8192, -1});
    EXPECT_EQ(m.activeCommand(), (Raw{0, kEscRawMax, kEscRawMax, 0}));
    m.step(0.001);
    EXPECT_DOUBLE_EQ(m.thrust()[0], 0.0);
    EXPECT_DOUBLE_EQ(m.thrust()[1], c.mixer.maxThrust);
    EXPECT_DOUBLE_EQ(m.thrust()[2], c.mixer.maxThrust);
    EXPECT_DOUBLE_EQ(m.thrust()[3], 0.0);
}

TEST(MotorModel, EscTimeoutStopsTheMotor) {
    MotorModelConfig c{};
    c.tau = 0.0;
    c.escTimeout = 0.05;
    MotorModel m(c);
    m.command(kFull);
    const double dt = 0.001;
    int k = 0;
    for (; k < 49; ++k) m.step(dt);  // 49 ms: still commanded
    EXPECT_DOUBLE_EQ(m.thrust()[0], c.mixer.maxThrust);
    EXPECT_EQ(m.timeouts(), 0u);
    for (; k < 52; ++k) m.step(dt);  // by 52 ms the ESCs have given up
    for (double f : m.thrust()) EXPECT_DOUBLE_EQ(f, 0.0);
    for (auto r : m.activeCommand()) EXPECT_EQ(r, 0);
    EXPECT_EQ(m.timeouts(), 4u);
    // It stays stopped, counted once, until the next command, which restarts it.
    for (int n = 0; n < 100; ++n) m.step(dt);
    EXPECT_EQ(m.timeouts(), 4u);
    EXPECT_DOUBLE_EQ(m.thrust()[3], 0.0);
    m.command(kFull);
    m.step(dt);
    EXPECT_DOUBLE_EQ(m.thrust()[3], c.mixer.maxThrust);
    // With a lag the thrust decays from the timeout on.
    c.tau = 0.02;
    MotorModel lag(c);
    lag.command(kFull);
    for (int n = 0; n < 1000; ++n) lag.step(dt);  // commanded for 50 ms, then decaying
    EXPECT_LT(lag.thrust()[0], 1e-12);  // 5.5 N (1 - e^-2.5) e^-47.5
    // A command every tick never times out.
    MotorModel fed(c);
    for (int n = 0; n < 1000; ++n) {
        fed.command(kFull);
        fed.step(dt);
    }
    EXPECT_EQ(fed.timeouts(), 0u);
    // escTimeout = 0: never.
    c.escTimeout = 0;
    MotorModel never(c);
    never.command(kFull);
    for (int n = 0; n < 5000; ++n) never.step(dt);
    EXPECT_NEAR(never.thrust()[0], c.mixer.maxThrust, 1e-9);
}

TEST(MotorModel, HoverThrustGivesZeroMoments) {
    for (auto g : {fsmc::control::MixerGeometry::QuadX, fsmc::control::MixerGeometry::QuadPlus}) {
        MotorModelConfig c{};
        c.mixer.geometry = g;
        c.tau = 0.02;
        MotorModel m(c);
        auto mixer = fsmc::control::makeMixer<double>(c.mixer);
        const auto& o = mixer.mix(Eigen::Vector3d::Zero());
        m.command(o.command);
        for (int n = 0; n < 200; ++n) {
            m.command(o.command);
            m.step(0.001);
        }
        EXPECT_EQ(m.moments(), Eigen::Vector3d::Zero());
        // The command's rounding to 1/8191 costs at most one count of thrust.
        EXPECT_NEAR(m.totalThrust(), fsmc::control::hoverThrust(c.mixer), 4 * c.mixer.maxThrust * 2.0 / kEscRawMax);
    }
}

TEST(MotorModel, MixerThenMotorsReproduceTheMoments) {
    // The firmware mixer's commands through the simulated ESCs (no lag) give back the moments.
    MotorModelConfig c{};
    c.tau = 0;
    MotorModel m(c);
    auto mixer = fsmc::control::makeMixer<float>(c.mixer);
    const Eigen::Vector3f want(0.3f, -0.2f, 0.05f);
    const auto& o = mixer.mix(want);
    m.command(o.command);
    m.step(0.001);
    const Eigen::Vector3d got = m.moments();
    // One ESC count is f_max / 8191 * dt/dc <= 5.5 / 8191 * 1.65 = 1.1 mN per motor.
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(got(i), want(i), 4 * 0.25 * 1.2e-3) << i;
}

TEST(MotorModel, RejectsBadConfigurations) {
    MotorModelConfig c{};
    c.tau = -1;
    EXPECT_THROW(MotorModel{c}, std::invalid_argument);
    c = {};
    c.escTimeout = std::nan("");
    EXPECT_THROW(MotorModel{c}, std::invalid_argument);
    c = {};
    c.mixer.maxThrust = 1.0;
    EXPECT_THROW(MotorModel{c}, std::invalid_argument);
}

// The vehicle with actuators "motors": the paper's scenario still flies (the motors' authority
// is enough for its moments), and with actuators "moments" the motor keys change nothing.
void fliesThePaperScenario(bool noisy) {
    SCOPED_TRACE(noisy ? "noise 1 dBW, seed 1" : "no noise");
    fsmc::sim::SilConfig c = fsmc::sim::defaultConfig();
    if (!noisy) c.noiseDbw.reset();
    c.fc.actuators = fsmc::node::Actuators::Motors;  // actuators "motors"
    const fsmc::sim::SilResult r = fsmc::sim::runSil(c);
    ASSERT_FALSE(r.rows.empty());
    const auto& last = r.rows.back();
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(last.euler(i), c.controller().target[static_cast<std::size_t>(i)], 0.02) << i;
    // The plant got the motors' moments, not the commands: they differ while the motors lag.
    double diff = 0;
    for (const auto& row : r.rows) diff = std::max(diff, (row.applied - row.cmd).cwiseAbs().maxCoeff());
    EXPECT_GT(diff, 1e-4);
    // The scenario stays inside the mixer's authority: no command needs limiting (docs/sil.md).
    auto mixer = fsmc::control::makeMixer<double>(c.fc.mixer);
    int limited = 0;
    double worstLow = c.fc.mixer.maxThrust, worstHigh = 0;
    for (const auto& row : r.rows) {
        const auto& o = mixer.mix(row.cmd);
        limited += (o.rollPitchScaled || o.yawLimited || o.thrustShifted) ? 1 : 0;
        for (double f : o.thrust) {
            worstLow = std::min(worstLow, f);
            worstHigh = std::max(worstHigh, f);
        }
    }
    std::printf("paper scenario (%s) through the mixer: %d limited mixes, motor thrust %.3f .. %.3f N\n",
                noisy ? "noise" : "no noise", limited, worstLow, worstHigh);
    EXPECT_EQ(limited, 0);
}

TEST(VehicleWithMotors, FliesThePaperScenarioThroughTheMixerAndTheMotors) {
    fliesThePaperScenario(false);
    fliesThePaperScenario(true);
}

TEST(VehicleWithMotors, MotorKeysChangeNothingWhenTheMotorsAreOff) {
    fsmc::sim::SilConfig a = fsmc::sim::defaultConfig();
    a.duration = 1.0;
    fsmc::sim::SilConfig b = a;
    b.motors.tau = 0.2;
    b.fc.mixer.armLength = 0.1;
    b.motors.escTimeout = 0.001;
    const auto ra = fsmc::sim::runSil(a), rb = fsmc::sim::runSil(b);
    ASSERT_EQ(ra.rows.size(), rb.rows.size());
    for (std::size_t k = 0; k < ra.rows.size(); ++k) {
        ASSERT_EQ(ra.rows[k].euler, rb.rows[k].euler) << k;
        ASSERT_EQ(ra.rows[k].applied, rb.rows[k].applied) << k;
    }
}

TEST(VehicleWithMotors, ZeroLagMotorsApplyTheMixedCommand) {
    fsmc::sim::SilConfig c = fsmc::sim::defaultConfig();
    c.duration = 0.5;
    c.fc.actuators = fsmc::node::Actuators::Motors;  // actuators "motors"
    c.motors.tau = 0;
    const auto r = fsmc::sim::runSil(c);
    // Each row's applied moment is the command as mixed (within the ESC's 1/8191 resolution),
    // unless the mixer had to limit it.
    auto mixer = fsmc::control::makeMixer<double>(c.fc.mixer);
    int compared = 0;
    for (const auto& row : r.rows) {
        const auto& o = mixer.mix(row.cmd);
        if (o.rollPitchScaled || o.yawLimited) continue;
        for (int i = 0; i < 3; ++i) EXPECT_NEAR(row.applied(i), row.cmd(i), 5e-3) << row.t;
        ++compared;
    }
    EXPECT_GT(compared, 100);
}


// The ESC telemetry's figures: rotor speed from thrust, shaft power c_Q w^3, the battery's sag, the
// first-order temperature (docs/dronecan.md, "The simulated nodes").
TEST(EscTelemetry, RpmPowerVoltageAndTemperature) {
    MotorModelConfig cfg{};
    cfg.tau = 0;
    cfg.escTimeout = 0;
    MotorModel m(cfg);
    // Full command on ESC 0 only: f = 5.5 N, w = sqrt(5.5 / 1e-5) = 741.62 rad/s, 7,082 rpm.
    m.settle(Raw{kEscRawMax, 0, 0, 0});
    EXPECT_NEAR(m.rotorSpeed(0), std::sqrt(5.5e5), 1e-9);
    EXPECT_EQ(m.rotorSpeed(1), 0.0);
    fsmc::sim::EscTelemetryModel t;
    const auto r0 = t.reading(m, 0);
    EXPECT_NEAR(r0.rpm, std::sqrt(5.5e5) * 60 / (2 * M_PI), 1e-9);
    EXPECT_NEAR(r0.rpm, 7082.0, 1.0);
    // Shaft 1.6e-7 w^3 = 65.26 W, electrical 93.23 W at 0.7; V = (14.8 + sqrt(14.8^2 - 0.2 P)) / 2.
    const double shaft = 1.6e-7 * std::pow(std::sqrt(5.5e5), 3);
    const double elec = shaft / 0.7;
    const double v = 0.5 * (14.8 + std::sqrt(14.8 * 14.8 - 4 * 0.05 * elec));
    EXPECT_NEAR(v, 14.48, 0.01);
    EXPECT_DOUBLE_EQ(r0.voltage, v);
    EXPECT_DOUBLE_EQ(r0.current, elec / v);
    EXPECT_DOUBLE_EQ(t.reading(m, 1).current, 0.0);
    EXPECT_DOUBLE_EQ(t.reading(m, 1).voltage, v);  // one battery for all four
    EXPECT_DOUBLE_EQ(r0.powerPct, 100.0);
    EXPECT_DOUBLE_EQ(r0.temperature, 298.15);
    // One step of one time constant: 1 - 1/e of the steady rise, 2 K/W of the loss.
    t.step(m, 60.0);
    EXPECT_NEAR(t.reading(m, 0).temperature, 298.15 + 2.0 * (elec - shaft) * (1 - std::exp(-1.0)), 1e-9);
    EXPECT_DOUBLE_EQ(t.reading(m, 1).temperature, 298.15);
    for (int i = 0; i < 100; ++i) t.step(m, 60.0);
    EXPECT_NEAR(t.reading(m, 0).temperature, 298.15 + 2.0 * (elec - shaft), 1e-9);
    // More power than the pack can deliver: half its voltage, no NaN.
    fsmc::sim::EscTelemetrySettings weak;
    weak.batteryResistance = 10.0;
    EXPECT_DOUBLE_EQ(fsmc::sim::EscTelemetryModel(weak).reading(m, 0).voltage, 7.4);
}

TEST(EscTelemetry, ErrorCountIsTheEscsTimeouts) {
    MotorModelConfig cfg{};
    cfg.escTimeout = 0.1;
    MotorModel m(cfg);
    m.command(Raw{4000, 4000, 4000, 4000});
    for (int i = 0; i < 60; ++i) m.step(0.002);  // 0.12 s: each ESC timed out once
    fsmc::sim::EscTelemetryModel t;
    EXPECT_EQ(t.reading(m, 3).errorCount, 1u);
    m.command(Raw{4000, 4000, 4000, 4000});
    for (int i = 0; i < 60; ++i) m.step(0.002);
    EXPECT_EQ(t.reading(m, 0).errorCount, 2u);
    EXPECT_EQ(m.timeouts(), 8u);
}

}  // namespace
