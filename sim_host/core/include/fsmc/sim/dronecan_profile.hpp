// The DroneCAN profile: everything the host does differently in DroneCAN (UAVCAN v0,
// docs/dronecan.md), in one type: its receive filters, its defaults and the rule behind them (the
// bus load), its flight-controller node, the vehicle as AHRS and ESC node, a ground station's
// setpoints, fsmc-log's decoder, fsmc-send's tool, its bus-load rows. protocol_profile.hpp says
// what a profile carries and is the one place that picks one.
#pragma once

#include "fsmc/dronecan/node_io.hpp"
#include "fsmc/dronecan/types.hpp"
#include "fsmc/hal/can.hpp"
#include "fsmc/hal/clock.hpp"
#include "fsmc/node/dronecan_fc_node.hpp"
#include "fsmc/node/fc_config.hpp"
#include "fsmc/sim/bus_load.hpp"
#include "fsmc/sim/dronecan_load.hpp"
#include "fsmc/sim/profile_default.hpp"
#include "fsmc/sim/sil_config.hpp"
#include "fsmc/sim/vehicle_io.hpp"

#include <Eigen/Core>

#include <array>
#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

namespace fsmc::sim {

class DronecanLogDecoder;  // sim_host/formats (log_decoders.hpp): fsmc-log's promiscuous reassembler
struct DronecanSendTool;   // sim_host/cli (send_tools.hpp): fsmc-send's tool node

/// The GetNodeInfo identity of a host-side node: "fsmc-sim" and its node ID (a board reports its
/// 96-bit UID).
[[nodiscard]] node::NodeIdentity hostIdentity(std::uint8_t nodeId) noexcept;

/// What the vehicle counts of DroneCAN.
struct VehicleDronecanCounters {
    std::uint64_t solutions = 0;        ///< ahrs.Solution transfers sent
    std::uint64_t arrayCommands = 0;    ///< actuator.ArrayCommand taken
    std::uint64_t rawCommands = 0;      ///< esc.RawCommand taken
    std::uint64_t targets = 0;          ///< fsmc.AttitudeTarget seen and accepted as the row's reference
    std::uint64_t decodeErrors = 0;
};

/// The vehicle's AHRS (ahrs.Solution out, every 1/dronecan.ahrs_hz; NodeStatus once a second) and
/// ESCs (esc.RawCommand in, or the moments' actuator.ArrayCommand without motors) as one node on
/// its bus; fsmc.AttitudeTarget is the rows' reference. The flight controller mixes: with motors
/// its esc.RawCommand goes to the ESCs as it is.
class DronecanVehicleIo final : public VehicleIo {
public:
    DronecanVehicleIo(hal::CanBus& bus, const SilConfig& cfg);
    /// On `bus` and, when `bus2` is not null, the redundant `bus2` too (every transfer on both).
    DronecanVehicleIo(hal::CanBus& bus, hal::CanBus* bus2, const SilConfig& cfg);
    unsigned publish(std::int64_t k, const Eigen::Vector3d& euler, const Eigen::Vector3d& rates) override;
    bool poll(std::int64_t k, VehicleInbox& in) override;
    [[nodiscard]] bool vehicleMixes() const noexcept override { return false; }
    /// DroneCAN's transfers carry a CRC, not the fsmc protocol's E2E counters: zeros.
    [[nodiscard]] const can::E2eCounters& commandE2e() const noexcept override { return noE2e_; }
    [[nodiscard]] const VehicleDronecanCounters& counters() const noexcept { return counters_; }
    [[nodiscard]] const dronecan::RxCounters& rxCounters() const noexcept { return io_.rxCounters(); }
    [[nodiscard]] std::uint8_t interfaceCount() const noexcept { return io_.interfaceCount(); }
    [[nodiscard]] const dronecan::InterfaceCounters& interfaceCounters(std::size_t i) const noexcept {
        return io_.interfaceCounters(i);
    }

private:
    static constexpr std::array kTypes{
        dronecan::messageType<dronecan::ActuatorArrayCommand>(),
        dronecan::messageType<dronecan::EscRawCommand>(),
        dronecan::messageType<dronecan::AttitudeTarget>(),
    };
    [[nodiscard]] std::uint64_t micros(std::int64_t k) const noexcept;

