// The cascaded PX4-style controller (control/cascaded_pid.hpp): the quaternion error and the
// reduced attitude against hand-computed cases, the rate limits, the integrator's limit and
// anti-windup, the derivative on the measurement, the carry-over of PX4's gains, float against
// Q16, and the paper's scenario flown with it (`fsmc-sil --controller pid`).
#include "fsmc/control/cascaded_pid.hpp"
#include "fsmc/control/controller_config.hpp"
#include "fsmc/control/mixer.hpp"
#include "fsmc/math/q16.hpp"
#include "fsmc/sim/metrics.hpp"
#include "fsmc/sim/sil_config.hpp"
#include "fsmc/sim/sil_runner.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

namespace {

using namespace fsmc;
using control::CascadedPid;
using control::ControllerConfig;
using Vec3d = math::Vec3<double>;

constexpr double kPi = 3.141592653589793;
constexpr double kDeg = kPi / 180.0;

ControllerConfig config() { return ControllerConfig{}; }

template <class T>
control::AttitudeErrorResult<T> attitude(const ControllerConfig& c, const Vec3d& measured, const Vec3d& target) {
    const control::PidParams<T> p = control::pidParams<T>(c);
    const auto cast = [](const Vec3d& v) { return math::Vec3<T>(T(v(0)), T(v(1)), T(v(2))); };
    const T half = p.half;
    return control::attitudeRateSetpoint(p, control::quatFromEuler(cast(measured), half),
                                         control::quatFromEuler(cast(target), half));
}

Vec3d toDouble(const math::Vec3<Q16>& v) {
    return Vec3d(static_cast<double>(v(0)), static_cast<double>(v(1)), static_cast<double>(v(2)));
}

// ---- the carry-over -----------------------------------------------------------------------------

TEST(CascadedPidDefaults, CarryPx4OverOnPx4sOwnTorqueScale) {
    // PX4's allocator (ControlAllocationPseudoInverse): the mix is the inverse of the effectiveness
    // E = B f_max; roll and pitch columns are normalised by sqrt(max |col|^2 / (n / 2)), yaw by its
    // largest entry. Recomputed here with Eigen's inverse from the default mixer.
    const control::MixerConfig m{};
    const Eigen::Matrix4d mix = control::allocationInverse(m) / m.maxThrust;
    const double sRp = std::sqrt(std::max(mix.col(0).squaredNorm(), mix.col(1).squaredNorm()) / 2.0);
    const double sYaw = mix.col(2).maxCoeff();
    EXPECT_NEAR(control::px4::kTorqueUnit[0], 1.0 / sRp, 1e-12);
    EXPECT_NEAR(control::px4::kTorqueUnit[1], 1.0 / sRp, 1e-12);
    EXPECT_NEAR(control::px4::kTorqueUnit[2], 1.0 / sYaw, 1e-12);
    // By hand for a quad X: 2 l f_max = 2.75 N m about roll and pitch, 4 k_yaw f_max = 0.352 N m.
    EXPECT_NEAR(control::px4::kTorqueUnit[0], 2.0 * m.armLength * m.maxThrust, 1e-12);
    EXPECT_NEAR(control::px4::kTorqueUnit[2], 4.0 * 0.016 * m.maxThrust, 1e-12);
    // Quad +: the roll column has two non-zero entries of +-1/(2 l f_max), norm^2 = 1/(2 l^2 f_max^2),
    // so s = 1/(2 l f_max): the same 2 l f_max as quad X (the normalisation does not see the
    // frame's rotation).
    control::MixerConfig plus{};
    plus.geometry = control::MixerGeometry::QuadPlus;
    const Eigen::Matrix4d mixPlus = control::allocationInverse(plus) / plus.maxThrust;
    const double sPlus = std::sqrt(std::max(mixPlus.col(0).squaredNorm(), mixPlus.col(1).squaredNorm()) / 2.0);
    EXPECT_NEAR(control::px4::torqueUnit(plus)[0], 1.0 / sPlus, 1e-12);
    EXPECT_NEAR(control::px4::torqueUnit(plus)[0], 2.0 * plus.armLength * plus.maxThrust, 1e-12);

    const ControllerConfig c = config();
    EXPECT_EQ(c.pid.attitudeP, (std::array<double, 3>{6.5, 6.5, 2.8}));
    EXPECT_DOUBLE_EQ(c.pid.yawWeight, 0.4);
    EXPECT_NEAR(c.pid.rateLimit[0], 220 * kDeg, 1e-12);
    EXPECT_NEAR(c.pid.rateLimit[2], 200 * kDeg, 1e-12);
    // PX4's P 0.15 / I 0.2 / D 0.003 / limit 0.3 (roll), times tau / J.
    EXPECT_NEAR(c.pid.rateP[0], 0.15 * 2.75 / 0.0144, 1e-9);  // 28.65
    EXPECT_NEAR(c.pid.rateP[1], 0.15 * 2.75 / 0.0254, 1e-9);  // 16.24
    EXPECT_NEAR(c.pid.rateP[2], 0.2 * 0.352 / 0.0312, 1e-9);  // 2.256
    EXPECT_NEAR(c.pid.rateI[0], 0.2 * 2.75 / 0.0144, 1e-9);
    EXPECT_NEAR(c.pid.rateI[2], 0.1 * 0.352 / 0.0312, 1e-9);
    EXPECT_NEAR(c.pid.rateD[0], 0.003 * 2.75 / 0.0144, 1e-9);
    EXPECT_EQ(c.pid.rateD[2], 0.0);
    EXPECT_NEAR(c.pid.integratorLimit[0], 0.3 * 2.75 / 0.0144, 1e-9);
    EXPECT_EQ(c.pid.rateFf, (std::array<double, 3>{0.0, 0.0, 0.0}));
}

TEST(CascadedPidDefaults, TheAirframesAuthorityAtHoverIsTheMixersRange) {
    // Every motor at its hover share h = m g / 4 = 2.4517 N may move by min(h, f_max - h) = h.
    const control::MixerConfig m{};
    const double hover = control::hoverThrust(m) / 4.0;
    const auto a = control::hoverAuthority(m);
    EXPECT_NEAR(a[0], 4.0 * hover * m.armLength / std::sqrt(2.0), 1e-12);  // 1.7336
    EXPECT_NEAR(a[1], a[0], 1e-15);
    EXPECT_NEAR(a[2], 4.0 * hover * 0.016, 1e-12);  // 0.15691
    EXPECT_NEAR(a[0], 1.7336, 1e-4);
    EXPECT_NEAR(a[2], 0.15691, 1e-5);
    // A heavy vehicle: the margin is f_max - h (up) instead of h (down).
    control::MixerConfig heavy = m;
    heavy.mass = 1.6;  // h = 3.92 N of 5.5 N
    const double up = heavy.maxThrust - control::hoverThrust(heavy) / 4.0;
    EXPECT_NEAR(control::hoverAuthority(heavy)[2], 4.0 * up * 0.016, 1e-12);
    // The mixer itself, fed that moment alone, needs no desaturation; 1 % more and it does.
    auto mixer = control::makeMixer<double>(m);
    for (std::size_t axis = 0; axis < 3; ++axis) {
        math::Vec3<double> mom = math::Vec3<double>::Zero();
        mom(static_cast<Eigen::Index>(axis)) = a[axis] * (1.0 - 1e-9);
        const auto& fit = mixer.mix(mom, control::hoverThrust(m));
        EXPECT_FALSE(fit.rollPitchScaled || fit.yawLimited || fit.thrustShifted) << axis;
        mom(static_cast<Eigen::Index>(axis)) = a[axis] * 1.01;
        const auto& over = mixer.mix(mom, control::hoverThrust(m));
        EXPECT_TRUE(over.rollPitchScaled || over.yawLimited || over.thrustShifted) << axis;
    }
}

// ---- the attitude loop: hand-computed cases -----------------------------------------------------

template <class T>
class AttitudeLoopCases : public ::testing::Test {};
using Scalars = ::testing::Types<double, float, Q16>;
TYPED_TEST_SUITE(AttitudeLoopCases, Scalars);

template <class T>
double tol() {
    return std::is_same_v<T, Q16> ? 2e-4 : (std::is_same_v<T, float> ? 2e-6 : 1e-12);
}
template <class T>
Vec3d d3(const math::Vec3<T>& v) {
    return Vec3d(static_cast<double>(v(0)), static_cast<double>(v(1)), static_cast<double>(v(2)));
}

TYPED_TEST(AttitudeLoopCases, PureTiltIsTheFullErrorWithoutYaw) {
    const auto r = attitude<TypeParam>(config(), Vec3d::Zero(), Vec3d(0.3, 0.0, 0.0));
    // A 0.3 rad roll error: eq = 2 sin(0.15) about x, rate 6.5 times that.
    EXPECT_NEAR(d3(r.eq)(0), 2 * std::sin(0.15), tol<TypeParam>());
    EXPECT_NEAR(d3(r.eq)(1), 0.0, tol<TypeParam>());
    EXPECT_NEAR(d3(r.eq)(2), 0.0, tol<TypeParam>());
    EXPECT_NEAR(d3(r.rateSetpoint)(0), 6.5 * 2 * std::sin(0.15), 10 * tol<TypeParam>());
    EXPECT_FALSE(r.fullAttitude);
}

TYPED_TEST(AttitudeLoopCases, PureYawIsWeightedByPointFourAndTheGainCompensated) {
    const auto r = attitude<TypeParam>(config(), Vec3d::Zero(), Vec3d(0.0, 0.0, 0.5));
    // 0.5 rad of yaw weighted 0.4: a 0.2 rad rotation, eq_z = 2 sin(0.1); the yaw gain is
    // 2.8 / 0.4 = 7 so that a small yaw error sees MC_YAW_P = 2.8.
    EXPECT_NEAR(d3(r.eq)(2), 2 * std::sin(0.1), tol<TypeParam>());
    EXPECT_NEAR(d3(r.eq)(0), 0.0, tol<TypeParam>());
    EXPECT_NEAR(d3(r.eq)(1), 0.0, tol<TypeParam>());
    EXPECT_NEAR(d3(r.rateSetpoint)(2), 7.0 * 2 * std::sin(0.1), 10 * tol<TypeParam>());
    ControllerConfig full = config();
    full.pid.yawWeight = 1.0;
    const auto f = attitude<TypeParam>(full, Vec3d::Zero(), Vec3d(0.0, 0.0, 0.5));
    EXPECT_NEAR(d3(f.eq)(2), 2 * std::sin(0.25), tol<TypeParam>());
}

TYPED_TEST(AttitudeLoopCases, TiltIsInTheBodyFrameWhateverTheHeading) {
    // Heading 1 rad, the target pitched 0.4 rad at the same heading: a pure pitch error in the body.
    const auto r = attitude<TypeParam>(config(), Vec3d(0.0, 0.0, 1.0), Vec3d(0.0, 0.4, 1.0));
    EXPECT_NEAR(d3(r.eq)(0), 0.0, tol<TypeParam>());
    EXPECT_NEAR(d3(r.eq)(1), 2 * std::sin(0.2), tol<TypeParam>());
    EXPECT_NEAR(d3(r.eq)(2), 0.0, tol<TypeParam>());
}

TYPED_TEST(AttitudeLoopCases, TiltComesFirstYawIsDeprioritised) {
    // Target roll 0.3 and yaw 0.5 from level: the tilt part is flown whole, the yaw part at 0.4.
    const auto r = attitude<TypeParam>(config(), Vec3d::Zero(), Vec3d(0.3, 0.0, 0.5));
    ControllerConfig full = config();
    full.pid.yawWeight = 1.0;
    const auto f = attitude<TypeParam>(full, Vec3d::Zero(), Vec3d(0.3, 0.0, 0.5));
    // The tilt magnitude (the x, y part) is the same with either weight, to first order...
    const double tiltW = std::hypot(d3(r.eq)(0), d3(r.eq)(1));
    EXPECT_NEAR(tiltW, 2 * std::sin(0.15), 0.02);
    // ...the yaw part is smaller with weight 0.4 than with the full attitude.
    EXPECT_LT(std::abs(d3(r.eq)(2)), 0.5 * std::abs(d3(f.eq)(2)));
}

TYPED_TEST(AttitudeLoopCases, UpsideDownFliesTheFullAttitudeAtTheRateLimit) {
    // Rolled by pi: the body z axis is opposite the desired one, the shortest tilt has no axis;
    // the full attitude is flown: a roll error of pi, |eq_x| = 2, the setpoint at +-220 deg/s.
    const auto r = attitude<TypeParam>(config(), Vec3d(kPi, 0.0, 0.0), Vec3d::Zero());
    EXPECT_TRUE(r.fullAttitude);
    EXPECT_NEAR(std::abs(d3(r.eq)(0)), 2.0, tol<TypeParam>());
    EXPECT_NEAR(d3(r.eq)(1), 0.0, tol<TypeParam>());
    EXPECT_NEAR(d3(r.eq)(2), 0.0, tol<TypeParam>());
    EXPECT_NEAR(std::abs(d3(r.rateSetpoint)(0)), 220 * kDeg, tol<TypeParam>());
    // One degree short of upside down the tilt path flies it: a roll back of 179 deg.
    const auto n = attitude<TypeParam>(config(), Vec3d(179 * kDeg, 0.0, 0.0), Vec3d::Zero());
    EXPECT_FALSE(n.fullAttitude);
    // (Q16 loses precision this close to the corner: the half-way quaternion (1 + c, e_z x e_z,d)
    // is normalised from 1 + c = 1.5e-4, ten LSB; the error is ~1e-3 of 2, where the setpoint is
    // at its limit either way.)
    EXPECT_NEAR(d3(n.eq)(0), -2 * std::sin(89.5 * kDeg), (std::is_same_v<TypeParam, Q16> ? 3e-3 : 5 * tol<TypeParam>()));
    EXPECT_NEAR(d3(n.rateSetpoint)(0), -220 * kDeg, tol<TypeParam>());
}

TYPED_TEST(AttitudeLoopCases, HalfATurnOfYawIsLimitedTo200DegPerSecond) {
    const auto r = attitude<TypeParam>(config(), Vec3d::Zero(), Vec3d(0.0, 0.0, kPi));
    // pi of yaw weighted 0.4: eq_z = 2 sin(0.2 pi) = 1.1756 either way round; 7 * 1.1756 = 8.2 rad/s
    // is beyond MC_YAWRATE_MAX.
    EXPECT_NEAR(std::abs(d3(r.eq)(2)), 2 * std::sin(0.2 * kPi), 5 * tol<TypeParam>());
    EXPECT_NEAR(std::abs(d3(r.rateSetpoint)(2)), 200 * kDeg, tol<TypeParam>());
    EXPECT_NEAR(d3(r.rateSetpoint)(0), 0.0, tol<TypeParam>());
}

TYPED_TEST(AttitudeLoopCases, RateSetpointsStayWithinTheirLimits) {
    ControllerConfig c = config();
    c.pid.rateLimit = {1.0, 0.5, 0.25};
    // Roll -0.8 then pitch 0.6 (heading 0): eq = 2 (-0.373, 0.272, .) in the body frame, times 6.5.
    const auto r = attitude<TypeParam>(c, Vec3d::Zero(), Vec3d(-0.8, 0.6, 0.0));
    EXPECT_NEAR(d3(r.rateSetpoint)(0), -1.0, tol<TypeParam>());
    EXPECT_NEAR(d3(r.rateSetpoint)(1), 0.5, tol<TypeParam>());
    // Heading 2 rad: 7 * 2 sin(0.4) = 5.45 rad/s, limited.
    const auto y = attitude<TypeParam>(c, Vec3d::Zero(), Vec3d(0.0, 0.0, 2.0));
    EXPECT_NEAR(d3(y.rateSetpoint)(2), 0.25, tol<TypeParam>());
    EXPECT_NEAR(d3(y.eq)(2), 2 * std::sin(0.4), tol<TypeParam>());
    // Within the limits nothing is clipped.
    const auto small = attitude<TypeParam>(c, Vec3d::Zero(), Vec3d(0.0, 0.0, 0.05));
    EXPECT_NEAR(d3(small.rateSetpoint)(2), 7.0 * 2 * std::sin(0.01), 10 * tol<TypeParam>());
}

// ---- the rate loop ------------------------------------------------------------------------------

TEST(CascadedPidRateLoop, TheIntegratorStopsAtItsLimit) {
    ControllerConfig c = config();
    c.target = {0.0, 0.0, 0.0};
    auto ctl = control::makeController<CascadedPid<double>>(c);
    // At the target attitude, rolling at -0.1 rad/s: a rate error of +0.1 rad/s, no acceleration.
    const Vec3d euler = Vec3d::Zero(), omega(-0.1, 0.0, 0.0);
    double prev = 0.0;
    for (int k = 0; k < 20000; ++k) {
        const auto& out = ctl.update(euler, omega);
        ASSERT_GE(ctl.integral()(0), prev);
        prev = ctl.integral()(0);
        ASSERT_EQ(out.saturated, 0);
    }
    // 38.19 rad/s^3 * 0.1 rad/s = 3.82 rad/s^2 per second: the 57.29 limit after 15 s of 20.
    EXPECT_DOUBLE_EQ(ctl.integral()(0), c.pid.integratorLimit[0]);
    EXPECT_NEAR(ctl.lastOutput().moment(0), c.inertia[0] * (c.pid.rateP[0] * 0.1 + c.pid.integratorLimit[0]), 1e-12);
    EXPECT_DOUBLE_EQ(ctl.lastOutput().eta(0), c.pid.integratorLimit[0]);
}

TEST(CascadedPidRateLoop, ASaturatedOutputDoesNotWindTheIntegratorUp) {
    ControllerConfig c = config();
    c.target = {0.5, 0.0, 0.0};
    c.pid.rateD = {0.0, 0.0, 0.0};  // the rate step below would kick the D term into the limit
    auto ctl = control::makeController<CascadedPid<double>>(c);
    ctl.setMomentLimit(Vec3d(0.01, 0.01, 0.01));  // what the loop tells it (AttitudeLoop::setConfig)
    for (int k = 0; k < 1000; ++k) {
        const auto& out = ctl.update(Vec3d::Zero(), Vec3d::Zero());
        ASSERT_EQ(out.saturated & 1u, 1u);
        ASSERT_GT(out.moment(0), 0.01);  // not limited here: the loop limits every law's output
    }
    EXPECT_EQ(ctl.integral()(0), 0.0);  // the positive error is not integrated against the limit
    // Rolling 0.02 rad/s faster than the setpoint: a negative error, an output inside the limit
    // (J 28.65 0.02 = 8.3e-3 N m): the integrator moves, away from the saturation.
    const double sp = ctl.lastOutput().rateSetpoint(0);
    const auto& back = ctl.update(Vec3d::Zero(), Vec3d(sp + 0.02, 0.0, 0.0));
    EXPECT_EQ(back.saturated & 1u, 0u);
    const double iFactor = 1.0 - std::pow(0.02 / (400 * kDeg), 2);
    EXPECT_NEAR(ctl.integral()(0), -iFactor * c.pid.rateI[0] * c.dt * 0.02, 1e-12);
    // Without the limit the same second winds it up.
    auto free = control::makeController<CascadedPid<double>>(c);
    free.setMomentLimit(Vec3d(3.0, 3.0, 3.0));
    for (int k = 0; k < 1000; ++k) (void)free.update(Vec3d::Zero(), Vec3d::Zero());
    EXPECT_GT(free.integral()(0), 20.0);
}

TEST(CascadedPidRateLoop, TheIntegratorFadesWithTheRateError) {
    ControllerConfig c = config();
    c.target = {0.0, 0.0, 0.0};
    c.pid.rateD = {0.0, 0.0, 0.0};
    const double kiDt = c.pid.rateI[0] * c.dt;
    for (const double errDeg : {100.0, 200.0, 400.0, 500.0}) {
        auto ctl = control::makeController<CascadedPid<double>>(c);
        (void)ctl.update(Vec3d::Zero(), Vec3d(-errDeg * kDeg, 0.0, 0.0));
        const double f = std::max(0.0, 1.0 - (errDeg / 400.0) * (errDeg / 400.0));
        EXPECT_NEAR(ctl.integral()(0), f * kiDt * errDeg * kDeg, 1e-12) << errDeg;
    }
}

TEST(CascadedPidRateLoop, ASetpointStepGivesNoDerivativeKick) {
    ControllerConfig c = config();
    c.target = {0.0, 0.0, 0.0};
    ControllerConfig noD = c;
    noD.pid.rateD = {0.0, 0.0, 0.0};
    auto a = control::makeController<CascadedPid<double>>(c);
    auto b = control::makeController<CascadedPid<double>>(noD);
    const Vec3d omega(0.05, -0.02, 0.01);
    for (int k = 0; k < 10; ++k) {
        (void)a.update(Vec3d::Zero(), omega);
        (void)b.update(Vec3d::Zero(), omega);
    }
    // The target steps: the rate setpoint jumps by 6.5 * 2 sin(0.1) = 1.3 rad/s on one tick.
    ASSERT_TRUE(a.setTarget(Vec3d(0.2, 0.0, 0.0)));
    ASSERT_TRUE(b.setTarget(Vec3d(0.2, 0.0, 0.0)));
    const auto oa = a.update(Vec3d::Zero(), omega);
    const auto ob = b.update(Vec3d::Zero(), omega);
    EXPECT_NEAR(oa.rateSetpoint(0) - ob.rateSetpoint(0), 0.0, 1e-15);
    EXPECT_GT(oa.rateSetpoint(0), 1.2);
    EXPECT_EQ(oa.sdot, Vec3d::Zero());  // the measured rate did not move: no acceleration
    for (int i = 0; i < 3; ++i) EXPECT_DOUBLE_EQ(oa.moment(i), ob.moment(i));
    // A step of the MEASURED rate does act, through the low-pass: alpha * dw / dt on the first tick.
    const auto step = a.update(Vec3d::Zero(), omega + Vec3d(0.1, 0.0, 0.0));
    const double tau = 1.0 / (2 * kPi * 30.0);
    const double alpha = c.dt / (tau + c.dt);
    EXPECT_NEAR(step.sdot(0), alpha * 0.1 / c.dt, 1e-9);
}

TEST(CascadedPidRateLoop, RetuneKeepsTheStateAndResetForgetsIt) {
    ControllerConfig c = config();
    auto ctl = control::makeController<CascadedPid<double>>(c);
    for (int k = 0; k < 100; ++k) (void)ctl.update(Vec3d::Zero(), Vec3d::Zero());
    const Vec3d i = ctl.integral();
    ASSERT_GT(i.norm(), 0.0);
    c.pid.rateP = {1.0, 1.0, 1.0};
    control::retuneController(ctl, c);
    EXPECT_EQ(ctl.integral(), i);
    EXPECT_DOUBLE_EQ(ctl.params().rateP(0), 1.0);
    EXPECT_DOUBLE_EQ(ctl.target()(2), 1.2);
    ctl.reset();
    EXPECT_EQ(ctl.integral(), Vec3d::Zero());
}

// ---- float against Q16 --------------------------------------------------------------------------

TEST(CascadedPidQ16, AgreesWithDoubleOnRandomStates) {
    const ControllerConfig c = config();
    std::mt19937 rng(7);
    // Attitudes within 1 rad of the target on each angle: away from the half-turn where q and -q
    // (the sign of qe.w) and the direction of a yaw of pi are a toss-up.
    std::uniform_real_distribution<double> ang(-1.0, 1.0), rate(-2.0, 2.0);
    double worstSp = 0.0, worstMoment = 0.0;
    auto q = control::makeController<CascadedPid<Q16>>(c);
    auto d = control::makeController<CascadedPid<double>>(c);
    for (int k = 0; k < 20000; ++k) {
        const Vec3d e(0.3 + ang(rng), 0.7 + 0.6 * ang(rng), 1.2 + ang(rng)), w(rate(rng), rate(rng), rate(rng));
        // Fresh derivative history each step would hide the filter: a slowly moving state instead.
        const Vec3d eu = (k % 2 == 0) ? e : e * 0.999;
        const auto& oq = q.update(math::Vec3<Q16>(Q16(eu(0)), Q16(eu(1)), Q16(eu(2))),
                                  math::Vec3<Q16>(Q16(w(0) * 0.01), Q16(w(1) * 0.01), Q16(w(2) * 0.01)));
        const auto& od = d.update(Vec3d(static_cast<double>(Q16(eu(0))), static_cast<double>(Q16(eu(1))),
                                        static_cast<double>(Q16(eu(2)))),
                                  Vec3d(static_cast<double>(Q16(w(0) * 0.01)), static_cast<double>(Q16(w(1) * 0.01)),
                                        static_cast<double>(Q16(w(2) * 0.01))));
        worstSp = std::max(worstSp, (toDouble(oq.rateSetpoint) - od.rateSetpoint).cwiseAbs().maxCoeff());
        worstMoment = std::max(worstMoment, (toDouble(oq.moment) - od.moment).cwiseAbs().maxCoeff());
    }
    std::printf("Q16 vs double: rate setpoint %.3g rad/s, moment %.3g N m\n", worstSp, worstMoment);
    // Measured 1.24e-3 rad/s (the yaw gain 7 on a Q16 eq within ~2e-4) and 1.13e-3 N m (the rate
    // gains on PX4's scale, 1.59 times the hover-margin carry-over's, which gave 6.8e-4).
    EXPECT_LT(worstSp, 2e-3);
    EXPECT_LT(worstMoment, 1.6e-3);
}

// ---- the paper's scenario -----------------------------------------------------------------------

// Measured on seed 1 (float): what the paper-scenario tests below hold the PID to.
constexpr double kTiltSettle = 0.596, kYawSettle = 3.361, kThetaSettle = 3.103, kPsiSettle = 3.392;
constexpr double kFirstRoll = -1.0022;
#define kNoNoiseSettle 5.942, 3.188, 5.264
constexpr double kNoNoiseYaw = 3.387;

sim::SilResult runPaper(control::ControllerKind kind, sim::Numeric numeric, bool noise = true,
                        node::Actuators actuators = node::Actuators::Airframe) {
    sim::SilConfig c = sim::defaultConfig();
    c.controller().kind = kind;
    c.numeric = numeric;
    c.fc.actuators = actuators;
    if (!noise) c.noiseDbw.reset();
    return sim::runSil(c);
}

void print(const char* name, const sim::RunMetrics& m) {
    std::printf("%-14s settle %.3f %.3f %.3f s (tilt %.3f, yaw %.3f)  RMS after 6 s %.3g %.3g %.3g rad  peak %.3g %.3g %.3g N m\n",
                name, m.axes[0].settlingTime.value_or(-1), m.axes[1].settlingTime.value_or(-1),
                m.axes[2].settlingTime.value_or(-1), m.tilt.settlingTime.value_or(-1), m.yaw.settlingTime.value_or(-1),
                m.axes[0].rmsErrorAfter6s, m.axes[1].rmsErrorAfter6s, m.axes[2].rmsErrorAfter6s, m.axes[0].peakMoment,
                m.axes[1].peakMoment, m.axes[2].peakMoment);
}

// PX4's gains on PX4's own torque scale fly the paper's step with the airframe's actuator limits
// (actuators "airframe": 1.7336, 1.7336, 0.15691 N m). The thrust axis comes first: the tilt
// settles in 0.6 s; the heading follows at about 3.3 s with the yaw moment at its 0.157 N m
// limit. The Euler phi, with its +-6 mrad band, is the wrong ruler for such a controller: a
// yaw error of a few mrad after the tilt has settled shows in phi with the slope sin(theta0)
// (0.64), so with the noise phi leaves its band again and again. The numbers are the measured
// ones (seed 1); a wrong gain, sign, frame, limit or yaw weight moves them by far more than the
// tolerances.
TEST(CascadedPidPaperScenario, SettlesWithPx4sDefaultsOnPx4sScale) {
    const sim::SilResult fr = runPaper(control::ControllerKind::Pid, sim::Numeric::Float);
    const sim::SilResult qr = runPaper(control::ControllerKind::Pid, sim::Numeric::Q16);
    const sim::RunMetrics f = sim::computeMetrics(fr.rows);
    const sim::RunMetrics q = sim::computeMetrics(qr.rows);
    print("pid float", f);
    print("pid q16", q);
    ASSERT_TRUE(f.tilt.settlingTime && f.yaw.settlingTime);
    EXPECT_NEAR(*f.tilt.settlingTime, kTiltSettle, 0.03);
    EXPECT_NEAR(*f.yaw.settlingTime, kYawSettle, 0.15);
    ASSERT_TRUE(q.tilt.settlingTime && q.yaw.settlingTime);
    EXPECT_NEAR(*q.tilt.settlingTime, *f.tilt.settlingTime, 0.02);
    EXPECT_NEAR(*q.yaw.settlingTime, *f.yaw.settlingTime, 0.05);
    EXPECT_FALSE(f.axes[0].settlingTime.has_value());  // phi: see above
    ASSERT_TRUE(f.axes[1].settlingTime && f.axes[2].settlingTime);
    EXPECT_NEAR(*f.axes[1].settlingTime, kThetaSettle, 0.15);
    EXPECT_NEAR(*f.axes[2].settlingTime, kPsiSettle, 0.15);
    // The loop holds the yaw moment at the airframe's limit, and counts it, as for every law.
    EXPECT_NEAR(f.axes[2].peakMoment, 0.15691, 1e-4);
    EXPECT_GT(fr.loopStatus.saturatedAxis[2], 90u);  // measured 98 ticks
    EXPECT_LE(f.axes[0].peakMoment, 1.7336 + 1e-4);
    // The first tick: the roll moment is negative although the roll target is positive (the tilt is
    // flown in the level frame, at heading 0: the z axis of (0.3, 0.7, 1.2) is reached by a negative
    // roll there), pitch at its 220 deg/s rate limit times rate_p times J (0.15 * 2.75 N m per rad/s).
    EXPECT_NEAR(fr.rows.front().cmd(0), kFirstRoll, 1e-3);
    EXPECT_NEAR(fr.rows.front().cmd(1), 220.0 * kDeg * 0.15 * 2.75, 1e-5);
    // Float against Q16 along the whole run.
    double angle = 0.0, moment = 0.0;
    for (std::size_t k = 0; k < fr.rows.size(); ++k) {
        angle = std::max(angle, (fr.rows[k].euler - qr.rows[k].euler).cwiseAbs().maxCoeff());
        moment = std::max(moment, (fr.rows[k].cmd - qr.rows[k].cmd).cwiseAbs().maxCoeff());
    }
    std::printf("float vs q16 along the run: %.3g rad, %.3g N m\n", angle, moment);
    EXPECT_LT(angle, 4e-3);
    EXPECT_LT(moment, 5e-4);
}

// Without the disturbance the same order: the tilt first, the heading about three seconds later.
TEST(CascadedPidPaperScenario, WithoutNoiseTheYawComesLast) {
    const sim::RunMetrics f = sim::computeMetrics(runPaper(control::ControllerKind::Pid, sim::Numeric::Float, false).rows);
    print("pid no noise", f);
    const std::array<double, 3> settle{kNoNoiseSettle};
    for (std::size_t i = 0; i < 3; ++i) {
        ASSERT_TRUE(f.axes[i].settlingTime.has_value()) << i;
        EXPECT_NEAR(*f.axes[i].settlingTime, settle[i], 0.03) << i;
    }
    ASSERT_TRUE(f.tilt.settlingTime && f.yaw.settlingTime);
    EXPECT_LT(*f.tilt.settlingTime, 0.7);
    EXPECT_NEAR(*f.yaw.settlingTime, kNoNoiseYaw, 0.03);
}

// With the paper's unlimited moments (actuators "moments") the yaw moment goes beyond what the
// airframe's rotors give (0.198 against 0.157 N m): the airframe's limits are what the
// comparison holds every law to.
TEST(CascadedPidPaperScenario, WithoutTheAirframesLimitsTheYawMomentExceedsThem) {
    const sim::SilResult r = runPaper(control::ControllerKind::Pid, sim::Numeric::Float, true, node::Actuators::Moments);
    const sim::RunMetrics m = sim::computeMetrics(r.rows);
    EXPECT_GT(m.axes[2].peakMoment, 0.19);
    EXPECT_EQ(r.loopStatus.saturatedAxis[2], 0u);
}

}  // namespace
