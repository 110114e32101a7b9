// The simulated vehicle, the one used by every transport and protocol of fsmc-sil, by fsmc-plant
// and by fsmc-pil: the plant and its disturbance, the sensor (with its own faults), the actuators
// that apply the commands they receive — directly, or with actuators "motors" through the mixer
// and the four simulated motors (MotorModel) —, and the recorder of the trajectory rows. Its bus
// is its protocol profile's VehicleIo (vehicle_io.hpp; the fsmc protocol's ATTITUDE + RATES out,
// MOMENT_CMD in; DroneCAN's ahrs.Solution out, ArrayCommand / esc.RawCommand in): the vehicle
// itself knows no protocol. Where the sensor sample goes is a SensorOutput: the bus (the default)
// or the host HAL's simulated sensor (HalSensorOutput, transport hal). What a row shows of the
// flight controller (its target, S, Sdot, eta, command) comes from the bus (the FC's target and
// telemetry, the command as received) unless the caller, who can see the controller itself, hands
// it over with setFcView().
#pragma once

#include "fsmc/can/e2e.hpp"
#include "fsmc/hal/can.hpp"
#include "fsmc/control/mixer.hpp"
#include "fsmc/hal/host/sim_io.hpp"
#include "fsmc/node/estimated_attitude.hpp"
#include "fsmc/sim/motor_model.hpp"
#include "fsmc/sim/noise.hpp"
#include "fsmc/sim/plant.hpp"
#include "fsmc/sim/sensor_models.hpp"
#include "fsmc/sim/sil_config.hpp"
#include "fsmc/sim/trajectory.hpp"
#include "fsmc/sim/vehicle_io.hpp"

#include <Eigen/Core>

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <vector>

namespace fsmc::sim {

/// The host HAL's simulated attitude sensor: a float sample, stamped with the clock's time.
/// With sensors imu, the raw samples into the host HAL's SimImuSensor (stamped with the clock's time).
class HalSensorOutput final : public SensorOutput {
public:
    HalSensorOutput(hal::host::SimAttitudeSensor& sensor, hal::host::SimImuSensor& imu, const hal::Clock& clock) noexcept
        : sensor_(sensor), imu_(imu), clock_(clock) {}
    unsigned publish(std::int64_t k, const Eigen::Vector3d& euler, const Eigen::Vector3d& rates) override;
    unsigned publishImu(std::int64_t k, const hal::ImuSample& s) override;
    unsigned publishMag(std::int64_t k, const hal::MagSample& s) override;

private:
    hal::host::SimAttitudeSensor& sensor_;
    hal::host::SimImuSensor& imu_;
    const hal::Clock& clock_;
};

class VehicleNode {
public:
    /// The vehicle of `cfg` on `bus`, which speaks cfg.protocol (its profile's VehicleIo; the
    /// commands arrive there). `sensor`: where its sensor samples go; null: on `bus`. Throws
    /// std::invalid_argument when `cfg` is not valid. `bus2`: the second bus of a redundant pair
    /// (DroneCAN's dronecan.interfaces 2), null for one bus.
    VehicleNode(const SilConfig& cfg, hal::CanBus& bus, SensorOutput* sensor = nullptr, hal::CanBus* bus2 = nullptr);

    /// Publish the current state as the sensor sample of this step (sensors state), or the sensor
    /// models' raw samples (sensors imu: the IMU's every step, the magnetometer's at its rate). The
    /// sensor's own faults act here: extra Gaussian measurement noise (faults.sensor_noise; with
    /// imu the rates' σ on the gyro, the attitude's σ times g on the accelerometer) and, in
    /// faults.sensor_stuck, the values of the last sample before the window repeated (with fresh
    /// alive counters and valid CRCs on a bus; with imu the IMU's and the magnetometer's).
    void publishSensors();
    /// Drain the bus. True when at least one new command was applied by this call.
    bool poll();
    /// This step's flight-controller side, seen directly (overrides what the bus said, for this
    /// step's row only).
    void setFcView(const FcView& view) noexcept;
    /// This step's estimate of the FC (sensors imu), for this step's row (valid false: none).
    void setEstimate(const node::EstimateReport& e) noexcept;
    /// The sensor models (sensors imu), else null.
    [[nodiscard]] const SensorModels* sensorModels() const noexcept { return sensors_ ? &*sensors_ : nullptr; }
    /// Log the row of the current step and advance the plant by dt with the held command (with
    /// actuators "motors": a new command is mixed and sent to the ESCs, the motors advance by dt,
    /// and their mean moments over the step act; the row's `applied` is those moments).
    void step();

