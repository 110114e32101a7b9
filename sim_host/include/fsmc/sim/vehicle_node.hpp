// The simulated vehicle as a CAN node: it publishes ATTITUDE and RATES of the plant every step,
// applies the MOMENT_CMD frames it receives (end-to-end checked), records the controller
// telemetry it sees, and keeps the trajectory rows. The same class serves fsmc-plant (over
// SocketCAN) and fsmc-sil --transport can (over the in-process bus), so the two produce the
// same trajectory.csv for the same configuration.
#pragma once

#include "fsmc/can/e2e.hpp"
#include "fsmc/hal/can.hpp"
#include "fsmc/sim/noise.hpp"
#include "fsmc/sim/plant.hpp"
#include "fsmc/sim/sil_config.hpp"
#include "fsmc/sim/sil_runner.hpp"

#include <Eigen/Core>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace fsmc::sim {

struct VehicleCounters {
    std::uint64_t steps = 0;
    std::uint64_t commandsApplied = 0;   ///< MOMENT_CMD frames accepted and applied
    std::uint64_t commandsRejected = 0;  ///< MOMENT_CMD frames the E2E check refused
    std::uint64_t stepsWithoutCommand = 0;  ///< steps that held the previous command
    std::uint64_t telemetryFrames = 0;
    std::uint64_t otherFrames = 0;
    std::uint64_t sendFailures = 0;
    std::uint64_t sensorStuckSamples = 0;  ///< samples sent with the values frozen (faults.sensor_stuck)
    std::uint64_t sensorNoisySamples = 0;  ///< samples sent with extra measurement noise (faults.sensor_noise)
};

class VehicleNode {
public:
    VehicleNode(const SilConfig& cfg, hal::CanBus& bus);

    /// Put the current state on the bus as ATTITUDE + RATES (one alive counter for both). The
    /// sensor's own faults act here, before the E2E protection: extra Gaussian measurement noise
    /// (faults.sensor_noise) and, in faults.sensor_stuck, the values of the last sample before the
    /// window repeated with fresh alive counters and valid CRCs.
    void publishSensors();
    /// Drain the bus. True when at least one new MOMENT_CMD was applied since the last step.
    bool poll();
    /// Log the row of the current step and advance the plant by dt with the held command.
    void step();

    [[nodiscard]] double time() const noexcept { return static_cast<double>(k_) * cfg_.dt; }
    [[nodiscard]] std::int64_t stepIndex() const noexcept { return k_; }
    [[nodiscard]] bool commandPending() const noexcept { return gotCommand_; }
    [[nodiscard]] const VehicleCounters& counters() const noexcept { return counters_; }
    [[nodiscard]] const can::E2eCounters& commandE2e() const noexcept { return cmdRx_.counters(); }
    [[nodiscard]] std::vector<TrajectoryRow>& rows() noexcept { return rows_; }
    [[nodiscard]] const std::string& commandStreamSha256() const noexcept { return sha_; }
    /// Finish the command-stream digest (call once, after the last step).
    void finish();
    /// After the run: finish and put the vehicle's rows, digest and command counters into `res`
    /// (the rows are moved out when keepRows).
    void exportTo(SilResult& res, bool keepRows = true);

private:
    SilConfig cfg_;
    hal::CanBus& bus_;
    Plant plant_;
    DisturbanceGenerator noise_;
    can::E2eReceiver cmdRx_;
    std::int64_t k_ = 0;
    std::uint8_t sensorCounter_ = 0;
    GaussianNoise sensorNoise_;  ///< unit variance, scaled per signal; stream kSensorNoiseStream
    bool haveLastSample_ = false;
    Eigen::Vector3d lastEuler_ = Eigen::Vector3d::Zero(), lastRates_ = Eigen::Vector3d::Zero();
    bool gotCommand_ = false;
    Eigen::Vector3d applied_ = Eigen::Vector3d::Zero();
    Eigen::Vector3d telemS_ = Eigen::Vector3d::Zero(), telemSdot_ = Eigen::Vector3d::Zero(),
                    telemEta_ = Eigen::Vector3d::Zero();
    std::vector<TrajectoryRow> rows_;
    VehicleCounters counters_{};
    struct Digest;
    std::shared_ptr<Digest> digest_;
    std::string sha_;
};

}  // namespace fsmc::sim
