// The loop's fail-safes, for both numeric types (float and Q16.16), through the flight-controller
// node on the in-process bus: actuator limits, pitch at and beyond +-90 deg, NaN/Inf samples and
// outputs, setpoint rejection per reason with the last good target kept, the configurable sensor
// timeout with recovery, and what FC_STATUS / FC_HEALTH say about each.
#include "fsmc/can/protocol.hpp"
#include "fsmc/control/controller_config.hpp"
#include "fsmc/hal/host/sim_io.hpp"
#include "fsmc/hal/host/virtual_can_bus.hpp"
#include "fsmc/loop/attitude_loop.hpp"
#include "fsmc/math/q16.hpp"
#include "fsmc/node/fc_node.hpp"
#include "fsmc/sim/config_fields.hpp"
#include "fsmc/sim/controller_factory.hpp"
#include "fsmc/sim/metrics.hpp"
#include "fsmc/hal/linux/rt_pacer.hpp"
#include "fsmc/sim/sil_runner.hpp"
#include "fsmc/sim/sil_config.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <thread>
#include <vector>

namespace {

using namespace fsmc;
using V3 = Eigen::Vector3d;

template <class T>
math::Vec3<T> vec(double a, double b, double c) {
    using C = math::ScalarConvert<T>;
    return {C::fromFloat(static_cast<float>(a)), C::fromFloat(static_cast<float>(b)),
            C::fromFloat(static_cast<float>(c))};
}

template <class T>
double toDouble(T x) {
    return static_cast<double>(x);
}

/// An FC node of scalar T on a virtual bus; the test plays the vehicle and the tools.
template <class T>
struct Rig {
    using Ctl = control::FuzzySmc<T>;
    sim::SilConfig cfg = sim::defaultConfig();
    hal::host::SimClock clock;
    hal::host::VirtualCanNetwork net{&clock};
    hal::host::VirtualCanPort* fcPort = net.attach();
    hal::host::VirtualCanPort* tool = net.attach();
    Ctl ctl = control::makeController<Ctl>(cfg.controller());
    node::RangeCheckHooks<control::kKindOf<Ctl>> hooks;
    node::FcNode<Ctl> fc;
    can::AliveCounter sensorCounter, setpointCounter;
    std::vector<can::FcStatusRaw> status;
    std::vector<can::FcHealthRaw> health;

