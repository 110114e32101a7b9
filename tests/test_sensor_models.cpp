// The vehicle's sensor models (sim_host/core/include/fsmc/sim/sensor_models.hpp) against closed
// forms: gravity through the attitude, the Earth's field, the noise from its density, the random
// walk's variance growth, the 16-bit step and the range, the rotors' vibration frequency, the
// latency, and the streams' independence.
#include "fsmc/sim/sensor_models.hpp"

#include "fsmc/sim/sil_config.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <vector>

namespace fsmc::sim {
namespace {

constexpr double kDt = 0.001;
constexpr double kG = 9.80665;
constexpr double kPi = std::numbers::pi;

ImuModelConfig ideal() {
    ImuModelConfig c;
    c.errors = false;
    return c;
}

/// Only white noise on both sensors (no bias, walk, scale, cross-axis, quantisation).
ImuModelConfig noiseOnly() {
    ImuModelConfig c;
    for (InertialErrors* e : {&c.gyro, &c.accel}) {
        e->bias = {0, 0, 0};
        e->biasRandomWalk = 0.0;
        e->scale = {0, 0, 0};
        e->misalignment = {0, 0, 0};
        e->quantize = false;
    }
    c.vibration = 0.0;
    return c;
}

Eigen::Vector3d accelOf(const hal::ImuSample& s) { return {s.accel[0], s.accel[1], s.accel[2]}; }
Eigen::Vector3d gyroOf(const hal::ImuSample& s) { return {s.gyro[0], s.gyro[1], s.gyro[2]}; }

TEST(SensorModels, LevelAtRestMeasuresMinusGAndNoRate) {
    SensorModels m(ideal(), MagModelConfig{}, kDt, 1);
    const hal::ImuSample s = m.imu(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), nullptr);
    EXPECT_EQ(s.accel[0], 0.0f);
    EXPECT_EQ(s.accel[1], 0.0f);
    EXPECT_FLOAT_EQ(s.accel[2], static_cast<float>(-kG));
    EXPECT_EQ(s.gyro[0], 0.0f);
}

TEST(SensorModels, GravityThroughTheAttitude) {
    SensorModels m(ideal(), MagModelConfig{}, kDt, 1);
    // Rolled right by 90°: the body's y axis points down, the specific force (up) is -y.
    Eigen::Vector3d a = accelOf(m.imu({kPi / 2, 0, 0}, Eigen::Vector3d::Zero(), nullptr));
    EXPECT_NEAR(a(0), 0.0, 1e-6);
    EXPECT_NEAR(a(1), -kG, 1e-5);
    EXPECT_NEAR(a(2), 0.0, 1e-5);
    // Nose up by 90°: x points up, +g on x.
    a = accelOf(m.imu({0, kPi / 2, 0}, Eigen::Vector3d::Zero(), nullptr));
    EXPECT_NEAR(a(0), kG, 1e-5);
    EXPECT_NEAR(a(2), 0.0, 1e-5);
    // 30° roll: (0, -g sin 30°, -g cos 30°); the heading changes nothing.
    a = accelOf(m.imu({kPi / 6, 0, 1.234}, Eigen::Vector3d::Zero(), nullptr));
    EXPECT_NEAR(a(0), 0.0, 1e-6);
    EXPECT_NEAR(a(1), -4.903325, 1e-5);
    EXPECT_NEAR(a(2), -8.492808, 1e-5);
    // The gyro measures the body rates.
    const Eigen::Vector3d g = gyroOf(m.imu(Eigen::Vector3d::Zero(), {0.1, -0.2, 0.3}, nullptr));
    EXPECT_FLOAT_EQ(static_cast<float>(g(0)), 0.1f);
    EXPECT_FLOAT_EQ(static_cast<float>(g(1)), -0.2f);
    EXPECT_FLOAT_EQ(static_cast<float>(g(2)), 0.3f);
}

TEST(SensorModels, MagnetometerAtInclination60) {
    MagModelConfig mc;  // 0.5 G, 60° down, declination 0
    const Eigen::Vector3d n = earthField(mc);
    EXPECT_NEAR(n(0), 0.25, 1e-12);
    EXPECT_NEAR(n(1), 0.0, 1e-12);
    EXPECT_NEAR(n(2), 0.4330127018922193, 1e-12);
    SensorModels m(ideal(), mc, kDt, 1);
    auto s = m.mag(0, Eigen::Vector3d::Zero());
    ASSERT_TRUE(s.has_value());
    EXPECT_NEAR(s->field[0], 0.25, 1e-6);
    EXPECT_NEAR(s->field[1], 0.0, 1e-6);
    EXPECT_NEAR(s->field[2], 0.4330127, 1e-6);
    // Heading east (psi 90°): north lies to the left, -y.
    s = m.mag(10, {0, 0, kPi / 2});
    ASSERT_TRUE(s.has_value());
    EXPECT_NEAR(s->field[0], 0.0, 1e-6);
    EXPECT_NEAR(s->field[1], -0.25, 1e-6);
    EXPECT_NEAR(s->field[2], 0.4330127, 1e-6);
    // Declination 10° east: the horizontal field turns by 10° toward east.
    mc.declination = 10.0 * kPi / 180.0;
    EXPECT_NEAR(earthField(mc)(1), 0.25 * std::sin(mc.declination), 1e-12);
}

TEST(SensorModels, HardAndSoftIron) {
    ImuModelConfig ic = noiseOnly();
    MagModelConfig mc;
    mc.noise = 0.0;
    mc.resolution = 0.0;
    mc.hardIron = {0.1, -0.05, 0.02};
    mc.softIron = {1.1, 0.05, 0, 0.05, 0.9, 0, 0, 0, 1.0};
    SensorModels m(ic, mc, kDt, 1);
    const auto s = m.mag(0, Eigen::Vector3d::Zero());  // body = (0.25, 0, 0.4330)
    ASSERT_TRUE(s.has_value());
    EXPECT_NEAR(s->field[0], 1.1 * 0.25 + 0.1, 1e-6);
    EXPECT_NEAR(s->field[1], 0.05 * 0.25 - 0.05, 1e-6);
    EXPECT_NEAR(s->field[2], 0.4330127 + 0.02, 1e-6);
}

TEST(SensorModels, MagnetometerRate) {
    MagModelConfig mc;
    for (const auto& [rate, expected] : {std::pair{100.0, 100}, {30.0, 30}, {1000.0, 1000}, {7.0, 7}}) {
        mc.rateHz = rate;
        SensorModels m(ideal(), mc, kDt, 1);
        int n = 0;
        for (std::int64_t k = 0; k < 1000; ++k) n += m.mag(k, Eigen::Vector3d::Zero()).has_value() ? 1 : 0;
        EXPECT_EQ(n, expected) << rate;
    }
    mc.rateHz = 100.0;
    SensorModels m(ideal(), mc, kDt, 1);
    EXPECT_TRUE(m.magDue(0));
    EXPECT_FALSE(m.magDue(9));
    EXPECT_TRUE(m.magDue(10));
}

TEST(SensorModels, WhiteNoiseStdFromTheDensity) {
    // ICM-42688-P: 0.0028 dps/√Hz at 1 kHz: σ = 4.8869e-5 · √500 = 1.0928e-3 rad/s; accel 70 µg/√Hz:
    // 6.8647e-4 · √500 = 0.015350 m/s².
    EXPECT_NEAR(whiteNoiseSigma(0.0028 * kPi / 180.0, 1000.0), 1.09275e-3, 1e-8);
    EXPECT_NEAR(whiteNoiseSigma(70e-6 * kG, 1000.0), 0.0153499, 1e-7);
    SensorModels m(noiseOnly(), MagModelConfig{}, kDt, 7);
    EXPECT_NEAR(m.gyroModel().noiseSigma(), 1.09275e-3, 1e-8);
    constexpr int kN = 20000;
    Eigen::Vector3d sg = Eigen::Vector3d::Zero(), sg2 = sg, sa = sg, sa2 = sg;
    const Eigen::Vector3d rates(0.1, 0.2, -0.3);
    const Eigen::Vector3d level(0.0, 0.0, -kG);
    for (int i = 0; i < kN; ++i) {
        const hal::ImuSample s = m.imu(Eigen::Vector3d::Zero(), rates, nullptr);
        const Eigen::Vector3d eg = gyroOf(s) - rates, ea = accelOf(s) - level;
        sg += eg;
        sg2 += eg.cwiseProduct(eg);
        sa += ea;
        sa2 += ea.cwiseProduct(ea);
    }
    const double tolerance = 3.0 / std::sqrt(2.0 * kN);  // 3 σ of a sample std, relative
    for (Eigen::Index i = 0; i < 3; ++i) {
        const double stdG = std::sqrt(sg2(i) / kN - (sg(i) / kN) * (sg(i) / kN));
        const double stdA = std::sqrt(sa2(i) / kN - (sa(i) / kN) * (sa(i) / kN));
        EXPECT_NEAR(stdG / 1.09275e-3, 1.0, tolerance + 1e-3) << i;  // + float rounding of the sample
        EXPECT_NEAR(stdA / 0.0153499, 1.0, tolerance + 1e-3) << i;
        EXPECT_NEAR(sg(i) / kN, 0.0, 3.0 * 1.09275e-3 / std::sqrt(kN) + 1e-6) << i;
    }
}

TEST(SensorModels, BiasRandomWalkVarianceGrowsLinearly) {
    // rw = 1e-3 rad/s/√s: the bias's variance over seeds is rw² t, 1e-6 at 1 s, 0.25e-6 at 0.25 s.
    InertialErrors e;
    e.biasRandomWalk = 1e-3;
    e.range = 34.9;
    e.quantize = false;
    constexpr int kSeeds = 600;
    double v250 = 0.0, v1000 = 0.0;
    for (int seed = 0; seed < kSeeds; ++seed) {
        InertialSensorModel g(e, true, kDt, 1000u + static_cast<std::uint64_t>(seed), 5000u + static_cast<std::uint64_t>(seed));
        for (int k = 0; k < 1000; ++k) {
            (void)g.measure(Eigen::Vector3d::Zero());
            if (k == 249) v250 += g.bias().squaredNorm() / 3.0;
        }
        v1000 += g.bias().squaredNorm() / 3.0;
    }
    v250 /= kSeeds;
    v1000 /= kSeeds;
    // 3 axes x 600 seeds: the variance estimate's relative std is √(2/1800) = 0.033.
    EXPECT_NEAR(v1000 / 1e-6, 1.0, 0.1);
    EXPECT_NEAR(v250 / 0.25e-6, 1.0, 0.1);
}

TEST(SensorModels, QuantisationStepAndSaturation) {
    InertialErrors e;
    e.range = 2000.0 * kPi / 180.0;
    InertialSensorModel g(e, true, kDt, 1, 2);
    const double step = 34.906585039886590 / 32768.0;  // 1.0653e-3 rad/s (16.4 LSB/dps)
    EXPECT_DOUBLE_EQ(g.step(), step);
    Eigen::Vector3d y = g.measure({5.3 * step, -5.6 * step, 0.49 * step});
    EXPECT_DOUBLE_EQ(y(0), 5.0 * step);
    EXPECT_DOUBLE_EQ(y(1), -6.0 * step);
    EXPECT_DOUBLE_EQ(y(2), 0.0);
    // Beyond the range: the largest code +32767 steps, the smallest -32768 steps (= -range).
    y = g.measure({50.0, -50.0, 34.9});
    EXPECT_DOUBLE_EQ(y(0), 32767.0 * step);
    EXPECT_DOUBLE_EQ(y(1), -e.range);
    EXPECT_DOUBLE_EQ(y(2), 32762.0 * step);  // 34.9 / step = 32761.8
    // Not quantised: clamped to the range exactly.
    e.quantize = false;
    InertialSensorModel raw(e, true, kDt, 1, 2);
    EXPECT_EQ(raw.step(), 0.0);
    y = raw.measure({50.0, -50.0, 1.2345});
    EXPECT_DOUBLE_EQ(y(0), e.range);
    EXPECT_DOUBLE_EQ(y(1), -e.range);
    EXPECT_DOUBLE_EQ(y(2), 1.2345);
}

TEST(SensorModels, ScaleMisalignmentAndBias) {
    InertialErrors e;
    e.bias = {0.01, -0.02, 0.03};
    e.scale = {0.005, -0.003, 0.002};
    e.misalignment = {0.01, 0.02, -0.01};
    e.range = 34.9;
    e.quantize = false;
    InertialSensorModel g(e, true, kDt, 1, 2);
    const Eigen::Vector3d y = g.measure({1.0, 2.0, -1.0});
    EXPECT_DOUBLE_EQ(y(0), 1.005 * 1.0 + 0.01 * 2.0 + 0.02 * -1.0 + 0.01);
    EXPECT_DOUBLE_EQ(y(1), 0.01 * 1.0 + 0.997 * 2.0 - 0.01 * -1.0 - 0.02);
    EXPECT_DOUBLE_EQ(y(2), 0.02 * 1.0 - 0.01 * 2.0 + 1.002 * -1.0 + 0.03);
    // Errors off: the truth, whatever the errors say (here a rate beyond the range).
    InertialSensorModel off(e, false, kDt, 1, 2);
    EXPECT_EQ(off.measure({50.0, 2.0, -1.0}), Eigen::Vector3d(50.0, 2.0, -1.0));
}

TEST(SensorModels, DefaultsAreTheDatasheetFigures) {
    const ImuModelConfig c;
    EXPECT_NEAR(c.gyro.noiseDensity, 4.8869e-5, 1e-9);   // 0.0028 dps/√Hz
    EXPECT_NEAR(c.gyro.range, 34.9066, 1e-4);            // ±2000 dps
    EXPECT_NEAR(c.gyro.bias[0], 8.7266e-3, 1e-7);        // 0.5 dps
    EXPECT_NEAR(c.accel.noiseDensity, 6.8647e-4, 1e-8);  // 70 µg/√Hz
    EXPECT_NEAR(c.accel.range, 156.9064, 1e-4);          // ±16 g
    const MagModelConfig m;
    EXPECT_DOUBLE_EQ(m.field, 0.5);
    EXPECT_NEAR(m.inclination * 180.0 / kPi, 60.0, 1e-12);
    EXPECT_DOUBLE_EQ(m.rateHz, 100.0);
}

TEST(SensorModels, VibrationAtTheRotorFrequencyScalesWithSpeedSquared) {
    ImuModelConfig c = noiseOnly();
    c.accel.noiseDensity = 0.0;
    c.vibration = 0.5;
    constexpr double kHover = 495.0;  // rad/s (78.8 Hz)
    SensorModels m(c, MagModelConfig{}, kDt, 3, kHover);
    const std::array<double, 4> speeds{kHover, 0.0, 0.0, 0.0};
    int crossings = 0;
    double prev = 0.0, peak = 0.0;
    constexpr int kN = 2000;  // 2 s
    for (int k = 0; k < kN; ++k) {
        const double ax = accelOf(m.imu(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), &speeds))(0);
        if (k > 0 && (ax > 0.0) != (prev > 0.0)) ++crossings;
        prev = ax;
        peak = std::max(peak, std::abs(ax));
    }
    // Two zero crossings per revolution: 2 · 495 · 2 s / 2π = 315.1.
    EXPECT_NEAR(crossings, 315, 2);
    EXPECT_NEAR(peak, 0.5, 0.01);
    // At √2 the hover speed: twice the amplitude (ω²).
    SensorModels fast(c, MagModelConfig{}, kDt, 3, kHover);
    const std::array<double, 4> faster{kHover * std::sqrt(2.0), 0.0, 0.0, 0.0};
    peak = 0.0;
    for (int k = 0; k < kN; ++k) {
        peak = std::max(peak, std::abs(accelOf(fast.imu(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), &faster))(1)));
    }
    EXPECT_NEAR(peak, 1.0, 0.02);
    // No rotors, or the errors off: none.
    c.errors = false;
    SensorModels none(c, MagModelConfig{}, kDt, 3, kHover);
    EXPECT_FLOAT_EQ(none.imu(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), &speeds).accel[0], 0.0f);
}

