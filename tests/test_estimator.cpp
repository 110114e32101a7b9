// Tests of the attitude estimator (fsmc/estimation/attitude_estimator.hpp), float and Q16 from one
// source, against closed forms of the filter's continuous dynamics (docs/estimator.md):
//   - the gyro alone integrates a constant rate to the exact rotation q0 exp(w t / 2);
//   - a tilt error delta decays as tan(delta/2) = tan(delta0/2) e^(-w_acc t) (the correction's
//     magnitude is w_acc sin delta), the heading error as e^(-w_mag t) (atan2: linear in the error);
//   - with a gyro bias b0 the linear tilt/bias loop is s^2 + w_acc s + w_acc w_bias: PX4's gains give
//     sigma = 0.1, omega_d = 0.1 (zeta 0.707), delta(t) = (b0/omega_d) e^(-sigma t) sin(omega_d t);
//   - the gyro low-pass (PX4's prewarped bilinear Butterworth): |H| = 1/sqrt(2) at the cut-off, the
//     DC group delay sqrt(2) T / (2 tan(pi fc T)).
// The vehicle's sensors are made here from a true attitude in double: accel = -g R^T e3,
// mag = R^T m (inclination 60 deg).
#define EIGEN_NO_MALLOC
#include "fsmc/estimation/attitude_estimator.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>

#include "fsmc/math/q16.hpp"