    dronecan::NodeIo<4, 64> io_;
    double dt_;
    double pitchLimit_;
    std::array<std::uint8_t, 3> actuatorIds_;
    std::uint32_t divider_;
    std::uint32_t statusDivider_;
    VehicleDronecanCounters counters_{};
    can::E2eCounters noE2e_{};
};

/// A ground station's setpoints in DroneCAN: fsmc.AttitudeTarget from node
/// DronecanProfile::kGroundNodeId, as fsmc-send sends them.
class DronecanGroundIo {
public:
    DronecanGroundIo(hal::CanBus& bus, const SilConfig& cfg) noexcept;
    void sendTarget(const Triple& target, std::uint64_t nowUs);

private:
    dronecan::NodeIo<1, 64> io_;  ///< only publishes
};

struct DronecanProfile {
    static constexpr Protocol kProtocol = Protocol::Dronecan;
    static constexpr std::string_view kName = "dronecan";
    /// Every extended frame (the reassembler keeps what its types name); standard frames are not DroneCAN.
    static constexpr std::span<const hal::IdFilter> kFcFilters{dronecan::kDronecanFilters};
    static constexpr std::span<const hal::IdFilter> kVehicleFilters{dronecan::kDronecanFilters};
    /// A ground station's (a tool's) node ID: fsmc-send's default source.
    static constexpr std::uint8_t kGroundNodeId = 127;
    /// The limit of the worst-case bus load (docs/dronecan.md, "Rates and bus load").
    static constexpr double kMaxLoad = kDronecanMaxLoad;
    /// The keys DroneCAN sets where the configuration does not, and why.
    static constexpr std::array<ProfileDefault, 3> kDefaultsArray{{
        {"transport", std::string_view("can"), "DroneCAN's transfers travel as CAN frames"},
        {"dt", node::kDronecanPeriodS,
         "500 Hz: the five-frame ahrs.Solution alone would load a 1 Mbit/s bus to 76 % at 1 kHz in the worst case, "
         "the limit is 60 %"},
        {"substeps", std::int64_t{2}, "the plant still steps 1 ms"},
    }};
    static constexpr std::span<const ProfileDefault> kDefaults{kDefaultsArray};
    /// Transport hal has no DroneCAN: its sensor is the host HAL's and its command MOMENT_CMD.
    static constexpr bool kHalTransport = false;
    static constexpr std::string_view kCommandName = "actuator or ESC command";
    static constexpr std::string_view kOption = " --protocol dronecan";
    /// The board images that speak it (fsmc-pil's hint).
    static constexpr std::string_view kImages = "fsmc-fw-dronecan-float, fsmc-fw-dronecan-q16";

    template <class Controller>
    using FcNode = node::DronecanFcNode<Controller>;
    /// The flight-controller node of `fc` (fc.dronecan: node ID, actuator IDs), its parameter
    /// services answered through `hooks`, with the host's identity.
    template <class Controller>
    static FcNode<Controller> makeFcNode(const node::FcConfig& fc, hal::CanBus& bus, const hal::Clock& clock,
                                         Controller& ctl, node::ParamHooks& hooks) noexcept {
        return FcNode<Controller>(fc, bus, clock, ctl, hooks, hostIdentity(fc.dronecan.nodeId));
    }
    /// The same on two redundant buses (dronecan.interfaces 2).
    template <class Controller>
    static FcNode<Controller> makeFcNode(const node::FcConfig& fc, hal::CanBus& bus1, hal::CanBus& bus2,
                                         const hal::Clock& clock, Controller& ctl, node::ParamHooks& hooks) noexcept {
        return FcNode<Controller>(fc, bus1, bus2, clock, ctl, hooks, hostIdentity(fc.dronecan.nodeId));
    }
    /// DroneCAN may run on two buses (SilConfig::dronecanInterfaces).
    static constexpr bool kRedundantInterfaces = true;
    using VehicleIo = DronecanVehicleIo;
    using GroundIo = DronecanGroundIo;
    using LogDecoder = DronecanLogDecoder;
    using SendTool = DronecanSendTool;

    /// DroneCAN's rules: transport can, no fault injection but faults.bus_kill (the others name the
    /// fsmc protocol's frames), distinct node and actuator IDs, rates within 1/dt, and the worst-case bus load
    /// within kMaxLoad. Throws std::invalid_argument with one sentence that says why.
    static void validate(const SilConfig& c);
    [[nodiscard]] static std::vector<BusLoadRow> busLoad(const SilConfig& c) { return dronecanBusLoadTable(c); }
    static constexpr std::string_view kBusLoadUnit = "transfer";
};

}  // namespace fsmc::sim