TEST(SensorModels, LatencyDelaysByWholeTicks) {
    ImuModelConfig c = ideal();
    c.latencyTicks = 2;
    SensorModels m(c, MagModelConfig{}, kDt, 1);
    std::vector<float> got;
    for (int k = 0; k < 6; ++k) got.push_back(m.imu(Eigen::Vector3d::Zero(), {0.1 * k, 0, 0}, nullptr).gyro[0]);
    EXPECT_EQ(got[0], 0.0f);  // the first measurement, until two more have been made
    EXPECT_EQ(got[1], 0.0f);
    EXPECT_EQ(got[2], 0.0f);
    EXPECT_FLOAT_EQ(got[3], 0.1f);
    EXPECT_FLOAT_EQ(got[5], 0.3f);
}

TEST(SensorModels, EachErrorItsOwnStream) {
    ImuModelConfig a = noiseOnly();
    ImuModelConfig b = a;
    b.accel.noiseDensity = 0.0;  // accel noise off
    b.gyro.biasRandomWalk = 1e-3;  // gyro walk on
    SensorModels ma(a, MagModelConfig{}, kDt, 42), mb(b, MagModelConfig{}, kDt, 42), mc(a, MagModelConfig{}, kDt, 43);
    bool differsWithSeed = false;
    for (int k = 0; k < 100; ++k) {
        const auto sa = ma.imu(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), nullptr);
        const auto sb = mb.imu(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), nullptr);
        const auto sc = mc.imu(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), nullptr);
        // The gyro's first sample is the same draw (its bias walks from the next sample on).
        if (k == 0) {
            EXPECT_EQ(sa.gyro[0], sb.gyro[0]);
        }
        differsWithSeed = differsWithSeed || sa.gyro[0] != sc.gyro[0];
        EXPECT_FLOAT_EQ(static_cast<float>(sb.accel[2]), static_cast<float>(-kG));
    }
    EXPECT_TRUE(differsWithSeed);
    // The same seed and configuration: the same samples bit for bit.
    SensorModels r1(ImuModelConfig{}, MagModelConfig{}, kDt, 9), r2(ImuModelConfig{}, MagModelConfig{}, kDt, 9);
    for (int k = 0; k < 50; ++k) {
        const auto s1 = r1.imu({0.1, 0.2, 0.3}, {0.01, 0.02, 0.03}, nullptr);
        const auto s2 = r2.imu({0.1, 0.2, 0.3}, {0.01, 0.02, 0.03}, nullptr);
        EXPECT_EQ(s1.gyro, s2.gyro);
        EXPECT_EQ(s1.accel, s2.accel);
    }
}

