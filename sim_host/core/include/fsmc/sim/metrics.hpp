// Figures of merit of a run: settling into the +-2 % band, errors, moment peaks and total variation,
// and the moments' high-frequency share (chattering).
#pragma once

#include "fsmc/sim/sil_config.hpp"
#include "fsmc/sim/trajectory.hpp"

#include <array>
#include <optional>
#include <vector>

namespace fsmc::sim {

struct AxisMetrics {
    double target = 0.0;
    double finalError = 0.0;               ///< angle - target at the last tick [rad] (bank, heading wrapped to [-pi, pi))
    std::optional<double> settlingTime;    ///< first t after the last tick outside the band [s]; none if outside at the end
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
    std::optional<double> settlingTime;  ///< after t0: first t after the segment's last row outside the band [s]; none if outside at its end
    /// How far the angle went past the target, as a share of |step| [-]; none for |step| <= 1e-3 rad.
    std::optional<double> overshoot;
    double peakError = 0.0;              ///< max |angle - target| in the segment [rad]
};

struct SegmentMetrics {
    double t0 = 0.0;   ///< the first row with this reference [s]
    double t1 = 0.0;   ///< the first row of the next segment, or the last row's t + dt [s]
    std::array<SegmentAxisMetrics, 3> axes{};
};

/// The segments of `rows`, split where the rows' reference changes.
[[nodiscard]] std::vector<SegmentMetrics> segmentMetrics(const std::vector<TrajectoryRow>& rows);

/// Band half-width for a target: 2 % of |target| (an absolute 1e-3 rad for a zero target).
[[nodiscard]] double bandHalfWidth(double target) noexcept;

[[nodiscard]] RunMetrics computeMetrics(const std::vector<TrajectoryRow>& rows);

}  // namespace fsmc::sim
