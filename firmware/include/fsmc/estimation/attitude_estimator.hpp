// The flight controller's attitude estimate from a gyro, an accelerometer and a magnetometer: a
// quaternion complementary filter with gyro-bias estimation in the manner of PX4's
// attitude_estimator_q and Mahony's (docs/estimator.md). Pure: no I/O, no clock (the IMU's sample
// period is configured; one updateImu per sample), no allocation, templated on the scalar (float
// or fixed::Q16) like control/'s laws.
//
// API first (issue 24): the body below integrates the gyro only; the corrections, the alignment,
// the gyro low-pass and the fault detection follow in the next commits without changing the API.
#pragma once

#include "fsmc/estimation/estimator_config.hpp"
#include "fsmc/math/quaternion.hpp"
#include "fsmc/math/scalar.hpp"

#include <array>
#include <cstdint>

namespace fsmc::estimation {

template <class T>  // float or fixed::Q16 (math/fixed.hpp)
class AttitudeEstimator {
public:
    using Scalar = T;
    using Vec3 = math::Vec3<T>;

    struct Output {
        math::Quaternion<T> q{T(0), T(0), T(0), T(1)};  ///< body relative to the level frame (x, y, z, w)
        Vec3 euler = Vec3::Zero();  ///< phi, theta, psi (Z-Y-X) [rad], psi in [-pi, pi]
        Vec3 rates = Vec3::Zero();  ///< gyro minus bias, low-passed: what the law flies [rad/s]
        Vec3 bias = Vec3::Zero();   ///< the gyro-bias estimate (gyro = rate + bias) [rad/s]
        std::uint16_t faults = kEstAligning;  ///< kEst* bits after the last update
        bool aligned = false;
    };

    /// Events since construction (reset() keeps them).
    struct Counters {
        std::uint64_t imuSamples = 0;      ///< updateImu calls
        std::uint64_t magSamples = 0;      ///< updateMag calls
        std::uint64_t accelRejected = 0;   ///< |a| outside 1 +- accelNormTolerance g: no tilt correction
        std::uint64_t nonFinite = 0;       ///< IMU samples with a NaN/Inf (not used)
        std::uint64_t magRejected = 0;     ///< magnetometer samples not used (NaN/Inf, zero field)
        std::uint64_t gyroSaturated = 0;   ///< IMU samples with a gyro axis at its range
        std::uint64_t accelSaturated = 0;  ///< IMU samples with an accelerometer axis at its range
        std::uint64_t gyroStuck = 0;       ///< IMU samples flagged kEstGyroStuck
        std::uint64_t accelStuck = 0;      ///< IMU samples flagged kEstAccelStuck
        std::uint64_t magStuck = 0;        ///< magnetometer samples flagged kEstMagStuck
        std::uint64_t magTimeouts = 0;     ///< times the magnetometer went missing (kEstMagMissing raised)
        std::uint64_t alignments = 0;      ///< alignments completed
    };

    /// dt: the IMU's sample period [s] (one updateImu per sample).
    AttitudeEstimator(const EstimatorConfig& cfg, double dt) noexcept { configure(cfg, dt); }

    /// Live retune: new gains, limits and filter; the attitude, the bias and the filter's state kept.
    void configure(const EstimatorConfig& cfg, double dt) noexcept {
        cfg_ = cfg;
        halfDt_ = T(0.5 * dt);
    }

    /// Back to aligning (the attitude, bias and filter forgotten).
    void reset() noexcept { out_ = Output{}; }

    /// One IMU sample: gyro [rad/s], accel [m/s^2] (specific force, level at rest (0, 0, -g)).
    void updateImu(const Vec3& gyro, const Vec3& accel) noexcept {
        (void)accel;
        ++counters_.imuSamples;
        auto& q = out_.q;
        const T hx = gyro.x() * halfDt_, hy = gyro.y() * halfDt_, hz = gyro.z() * halfDt_;
        const math::Quaternion<T> d{q.w * hx + q.y * hz - q.z * hy, q.w * hy + q.z * hx - q.x * hz,
                                    q.w * hz + q.x * hy - q.y * hx, -(q.x * hx + q.y * hy + q.z * hz)};
        q = {q.x + d.x, q.y + d.y, q.z + d.z, q.w + d.w};
        out_.rates = gyro;
    }
    /// The same from the HAL's float arrays (hal::ImuSample's fields); a NaN/Inf is refused without
    /// a floating-point operation (the Q16 build stays integer-only).
    void updateImu(const std::array<float, 3>& gyro, const std::array<float, 3>& accel) noexcept {
        updateImu(Vec3{math::ScalarConvert<T>::fromFloat(gyro[0]), math::ScalarConvert<T>::fromFloat(gyro[1]),
                       math::ScalarConvert<T>::fromFloat(gyro[2])},
                  Vec3{math::ScalarConvert<T>::fromFloat(accel[0]), math::ScalarConvert<T>::fromFloat(accel[1]),
                       math::ScalarConvert<T>::fromFloat(accel[2])});
    }

    /// One magnetometer sample [gauss], body frame.
    void updateMag(const Vec3& field) noexcept {
        (void)field;
        ++counters_.magSamples;
    }
    void updateMag(const std::array<float, 3>& field) noexcept {
        updateMag(Vec3{math::ScalarConvert<T>::fromFloat(field[0]), math::ScalarConvert<T>::fromFloat(field[1]),
                       math::ScalarConvert<T>::fromFloat(field[2])});
    }

    [[nodiscard]] const Output& output() const noexcept { return out_; }
    [[nodiscard]] const Counters& counters() const noexcept { return counters_; }
    [[nodiscard]] const EstimatorConfig& config() const noexcept { return cfg_; }

private:
    EstimatorConfig cfg_{};
    T halfDt_{};
    Output out_{};
    Counters counters_{};
};

}  // namespace fsmc::estimation
