// Everything a flight controller is configured with, in physical units: the controller, its
// frame rates, its fail-safes. The board compiles it in (firmware/board/board_config.hpp), the
// host programs read it from config.json (sim_host's SilConfig embeds it). fcNodeConfig() is the
// one place that turns it into the node's integer settings (tick dividers, period).
#pragma once

#include "fsmc/can/protocol.hpp"
#include "fsmc/control/controller_config.hpp"
#include "fsmc/control/mixer.hpp"
#include "fsmc/dronecan/types.hpp"
#include "fsmc/estimation/estimator_config.hpp"
#include "fsmc/node/fc_node_settings.hpp"

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>

namespace fsmc::node {

/// How the flight controller's actuator.ArrayCommand carries the moments (dronecan.array_mode).
enum class ArrayMode : std::uint8_t {
    /// command_type FORCE, the moments l, m, n in N m, actuator IDs `actuatorIds` (0, 1, 2).
    Force,
    /// ArduPilot's servo convention (AP_DroneCAN's servo output: actuator_id = servo index + 1,
    /// command_type UNITLESS, value in -1 .. 1): actuator IDs `servoIds` (1, 2, 3), each moment
    /// divided by its limit in force (momentLimitsInForce), clamped to -1 .. 1.
    Unitless,
};

/// The most ground stations / tools the FC takes commands from (dronecan.command_sources).
inline constexpr std::size_t kMaxCommandSources = 4;

/// The flight controller as a DroneCAN node (node/dronecan_fc_node.hpp, docs/dronecan.md).
struct DronecanConfig {
    std::uint8_t nodeId = 10;                          ///< 1..127; ArduPilot's FC default
    std::array<std::uint8_t, 3> actuatorIds{0, 1, 2};  ///< ArrayCommand IDs of l, m, n (ArrayMode::Force)
    std::array<std::uint8_t, 3> servoIds{1, 2, 3};     ///< ArrayCommand IDs of l, m, n (ArrayMode::Unitless)
    ArrayMode arrayMode = ArrayMode::Force;
    double nodeStatusHz = 1.0;  ///< NodeStatus rate [Hz]; the specification asks at least 1 Hz
    /// safety.ArmingStatus and ardupilot.indication.SafetyState rate [Hz] (ArduPilot's 2 Hz).
    double armingStatusHz = 2.0;
    /// ArrayCommand rate [Hz] when the motors are driven (esc.RawCommand every tick): the moments
    /// are then only reported; without motors the ArrayCommand is the command, every tick.
    double monitorHz = 100.0;
    /// The nodes whose safety.ArmingStatus and fsmc.AttitudeTarget the FC obeys (1..127; 0: an
    /// unused slot): the ground station's 127 by default. Others are refused and counted.
    std::array<std::uint8_t, kMaxCommandSources> commandSources{127, 0, 0, 0};
    /// fsmc.AttitudeTarget's data type ID (a vendor ID, 20000..20999; parameter
    /// uavcan.dtid-fsmc.AttitudeTarget, the specification's name for it).
    std::uint16_t attitudeTargetTypeId = dronecan::AttitudeTarget::kDataTypeId;
    /// The FC allocates node IDs to nodes that start anonymous (dynamic node ID allocation, a
    /// non-redundant allocator as ArduPilot's and PX4's FC run by default).
    bool allocator = true;
    friend constexpr bool operator==(const DronecanConfig&, const DronecanConfig&) noexcept = default;

