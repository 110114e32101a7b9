// The attitude estimator's settings, in physical units (firmware/include/fsmc/estimation/
// attitude_estimator.hpp; docs/estimator.md). Defaults and their origins (PX4's
// attitude_estimator_q parameters, Betaflight's imu.c) are in docs/design-choices.md.
#pragma once

#include <array>
#include <cstdint>

namespace fsmc::estimation {

struct EstimatorConfig {
    double accelWeight = 0.2;      ///< complementary filter gain of the accelerometer's tilt correction [1/s], [0, 1] (PX4 ATT_W_ACC)
    double magWeight = 0.1;        ///< gain of the magnetometer's heading correction [1/s], [0, 1] (PX4 ATT_W_MAG)
    double gyroBiasWeight = 0.1;   ///< gyro-bias integral gain [1/s], [0, 1] (PX4 ATT_W_GYRO_BIAS)
    double biasLimit = 0.05;       ///< |each bias estimate| limit [rad/s], [0, 1] (PX4 ATT_BIAS_MAX)
    double gyroCutoffHz = 40.0;    ///< gyro low-pass (2nd-order Butterworth) before the law [Hz]; 0: none; below 0.4 / dt (PX4 IMU_GYRO_CUTOFF)
    double magDeclination = 0.0;   ///< local magnetic declination [rad], [-pi, pi]: heading = magnetic heading + this
    /// The accelerometer corrects tilt only while |a| is within this fraction of g, (0, 0.4] (0.2:
    /// 0.8 .. 1.2 g); beyond it the correction is skipped and the fault counted.
    double accelNormTolerance = 0.2;
    double alignTime = 0.1;        ///< initial alignment: the first usable samples averaged over this [s], [0, 10] (at most 20,000 samples)
    double stuckTime = 0.1;        ///< a sensor whose three axes repeat bit for bit this long is stuck [s], [0, 10]; 0: no check
    double magTimeout = 0.5;       ///< no magnetometer sample for this long: heading held on the gyro, fault [s], (0, 60]
    /// An axis at or beyond this magnitude is saturated [rad/s]: just below the clip of the fsmc
    /// protocol's IMU_GYRO (+-32.767 rad/s) and of the ICM-42688-P's +-2000 dps (34.9 rad/s),
    /// whichever clips first. (0, 100].
    double gyroRange = 32.7;
    /// An axis at or beyond this magnitude is saturated [m/s^2]: just below the ICM-42688-P's
    /// +-16 g (156.9 m/s^2), which clips before the IMU_ACCEL frame's +-163.8 m/s^2. (0, 400].
    double accelRange = 156.0;
    /// The bias integrates only while |gyro - bias| is below this [rad/s] (PX4: 0.175, 10 deg/s;
    /// a manoeuvre's transient correction would otherwise be learned as bias). [0, 100].
    double biasLearnMaxRate = 0.175;
    /// true: align from the first samples (the flight controller's start). false: start at
    /// initialAttitude at once (aligned, bias zero): the study "from a wrong start".
    bool align = true;
    std::array<double, 3> initialAttitude{0.0, 0.0, 0.0};  ///< phi, theta, psi [rad] with align false (Z-Y-X)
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
    kEstNonFinite = 1u << 8,       ///< a NaN/Inf IMU sample (not used)
    kEstMagInvalid = 1u << 9,      ///< the last magnetometer sample had a NaN/Inf or no field (not used)
};

/// The faults that leave no attitude to fly on: the FC commands zero moments (its fail-safe).
/// Aligning: there is no attitude yet. A stuck gyro: the attitude integrates a frozen rate and
/// the law damps a rate that is not there. A saturated gyro: the rate the law flies and the
/// integrated attitude are wrong while it lasts. A NaN/Inf IMU sample: nothing new to fly on.
/// Not here: the accelerometer's faults (the attitude holds on the gyro, drifting by the bias
/// error only, ~0.05 rad/s at worst, while the tilt correction is skipped) and the magnetometer's
/// (heading on the gyro): they are reported, the vehicle keeps flying.
inline constexpr std::uint16_t kEstFailsafeFaults = kEstAligning | kEstGyroStuck | kEstGyroSaturated | kEstNonFinite;

/// Why `cfg` with the IMU sample period `dt` [s] cannot run, as one sentence naming the field
/// and its range; nullptr when it can. The estimator clamps what it is given anyway; the
/// configuration's validate() refuses with this sentence.
[[nodiscard]] constexpr const char* checkEstimatorConfig(const EstimatorConfig& c, double dt) noexcept {
    constexpr double pi = 3.14159265358979323846;
    const auto in = [](double v, double lo, double hi) { return v >= lo && v <= hi; };
    if (!(dt > 0.0 && dt <= 0.05)) return "the IMU sample period must be in (0, 0.05] s";
    if (!in(c.accelWeight, 0.0, 1.0)) return "accelWeight must be in [0, 1] 1/s";
    if (!in(c.magWeight, 0.0, 1.0)) return "magWeight must be in [0, 1] 1/s";
    if (!in(c.gyroBiasWeight, 0.0, 1.0)) return "gyroBiasWeight must be in [0, 1] 1/s";
    if (!in(c.biasLimit, 0.0, 1.0)) return "biasLimit must be in [0, 1] rad/s";
    if (!(c.gyroCutoffHz == 0.0 || (c.gyroCutoffHz > 0.0 && c.gyroCutoffHz * dt < 0.4)))
        return "gyroCutoffHz must be 0 (off) or in (0, 0.4 x the IMU rate) Hz";
    if (!in(c.magDeclination, -pi, pi)) return "magDeclination must be in [-pi, pi] rad";
    if (!(c.accelNormTolerance > 0.0 && c.accelNormTolerance <= 0.4)) return "accelNormTolerance must be in (0, 0.4]";
    if (!in(c.alignTime, 0.0, 10.0)) return "alignTime must be in [0, 10] s";
    if (c.alignTime / dt > 20000.0) return "alignTime must span at most 20000 IMU samples";
    if (!in(c.stuckTime, 0.0, 10.0)) return "stuckTime must be in [0, 10] s (0: no check)";
    if (!(c.magTimeout > 0.0 && c.magTimeout <= 60.0)) return "magTimeout must be in (0, 60] s";
    if (!(c.gyroRange > 0.0 && c.gyroRange <= 100.0)) return "gyroRange must be in (0, 100] rad/s";
    if (!(c.accelRange > 0.0 && c.accelRange <= 400.0)) return "accelRange must be in (0, 400] m/s^2";
    if (!in(c.biasLearnMaxRate, 0.0, 100.0)) return "biasLearnMaxRate must be in [0, 100] rad/s";
    if (!in(c.initialAttitude[0], -pi, pi) || !in(c.initialAttitude[1], -pi / 2, pi / 2) ||
        !in(c.initialAttitude[2], -pi, pi))
        return "initialAttitude must be phi in [-pi, pi], theta in [-pi/2, pi/2], psi in [-pi, pi] rad";
    return nullptr;
}

}  // namespace fsmc::estimation
