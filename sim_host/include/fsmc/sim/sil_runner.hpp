// Software-in-the-loop: the firmware attitude loop (float) against the simulated plant, the moment
// commands crossing the in-process virtual CAN bus as encoded frames.
#pragma once

#include "fsmc/loop/attitude_loop.hpp"
#include "fsmc/node/fc_node.hpp"
#include "fsmc/sim/fault_injection.hpp"
#include "fsmc/sim/sil_config.hpp"

#include <Eigen/Core>

#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace fsmc::sim {

/// One control tick, SI units. The state is the one at t, before the tick's command acts;
/// `applied` and `d` act over [t, t + dt).
struct TrajectoryRow {
    double t = 0.0;
    Eigen::Vector3d euler, rates, ref, s, sdot, eta, cmd, applied, d;
};

struct ActuatorStats {
    std::uint64_t framesApplied = 0;  ///< moment frames decoded and applied
    std::uint64_t ticksWithoutFrame = 0;  ///< ticks where no new frame arrived (last one held)
    std::uint64_t foreignFrames = 0;  ///< frames on the bus that were not moment commands
    std::uint64_t commandsRejected = 0;  ///< moment commands the end-to-end check refused
    std::uint64_t commandsWrongCrc = 0;  ///< of those, refused for a wrong CRC
};

/// What the vehicle's sensor path did (transport "can").
struct SensorFaultCounters {
    std::uint64_t stuckSamples = 0;  ///< ATTITUDE + RATES pairs sent with frozen values
    std::uint64_t noisySamples = 0;  ///< pairs sent with extra measurement noise
    std::uint64_t sendFailures = 0;  ///< sensor frames the bus refused (bus-off)
};

struct SilResult {
    std::vector<TrajectoryRow> rows;  ///< empty when the run was asked not to keep them
    loop::LoopStatus loopStatus{};
    ActuatorStats actuator{};
    std::uint64_t framesOnWire = 0;
    double wallSeconds = 0.0;  ///< wall time of the simulation loop alone (no file output)
    /// SHA-256 (hex) of the command stream: bytes 0-5 (l, m, n, int16 little-endian) of every
    /// MOMENT_CMD frame the vehicle received, in tick order (docs/q-format.md).
    std::string commandStreamSha256;
    std::uint64_t busLogLines = 0;  ///< lines written to bus.log
    FaultCounters fcFaults{}, vehicleFaults{};  ///< what the fault injection did to each node's frames
    SensorFaultCounters sensorFaults{};         ///< what the vehicle's sensor faults did
};

/// Where a run's bus goes, besides the simulation itself.
struct RunIo {
    std::string busLogPath;               ///< candump-format log of every frame on the bus; empty: none
    std::string logInterface = "vcan0";   ///< interface name written into the log (canplayer replays onto it)
    std::string canInterface;             ///< run over this real SocketCAN interface; empty: in-process bus
};

/// Run the scenario of `cfg` (validated first; throws std::invalid_argument when it is not valid,
/// std::runtime_error when the bus or its log fails).
[[nodiscard]] SilResult runSil(const SilConfig& cfg, bool keepRows = true, const RunIo& io = {});

/// The flight-controller node's configuration a configuration implies: armed at start, the
/// telemetry divider (telemetry_hz) and the status divider (statusHz) at the loop rate 1/dt, the
/// actuator limits (moment_limit) and the sensor timeout (sensor_timeout_ticks).
[[nodiscard]] node::FcNodeConfig fcNodeConfig(const SilConfig& cfg, double statusHz = 10.0);

/// Write config.json, trajectory.csv and summary.json of a run into `dir` (created if needed).
/// Throws std::runtime_error when a file cannot be written.
void writeRunOutputs(const std::filesystem::path& dir, const SilConfig& cfg, const SilResult& r);

/// The CSV header of trajectory.csv.
[[nodiscard]] const char* trajectoryCsvHeader() noexcept;

}  // namespace fsmc::sim