TEST(SensorModels, GyroNoiseUnchangedWhenTheWalkIsSwitchedOn) {
    // With a walk, the gyro's sample is the no-walk sample plus the bias it had walked to.
    ImuModelConfig a = noiseOnly();
    ImuModelConfig b = a;
    b.gyro.biasRandomWalk = 1e-3;
    SensorModels ma(a, MagModelConfig{}, kDt, 5), mb(b, MagModelConfig{}, kDt, 5);
    for (int k = 0; k < 200; ++k) {
        const Eigen::Vector3d walkBefore = mb.gyroBias();
        const auto sa = ma.imu(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), nullptr);
        const auto sb = mb.imu(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), nullptr);
        EXPECT_NEAR(sb.gyro[1] - sa.gyro[1], walkBefore(1), 1e-8) << k;
    }
    EXPECT_GT(mb.gyroBias().norm(), 1e-5);
}

TEST(SensorModels, ConfigRefusesAMagnetometerFasterThanTheTickAndASingularSoftIron) {
    SilConfig imu = defaultConfig();
    imu.fc.sensors = node::SensorSource::Imu;
    SilConfig c = imu;
    c.mag.rateHz = 1500.0;  // dt 1 ms
    EXPECT_THROW(validate(c), std::invalid_argument);
    c.mag.rateHz = 1000.0;
    EXPECT_NO_THROW(validate(c));
    c.fc.sensors = node::SensorSource::State;  // the magnetometer unused: no rule
    c.mag.rateHz = 1500.0;
    EXPECT_NO_THROW(validate(c));
    c = imu;
    c.mag.softIron = {1, 0, 0, 0, -1, 0, 0, 0, 1};
    EXPECT_THROW(validate(c), std::invalid_argument);
    c.mag.softIron = {1.1, 0.05, 0, 0.05, 0.9, 0, 0, 0, 1.0};
    EXPECT_NO_THROW(validate(c));
}

}  // namespace
}  // namespace fsmc::sim
