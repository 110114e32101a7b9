// The attitude estimator's settings, in physical units (firmware/include/fsmc/estimation/
// attitude_estimator.hpp; docs/estimator.md). Defaults and their origins (PX4's
// attitude_estimator_q parameters, Betaflight's imu.c) are in docs/design-choices.md.
#pragma once

#include <cstdint>

namespace fsmc::estimation {

struct EstimatorConfig {
    double accelWeight = 0.2;      ///< complementary filter gain of the accelerometer's tilt correction [1/s] (PX4 ATT_W_ACC)
    double magWeight = 0.1;        ///< gain of the magnetometer's heading correction [1/s] (PX4 ATT_W_MAG)
    double gyroBiasWeight = 0.1;   ///< gyro-bias integral gain [1/s] (PX4 ATT_W_GYRO_BIAS)
    double biasLimit = 0.05;       ///< |each bias estimate| limit [rad/s] (PX4 ATT_BIAS_MAX)
    double gyroCutoffHz = 40.0;    ///< gyro low-pass before the law [Hz]; 0: none (PX4 IMU_GYRO_CUTOFF)
    double magDeclination = 0.0;   ///< local magnetic declination [rad]: heading = magnetic heading + this
    /// The accelerometer corrects tilt only while |a| is within this fraction of g (0.2: 0.8 .. 1.2 g);
    /// beyond it the correction is skipped and the fault counted.
    double accelNormTolerance = 0.2;
    double alignTime = 0.1;        ///< initial alignment: the first samples averaged over this [s]
    double stuckTime = 0.1;        ///< a sensor whose three axes repeat bit for bit this long is stuck [s]
    double magTimeout = 0.5;       ///< no magnetometer sample for this long: heading held on the gyro, fault [s]
    friend constexpr bool operator==(const EstimatorConfig&, const EstimatorConfig&) noexcept = default;
};

/// Fault bits of the estimator (Output::faults); what the FC's faults and fail-safe read.
enum EstimatorFault : std::uint16_t {
    kEstAligning = 1u << 0,        ///< not aligned yet: no attitude to fly on
    kEstAccelNorm = 1u << 1,       ///< |a| outside the tolerance: tilt correction skipped
    kEstGyroSaturated = 1u << 2,   ///< a gyro axis at its range
    kEstAccelSaturated = 1u << 3,  ///< an accelerometer axis at its range
    kEstGyroStuck = 1u << 4,       ///< the gyro repeats its sample bit for bit (stuckTime)
    kEstAccelStuck = 1u << 5,      ///< the accelerometer repeats its sample (stuckTime)
    kEstMagStuck = 1u << 6,        ///< the magnetometer repeats its sample
    kEstMagMissing = 1u << 7,      ///< no magnetometer sample within magTimeout: heading on the gyro only
    kEstNonFinite = 1u << 8,       ///< a NaN/Inf sample (not used)
};

/// The faults that leave no attitude to fly on: the FC commands zero moments (its fail-safe).
inline constexpr std::uint16_t kEstFailsafeFaults = kEstAligning | kEstGyroStuck | kEstGyroSaturated | kEstNonFinite;

}  // namespace fsmc::estimation