    /// `node` may command the FC (arming, setpoints).
    [[nodiscard]] constexpr bool isCommandSource(std::uint8_t node) const noexcept {
        if (node == 0) return false;
        for (std::uint8_t s : commandSources) {
            if (s == node) return true;
        }
        return false;
    }
};

/// The vendor data type ID range of the specification (Specification 2, "Data type ID").
inline constexpr std::uint16_t kVendorTypeIdLo = 20000;
inline constexpr std::uint16_t kVendorTypeIdHi = 20999;

/// What the flight controller's moments act on, and so which actuator limits the loop enforces
/// after every law (momentLimitsInForce).
enum class Actuators : std::uint8_t {
    /// The moments act on the plant directly, limited by `momentLimit` only (the MOMENT_CMD frame's
    /// range by default): the paper's scenario, which has no actuator limit.
    Moments,
    /// The moments act on the plant directly, each limited to what the airframe's four rotors give
    /// about that axis at hover (control::hoverAuthority of `mixer`).
    Airframe,
    /// Four motors make the moments through the mixer (DroneCAN: esc.RawCommand; the fsmc
    /// protocol: the simulated vehicle mixes MOMENT_CMD); the loop holds the moments to the
    /// airframe's limits at hover, as with Airframe.
    Motors,
};

struct FcConfig {
    control::ControllerConfig controller{};
    double telemetryHz = 100.0;  ///< TELEM_* rate [Hz], at most 1/dt; 0: off
    double statusHz = 10.0;      ///< FC_STATUS, FC_E2E, FC_HEALTH, FC_CAN (and FC_TARGET) rate [Hz], > 0
    /// Actuator limits |l|, |m|, |n| [N m] with actuators Moments; the default is the MOMENT_CMD
    /// frame's own range. With Airframe and Motors the airframe's limits apply instead.
    std::array<double, 3> momentLimit{can::kMomentFrameHi<double>, can::kMomentFrameHi<double>,
                                      can::kMomentFrameHi<double>};
    std::uint32_t sensorTimeoutTicks = 3;  ///< a sample older than this many ticks is not used
    bool armAtStart = false;               ///< a real flight controller starts disarmed
    DronecanConfig dronecan{};
    /// What the moments act on (config.json `actuators`). With Motors, on DroneCAN the FC sends
    /// esc.RawCommand (besides the moments' ArrayCommand); the simulated vehicle on the native
    /// protocol mixes the MOMENT_CMD itself.
    Actuators actuators = Actuators::Moments;
    /// The vehicle's motor geometry and thrust as the mixer knows them (the simulated vehicle's
    /// motors are built from the same).
    control::MixerConfig mixer{};
    /// What the FC flies on: a ready attitude (State) or its own estimate from raw samples (Imu).
    SensorSource sensors = SensorSource::State;
    /// The attitude estimator's gains and fault thresholds (sensors Imu).
    estimation::EstimatorConfig estimator{};
    /// The IMU's sample rate [Hz] (sensors Imu; config.json `estimator.imu_rate_hz`): the
    /// estimator integrates one sample per 1 / this. 0 (default): one sample per tick, 1 / dt. Set
    /// it when the IMU sends slower than the loop (DroneCAN's `dronecan.ahrs_hz` 250 at 500 Hz).
    double imuRateHz = 0.0;
    friend constexpr bool operator==(const FcConfig&, const FcConfig&) noexcept = default;
};

/// The estimator's sample period [s]: 1 / imuRateHz, or the control period dt when it is 0.
[[nodiscard]] constexpr double estimatorPeriodS(const FcConfig& c) noexcept {
    return c.imuRateHz > 0.0 ? 1.0 / c.imuRateHz : c.controller.dt;
}

/// The vehicle flies on four motors driven through the mixer.
[[nodiscard]] constexpr bool drivesMotors(const FcConfig& c) noexcept { return c.actuators == Actuators::Motors; }

/// The actuator limits |l|, |m|, |n| the loop enforces after every law [N m]: `momentLimit` with
/// actuators Moments, the airframe's authority at hover (control::hoverAuthority) otherwise.
[[nodiscard]] constexpr std::array<double, 3> momentLimitsInForce(const FcConfig& c) noexcept {
    return c.actuators == Actuators::Moments ? c.momentLimit : control::hoverAuthority(c.mixer);
}

/// Ticks per frame of a frame rate `hz` at the loop rate 1/dt: round((1/dt) / hz), at least 1;
/// 0 (never) for hz <= 0.
[[nodiscard]] inline std::uint32_t ticksPerFrame(double dt, double hz) noexcept {
    if (!(hz > 0.0)) return 0;
    const double n = std::round((1.0 / dt) / hz);
    return n < 1.0 ? 1u : static_cast<std::uint32_t>(n);
}

/// The node's settings for a configuration.
[[nodiscard]] inline FcNodeConfig fcNodeConfig(const FcConfig& c) noexcept {
    FcNodeConfig n;
    n.periodNs = static_cast<std::uint64_t>(std::llround(c.controller.dt * 1e9));
    n.telemetryDivider = ticksPerFrame(c.controller.dt, c.telemetryHz);
    n.statusDivider = ticksPerFrame(c.controller.dt, c.statusHz);
    if (n.statusDivider == 0) n.statusDivider = 1;
    n.armAtStart = c.armAtStart;
    n.sensorTimeoutTicks = c.sensorTimeoutTicks;
    const std::array<double, 3> limit = momentLimitsInForce(c);
    for (std::size_t i = 0; i < 3; ++i) n.loop.momentLimit[i] = static_cast<float>(limit[i]);
    n.loop.commandDeadlineUs = static_cast<std::uint32_t>(n.periodNs / 1000u);  // one period
    n.frameDeadlineUs = static_cast<std::uint32_t>(n.periodNs / 1000u * 10u);  // ten periods
    n.sensors = c.sensors;
    n.estimator = c.estimator;
    n.imuPeriodS = estimatorPeriodS(c);
    return n;
}

}  // namespace fsmc::node
