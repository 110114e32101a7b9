// The simulated vehicle's side of the bus, one class per protocol (a protocol profile's VehicleIo,
// protocol_profile.hpp): what it publishes of its sensor and how it takes the flight controller's
// frames (the command, the target the FC flies, its telemetry). VehicleNode owns one and knows no
// protocol: the fsmc protocol's is FsmcVehicleIo (fsmc_profile.hpp), DroneCAN's DronecanVehicleIo
// (dronecan_profile.hpp). Host code: a virtual interface, one call per step.
#pragma once

#include "fsmc/can/e2e.hpp"
#include "fsmc/hal/can.hpp"
#include "fsmc/hal/imu.hpp"
#include "fsmc/sim/motor_model.hpp"

#include <Eigen/Core>

#include <array>
#include <cstdint>
#include <functional>

namespace fsmc::sim {

struct VehicleCounters {
    std::uint64_t steps = 0;
    std::uint64_t commandsApplied = 0;   ///< commands (MOMENT_CMD frames, DroneCAN command transfers) accepted and applied
    std::uint64_t commandsRejected = 0;  ///< MOMENT_CMD frames the E2E check refused
    std::uint64_t stepsWithoutCommand = 0;  ///< steps that held the previous command
    std::uint64_t telemetryFrames = 0;   ///< TELEM_* frames taken
    std::uint64_t targetFrames = 0;      ///< FC_TARGET frames taken
    std::uint64_t otherFrames = 0;       ///< frames of other IDs (none where the bus filters)
    std::uint64_t sendFailures = 0;      ///< sensor frames the bus refused
    std::uint64_t sensorStuckSamples = 0;  ///< samples sent with the values frozen (faults.sensor_stuck)
    std::uint64_t sensorNoisySamples = 0;  ///< samples sent with extra measurement noise (faults.sensor_noise)
    std::uint64_t imuSamples = 0;        ///< raw IMU samples published (sensors imu)
    std::uint64_t magSamples = 0;        ///< magnetometer samples published (sensors imu)
};

/// What a trajectory row shows of the flight controller.
struct FcView {
    Eigen::Vector3d ref = Eigen::Vector3d::Zero();   ///< the target it flies [rad]
    Eigen::Vector3d s = Eigen::Vector3d::Zero();     ///< S [rad/s]
    Eigen::Vector3d sdot = Eigen::Vector3d::Zero();  ///< Sdot fed to the bound [rad/s^2]
    Eigen::Vector3d eta = Eigen::Vector3d::Zero();   ///< the bound [rad/s^2]
    Eigen::Vector3d cmd = Eigen::Vector3d::Zero();   ///< the command [N m]
};

/// Where the vehicle's sensor sample goes.
class SensorOutput {
public:
    virtual ~SensorOutput() = default;
    /// Publish the measured attitude (phi, theta, psi) [rad] and body rates (P, Q, R) [rad/s] of
    /// step k. Returns how many sends the bus refused.
    virtual unsigned publish(std::int64_t k, const Eigen::Vector3d& euler, const Eigen::Vector3d& rates) = 0;
    /// Publish the IMU's raw sample of step k (sensors imu: gyro [rad/s], specific force [m/s^2]).
    /// Returns how many sends the bus refused. Called every step (a node's periodic services,
    /// which publish() does with sensors state, happen here).
    virtual unsigned publishImu(std::int64_t k, const hal::ImuSample& s) = 0;
    /// Publish the magnetometer's sample of step k [gauss] (only at the steps it samples).
    virtual unsigned publishMag(std::int64_t k, const hal::MagSample& s) = 0;

protected:
    SensorOutput() = default;
    SensorOutput(const SensorOutput&) = default;
    SensorOutput& operator=(const SensorOutput&) = default;
};

/// What the vehicle's I/O writes when it takes the flight controller's frames.
struct VehicleInbox {
    Eigen::Vector3d& applied;    ///< the commanded moments [N m], held until the next command
    FcView& view;                ///< the flight controller as the bus shows it (target, S, Sdot, eta)
    VehicleCounters& counters;
    MotorModel* motors;          ///< the ESCs (actuators "motors"), else null
};

/// The vehicle's bus in one protocol: the sensor out (SensorOutput), the flight controller's
/// frames in.
class VehicleIo : public SensorOutput {
public:
    /// Take every waiting frame at step k. True when at least one new command was applied: new
    /// moments into `in.applied`, or (a protocol whose flight controller mixes) an ESC command
    /// straight to `in.motors`.
    virtual bool poll(std::int64_t k, VehicleInbox& in) = 0;
    /// True when the vehicle itself mixes the commanded moments into its motors (the protocol
    /// carries moments only); false when the flight controller sends the ESCs' commands.
    [[nodiscard]] virtual bool vehicleMixes() const noexcept = 0;
    /// The end-to-end check of the command frames (zeros where the protocol has none).
    [[nodiscard]] virtual const can::E2eCounters& commandE2e() const noexcept = 0;
    /// What the ESC node last sent in esc.Status per ESC 0..3 (rpm [1/min], voltage [V], current [A],
    /// temperature [K]), for the rows; null where the protocol has no ESC telemetry or none was sent.
    [[nodiscard]] virtual const std::array<std::array<double, 4>, 4>* escTelemetry() const noexcept { return nullptr; }
    /// Called with every frame of the command the vehicle flies on, in order (the command-stream digest).
    void setCommandTap(std::function<void(const hal::CanFrame&)> tap) { commandTap_ = std::move(tap); }

protected:
    void tapCommand(const hal::CanFrame& f) const {
        if (commandTap_) commandTap_(f);
    }

private:
    std::function<void(const hal::CanFrame&)> commandTap_;
};

}  // namespace fsmc::sim