    [[nodiscard]] double time() const noexcept { return static_cast<double>(k_) * cfg_.dt(); }
    [[nodiscard]] std::int64_t stepIndex() const noexcept { return k_; }
    /// True when a command was applied since the last step.
    [[nodiscard]] bool commandPending() const noexcept { return gotCommand_; }
    [[nodiscard]] const VehicleCounters& counters() const noexcept { return counters_; }
    /// The end-to-end check of the command frames (zeros for a protocol without one).
    [[nodiscard]] const can::E2eCounters& commandE2e() const noexcept { return io_->commandE2e(); }
    [[nodiscard]] const std::vector<TrajectoryRow>& rows() const noexcept { return rows_; }
    /// The rows, moved out (the node keeps none).
    [[nodiscard]] std::vector<TrajectoryRow> takeRows() noexcept { return std::move(rows_); }
    /// Called with every frame of the command the vehicle applies, in order (e.g. the command-stream digest).
    void setCommandTap(std::function<void(const hal::CanFrame&)> tap) { io_->setCommandTap(std::move(tap)); }
    /// Keep no rows (a campaign that needs only the counters or the taps).
    void setKeepRows(bool keep) noexcept { keepRows_ = keep; }
    /// Its bus, in its protocol.
    [[nodiscard]] const VehicleIo& io() const noexcept { return *io_; }
    [[nodiscard]] VehicleIo& io() noexcept { return *io_; }
    ~VehicleNode();
    VehicleNode(const VehicleNode&) = delete;
    VehicleNode& operator=(const VehicleNode&) = delete;
    /// The motors (actuators "motors"), else null.
    [[nodiscard]] const MotorModel* motors() const noexcept { return motors_ ? &*motors_ : nullptr; }
    /// The last mix (actuators "motors"), else null.
    [[nodiscard]] const control::MixerOutput<float>* lastMix() const noexcept {
        return mixer_ ? &mixer_->lastOutput() : nullptr;
    }

private:
    void publishRaw();  ///< sensors imu: the sensor models' samples of this step
    SilConfig cfg_;
    std::unique_ptr<VehicleIo> io_;  ///< its protocol's side of the bus
    SensorOutput* sensor_;
    Plant plant_;
    DisturbanceGenerator noise_;
    GaussianNoise sensorNoise_;  ///< unit variance, scaled per signal; stream kSensorNoiseStream
    std::int64_t k_ = 0;
    Eigen::Vector3d lastEuler_ = Eigen::Vector3d::Zero(), lastRates_ = Eigen::Vector3d::Zero();
    Eigen::Vector3d applied_ = Eigen::Vector3d::Zero();
    std::optional<control::Mixer<float>> mixer_;  ///< actuators "motors"
    std::optional<MotorModel> motors_;            ///< actuators "motors"
    FcView busView_{};                 ///< the FC as the bus shows it
    std::optional<FcView> directView_;  ///< this step's view handed over by setFcView()
    std::optional<node::EstimateReport> estimate_;  ///< this step's estimate handed over by setEstimate()
    std::optional<SensorModels> sensors_;  ///< sensors imu
    hal::ImuSample lastImu_{};
    std::optional<hal::MagSample> lastMag_;
    bool haveLastImu_ = false;
    std::vector<TrajectoryRow> rows_;
    VehicleCounters counters_{};
    bool haveLastSample_ = false;
    bool gotCommand_ = false;
    bool keepRows_ = true;
};

}  // namespace fsmc::sim
