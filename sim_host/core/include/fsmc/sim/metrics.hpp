// Figures of merit of a run: settling into the +-2 % band, errors, moment peaks and total variation,
// and the moments' high-frequency share (chattering).
//
// Two views of the attitude error. Per Euler axis (phi, theta, psi against their targets, bank and
// heading wrapped): the frame the sliding-mode laws work in. Frame-free: the tilt error, the angle
// between the measured and the target thrust (body z) axis, and the yaw error, the heading about
// the thrust axis that remains once the tilt is taken out (the rotation about the target z axis
// between the target attitude and the measured one tilted by the shortest rotation onto the
// target's thrust axis, wrapped into [-pi, pi)): no law's frame of reference, and the split a
// multirotor's physics makes (thrust axis first, heading second).
//
// Settling: a run (or a step) settles at the first time from which the error stays inside its band
// to the end, and only when that is at least kSettleHold before the end: an error that enters its
// band in the last kSettleHold has not been seen to stay there ("not settled").
#pragma once

#include "fsmc/sim/sil_config.hpp"
#include "fsmc/sim/trajectory.hpp"

#include <Eigen/Core>

#include <array>
#include <optional>
#include <vector>

namespace fsmc::sim {

/// How long an error must be seen inside its band, to the end of the run or of its step, for the
/// run or the step to count as settled [s].
inline constexpr double kSettleHold = 1.0;

/// One frame-free error (tilt or yaw) over a run.
struct ErrorMetrics {
    double initial = 0.0;                  ///< |error| at the first row [rad]
    double band = 0.0;                     ///< max(2 % of initial, 1e-3 rad) [rad]
    double finalError = 0.0;               ///< error at the last row [rad] (tilt >= 0; yaw signed)
    double peak = 0.0;                     ///< max |error| [rad]
    std::optional<double> settlingTime;    ///< as AxisMetrics::settlingTime [s]
    std::optional<double> rmsAfterSettling;  ///< RMS error from the settling time on [rad]
    double rmsAfter6s = 0.0;               ///< RMS error over t >= 6 s [rad]
};

/// The tilt error (>= 0) and the yaw error (signed, [-pi, pi): the measured heading minus the
/// target's, about the thrust axis, as the Euler errors are angle - target) of an attitude against
/// a target, both Euler angles (phi, theta, psi) Z-Y-X [rad] (see the file comment).
struct TiltYaw {
    double tilt = 0.0;
    double yaw = 0.0;
};
[[nodiscard]] TiltYaw tiltYawError(const Eigen::Vector3d& euler, const Eigen::Vector3d& target);

struct AxisMetrics {
    double target = 0.0;
    double finalError = 0.0;               ///< angle - target at the last tick [rad] (bank, heading wrapped to [-pi, pi))
    /// first t after the last tick outside the band [s]; none if outside at the end or inside for
    /// less than kSettleHold before it
    std::optional<double> settlingTime;
    double rmsErrorAfter6s = 0.0;          ///< RMS of angle - target over t >= 6 s [rad]
    double peakMoment = 0.0;               ///< max |moment command| [N m]
    double momentTotalVariation = 0.0;     ///< sum |u_cmd[k+1] - u_cmd[k]| [N m]
    /// RMS of angle - target over the rows from the settling time on [rad]; none if never settled.
    std::optional<double> rmsErrorAfterSettling;
    /// Chattering: the share of the moment command's power above kChatterHz, of its power at all
    /// frequencies above 0 (the mean removed), over the same rows as rmsErrorAfterSettling [-],
    /// in [0, 1]; none if never settled, 0 for a constant moment.
    std::optional<double> momentHfShare;
};

/// The frequency above which moment power counts as chattering [Hz].
inline constexpr double kChatterHz = 50.0;

/// The share of the power of `x` (sampled every `dt` s) above `hz`, of its power above 0 Hz: the
/// discrete Fourier transform (Eigen's FFT) of x minus its mean, zero-padded to a power of two,
/// bins with |f| > hz over all bins but 0. 0 when x is constant or has fewer than 2 samples.
[[nodiscard]] double powerShareAbove(const std::vector<double>& x, double dt, double hz);

struct RunMetrics {
    std::array<AxisMetrics, 3> axes{};
    ErrorMetrics tilt{};  ///< the angle between the measured and the target thrust axis
    ErrorMetrics yaw{};   ///< the heading about the thrust axis
    bool allSettledBy6s = false;  ///< every angle inside its band from t <= 6 s to the end
};

/// One step of a run: from a change of the flight controller's reference (or t = 0) to the next
/// change or the end (a run with a setpoint schedule has one per setpoint, and the first).
struct SegmentAxisMetrics {
    double target = 0.0;
    /// target - the previous target (the first segment: - the initial angle), bank and heading
    /// wrapped into [-pi, pi): the way the law turns [rad]
    double step = 0.0;
    double band = 0.0;                   ///< max(2 % of |step|, 1e-3 rad) [rad]
    /// after t0: first t after the segment's last row outside the band [s]; none if outside at its
    /// end or inside for less than kSettleHold before it
    std::optional<double> settlingTime;
    /// How far the angle went past the target, as a share of |step| [-]; none for |step| <= 1e-3 rad.
    std::optional<double> overshoot;
    double peakError = 0.0;              ///< max |angle - target| in the segment [rad]
};

/// A frame-free error (tilt or yaw) over one segment.
struct SegmentErrorMetrics {
    double initial = 0.0;                ///< |error| at the segment's first row [rad]
    double band = 0.0;                   ///< max(2 % of initial, 1e-3 rad) [rad]
    std::optional<double> settlingTime;  ///< after t0, as SegmentAxisMetrics::settlingTime [s]
    double peak = 0.0;                   ///< max |error| in the segment [rad]
};

struct SegmentMetrics {
    double t0 = 0.0;   ///< the first row with this reference [s]
    double t1 = 0.0;   ///< the first row of the next segment, or the last row's t + dt [s]
    std::array<SegmentAxisMetrics, 3> axes{};
    SegmentErrorMetrics tilt{}, yaw{};
};

/// The segments of `rows`, split where the rows' reference changes.
[[nodiscard]] std::vector<SegmentMetrics> segmentMetrics(const std::vector<TrajectoryRow>& rows);

/// Band half-width for a target: 2 % of |target| (an absolute 1e-3 rad for a zero target).
[[nodiscard]] double bandHalfWidth(double target) noexcept;

[[nodiscard]] RunMetrics computeMetrics(const std::vector<TrajectoryRow>& rows);

/// The estimator converged (sensors imu) at the first row from which its tilt error stays below
/// kEstimateConvergedTilt for kEstimateConvergedHold [rad], [s].
inline constexpr double kEstimateConvergedTilt = 0.017453292519943295;  // 1°
inline constexpr double kEstimateConvergedHold = 1.0;

/// The FC's estimate against the truth (sensors imu; the rows with hasEstimate): the tilt error is
/// the angle between the true and the estimated body z axes (frame-free), the heading error the
/// rotation about it that remains (tiltYawError of the truth against the estimate, wrapped).
struct EstimatorMetrics {
    std::size_t rows = 0;                     ///< rows with an estimate
    std::optional<double> firstEstimateS;     ///< the first row with one [s]
    std::optional<double> convergeS;          ///< see kEstimateConvergedTilt; none: never for 1 s
    std::optional<double> tiltRmsAfterConvergence, headingRmsAfterConvergence;  ///< [rad]
    std::optional<double> tiltMaxAfterConvergence, headingMaxAfterConvergence;  ///< max |error| [rad]
    double tiltMax = 0.0, headingMax = 0.0;   ///< max |error| over every row with an estimate [rad]
    Eigen::Vector3d finalBiasEstimate = Eigen::Vector3d::Zero();  ///< the last row's [rad/s]
    Eigen::Vector3d finalTrueBias = Eigen::Vector3d::Zero();      ///< the gyro model's then [rad/s]
};

[[nodiscard]] EstimatorMetrics estimatorMetrics(const std::vector<TrajectoryRow>& rows);

}  // namespace fsmc::sim