    explicit Rig(node::FcConfig fcCfg = sim::defaultConfig().fc) : fc(withArm(fcCfg), *fcPort, clock, ctl, hooks) {
        EXPECT_TRUE(ctl.setTarget(vec<T>(0.3, 0.7, 1.2)));
    }
    static node::FcConfig withArm(node::FcConfig c) {
        c.armAtStart = true;
        c.telemetryHz = 0.0;  // no TELEM_*
        return c;
    }
    void sensors(const V3& euler, const V3& rates) {
        const std::uint8_t c = sensorCounter.take();
        ASSERT_EQ(tool->send(can::encodeAttitude<double>(euler, c)), hal::IoResult::Done);
        ASSERT_EQ(tool->send(can::encodeRates<double>(rates, c)), hal::IoResult::Done);
    }
    void setpoint(const V3& target) {
        ASSERT_EQ(tool->send(can::encodeSetpoint<double>(target, setpointCounter.take())), hal::IoResult::Done);
    }
    /// One sample (when given), poll, tick; returns the tick's MOMENT_CMD and collects status.
    can::MomentCommandRaw step(const V3* euler = nullptr, const V3* rates = nullptr) {
        if (euler != nullptr) sensors(*euler, *rates);
        (void)fc.poll();
        fc.tick();
        hal::CanFrame f;
        can::MomentCommandRaw cmd{};
        int commands = 0;
        while (tool->receive(f) == hal::IoResult::Done) {
            EXPECT_TRUE(can::e2eCrcOk(f)) << std::hex << f.id;
            if (const auto m = can::unpackMomentCommand(f)) {
                cmd = *m;
                ++commands;
            } else if (const auto s = can::unpackFcStatus(f)) {
                status.push_back(*s);
            } else if (const auto h = can::unpackFcHealth(f)) {
                health.push_back(*h);
            }
        }
        EXPECT_EQ(commands, 1);
        return cmd;
    }
    can::MomentCommandRaw step(const V3& euler, const V3& rates) { return step(&euler, &rates); }
    /// Ticks until the next FC_STATUS (every 100 ticks), feeding the same sample.
    void runToStatus(const V3& euler, const V3& rates) {
        const std::size_t n = status.size();
        for (int k = 0; k < 100 && status.size() == n; ++k) (void)step(euler, rates);
        ASSERT_EQ(status.size(), n + 1);
    }
};

template <class T>
class FailSafe : public ::testing::Test {};
using Scalars = ::testing::Types<float, fixed::Q16>;
TYPED_TEST_SUITE(FailSafe, Scalars);

TYPED_TEST(FailSafe, ActuatorLimitsClampEachAxisAndTheStatusSaysSo) {
    // Unlimited, the first command at rest towards (0.3, 0.7, 1.2) is about (0.05, 0.11, 0.14) N m.
    Rig<TypeParam> free;
    const auto u = free.step(V3::Zero(), V3::Zero());
    ASSERT_GT(u.moment[0], 400);
    ASSERT_GT(u.moment[1], 1000);
    ASSERT_GT(u.moment[2], 1300);
    EXPECT_EQ(u.saturated, 0);

    node::FcConfig nc = sim::defaultConfig().fc;
    nc.momentLimit = {0.08, 0.1, 0.0};  // l above its command, m and n below; n held at 0
    Rig<TypeParam> r(nc);
    const auto c = r.step(V3::Zero(), V3::Zero());
    EXPECT_EQ(c.moment[0], u.moment[0]);  // within its limit: unchanged
    EXPECT_EQ(c.moment[1], 1000);         // 0.1 N m
    EXPECT_EQ(c.moment[2], 0);
    EXPECT_EQ(c.saturated, 0b110);
    r.runToStatus(V3::Zero(), V3::Zero());
    EXPECT_TRUE(r.status.back().faults & can::fault::kActuatorSaturated);
    const auto& ls = r.fc.loop().status();
    EXPECT_EQ(ls.saturatedAxis[0], 0u);
    EXPECT_EQ(ls.saturatedAxis[1], ls.ticks);
    EXPECT_EQ(ls.saturatedAxis[2], ls.ticks);
    EXPECT_EQ(ls.saturatedFrames, ls.ticks);
    ASSERT_FALSE(r.health.empty());
    EXPECT_EQ(r.health.back().saturatedFrames, 100u);
    // The limits in force are the configured ones, in the loop's own scalar.
    EXPECT_NEAR(toDouble(r.fc.loop().momentLimit()(1)), 0.1, 2e-5);
}

TYPED_TEST(FailSafe, PitchAtAndBeyondNinetyDegreesStaysFiniteAndIsReported) {
    Rig<TypeParam> r;
    const double halfPi = M_PI / 2;
    int limited = 0;
    for (const double theta : {1.39, 1.45, halfPi - 1e-4, halfPi, halfPi + 1e-4, 2.0, 3.1, -halfPi, -2.5}) {
        for (const double rate : {0.0, 3.0, -8.0}) {
            const auto c = r.step(V3(0.2, theta, -0.4), V3(rate, -rate, 0.5 * rate));
            // The law's own output: finite and bounded (80 deg and 8 rad/s ask for up to 8.8 N m);
            // the command is that, limited to the frame's 3.2767 N m.
            const auto& out = r.fc.loop().lastOutput().moment;
            const auto& m = r.fc.loop().lastCommand();
            for (int i = 0; i < 3; ++i) {
                const double oi = toDouble(out(i));
                EXPECT_TRUE(std::isfinite(oi)) << theta << " " << rate;
                EXPECT_LT(std::abs(oi), 20.0) << theta << " " << rate;
                EXPECT_NEAR(toDouble(m(i)), std::clamp(oi, -3.2768, 3.2767), 1e-4) << theta << " " << rate;
                const double sent = can::momentFromRaw(c.moment[static_cast<std::size_t>(i)]);
                EXPECT_NEAR(sent, toDouble(m(i)), 0.5e-4 + 1e-6) << theta << " " << rate;
            }
            limited += std::abs(theta) > 1.3963 ? 1 : 0;  // 80 deg = 1.39626 rad
        }
    }
    const auto& ls = r.fc.loop().status();
    EXPECT_EQ(ls.pitchLimitedTicks, static_cast<std::uint64_t>(limited));
    EXPECT_EQ(ls.nonFiniteOutputs, 0u);
    r.runToStatus(V3(0, halfPi, 0), V3::Zero());
    EXPECT_TRUE(r.status.back().faults & can::fault::kPitchLimited);
    EXPECT_FALSE(r.status.back().faults & can::fault::kNonFinite);
}

TYPED_TEST(FailSafe, SetpointsAreRejectedPerReasonAndTheLastGoodTargetIsHeld) {
    Rig<TypeParam> r;
    r.setpoint(V3(0.1, -0.2, 0.5));
    (void)r.step(V3::Zero(), V3::Zero());
    EXPECT_EQ(r.fc.counters().setpointsAccepted, 1u);
    r.setpoint(V3(0.0, 1.3963, 0.0));   // at the 80 deg limit (1.39626 rad, rounded up by the frame)
    r.setpoint(V3(0.0, -1.50, 0.0));    // beyond it
    r.setpoint(V3(0.0, 0.0, 3.2));      // psi0 beyond pi
    r.setpoint(V3(-3.25, 0.0, 0.0));    // phi0 beyond -pi
    r.setpoint(V3(M_PI, 0.3, -M_PI));   // +-pi exactly (3.1416 after rounding): accepted
    (void)r.step(V3::Zero(), V3::Zero());
    if constexpr (std::is_floating_point_v<TypeParam>) {
        // Only the API can hand the law a NaN or an infinity (a frame carries integers).
        const float nan = std::numeric_limits<float>::quiet_NaN();
        EXPECT_EQ(r.fc.setTarget(math::Vec3<float>(0.1f, nan, 0.0f)), control::TargetCheck::NonFinite);
        EXPECT_EQ(r.fc.setTarget(math::Vec3<float>(0.0f, 0.0f, std::numeric_limits<float>::infinity())),
                  control::TargetCheck::NonFinite);
    }
    const std::uint64_t nonFinite = std::is_floating_point_v<TypeParam> ? 2u : 0u;
    const auto& n = r.fc.counters();
    EXPECT_EQ(n.setpointsAccepted, 2u);
    EXPECT_EQ(n.setpointsPitchAtLimit, 2u);
    EXPECT_EQ(n.setpointsOutOfRange, 2u);
    EXPECT_EQ(n.setpointsNonFinite, nonFinite);
    EXPECT_EQ(n.setpointsRejected, 4u + nonFinite);
    EXPECT_NEAR(toDouble(r.ctl.target()(0)), M_PI, 1e-4);
    EXPECT_NEAR(toDouble(r.ctl.target()(1)), 0.3, 1e-4);
    // No setpoint for 2 s: the target is held (not zeroed) and still flown towards.
    for (int k = 0; k < 2000; ++k) (void)r.step(V3::Zero(), V3::Zero());
    EXPECT_NEAR(toDouble(r.ctl.target()(1)), 0.3, 1e-4);
    EXPECT_GT(r.step(V3::Zero(), V3::Zero()).moment[1], 0);  // pitching up towards 0.3 rad
    ASSERT_FALSE(r.health.empty());
    const can::FcHealthRaw& h = r.health.back();
    EXPECT_EQ(h.setpointsPitchAtLimit, 2u);
    EXPECT_EQ(h.setpointsOutOfRange, 2u);
    EXPECT_EQ(h.setpointsNonFinite, nonFinite);
    // The first status frame (after the rejections) carried the flag; later ones do not.
    EXPECT_TRUE(r.status.front().faults & can::fault::kSetpointRejected);
    EXPECT_FALSE(r.status.back().faults & can::fault::kSetpointRejected);
}

TYPED_TEST(FailSafe, SensorTimeoutIsConfigurableZeroesTheMomentsAndRecovers) {
    node::FcConfig nc = sim::defaultConfig().fc;
    nc.sensorTimeoutTicks = 10;
    Rig<TypeParam> r(nc);
    const V3 euler(0.1, 0.1, 0.1);
    ASSERT_NE(r.step(euler, V3::Zero()).moment[0], 0);
    for (int k = 0; k < 10; ++k) EXPECT_NE(r.step().moment[0], 0) << k;  // the held sample
    for (int k = 0; k < 50; ++k) EXPECT_EQ(r.step().moment, (std::array<std::int16_t, 3>{0, 0, 0})) << k;
    EXPECT_EQ(r.fc.loop().status().sensorMisses, 50u);
    EXPECT_NE(r.step(euler, V3::Zero()).moment[0], 0);  // fresh data: flying again
    r.runToStatus(euler, V3::Zero());
    EXPECT_TRUE(r.status.front().faults & can::fault::kSensorTimeout);
    r.runToStatus(euler, V3::Zero());
    EXPECT_FALSE(r.status.back().faults & can::fault::kSensorTimeout);  // recovered: flag clears
}

/// The loop alone, fed through the HAL sensor, which can carry NaN and huge values.
template <class T>
struct LoopRig {
    using Ctl = control::FuzzySmc<T>;
    sim::SilConfig cfg = sim::defaultConfig();
    hal::host::SimClock clock;
    hal::host::VirtualCanNetwork net{&clock};
    hal::host::VirtualCanPort* fc = net.attach();
    hal::host::VirtualCanPort* act = net.attach();
    hal::host::SimAttitudeSensor sensor;
    Ctl ctl = control::makeController<Ctl>(cfg.controller());
    loop::AttitudeLoop<Ctl> loop{loop::LoopConfig{}, sensor, *fc, clock, ctl};
    can::MomentCommandRaw tick(const hal::AttitudeSample& s) {
        sensor.publish(s);
        loop.tick();
        hal::CanFrame f;
        EXPECT_EQ(act->receive(f), hal::IoResult::Done);
        return can::unpackMomentCommand(f).value_or(can::MomentCommandRaw{});
    }
};

TYPED_TEST(FailSafe, NaNOrInfinitySamplesNeverReachTheActuators) {
    LoopRig<TypeParam> r;
    ASSERT_TRUE(r.ctl.setTarget(vec<TypeParam>(0.3, 0.7, 1.2)));
    hal::AttitudeSample good{};
    ASSERT_NE(r.tick(good).moment[2], 0);
    for (const float bad : {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity(),
                            -std::numeric_limits<float>::infinity()}) {
        for (int field = 0; field < 6; ++field) {
            hal::AttitudeSample s = good;
            (&s.phi)[field] = bad;
            EXPECT_EQ(r.tick(s).moment, (std::array<std::int16_t, 3>{0, 0, 0})) << field;
        }
    }
    EXPECT_EQ(r.loop.status().nonFiniteInputs, 18u);
    EXPECT_NE(r.tick(good).moment[2], 0);  // the next good sample flies again
}

TYPED_TEST(FailSafe, HugeRatesGiveNoNonFiniteCommand) {
    // 1e30 rad/s is finite but squares past float's range: the float law's moments come out
    // Inf/NaN, which the loop replaces by zero (and resets the law); Q16 saturates instead and
    // counts an arithmetic overflow. Either way the frame carries finite, bounded moments.
    LoopRig<TypeParam> r;
    ASSERT_TRUE(r.ctl.setTarget(vec<TypeParam>(0.3, 0.7, 1.2)));
    hal::AttitudeSample s{};
    s.theta = 0.5f;
    s.p = 1e30f;
    s.q = -1e30f;
    s.r = 1e30f;
    const auto c = r.tick(s);
    const auto& ls = r.loop.status();
    if constexpr (std::is_floating_point_v<TypeParam>) {
        EXPECT_EQ(ls.nonFiniteOutputs, 1u);
        EXPECT_EQ(c.moment, (std::array<std::int16_t, 3>{0, 0, 0}));
    } else {
        EXPECT_EQ(ls.nonFiniteOutputs, 0u);
        EXPECT_EQ(ls.arithmeticOverflows, 1u);
    }
    for (int i = 0; i < 3; ++i) EXPECT_TRUE(std::isfinite(toDouble(r.loop.lastCommand()(i))));
    // And after it, a normal sample gives the normal first command (the Sdot filter holds no NaN).
    LoopRig<TypeParam> fresh;
    ASSERT_TRUE(fresh.ctl.setTarget(vec<TypeParam>(0.3, 0.7, 1.2)));
    hal::AttitudeSample rest{};
    const auto expect = fresh.tick(rest);
    if constexpr (std::is_floating_point_v<TypeParam>) {
        EXPECT_EQ(r.tick(rest).moment, expect.moment);
    }
}

TEST(LoopOverrun, ATickThatRunsPastItsPeriodAndOneThatStartsLateAreBothSeen) {
    // Real time, but only lower bounds are asserted: a sleep lasts at least what was asked.
    hal::linux_can::RtPacer pacer(1'000'000);  // 1 ms
    pacer.start();
    (void)pacer.waitNext();
    std::this_thread::sleep_for(std::chrono::milliseconds(3));  // the tick's work takes 3 periods
    EXPECT_TRUE(pacer.behind());       // ran past the next deadline
    EXPECT_TRUE(pacer.waitNext());     // and so the next tick starts >= 1 period late
    EXPECT_GE(pacer.stats().deadlineMisses, 1u);
    // The node counts what the caller's pacing saw, and FC_STATUS reports it.
    Rig<float> r;
    r.fc.noteOverrun();
    r.fc.noteOverrun();
    r.runToStatus(V3::Zero(), V3::Zero());
    EXPECT_EQ(r.status.back().loopOverruns, 2u);
    EXPECT_TRUE(r.status.back().faults & can::fault::kLoopOverrun);
}

TEST(RtPacerSpin, TheBusyWaitNeverWakesBeforeTheDeadline) {
    // --spin-us: sleep to 200 us before each deadline, spin the rest. Only the lower bound is
    // asserted (no wake-up before its deadline, none skipped); how much it helps is tools/bench-rt's.
    hal::linux_can::RtPacer pacer(1'000'000, 200'000);
    pacer.start();
    for (int i = 0; i < 20; ++i) {
        const std::uint64_t deadline = pacer.nextDeadlineNs();
        (void)pacer.waitNext();
        EXPECT_GE(hal::linux_can::RtPacer::nowNs(), deadline) << i;
    }
    EXPECT_EQ(pacer.stats().periods, 20u);
    // A spin longer than the period is a spin from now on: still never early.
    const std::uint64_t target = hal::linux_can::RtPacer::nowNs() + 300'000;
    hal::linux_can::RtPacer::sleepUntil(target, 5'000'000);
    EXPECT_GE(hal::linux_can::RtPacer::nowNs(), target);
}

TEST(ActuatorLimits, ThePaperScenarioUnderAThirdOfItsPeakMomentStillSettles) {
    // Unlimited, the paper run peaks at 0.050 / 0.114 / 0.140 N m. At 0.05 N m per axis (config
    // key moment_limit) the moments are held to it, the frames say so, and every angle is still
    // inside +-2 % by 2.5 s (2.46 s on psi against 2.40 s unlimited).
    for (const sim::Transport transport : {sim::Transport::Hal, sim::Transport::Can}) {
        sim::SilConfig cfg = sim::defaultConfig();
        cfg.transport = transport;
        cfg.fc.momentLimit = {0.05, 0.05, 0.05};
        const sim::SilResult r = sim::runSil(cfg);
        const sim::RunMetrics m = sim::computeMetrics(r.rows);
        double peakApplied = 0;
        for (const auto& row : r.rows) peakApplied = std::max(peakApplied, row.applied.cwiseAbs().maxCoeff());
        EXPECT_LE(peakApplied, 0.05 + 1e-12) << sim::nameOf(transport);
        EXPECT_GE(peakApplied, 0.05 - 1e-4) << sim::nameOf(transport);
        EXPECT_GT(r.loopStatus.saturatedAxis[1], 100u) << sim::nameOf(transport);
        EXPECT_GT(r.loopStatus.saturatedAxis[2], 100u) << sim::nameOf(transport);
        EXPECT_EQ(r.loopStatus.saturatedFrames, std::max({r.loopStatus.saturatedAxis[0], r.loopStatus.saturatedAxis[1],
                                                          r.loopStatus.saturatedAxis[2]}))
            << sim::nameOf(transport);  // here the axes saturate together (m and n within the same ticks)
        for (int a = 0; a < 3; ++a) {
            ASSERT_TRUE(m.axes[static_cast<std::size_t>(a)].settlingTime.has_value()) << sim::nameOf(transport) << a;
            EXPECT_LT(*m.axes[static_cast<std::size_t>(a)].settlingTime, 2.5) << sim::nameOf(transport) << a;
        }
        EXPECT_GT(*m.axes[2].settlingTime, 2.41) << sim::nameOf(transport);  // slower than unlimited (2.40 s)
    }
}

TEST(ActuatorLimits, TheDefaultsAreTheFramesRangeEverywhere) {
    const sim::SilConfig cfg = sim::defaultConfig();
    const loop::LoopConfig lc{};
    for (std::size_t i = 0; i < 3; ++i) {
        EXPECT_EQ(cfg.fc.momentLimit[i], can::kMomentFrameHi<double>);
        EXPECT_EQ(lc.momentLimit[i], can::kMomentFrameHi<float>);
        EXPECT_EQ(sim::fcNodeConfig(cfg).loop.momentLimit[i], lc.momentLimit[i]);
    }
}

}  // namespace