namespace {

using fsmc::Q16;
using fsmc::estimation::AttitudeEstimator;
using fsmc::estimation::EstimatorConfig;
namespace est = fsmc::estimation;

constexpr double kPi = 3.14159265358979323846;
constexpr double kG = 9.80665;
constexpr double kDt = 0.001;  // 1 kHz

using F3 = std::array<float, 3>;

/// The level frame's field: 0.5 G, inclination 60 deg (down), declination `decl`.
Eigen::Vector3d earthField(double decl = 0.0) {
    const double inc = 60.0 * kPi / 180.0, b = 0.5;
    return {b * std::cos(inc) * std::cos(decl), b * std::cos(inc) * std::sin(decl), b * std::sin(inc)};
}

Eigen::Quaterniond fromEuler(double phi, double theta, double psi) {
    return Eigen::AngleAxisd(psi, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(theta, Eigen::Vector3d::UnitY()) *
           Eigen::AngleAxisd(phi, Eigen::Vector3d::UnitX());
}

F3 toF3(const Eigen::Vector3d& v) { return {static_cast<float>(v.x()), static_cast<float>(v.y()), static_cast<float>(v.z())}; }

/// Specific force and field in the body of attitude q (body to level), at rest.
F3 accelOf(const Eigen::Quaterniond& q) { return toF3(q.conjugate() * Eigen::Vector3d(0, 0, -kG)); }
F3 magOf(const Eigen::Quaterniond& q, double decl = 0.0) { return toF3(q.conjugate() * earthField(decl)); }

template <class T>
double d(T v) {
    return static_cast<double>(v);
}

template <class T>
Eigen::Quaterniond quatOf(const typename AttitudeEstimator<T>::Output& o) {
    return Eigen::Quaterniond(d(o.q.w), d(o.q.x), d(o.q.y), d(o.q.z)).normalized();
}

double angleBetween(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) { return a.angularDistance(b); }

/// Configuration starting at a given attitude (no alignment), gains as given.
EstimatorConfig startAt(double phi, double theta, double psi, double wAcc, double wMag, double wBias) {
    EstimatorConfig c;
    c.align = false;
    c.initialAttitude = {phi, theta, psi};
    c.accelWeight = wAcc;
    c.magWeight = wMag;
    c.gyroBiasWeight = wBias;
    c.stuckTime = 0.0;  // the ideal samples here repeat bit for bit: no stuck check
    return c;
}

/// The defaults without the stuck check (ideal samples repeat bit for bit).
EstimatorConfig ideal() {
    EstimatorConfig c;
    c.stuckTime = 0.0;
    return c;
}

template <class T>
class EstimatorTest : public ::testing::Test {};
using Scalars = ::testing::Types<float, Q16>;
TYPED_TEST_SUITE(EstimatorTest, Scalars);

// ---------------------------------------------------------------------------------------------
// Alignment and rest

TYPED_TEST(EstimatorTest, AlignsAtRestLevelToIdentity) {
    using T = TypeParam;
    AttitudeEstimator<T> e(ideal(), kDt);
    const Eigen::Quaterniond level = Eigen::Quaterniond::Identity();
    EXPECT_FALSE(e.output().aligned);
    EXPECT_EQ(e.output().faults, est::kEstAligning);
    // alignTime 0.1 s at 1 kHz: 100 samples; the 100th completes it.
    for (int n = 1; n <= 100; ++n) {
        if (n % 10 == 1) e.updateMag(magOf(level));
        e.updateImu(F3{0, 0, 0}, accelOf(level));
        ASSERT_EQ(e.output().aligned, n == 100) << n;
    }
    EXPECT_EQ(e.counters().alignments, 1u);
    for (int n = 0; n < 1000; ++n) {
        if (n % 10 == 0) e.updateMag(magOf(level));
        e.updateImu(F3{0, 0, 0}, accelOf(level));
    }
    const auto& o = e.output();
    EXPECT_EQ(o.faults, 0);
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(d(o.euler(i)), 0.0, 1e-4) << i;
    EXPECT_NEAR(d(o.q.w), 1.0, 1e-4);
    EXPECT_NEAR(d(o.q.x), 0.0, 1e-4);
    EXPECT_NEAR(d(o.q.y), 0.0, 1e-4);
    EXPECT_NEAR(d(o.q.z), 0.0, 1e-4);
}

TYPED_TEST(EstimatorTest, AlignsTiltAndHeadingFromTheMagnetometerAtInclination60) {
    using T = TypeParam;
    // Tilted and turned: the heading must come from the tilt-compensated field, with declination.
    const double decl = 0.2;
    const Eigen::Quaterniond truth = fromEuler(0.3, -0.2, 2.5);
    EstimatorConfig c = ideal();
    c.magDeclination = decl;
    AttitudeEstimator<T> e(c, kDt);
    for (int n = 0; n < 100; ++n) {
        if (n % 10 == 0) e.updateMag(magOf(truth, decl));
        e.updateImu(F3{0, 0, 0}, accelOf(truth));
    }
    ASSERT_TRUE(e.output().aligned);
    const auto& o = e.output();
    EXPECT_NEAR(d(o.euler(0)), 0.3, 2e-4);
    EXPECT_NEAR(d(o.euler(1)), -0.2, 2e-4);
    EXPECT_NEAR(d(o.euler(2)), 2.5, 2e-4);
    EXPECT_LT(angleBetween(quatOf<T>(o), truth), 3e-4);
}

TYPED_TEST(EstimatorTest, AlignsHeadingZeroWithoutMagnetometerAndReportsItMissing) {
    using T = TypeParam;
    const Eigen::Quaterniond truth = fromEuler(-0.4, 0.25, 1.0);
    AttitudeEstimator<T> e(ideal(), kDt);
    for (int n = 0; n < 600; ++n) e.updateImu(F3{0, 0, 0}, accelOf(truth));
    const auto& o = e.output();
    ASSERT_TRUE(o.aligned);
    EXPECT_NEAR(d(o.euler(0)), -0.4, 2e-4);
    EXPECT_NEAR(d(o.euler(1)), 0.25, 2e-4);
    EXPECT_NEAR(d(o.euler(2)), 0.0, 2e-4);
    // magTimeout 0.5 s = 500 samples: missing from the 501st on, counted once, not a fail-safe.
    EXPECT_EQ(o.faults, est::kEstMagMissing);
    EXPECT_EQ(e.counters().magTimeouts, 1u);
    EXPECT_EQ(o.faults & est::kEstFailsafeFaults, 0);
    e.updateMag(magOf(truth));
    EXPECT_EQ(e.output().faults, 0);
}

TYPED_TEST(EstimatorTest, AlignmentSkipsSamplesOutsideTheNormAndResetGoesBackToAligning) {
    using T = TypeParam;
    AttitudeEstimator<T> e(ideal(), kDt);
    const Eigen::Quaterniond level = Eigen::Quaterniond::Identity();
    for (int n = 0; n < 50; ++n) e.updateImu(F3{0, 0, 0}, accelOf(level));
    for (int n = 0; n < 30; ++n) e.updateImu(F3{0, 0, 0}, F3{0, 0, static_cast<float>(-2 * kG)});  // 2 g: not averaged
    EXPECT_FALSE(e.output().aligned);
    EXPECT_EQ(e.counters().accelRejected, 30u);
    for (int n = 0; n < 49; ++n) e.updateImu(F3{0, 0, 0}, accelOf(level));
    EXPECT_FALSE(e.output().aligned);
    e.updateImu(F3{0, 0, 0}, accelOf(level));
    EXPECT_TRUE(e.output().aligned);
    e.reset();
    EXPECT_FALSE(e.output().aligned);
    EXPECT_EQ(e.output().faults, est::kEstAligning);
    EXPECT_EQ(e.counters().alignments, 1u);
}

// ---------------------------------------------------------------------------------------------
// The gyro

TYPED_TEST(EstimatorTest, ConstantRateIntegratesToTheClosedForm) {
    using T = TypeParam;
    // Gyro only (all weights 0): q(t) = q0 exp(w t / 2), w about a skew axis, 2 s at 1 kHz.
    const Eigen::Vector3d w(0.9, -0.6, 1.3);
    const Eigen::Quaterniond q0 = fromEuler(0.1, 0.2, -0.3);
    AttitudeEstimator<T> e(startAt(0.1, 0.2, -0.3, 0.0, 0.0, 0.0), kDt);
    for (int n = 0; n < 2000; ++n) e.updateImu(toF3(w), F3{0, 0, static_cast<float>(-kG)});
    const Eigen::Quaterniond truth = q0 * Eigen::Quaterniond(Eigen::AngleAxisd(w.norm() * 2.0, w.normalized()));
    const double err = angleBetween(quatOf<T>(e.output()), truth);
    // float: the rate's float rounding and the step's; Q16: the rate in Q16 (1.5e-5 rad/s: 3e-5 rad
    // over 2 s) and the output quaternion's Q16 rounding (1.5e-5).
    const double bound = std::is_same_v<T, float> ? 2e-5 : 8e-5;
    EXPECT_LT(err, bound);
    const auto e2 = fsmc::math::eulerFromQuaternion<double>({truth.x(), truth.y(), truth.z(), truth.w()});
    EXPECT_NEAR(d(e.output().euler(0)), e2->phi, 1e-4);
    EXPECT_NEAR(d(e.output().euler(1)), e2->theta, 1e-4);
    EXPECT_NEAR(d(e.output().euler(2)), e2->psi, 1e-4);
}

TYPED_TEST(EstimatorTest, OneRadianPerSecondForOneSecondIsOneRadian) {
    using T = TypeParam;
    AttitudeEstimator<T> e(startAt(0, 0, 0, 0.0, 0.0, 0.0), kDt);
    for (int n = 0; n < 1000; ++n) e.updateImu(F3{1.0f, 0, 0}, F3{0, 0, static_cast<float>(-kG)});
    EXPECT_NEAR(d(e.output().euler(0)), 1.0, 3e-5);
    EXPECT_NEAR(d(e.output().euler(1)), 0.0, 2e-5);
    EXPECT_NEAR(d(e.output().euler(2)), 0.0, 2e-5);
}

// ---------------------------------------------------------------------------------------------
// The corrections against their closed forms

TYPED_TEST(EstimatorTest, TiltFrom30DegreesConvergesWithTimeConstantOneOverAccelWeight) {
    using T = TypeParam;
    // Truth level at rest, the estimate starts rolled 30 deg; no bias learning, no magnetometer.
    // tan(delta/2) = tan(delta0/2) e^(-w t), w = 0.2: the time constant 1/w = 5 s.
    const double d0 = 30.0 * kPi / 180.0, w = 0.2;
    AttitudeEstimator<T> e(startAt(d0, 0, 0, w, 0.0, 0.0), kDt);
    const F3 a = accelOf(Eigen::Quaterniond::Identity());
    double tau = 0.0;
    for (int n = 1; n <= 20000; ++n) {
        e.updateImu(F3{0, 0, 0}, a);
        const double t = n * kDt;
        const double delta = d(e.output().euler(0));
        const double expected = 2.0 * std::atan(std::tan(d0 / 2) * std::exp(-w * t));
        if (n % 1000 == 0) {
            ASSERT_NEAR(delta, expected, 1e-4) << "t " << t;
        }
        if (tau == 0.0 && std::tan(delta / 2) <= std::tan(d0 / 2) * std::exp(-1.0)) tau = t;
        ASSERT_NEAR(d(e.output().euler(2)), 0.0, 1e-5) << "the tilt correction moved the heading, t " << t;
    }
    EXPECT_NEAR(tau, 1.0 / w, 0.005);
    EXPECT_NEAR(d(e.output().euler(0)), 2.0 * std::atan(std::tan(d0 / 2) * std::exp(-4.0)), 1e-4);
}

TYPED_TEST(EstimatorTest, TiltCorrectionKeepsTheHeadingAndMagnetometerKeepsTheTilt) {
    using T = TypeParam;
    // (a) A pitch error at heading 1.2 rad, no magnetometer: the heading stays 1.2.
    {
        AttitudeEstimator<T> e(startAt(0, 0.4, 1.2, 0.2, 0.0, 0.0), kDt);
        const F3 a = accelOf(fromEuler(0, 0, 1.2));
        for (int n = 0; n < 10000; ++n) e.updateImu(F3{0, 0, 0}, a);
        EXPECT_NEAR(d(e.output().euler(1)), 2.0 * std::atan(std::tan(0.2) * std::exp(-2.0)), 1e-4);
        // float: q's rounding (6e-8 per component and sample) accumulates over 10^4 samples.
        const double headingBound = std::is_same_v<T, float> ? 1e-4 : 2e-5;
        EXPECT_NEAR(d(e.output().euler(2)), 1.2, headingBound);
    }
    // (b) A 90 deg heading error at a tilt of (0.3, 0.2), no accelerometer correction: the
    // magnetometer turns the heading (e^(-w_mag t), w_mag 0.1) and leaves the tilt alone.
    {
        const Eigen::Quaterniond truth = fromEuler(0.3, 0.2, 0.0);
        AttitudeEstimator<T> e(startAt(0.3, 0.2, kPi / 2, 0.0, 0.1, 0.0), kDt);
        const F3 a = accelOf(truth), m = magOf(truth);
        for (int n = 0; n < 10000; ++n) {
            if (n % 10 == 0) e.updateMag(m);
            e.updateImu(F3{0, 0, 0}, a);
        }
        EXPECT_NEAR(d(e.output().euler(0)), 0.3, 2e-5);
        EXPECT_NEAR(d(e.output().euler(1)), 0.2, 2e-5);
        // 10 s = 1/w_mag: 90 deg e^-1 = 33.1 deg (the 100 Hz samples held 10 ms: 5e-4 of the decay).
        EXPECT_NEAR(d(e.output().euler(2)), kPi / 2 * std::exp(-1.0), 2e-3);
    }
}

TYPED_TEST(EstimatorTest, GyroBiasOf005IsLearnedAsTheLinearLoopPredicts) {
    using T = TypeParam;
    // Truth level at rest, gyro x reads +0.05 rad/s; PX4's gains. Linear loop (delta: roll error,
    // beta = b - b_est): delta' = beta - w_a delta, beta' = -w_a w_b delta; s^2 + 0.2 s + 0.02:
    // sigma = 0.1, omega_d = 0.1. delta(t) = (b/omega_d) e^(-sigma t) sin(omega_d t),
    // beta(t) = b e^(-sigma t) (cos omega_d t - (sigma/omega_d) sin omega_d t) + ... (from delta).
    const double b = 0.05, sigma = 0.1, wd = 0.1;
    // No magnetometer correction: a tilt error delta reads as a heading error of about
    // tan(inclination) delta (1.7 delta at 60 deg) and would couple the z axis in (docs/estimator.md).
    EstimatorConfig c = startAt(0, 0, 0, 0.2, 0.0, 0.1);
    c.biasLimit = 0.1;  // the linear loop overshoots b by 1.7 % at 25 s: PX4's 0.05 would clip it
    AttitudeEstimator<T> e(c, kDt);
    const Eigen::Quaterniond level = Eigen::Quaterniond::Identity();
    const F3 a = accelOf(level);
    for (int n = 1; n <= 60000; ++n) {
        e.updateImu(F3{static_cast<float>(b), 0, 0}, a);
        if (n % 5000 == 0) {
            const double t = n * kDt;
            const double delta = b / wd * std::exp(-sigma * t) * std::sin(wd * t);
            const double deltaDot = b / wd * std::exp(-sigma * t) * (wd * std::cos(wd * t) - sigma * std::sin(wd * t));
            const double biasEst = b - (deltaDot + 0.2 * delta);  // beta = delta' + w_a delta
            // The linear model's error: sin(delta) against delta at the 0.16 rad peak, ~1e-3 rad.
            ASSERT_NEAR(d(e.output().euler(0)), delta, 2e-3) << "t " << t;
            ASSERT_NEAR(d(e.output().bias(0)), biasEst, 5e-4) << "t " << t;
        }
    }
    // After 60 s (6 time constants 1/sigma) within 2e-4 rad/s of the true bias, the other axes ~0.
    EXPECT_NEAR(d(e.output().bias(0)), b, 2e-4);
    EXPECT_NEAR(d(e.output().bias(1)), 0.0, 1e-5);
    EXPECT_NEAR(d(e.output().bias(2)), 0.0, 1e-5);
    EXPECT_NEAR(d(e.output().euler(0)), 0.0, 1e-3);
    // The law's rates are gyro minus bias.
    EXPECT_NEAR(d(e.output().rates(0)), b - d(e.output().bias(0)), 2e-5);
}

TYPED_TEST(EstimatorTest, BiasIsLimitedToBiasLimit) {
    using T = TypeParam;
    // A 0.2 rad/s bias with the limit 0.05: the estimate stops at 0.05.
    AttitudeEstimator<T> e(startAt(0, 0, 0, 0.2, 0.0, 0.1), kDt);
    for (int n = 0; n < 60000; ++n) e.updateImu(F3{0.1f, 0, 0}, accelOf(Eigen::Quaterniond::Identity()));
    EXPECT_NEAR(d(e.output().bias(0)), 0.05, 8e-6);  // Q16's output: 0.5 LSB
}

TYPED_TEST(EstimatorTest, AccelerometerAtTwoGIsRejected) {
    using T = TypeParam;
    // Estimate rolled 0.3 rad, the accelerometer reads 2 g (level direction): no correction.
    AttitudeEstimator<T> e(startAt(0.3, 0, 0, 0.2, 0.0, 0.1), kDt);
    for (int n = 0; n < 2000; ++n) e.updateImu(F3{0, 0, 0}, F3{0, 0, static_cast<float>(-2 * kG)});
    EXPECT_EQ(e.counters().accelRejected, 2000u);
    EXPECT_TRUE(e.output().faults & est::kEstAccelNorm);
    EXPECT_EQ(e.output().faults & est::kEstFailsafeFaults, 0);
    EXPECT_NEAR(d(e.output().euler(0)), 0.3, 2e-5);
    // Back at 1.1 g (inside 1 +- 0.2): corrected again.
    for (int n = 0; n < 1000; ++n) e.updateImu(F3{0, 0, 0}, F3{0, 0, static_cast<float>(-1.1 * kG)});
    EXPECT_FALSE(e.output().faults & est::kEstAccelNorm);
    EXPECT_LT(d(e.output().euler(0)), 0.3 - 0.03);
}

// ---------------------------------------------------------------------------------------------
// Fault detection

TYPED_TEST(EstimatorTest, StuckGyroAndAccelerometerAfterStuckTime) {
    using T = TypeParam;
    EstimatorConfig c = startAt(0, 0, 0, 0.2, 0.0, 0.1);
    c.stuckTime = 0.1;
    AttitudeEstimator<T> e(c, kDt);
    std::mt19937 rng(7);
    std::normal_distribution<float> noise(0.0f, 0.002f);
    for (int n = 0; n < 200; ++n) e.updateImu(F3{noise(rng), noise(rng), noise(rng)}, F3{noise(rng), noise(rng), static_cast<float>(-kG) + noise(rng)});
    EXPECT_EQ(e.output().faults & (est::kEstGyroStuck | est::kEstAccelStuck), 0);
    // The gyro freezes: stuckTime 0.1 s = 100 sample periods; 101 equal samples span them.
    const F3 frozen{0.01f, -0.02f, 0.003f};
    for (int n = 1; n <= 101; ++n) {
        e.updateImu(frozen, F3{noise(rng), noise(rng), static_cast<float>(-kG) + noise(rng)});
        ASSERT_EQ((e.output().faults & est::kEstGyroStuck) != 0, n == 101) << n;
    }
    EXPECT_TRUE(e.output().faults & est::kEstFailsafeFaults);
    EXPECT_EQ(e.counters().gyroStuck, 1u);
    // It moves again: cleared at once.
    e.updateImu(F3{0.0f, 0, 0}, F3{0, 0, static_cast<float>(-kG)});
    EXPECT_EQ(e.output().faults & est::kEstGyroStuck, 0);
    // The accelerometer freezes: flagged (not a fail-safe), its correction skipped.
    for (int n = 1; n <= 101; ++n) e.updateImu(F3{noise(rng), noise(rng), noise(rng)}, F3{0.1f, 0.2f, -9.7f});
    EXPECT_TRUE(e.output().faults & est::kEstAccelStuck);
    EXPECT_EQ(e.output().faults & est::kEstFailsafeFaults, 0);
    // stuckTime 0: never.
    EstimatorConfig off = startAt(0, 0, 0, 0.2, 0.0, 0.1);
    off.stuckTime = 0.0;
    AttitudeEstimator<T> e2(off, kDt);
    for (int n = 0; n < 1000; ++n) e2.updateImu(frozen, F3{0, 0, static_cast<float>(-kG)});
    EXPECT_EQ(e2.output().faults & est::kEstGyroStuck, 0);
}

TYPED_TEST(EstimatorTest, SaturatedAxesAreFlaggedAtTheirRange) {
    using T = TypeParam;
    AttitudeEstimator<T> e(startAt(0, 0, 0, 0.2, 0.0, 0.1), kDt);
    e.updateImu(F3{32.69f, 0, 0}, F3{0, 0, static_cast<float>(-kG)});
    EXPECT_EQ(e.output().faults & est::kEstGyroSaturated, 0);
    e.updateImu(F3{0, -32.767f, 0}, F3{0, 0, static_cast<float>(-kG)});  // the IMU_GYRO frame's clip
    EXPECT_TRUE(e.output().faults & est::kEstGyroSaturated);
    EXPECT_TRUE(e.output().faults & est::kEstFailsafeFaults);
    e.updateImu(F3{0, 0, 0}, F3{0, 0, -156.9f});  // the ICM-42688-P's 16 g
    EXPECT_TRUE(e.output().faults & est::kEstAccelSaturated);
    EXPECT_EQ(e.output().faults & est::kEstFailsafeFaults, 0);
    e.updateImu(F3{0, 0, 0}, F3{0, 155.9f, static_cast<float>(-kG)});
    EXPECT_EQ(e.output().faults & est::kEstAccelSaturated, 0);
    EXPECT_EQ(e.counters().gyroSaturated, 1u);
    EXPECT_EQ(e.counters().accelSaturated, 1u);
}

TYPED_TEST(EstimatorTest, NonFiniteSamplesAreRefusedAndTheStateKept) {
    using T = TypeParam;
    AttitudeEstimator<T> e(startAt(0.2, 0, 0, 0.2, 0.1, 0.1), kDt);
    for (int n = 0; n < 100; ++n) e.updateImu(F3{0.1f, 0, 0}, F3{0, 0, static_cast<float>(-kG)});
    const auto before = e.output();
    const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
    e.updateImu(F3{nan, 0, 0}, F3{0, 0, static_cast<float>(-kG)});
    EXPECT_TRUE(e.output().faults & est::kEstNonFinite);
    EXPECT_TRUE(e.output().faults & est::kEstFailsafeFaults);
    e.updateImu(F3{0, 0, 0}, F3{0, -inf, static_cast<float>(-kG)});
    EXPECT_EQ(e.counters().nonFinite, 2u);
    EXPECT_EQ(e.output().q.x, before.q.x);
    EXPECT_EQ(e.output().q.w, before.q.w);
    EXPECT_EQ(e.output().bias(0), before.bias(0));
    e.updateMag(F3{nan, 0.2f, 0.4f});
    e.updateMag(F3{0, 0, 0});
    EXPECT_EQ(e.counters().magRejected, 2u);
    EXPECT_TRUE(e.output().faults & est::kEstMagInvalid);
    e.updateImu(F3{0.1f, 0, 0}, F3{0, 0, static_cast<float>(-kG)});
    EXPECT_EQ(e.output().faults & est::kEstNonFinite, 0);
}

TYPED_TEST(EstimatorTest, StuckMagnetometerStopsTheHeadingCorrection) {
    using T = TypeParam;
    // Heading off by 0.5 rad; the magnetometer sends one value again and again (100 Hz): after
    // stuckTime (0.1 s) of repeats it is stuck and the heading stops converging.
    const Eigen::Quaterniond level = Eigen::Quaterniond::Identity();
    EstimatorConfig c = startAt(0, 0, 0.5, 0.2, 0.1, 0.0);
    c.stuckTime = 0.1;
    AttitudeEstimator<T> e(c, kDt);
    const F3 m = magOf(level);
    std::mt19937 rng(3);
    std::normal_distribution<float> noise(0.0f, 0.002f);
    for (int n = 0; n < 2000; ++n) {
        if (n % 10 == 0) e.updateMag(m);
        const F3 a = accelOf(level);
        e.updateImu(F3{noise(rng), noise(rng), noise(rng)}, F3{a[0] + noise(rng), a[1] + noise(rng), a[2] + noise(rng)});
    }
    EXPECT_TRUE(e.output().faults & est::kEstMagStuck);
    EXPECT_EQ(e.output().faults & est::kEstFailsafeFaults, 0);
    // It converged only for the 0.1 s before: 0.5 e^(-0.1 x 0.1) = 0.495.
    EXPECT_NEAR(d(e.output().euler(2)), 0.5 * std::exp(-0.01), 5e-4);
}

// ---------------------------------------------------------------------------------------------
// The gyro low-pass

/// Amplitude of the filter's response to a unit sine at f [Hz], sampled at 1/dt (the rates).
template <class T>
double responseAmplitude(double f, double dt, double cutoff) {
    EstimatorConfig c = startAt(0, 0, 0, 0.0, 0.0, 0.0);
    c.gyroCutoffHz = cutoff;
    c.stuckTime = 0.0;
    AttitudeEstimator<T> e(c, dt);
    const int settle = static_cast<int>(0.5 / dt), cycles = static_cast<int>(std::lround(1.0 / (f * dt)));
    const int n = settle + 20 * cycles;
    double sc = 0, ss = 0;
    for (int k = 0; k < n; ++k) {
        const double x = std::sin(2 * kPi * f * k * dt);
        e.updateImu(F3{static_cast<float>(x), 0, 0}, F3{0, 0, static_cast<float>(-kG)});
        if (k >= settle) {
            sc += d(e.output().rates(0)) * std::cos(2 * kPi * f * k * dt);
            ss += d(e.output().rates(0)) * std::sin(2 * kPi * f * k * dt);
        }
    }
    return 2.0 * std::hypot(sc, ss) / (n - settle);
}

/// The lag of the rates behind a ramp (the DC group delay) [s].
template <class T>
double rampLag(double dt, double cutoff) {
    EstimatorConfig c = startAt(0, 0, 0, 0.0, 0.0, 0.0);
    c.gyroCutoffHz = cutoff;
    AttitudeEstimator<T> e(c, dt);
    const double slope = 10.0;  // rad/s per s
    const int n = static_cast<int>(0.5 / dt);
    for (int k = 0; k <= n; ++k) e.updateImu(F3{static_cast<float>(slope * k * dt), 0, 0}, F3{0, 0, static_cast<float>(-kG)});
    return (slope * n * dt - d(e.output().rates(0))) / slope;
}

TYPED_TEST(EstimatorTest, GyroLowPassIsMinus3DbAtTheCutoffWithItsGroupDelay) {
    using T = TypeParam;
    // The bilinear transform of the Butterworth: |H(f)|^2 = 1 / (1 + (tan(pi f T) / tan(pi fc T))^4).
    const auto gain = [](double f, double dt, double fc) {
        const double r = std::tan(kPi * f * dt) / std::tan(kPi * fc * dt);
        return 1.0 / std::sqrt(1.0 + r * r * r * r);
    };
    EXPECT_NEAR(responseAmplitude<T>(40.0, 0.001, 40.0), 1.0 / std::sqrt(2.0), 2e-3);
    EXPECT_NEAR(responseAmplitude<T>(40.0, 0.002, 40.0), 1.0 / std::sqrt(2.0), 2e-3);
    EXPECT_NEAR(responseAmplitude<T>(2.0, 0.001, 40.0), 1.0, 2e-3);
    EXPECT_NEAR(gain(200.0, 0.001, 40.0), 0.0302, 1e-4);
    EXPECT_NEAR(responseAmplitude<T>(200.0, 0.001, 40.0), gain(200.0, 0.001, 40.0), 1e-3);
    EXPECT_NEAR(responseAmplitude<T>(100.0, 0.002, 40.0), gain(100.0, 0.002, 40.0), 1e-3);
    // DC group delay sqrt(2) T / (2 tan(pi fc T)): 5.597 ms at 1 kHz, 5.508 ms at 500 Hz.
    const auto tau = [](double dt, double fc) { return std::sqrt(2.0) * dt / (2.0 * std::tan(kPi * fc * dt)); };
    EXPECT_NEAR(tau(0.001, 40.0), 5.597e-3, 1e-6);
    EXPECT_NEAR(tau(0.002, 40.0), 5.508e-3, 1e-6);
    EXPECT_NEAR(rampLag<T>(0.001, 40.0), tau(0.001, 40.0), 2e-5);
    EXPECT_NEAR(rampLag<T>(0.002, 40.0), tau(0.002, 40.0), 2e-5);
    // Off: no lag at all.
    EXPECT_NEAR(rampLag<T>(0.001, 0.0), 0.0, 2e-6);
}

TYPED_TEST(EstimatorTest, LiveRetuneKeepsTheStateAndTakesTheNewGain) {
    using T = TypeParam;
    EstimatorConfig c = startAt(0.5, 0, 0, 0.2, 0.0, 0.0);
    AttitudeEstimator<T> e(c, kDt);
    const F3 a = accelOf(Eigen::Quaterniond::Identity());
    for (int n = 0; n < 1000; ++n) e.updateImu(F3{0, 0, 0}, a);
    const double d1 = d(e.output().euler(0));
    EXPECT_NEAR(d1, 2.0 * std::atan(std::tan(0.25) * std::exp(-0.2)), 1e-4);
    c.accelWeight = 1.0;
    e.configure(c, kDt);
    EXPECT_EQ(d(e.output().euler(0)), d1);
    for (int n = 0; n < 1000; ++n) e.updateImu(F3{0, 0, 0}, a);
    EXPECT_NEAR(d(e.output().euler(0)), 2.0 * std::atan(std::tan(d1 / 2) * std::exp(-1.0)), 1e-4);
}

// ---------------------------------------------------------------------------------------------
// Q16 against float

TEST(EstimatorQ16, FollowsTheFloatFilterWithin2e4OnAManoeuvre) {
    // 20 s of a manoeuvre (rates up to 2 rad/s), with a 0.02 rad/s bias, noise and the
    // magnetometer at 100 Hz, from the alignment on: the Q16 and float estimates' attitudes
    // within 2e-4 rad of each other all along (Q16's inputs: 1.5e-5 per axis; its increments
    // and quaternion: Q2.30), the bias within 2e-5 rad/s.
    AttitudeEstimator<float> ef(EstimatorConfig{}, kDt);  // with the stuck check: the samples are noisy
    AttitudeEstimator<Q16> eq(EstimatorConfig{}, kDt);
    std::mt19937 rng(11);
    std::normal_distribution<double> gn(0.0, 0.002), an(0.0, 0.02), mn(0.0, 0.001);
    Eigen::Quaterniond truth = fromEuler(0.05, -0.03, 0.4);
    double worst = 0.0, worstBias = 0.0;
    for (int n = 0; n < 20000; ++n) {
        const double t = n * kDt;
        const Eigen::Vector3d w = t < 1.0 ? Eigen::Vector3d::Zero()
                                          : Eigen::Vector3d(2.0 * std::sin(1.3 * t), 1.5 * std::sin(0.7 * t + 1.0),
                                                            1.0 * std::cos(0.4 * t));
        truth = (truth * Eigen::Quaterniond(Eigen::AngleAxisd(w.norm() * kDt, w.norm() > 0 ? w.normalized() : Eigen::Vector3d::UnitX())))
                    .normalized();
        const Eigen::Vector3d g = w + Eigen::Vector3d(0.02, -0.02, 0.01) + Eigen::Vector3d(gn(rng), gn(rng), gn(rng));
        const Eigen::Vector3d a = truth.conjugate() * Eigen::Vector3d(0, 0, -kG) + Eigen::Vector3d(an(rng), an(rng), an(rng));
        if (n % 10 == 0) {
            const F3 m = toF3(truth.conjugate() * earthField() + Eigen::Vector3d(mn(rng), mn(rng), mn(rng)));
            ef.updateMag(m);
            eq.updateMag(m);
        }
        ef.updateImu(toF3(g), toF3(a));
        eq.updateImu(toF3(g), toF3(a));
        ASSERT_EQ(ef.output().aligned, eq.output().aligned) << n;
        ASSERT_EQ(ef.output().faults, eq.output().faults) << n;
        if (ef.output().aligned) {
            worst = std::max(worst, angleBetween(quatOf<float>(ef.output()), quatOf<Q16>(eq.output())));
            for (int i = 0; i < 3; ++i) worstBias = std::max(worstBias, std::abs(d(ef.output().bias(i)) - d(eq.output().bias(i))));
        }
    }
    EXPECT_LT(worst, 2e-4);
    EXPECT_LT(worstBias, 2e-5);
    // And both track the truth: while the rates exceed biasLearnMaxRate the bias is not learned,
    // and a complementary filter holds an unlearned bias b at an error b / w: 0.02 / 0.2 = 0.1 rad.
    EXPECT_LT(angleBetween(quatOf<Q16>(eq.output()), truth), 0.15);
    std::printf("Q16 vs float: attitude %.3g rad, bias %.3g rad/s\n", worst, worstBias);
}

TEST(EstimatorQ16, IsDeterministicBitForBit) {
    // Two estimators fed the same samples agree to the bit (no hidden state outside the object),
    // and a different sample stream gives a different stream of outputs.
    const auto run = [](double amplitude) {
        AttitudeEstimator<Q16> e(EstimatorConfig{}, kDt);
        std::uint64_t h = 1469598103934665603ull;
        const auto mix = [&h](std::int32_t v) {
            h ^= static_cast<std::uint32_t>(v);
            h *= 1099511628211ull;
        };
        for (int n = 0; n < 3000; ++n) {
            const float s = static_cast<float>(amplitude * std::sin(n * 0.01));
            if (n % 10 == 0) e.updateMag(F3{0.25f, 0.01f * s, 0.43f});
            e.updateImu(F3{s, 0.5f * s, -0.2f * s}, F3{0.1f * s, 0.2f, -9.8f});
            const auto& o = e.output();
            for (int i = 0; i < 3; ++i) {
                mix(o.euler(i).raw());
                mix(o.rates(i).raw());
                mix(o.bias(i).raw());
            }
        }
        return h;
    };
    EXPECT_EQ(run(0.3), run(0.3));
    EXPECT_NE(run(0.3), run(0.31));
}

TEST(EstimatorQ16, RaisesNoOverflowInNormalUse) {
    // The estimator's arithmetic never saturates in its ranges: the law's sticky overflow flag
    // (ScalarStatus) must not be raised by it. Extremes: full-scale rates, 1.4 g, the limits.
    fsmc::fixed::clearOverflow();
    EstimatorConfig c;
    c.accelNormTolerance = 0.4;
    c.gyroCutoffHz = 400.0 * 0.999;  // just below 0.4 x 1 kHz
    AttitudeEstimator<Q16> e(c, kDt);
    for (int n = 0; n < 5000; ++n) {
        const float s = (n / 7) % 2 == 0 ? 1.0f : -1.0f;
        if (n % 10 == 0) e.updateMag(F3{0.6f * s, -0.6f, 0.6f});
        e.updateImu(F3{32.6f * s, -32.6f * s, 32.6f}, F3{0, 0, static_cast<float>(-1.39 * kG * s)});
    }
    EXPECT_FALSE(fsmc::fixed::overflowed());
}

TEST(EstimatorConfigCheck, RefusesOutOfRangeWithOneSentence) {
    EXPECT_EQ(est::checkEstimatorConfig(EstimatorConfig{}, 0.001), nullptr);
    EXPECT_EQ(est::checkEstimatorConfig(EstimatorConfig{}, 0.002), nullptr);
    EstimatorConfig c;
    c.gyroCutoffHz = 200.0;  // 0.4 x 500 Hz
    EXPECT_STREQ(est::checkEstimatorConfig(c, 0.002), "gyroCutoffHz must be 0 (off) or in (0, 0.4 x the IMU rate) Hz");
    EXPECT_EQ(est::checkEstimatorConfig(c, 0.001), nullptr);
    c = EstimatorConfig{};
    c.accelWeight = 1.5;
    EXPECT_STREQ(est::checkEstimatorConfig(c, 0.001), "accelWeight must be in [0, 1] 1/s");
    c = EstimatorConfig{};
    c.alignTime = 5.0;
    EXPECT_STREQ(est::checkEstimatorConfig(c, 0.0001), "alignTime must span at most 20000 IMU samples");
    EXPECT_STREQ(est::checkEstimatorConfig(EstimatorConfig{}, 0.0), "the IMU sample period must be in (0, 0.05] s");
}

}  // namespace
