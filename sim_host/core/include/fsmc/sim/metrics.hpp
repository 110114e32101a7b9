// Figures of merit of a run: settling into the +-2 % band, errors, moment peaks and total variation.
#pragma once

#include "fsmc/sim/sil_config.hpp"
#include "fsmc/sim/trajectory.hpp"

#include <array>
#include <optional>

namespace fsmc::sim {

struct AxisMetrics {
    double target = 0.0;
    double finalError = 0.0;               ///< angle - target at the last tick [rad] (bank, heading wrapped to [-pi, pi))
    std::optional<double> settlingTime;    ///< first t after the last tick outside the band [s]; none if outside at the end
    double rmsErrorAfter6s = 0.0;          ///< RMS of angle - target over t >= 6 s [rad]
    double peakMoment = 0.0;               ///< max |moment command| [N m]
    double momentTotalVariation = 0.0;     ///< sum |u_cmd[k+1] - u_cmd[k]| [N m]
};

struct RunMetrics {
    std::array<AxisMetrics, 3> axes{};
    bool allSettledBy6s = false;  ///< every angle inside its band from t <= 6 s to the end
};

/// Band half-width for a target: 2 % of |target| (an absolute 1e-3 rad for a zero target).
[[nodiscard]] double bandHalfWidth(double target) noexcept;

[[nodiscard]] RunMetrics computeMetrics(const std::vector<TrajectoryRow>& rows);

}  // namespace fsmc::sim
