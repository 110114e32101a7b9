// node::EstimatedAttitude, the FC's attitude source with sensors imu (estimated_attitude.hpp):
// the Q16 estimate's exact way into the float AttitudeSample, and the adapter's gating.
#include "fsmc/node/estimated_attitude.hpp"

#include "fsmc/math/q16.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>

namespace {

using fsmc::Q16;
using fsmc::node::floatOfFixed;

float castOf(std::int32_t raw) { return static_cast<float>(Q16::fromRaw(raw)); }

TEST(FloatOfFixed, EqualsTheFloatConversionOnEveryRawValueOfTheAnglesAndRates) {
    // |raw| < 2^22 covers |angle| <= pi (205,887) and |rate| <= 32.767 rad/s (2,147,418): every value.
    for (std::int32_t raw = -(1 << 22); raw <= (1 << 22); ++raw) {
        const float f = floatOfFixed(Q16::fromRaw(raw));
        ASSERT_EQ(f, castOf(raw)) << raw;
        ASSERT_EQ(fsmc::fixed::fromFloatBits<Q16>(f).raw(), raw) << raw;  // back bit for bit
    }
}

TEST(FloatOfFixed, RoundsWideValuesTiesToEvenAsTheConversion) {
    // Beyond 24 significant bits the float is the nearest, ties to even.
    EXPECT_EQ(floatOfFixed(Q16::fromRaw((1 << 24) + 1)), 256.0f);          // tie: down to even
    EXPECT_EQ(floatOfFixed(Q16::fromRaw((1 << 24) + 3)), 256.0f + 4.0f / 65536.0f);  // tie: up to even
    EXPECT_EQ(floatOfFixed(Q16::fromRaw(0x7FFF'FFFF)), 32768.0f);           // rounds up a binade
    EXPECT_EQ(floatOfFixed(Q16::fromRaw(-0x7FFF'FFFF - 1)), -32768.0f);
    for (std::int32_t raw = 0x7FFF'0000; raw < 0x7FFF'FFFF - 997; raw += 997) {
        ASSERT_EQ(floatOfFixed(Q16::fromRaw(raw)), castOf(raw)) << raw;
        ASSERT_EQ(floatOfFixed(Q16::fromRaw(-raw)), castOf(-raw)) << raw;
    }
}

TEST(FloatOfFixed, FloatIsItself) {
    EXPECT_EQ(floatOfFixed(0.1234567f), 0.1234567f);
    EXPECT_EQ(floatOfFixed(Q16::fromRaw(0)), 0.0f);
    EXPECT_EQ(floatOfFixed(Q16::fromRaw(1)), 1.0f / 65536.0f);
    EXPECT_EQ(floatOfFixed(Q16::fromRaw(-205887)), -205887.0f / 65536.0f);
}

// ---- the adapter over the estimator ----------------------------------------------------------

constexpr float kG = 9.80665f;

/// Specific force at rest with attitude (phi, theta): the body's view of (0, 0, -g) (z down).
std::array<float, 3> restAccel(double phi, double theta) {
    const double g = kG;
    return {static_cast<float>(g * std::sin(theta)), static_cast<float>(-g * std::sin(phi) * std::cos(theta)),
            static_cast<float>(-g * std::cos(phi) * std::cos(theta))};
}

/// Sample k at rest with attitude (phi, theta): the gyro dithers by one 1e-3 rad/s step around 0
/// (a sensor's noise: a bit-for-bit repeat would be a stuck sensor), the accelerometer too.
fsmc::hal::ImuSample restSample(int k, double phi = 0.0, double theta = 0.0) {
    fsmc::hal::ImuSample s{};
    const float d = (k % 2 == 0) ? 1e-3f : -1e-3f;
    s.gyro = {d, -d, d};
    s.accel = restAccel(phi, theta);
    s.accel[2] += d;
    s.stampUs = static_cast<std::uint64_t>(k) * 1000u;
    return s;
}

template <class T>
struct AdapterCase : ::testing::Test {};
using Scalars = ::testing::Types<float, Q16>;
TYPED_TEST_SUITE(AdapterCase, Scalars);

TYPED_TEST(AdapterCase, NoAttitudeUntilAlignedThenTheTiltAndStaleAfterTheTimeout) {
    using T = TypeParam;
    fsmc::estimation::EstimatorConfig cfg;  // alignTime 0.1 s: 100 samples at 1 kHz
    fsmc::node::EstimatedAttitude<T> a(cfg, 0.001, 3);
    fsmc::hal::AttitudeSample x{};
    EXPECT_FALSE(a.read(x));  // no sample yet
    EXPECT_FALSE(a.report().valid);
    int k = 0;
    for (; k < 99; ++k) {
        a.takeImu(restSample(k, 0.3, -0.2));
        ASSERT_FALSE(a.read(x)) << k;  // aligning
        a.ageOneTick();
    }
    EXPECT_NE(a.faults() & fsmc::estimation::kEstAligning, 0);
    for (; k < 200; ++k) {
        a.takeImu(restSample(k, 0.3, -0.2));
        a.ageOneTick();
    }
    ASSERT_TRUE(a.read(x));
    EXPECT_EQ(a.faults() & fsmc::estimation::kEstFailsafeFaults, 0);
    // The tilt of the accelerometer (the estimator's accuracy on a dithered rest sample), heading 0.
    EXPECT_NEAR(x.phi, 0.3, 2e-3);
    EXPECT_NEAR(x.theta, -0.2, 2e-3);
    EXPECT_NEAR(x.psi, 0.0, 2e-3);
    EXPECT_NEAR(x.p, 0.0, 2e-3);
    EXPECT_EQ(x.stampUs, 199'000u);
    const fsmc::node::EstimateReport r = a.report();
    EXPECT_TRUE(r.valid);
    EXPECT_TRUE(r.aligned);
    EXPECT_EQ(r.phi, x.phi);
    EXPECT_EQ(r.theta, x.theta);
    // The sample stays usable timeoutTicks (3) ticks after it came, then none.
    for (int t = 0; t < 2; ++t) {
        a.ageOneTick();
        EXPECT_TRUE(a.read(x)) << t;
    }
    a.ageOneTick();  // 4 ticks old
    EXPECT_FALSE(a.read(x));
    a.takeImu(restSample(k++, 0.3, -0.2));
    EXPECT_TRUE(a.read(x));
    // reset(): aligning again, nothing to read.
    a.reset();
    EXPECT_FALSE(a.read(x));
    a.takeImu(restSample(k++, 0.3, -0.2));
    EXPECT_FALSE(a.read(x));
    EXPECT_EQ(a.imuSamples(), 202u);  // 200 + 2, reset() counted on
}

TYPED_TEST(AdapterCase, AFailsafeFaultLeavesNoAttitudeUntilItClears) {
    using T = TypeParam;
    fsmc::estimation::EstimatorConfig cfg;
    fsmc::node::EstimatedAttitude<T> a(cfg, 0.001, 3);
    fsmc::hal::AttitudeSample x{};
    int k = 0;
    for (; k < 150; ++k) a.takeImu(restSample(k));
    ASSERT_TRUE(a.read(x));
    fsmc::hal::ImuSample bad = restSample(k++);
    bad.gyro[1] = std::numeric_limits<float>::quiet_NaN();
    a.takeImu(bad);
    EXPECT_NE(a.faults() & fsmc::estimation::kEstNonFinite, 0);
    EXPECT_FALSE(a.read(x));  // the fail-safe: the loop commands zero moments
    a.takeImu(restSample(k++));
    EXPECT_TRUE(a.read(x));
    // A stuck gyro (the same sample bit for bit for stuckTime, 100 samples): no attitude.
    const fsmc::hal::ImuSample frozen = restSample(k);
    int n = 0;
    while (a.read(x) && n < 1000) {
        a.takeImu(frozen);
        ++n;
    }
    EXPECT_NE(a.faults() & fsmc::estimation::kEstGyroStuck, 0);
    EXPECT_GE(n, 100);
    EXPECT_LE(n, 102);
}

TEST(EstimatedAttitudeQ16, TheLoopGetsTheEstimatorsRawValuesBack) {
    // The Q16 estimate crosses the float AttitudeSample exactly: the loop's ScalarConvert returns
    // the estimator's raw values bit for bit.
    fsmc::estimation::EstimatorConfig cfg;
    fsmc::node::EstimatedAttitude<Q16> a(cfg, 0.001, 3);
    fsmc::hal::AttitudeSample x{};
    int checked = 0;
    for (int k = 0; k < 400; ++k) {
        fsmc::hal::ImuSample s = restSample(k, 0.5 * std::sin(k * 0.01), 0.3);
        s.gyro = {0.2f + 1e-3f * static_cast<float>(k % 3), -0.1f, 0.05f};
        a.takeImu(s);
        if (!a.read(x)) continue;
        const auto& o = a.estimate();
        using fsmc::fixed::fromFloatBits;
        ASSERT_EQ(fromFloatBits<Q16>(x.phi).raw(), o.euler(0).raw()) << k;
        ASSERT_EQ(fromFloatBits<Q16>(x.theta).raw(), o.euler(1).raw()) << k;
        ASSERT_EQ(fromFloatBits<Q16>(x.psi).raw(), o.euler(2).raw()) << k;
        ASSERT_EQ(fromFloatBits<Q16>(x.p).raw(), o.rates(0).raw()) << k;
        ASSERT_EQ(fromFloatBits<Q16>(x.q).raw(), o.rates(1).raw()) << k;
        ASSERT_EQ(fromFloatBits<Q16>(x.r).raw(), o.rates(2).raw()) << k;
        ++checked;
    }
    EXPECT_GE(checked, 290);
    EXPECT_NE(a.estimate().euler(2).raw(), 0);  // the yaw rate integrated: a non-trivial value crossed
}

TEST(EstimatedAttitudeQ16, ReadQ16IsReadConvertedBitForBit) {
    // The loop of a Q16 law takes readQ16() instead of read() + ScalarConvert: the reference is
    // that old path, on every sample (aligning, usable, stale, dropped, a gyro past 256 rad/s).
    fsmc::estimation::EstimatorConfig cfg;
    fsmc::node::EstimatedAttitude<Q16> a(cfg, 0.001, 3);
    fsmc::hal::AttitudeSample x{};
    fsmc::hal::AttitudeSampleQ16 q{};
    EXPECT_EQ(a.readQ16(q), fsmc::hal::Q16Read::None);  // no sample yet, as read()
    int samples = 0, wide = 0;
    for (int k = 0; k < 700; ++k) {
        fsmc::hal::ImuSample s = restSample(k, 0.5 * std::sin(k * 0.01), 0.3);
        s.gyro = {0.2f + 1e-3f * static_cast<float>(k % 3), -0.1f, 0.05f};
        if (k >= 600) s.gyro[0] = 300.0f + static_cast<float>(k % 2);  // > 256 rad/s: past 24 bits of Q16 (the estimator's fail-safe)
        if (k % 50 != 7) a.takeImu(s);
        for (int t = 0; t < (k % 97 == 0 ? 5 : 1); ++t) a.ageOneTick();  // now and then stale
        const bool got = a.read(x);
        const fsmc::hal::Q16Read r = a.readQ16(q);
        if (!got) {
            ASSERT_EQ(r, fsmc::hal::Q16Read::None) << k;
            continue;
        }
        using fsmc::fixed::fromFloatBits;
        const std::array<float, 6> v{x.phi, x.theta, x.psi, x.p, x.q, x.r};
        bool inFloat = true;
        for (float f : v) inFloat = inFloat && std::fabs(f) < 256.0f;
        if (!inFloat) {
            ASSERT_EQ(r, fsmc::hal::Q16Read::UseFloat) << k;
            ++wide;
            continue;
        }
        ASSERT_EQ(r, fsmc::hal::Q16Read::Sample) << k;
        for (std::size_t i = 0; i < 3; ++i) {
            ASSERT_EQ(q.euler[i], fromFloatBits<Q16>(v[i]).raw()) << k << " " << i;
            ASSERT_EQ(q.rates[i], fromFloatBits<Q16>(v[3 + i]).raw()) << k << " " << i;
        }
        ASSERT_EQ(q.stampUs, x.stampUs);
        ++samples;
    }
    EXPECT_GE(samples, 450);
    EXPECT_EQ(wide, 0);  // such rates are the estimator's fail-safe (None), never a wide sample
    // The float estimate has no Q16 sample: the loop reads the floats.
    fsmc::node::EstimatedAttitude<float> f(cfg, 0.001, 3);
    for (int k = 0; k < 150; ++k) f.takeImu(restSample(k));
    ASSERT_TRUE(f.read(x));
    EXPECT_EQ(f.readQ16(q), fsmc::hal::Q16Read::UseFloat);
}

TEST(EstimatedAttitude, ARetuneKeepsTheEstimate) {
    fsmc::estimation::EstimatorConfig cfg;
    fsmc::node::EstimatedAttitude<float> a(cfg, 0.001, 3);
    for (int k = 0; k < 150; ++k) a.takeImu(restSample(k, 0.2, 0.1));
    const auto before = a.estimate();
    cfg.accelWeight = 0.5;
    cfg.gyroCutoffHz = 20.0;
    a.configure(cfg, 0.001);
    EXPECT_EQ(a.estimate().euler, before.euler);
    EXPECT_EQ(a.estimate().aligned, true);
    EXPECT_EQ(a.estimator().config().accelWeight, 0.5);
    fsmc::hal::AttitudeSample x{};
    EXPECT_TRUE(a.read(x));
}

}  // namespace
