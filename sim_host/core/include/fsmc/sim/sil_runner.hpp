// Software-in-the-loop in one process: the firmware flight controller against the one simulated
// vehicle (VehicleNode), stepped by the one lock-step routine (lockstep.hpp), over the transport
// the configuration names, in its protocol (one runner over the protocol profile,
// protocol_profile.hpp):
//   hal  the firmware AttitudeLoop reads the sensor through the host HAL (HalSensorOutput) and
//        sends MOMENT_CMD on the in-process virtual bus (a profile whose kHalTransport is true:
//        the fsmc protocol);
//   can  the profile's flight-controller node (FcNode, DronecanFcNode) and the vehicle exchange
//        every frame on the in-process virtual bus, each node's send path through fault
//        injection (FaultyBus; a no-op without faults).
// A real interface (fsmc-sil --bus IF) is the command-line layer's (sim_host/cli, bus_runner.hpp).
#pragma once

#include "fsmc/hal/byte_link.hpp"
#include "fsmc/hal/can.hpp"
#include "fsmc/loop/attitude_loop.hpp"
#include "fsmc/node/dronecan_fc_node.hpp"
#include "fsmc/node/gcs_endpoint.hpp"
#include "fsmc/sim/dronecan_profile.hpp"
#include "fsmc/sim/fc_bus_report.hpp"
#include "fsmc/sim/fault_injection.hpp"
#include "fsmc/sim/sil_config.hpp"
#include "fsmc/sim/trajectory.hpp"
#include "fsmc/sim/vehicle_node.hpp"

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace fsmc::sim {

/// The host's answers to an FC node's parameter services (DroneCAN's): a write is accepted when the whole
/// configuration still passes validate() (config.json's rules); SAVE and ERASE call the given
/// functions (none: answered "not done").
class SilParamHooks final : public node::ParamHooks {
public:
    explicit SilParamHooks(SilConfig base, std::function<bool(const node::FcConfig&)> save = {},
                           std::function<bool()> erase = {})
        : base_(std::move(base)), save_(std::move(save)), erase_(std::move(erase)) {}
    bool accept(const node::FcConfig& candidate) noexcept override;
    bool save(const node::FcConfig& c) noexcept override;
    bool erase() noexcept override;

private:
    SilConfig base_;
    std::function<bool(const node::FcConfig&)> save_;
    std::function<bool()> erase_;
};

/// One bus of a DroneCAN run on two (dronecan.interfaces 2), as summary.json's
/// dronecan_interfaces shows it: frames are the nodes' own counts (the FC's and the vehicle's
/// NodeIo), duplicates the copies their reassemblers dropped (RxCounters::otherInterface).
struct InterfaceReport {
    int bus = 1;                       ///< 1 or 2 (the FC's interface 0 or 1)
    std::uint64_t framesOnWire = 0;    ///< frames the virtual bus delivered
    std::uint64_t fcSent = 0, fcRefused = 0, fcReceived = 0, fcDuplicates = 0, fcFailures = 0;
    std::optional<double> fcFailedAtS;  ///< when the FC last marked it failed [s]; null: never
    std::string fcLastFailure;          ///< why: "", "error_passive", "bus_off", "refused", "silent"
    bool fcFailedAtEnd = false;
    std::uint64_t vehicleSent = 0, vehicleReceived = 0, vehicleDuplicates = 0;
    std::optional<double> killedAtS;    ///< faults.bus_kill: when it died [s]
    std::uint64_t killedSent = 0, killedReceived = 0;  ///< frames lost on it once dead (both nodes)
};
struct RedundancyReport {
    std::vector<InterfaceReport> interfaces;
    /// With a bus kill: from the kill to the FC's poll that took the next ahrs.Solution [s]; null
    /// when none came.
    std::optional<double> failoverS;
    std::uint64_t samplesMissed = 0;  ///< FC ticks from the kill to then without a new sample
};

/// A run's ground station (RunTaps::gcs) at the end: its link's counters and the endpoint's.
struct GcsReport {
    hal::ByteLinkCounters link{};
    node::GcsCounters endpoint{};
    double flightS = 0.0;  ///< the simulated time the endpoint served [s] (bytes per second: link.txBytes / flightS)
};

struct SilResult {
    std::vector<TrajectoryRow> rows;  ///< empty when the run was asked not to keep them
    loop::LoopStatus loopStatus{};    ///< the flight controller's loop
    VehicleCounters vehicle{};        ///< the vehicle's counters
    can::E2eCounters commandE2e{};    ///< the vehicle's end-to-end check of MOMENT_CMD
    std::uint64_t framesOnWire = 0;
    double wallSeconds = 0.0;  ///< wall time of the simulation loop alone (no file output)
    FaultCounters fcFaults{}, vehicleFaults{};  ///< what the fault injection did to each node's frames
    std::optional<RedundancyReport> redundancy;  ///< DroneCAN on two buses only
    /// DroneCAN: the simulated nodes (AHRS, ESC, the time master) as they saw themselves.
    std::vector<SimNodeReport> dronecanNodes;
    /// DroneCAN: what the ESC node counted.
    std::optional<EscNodeCounters> escNode;
    /// DroneCAN: the bus as the flight controller saw it at the end (its node monitor, allocator
    /// and ESC telemetry): summary.json's fc_nodes.
    std::optional<FcBusReport> fcBus;
    /// The flight's t = 0 on the bus clock [s]: the end of the nodes' allocation (dronecan.dynamic_ids), else 0.
    double flightStartS = 0.0;
    /// Filled by the recording layer (run_record.hpp): SHA-256 (hex) of the command stream, bytes
    /// 0-5 (l, m, n int16 little-endian) of every MOMENT_CMD the vehicle applied, in tick order
    /// (docs/q-format.md); lines written to bus.log.
    std::string commandStreamSha256;
    std::uint64_t busLogLines = 0;
    /// With a ground station (RunTaps::gcs): what its link and the FC's MAVLink endpoint counted.
    std::optional<GcsReport> gcs;
};

/// What a run shows the outside as it goes, and what it lets in.
struct RunTaps {
    std::function<void(const hal::CanFrame&)> bus;      ///< every frame put on the wire, time-stamped
    std::function<void(const hal::CanFrame&)> command;  ///< every MOMENT_CMD the vehicle applied
    /// A ground station's link (MAVLink: fsmc-sil --mavlink, whose program opens it): the FC
    /// node's node::GcsEndpoint on it, on the simulation's clock, polled after the node's poll()
    /// and sending after its tick() (transport can; transport hal has no node and is refused).
    /// Null: no endpoint, the run is the one without (the same trajectory and command stream).
    hal::ByteLink* gcs = nullptr;
    node::GcsConfig gcsConfig{};
    /// Called first in every step k of the flight (before its sensor sample goes out; DroneCAN's
    /// pre-flight allocation is not paced): e.g. a wait to pace the run at real time (fsmc-sil
    /// --speed). Empty: as fast as the host runs.
    std::function<void(std::int64_t k)> pace;
};

/// For a run with a ground station (RunTaps::gcs): throws std::invalid_argument (one sentence why)
/// when `cfg`'s transport has no flight-controller node to serve it (transport hal).
void requireFcNodeForGcs(const SilConfig& cfg);

/// Run the scenario of `cfg` in this process (validated first; throws std::invalid_argument when
/// it is not valid, or when a ground station's link comes with transport hal; what a tap throws
/// goes through).
[[nodiscard]] SilResult runSil(const SilConfig& cfg, bool keepRows = true, const RunTaps& taps = {});

/// The flight-controller node's settings for a run of `cfg` (node::fcNodeConfig of its FcConfig).
[[nodiscard]] node::FcNodeConfig fcNodeConfig(const SilConfig& cfg);

/// The simulation clock's time at step k [µs].
[[nodiscard]] std::uint64_t stepMicros(const SilConfig& cfg, std::int64_t k) noexcept;

/// The vehicle's results into `r` (rows moved out when keepRows).
void takeVehicleResults(VehicleNode& vehicle, SilResult& r, bool keepRows = true);

}  // namespace fsmc::sim
