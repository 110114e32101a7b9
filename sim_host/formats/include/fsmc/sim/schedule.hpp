// fsmc-send's setpoint schedule: a text file of timed SETPOINT targets, one "t phi theta psi" per
// line (seconds, radians). Fields are separated by blanks, tabs, commas or semicolons; '#' starts
// a comment; blank lines are skipped. Times are finite, in [0, kMaxScheduleTime] s and never
// decrease (equal times are allowed: the frames go out back to back). Every target passes
// checkSetpointTarget.
#pragma once

#include <Eigen/Dense>

#include <istream>
#include <string>
#include <string_view>
#include <vector>

namespace fsmc::sim {

struct Setpoint {
    double t;                // seconds after the start of the schedule
    Eigen::Vector3d target;  // phi, theta, psi [rad]
};

/// The representable range of a SETPOINT angle: int16 at 1e-4 rad (can::kSetpointLsb).
inline constexpr double kMaxSetpointAngle = 3.2767;
/// The latest time a schedule may name [s] (about 116 days; keeps the wait representable).
inline constexpr double kMaxScheduleTime = 1e7;

/// "" when v is a sendable SETPOINT target (finite, inside the frame's range, pitch strictly
/// inside +-pi/2), else one sentence saying why not.
[[nodiscard]] std::string checkSetpointTarget(const Eigen::Vector3d& v);

/// Parse a schedule from `in`; `source` names it in error messages ("SOURCE:LINE: what").
/// Throws std::invalid_argument with one line on the first bad line, or when there is no setpoint.
[[nodiscard]] std::vector<Setpoint> parseSchedule(std::istream& in, std::string_view source);

/// The schedule file at `path` (parseSchedule); throws std::invalid_argument with one line naming
/// the file when it cannot be read or is a directory.
[[nodiscard]] std::vector<Setpoint> readScheduleFile(const std::string& path);

}  // namespace fsmc::sim
