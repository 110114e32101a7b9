// The DroneCAN profile: everything the host does differently in DroneCAN (UAVCAN v0,
// docs/dronecan.md), in one type: its receive filters, its defaults and the rule behind them (the
// bus load), its flight-controller node, the vehicle as AHRS and ESC node, a ground station's
// setpoints, fsmc-log's decoder, fsmc-send's tool, its bus-load rows. protocol_profile.hpp says
// what a profile carries and is the one place that picks one.
#pragma once

#include "fsmc/dronecan/dna_client.hpp"
#include "fsmc/dronecan/node_io.hpp"
#include "fsmc/dronecan/types.hpp"
#include "fsmc/hal/can.hpp"
#include "fsmc/hal/clock.hpp"
#include "fsmc/node/dronecan_fc_node.hpp"
#include "fsmc/node/fc_config.hpp"
#include "fsmc/sim/bus_load.hpp"
#include "fsmc/sim/dronecan_load.hpp"
#include "fsmc/sim/motor_model.hpp"
#include "fsmc/sim/profile_default.hpp"
#include "fsmc/sim/sil_config.hpp"
#include "fsmc/sim/vehicle_io.hpp"

#include <Eigen/Core>

#include <array>
#include <cstdint>
#include <deque>
#include <memory>
#include <optional>
#include <span>
#include <string>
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
    std::uint64_t rawImu = 0;           ///< ahrs.RawIMU transfers sent (sensors imu)
    std::uint64_t magneticFields = 0;   ///< ahrs.MagneticFieldStrength2 transfers sent (sensors imu)
    std::uint64_t arrayCommands = 0;    ///< actuator.ArrayCommand taken
    std::uint64_t rawCommands = 0;      ///< esc.RawCommand taken
    std::uint64_t targets = 0;          ///< fsmc.AttitudeTarget seen and accepted as the row's reference
    std::uint64_t decodeErrors = 0;
};

/// What the ESC node counts (docs/dronecan.md, "The simulated nodes").
struct EscNodeCounters {
    std::uint64_t gatedCommands = 0;     ///< esc.RawCommand taken while safety was on: outputs 0
    std::uint64_t clampedValues = 0;     ///< negative RawCommand values clamped to 0
    std::uint64_t ignoredIndices = 0;    ///< RawCommand values beyond its four ESCs, ignored
    std::uint64_t commandTimeouts = 0;   ///< times its outputs went to 0 for want of a RawCommand
    std::uint64_t safetyStates = 0;      ///< ardupilot.indication.SafetyState taken
    std::uint64_t safetyOffSeen = 0;     ///< ... with status 255 (SAFETY_OFF)
    std::uint64_t armingStatuses = 0;    ///< uavcan.equipment.safety.ArmingStatus taken
    std::uint64_t escStatusSent = 0;     ///< uavcan.equipment.esc.Status transfers sent
    std::uint64_t unitlessCommands = 0;  ///< ArrayCommand entries of type UNITLESS taken as moments
};

/// One wire shared by several simulated nodes, each with a port (a receive queue) of its own, as
/// separate CAN controllers on one bus: a frame the wire delivers reaches every port, and what a
/// port sends goes on the wire and to the other ports (the other controllers hear it). Host code.
class SharedBus {
public:
    explicit SharedBus(hal::CanBus& wire) noexcept : wire_(wire) {}
    SharedBus(const SharedBus&) = delete;
    SharedBus& operator=(const SharedBus&) = delete;
    /// A new port, valid as long as this SharedBus.
    hal::CanBus& addPort();

private:
    class Port final : public hal::CanBus {
    public:
        explicit Port(SharedBus& owner) noexcept : owner_(owner) {}
        hal::IoResult send(const hal::CanFrame& f) noexcept override { return owner_.sendFrom(*this, f, nullptr); }
        hal::IoResult sendBy(const hal::CanFrame& f, std::uint64_t deadlineUs) noexcept override {
            return owner_.sendFrom(*this, f, &deadlineUs);
        }
        hal::IoResult receive(hal::CanFrame& f) noexcept override;
        [[nodiscard]] const hal::BusCounters& counters() const noexcept override;

    private:
        friend class SharedBus;
        SharedBus& owner_;
        std::deque<hal::CanFrame> queue_;
        mutable hal::BusCounters counters_{};
    };
    hal::IoResult sendFrom(Port& from, const hal::CanFrame& f, const std::uint64_t* deadlineUs) noexcept;
    void pump() noexcept;

    hal::CanBus& wire_;
    std::vector<std::unique_ptr<Port>> ports_;
};

/// What one simulated node reports (summary.json `dronecan_nodes`).
struct SimNodeReport {
    std::string name;
    std::array<std::uint8_t, 16> uniqueId{};
    std::uint8_t preferredId = 0;        ///< the configured ID
    std::uint8_t nodeId = 0;             ///< its ID at the end (0: still anonymous)
    bool dynamic = false;                ///< started anonymous (dronecan.dynamic_ids)
    std::optional<double> allocatedAtS;  ///< when it took its allocated ID [s, the bus clock]
    std::uint64_t requests = 0;          ///< Allocation requests it sent
    std::uint64_t transfers = 0;         ///< transfers it sent (every interface counted once)
    std::uint64_t nodeStatus = 0;        ///< NodeStatus it sent
    std::uint64_t nodeInfo = 0;          ///< GetNodeInfo requests it answered
    std::uint64_t silenced = 0;          ///< transfers it did not send (faults.node_silence; unallocated)
};

/// A simulated DroneCAN node of the vehicle: its own NodeIo (on one bus or two), NodeStatus once a
/// second from its start (health OK, mode OPERATIONAL), GetNodeInfo answered (its name, the host's
/// unique ID of its configured node ID: hostIdentity), silent when told (faults.node_silence). A
/// dynamic node starts with node ID 0 and sends nothing but the DNA client's anonymous Allocation
/// requests until it has an ID (setNodeId). Host code.
class SimNode {
public:
    /// Eight receive slots: the reassembler keeps a sender's state per type to its 2 s timeout, and
    /// the ESC node hears up to seven (source, type) pairs of the FC at once (RawCommand,
    /// ArrayCommand, SafetyState, ArmingStatus, Allocation, GetNodeInfo, a tool's): with four, the
    /// FC's Allocation answers kept the ArrayCommand out for 2 s after the allocation.
    using Io = dronecan::NodeIo<8, 64>;
    SimNode(std::string_view name, std::uint8_t configuredId, bool dynamic, hal::CanBus& bus1, hal::CanBus* bus2,
            std::span<const dronecan::KnownType> types);
    /// Take every waiting frame: GetNodeInfo is answered here, every other transfer goes to
    /// `onTransfer(const RxTransfer&)`; `onFrame(frame, result)` sees every frame.
    template <class F, class G>
    void poll(std::uint64_t nowUs, F&& onTransfer, G&& onFrame) {
        (void)io_->poll(nowUs, [&](const dronecan::RxTransfer& t) {
            if (dronecan::isRequest<dronecan::GetNodeInfo>(t)) {
                answerNodeInfo(t, nowUs);
            } else if (dronecan::isMessage<dronecan::DynamicNodeIdAllocation>(t)) {
                onAllocation(t, nowUs);
            } else {
                onTransfer(t);
            }
        }, onFrame);
    }
    /// Its periodic part at nowUs: NodeStatus when due (once it has an ID, and not silent).
    void service(std::uint64_t nowUs);
    /// Broadcast `m` unless it is silent or has no ID yet (counted as silenced).
    template <class Msg>
    bool publish(const Msg& m, std::uint8_t priority, std::uint64_t nowUs) {
        if (!canSend()) {
            ++report_.silenced;
            return false;
        }
        const bool ok = io_->publish(m, priority, nowUs);
        if (ok) ++report_.transfers;
        return ok;
    }
    /// Its ID from now on (the allocator's answer, which the DNA client hands it): NodeStatus from 1 s after.
    void setNodeId(std::uint8_t id, std::uint64_t nowUs);
    void setSilent(bool silent) noexcept { silent_ = silent; }
    [[nodiscard]] bool silent() const noexcept { return silent_; }
    [[nodiscard]] bool hasId() const noexcept { return report_.nodeId != 0; }
    [[nodiscard]] std::uint8_t nodeId() const noexcept { return report_.nodeId; }
    [[nodiscard]] const SimNodeReport& report() const noexcept { return report_; }
    [[nodiscard]] const Io& io() const noexcept { return *io_; }

private:
    [[nodiscard]] bool canSend() const noexcept { return !silent_ && hasId(); }
    void answerNodeInfo(const dronecan::RxTransfer& t, std::uint64_t nowUs);
    void onAllocation(const dronecan::RxTransfer& t, std::uint64_t nowUs);
    [[nodiscard]] dronecan::NodeStatus status(std::uint64_t nowUs) const noexcept;

    std::string name_;
    node::NodeIdentity identity_;
    hal::CanBus* bus1_;
    hal::CanBus* bus2_;
    std::span<const dronecan::KnownType> types_;
    std::optional<Io> io_;
    std::optional<dronecan::DnaClient> dna_;  ///< a dynamic node until allocated
    std::uint64_t nextStatusUs_ = 1'000'000;
    bool silent_ = false;
    SimNodeReport report_{};
};

/// The vehicle on DroneCAN, as the separate nodes of a real one (AP_Periph-like peripherals,
/// docs/dronecan.md "The simulated nodes"), each with its own NodeIo and port on the bus (on both
/// buses with dronecan.interfaces 2):
///   AHRS node (dronecan.vehicle_node_id, "org.fsmc.sim.ahrs"): ahrs.Solution every 1/ahrs_hz,
///     NodeStatus 1 Hz, GetNodeInfo; fsmc.AttitudeTarget is the rows' reference;
///   ESC node (dronecan.esc_node_id, "org.fsmc.sim.esc"): esc.RawCommand to the four ESCs
///     (motors) as AP_Periph takes it, or the moments' actuator.ArrayCommand (FORCE and UNITLESS)
///     without motors; esc.Status per ESC at dronecan.esc_status_hz (motors); NodeStatus,
///     GetNodeInfo;
///   time master (dronecan.time_master_node_id, optional, "org.fsmc.sim.time"): GlobalTimeSync
///     every 1 s, NodeStatus, GetNodeInfo.
/// The flight controller mixes: with motors its esc.RawCommand goes to the ESCs as it is.
class DronecanVehicleIo final : public VehicleIo {
public:
    DronecanVehicleIo(hal::CanBus& bus, const SilConfig& cfg);
    /// On `bus` and, when `bus2` is not null, the redundant `bus2` too (every transfer on both).
    DronecanVehicleIo(hal::CanBus& bus, hal::CanBus* bus2, const SilConfig& cfg);
    ~DronecanVehicleIo() override;
    DronecanVehicleIo(const DronecanVehicleIo&) = delete;
    DronecanVehicleIo& operator=(const DronecanVehicleIo&) = delete;
    unsigned publish(std::int64_t k, const Eigen::Vector3d& euler, const Eigen::Vector3d& rates) override;
    /// sensors imu: the AHRS node's ahrs.RawIMU (every 1/ahrs_hz, as ahrs.Solution with state;
    /// integration_interval -1: no integrals, covariance empty) and the nodes' periodic services.
    unsigned publishImu(std::int64_t k, const hal::ImuSample& s) override;
    /// sensors imu: the AHRS node's ahrs.MagneticFieldStrength2 (sensor_id 0).
    unsigned publishMag(std::int64_t k, const hal::MagSample& s) override;
    bool poll(std::int64_t k, VehicleInbox& in) override;
    [[nodiscard]] bool vehicleMixes() const noexcept override { return false; }
    /// DroneCAN's transfers carry a CRC, not the fsmc protocol's E2E counters: zeros.
    [[nodiscard]] const can::E2eCounters& commandE2e() const noexcept override { return noE2e_; }
    [[nodiscard]] const std::array<std::array<double, 4>, 4>* escTelemetry() const noexcept override;

    /// Before the flight (dronecan.dynamic_ids): the nodes' turn at bus time nowUs [µs]: what
    /// arrived is taken (the allocator's answers), the DNA clients' requests and, once allocated,
    /// NodeStatus are sent.
    void preflight(std::uint64_t nowUs);
    /// The AHRS node has its node ID (always, with static IDs).
    [[nodiscard]] bool ahrsReady() const noexcept { return ahrs_.hasId(); }
    /// The flight's t = 0 on the bus clock [µs] (the end of the pre-flight; 0 without one).
    void setFlightStartUs(std::uint64_t us) noexcept { startUs_ = us; }

    [[nodiscard]] std::vector<SimNodeReport> nodeReports() const;
    [[nodiscard]] const VehicleDronecanCounters& counters() const noexcept { return counters_; }
    [[nodiscard]] const EscNodeCounters& escCounters() const noexcept { return esc_; }
    /// The nodes' receive counters, summed.
    [[nodiscard]] dronecan::RxCounters rxCounters() const noexcept;
    [[nodiscard]] std::uint8_t interfaceCount() const noexcept { return ahrs_.io().interfaceCount(); }
    /// Interface i as the vehicle's nodes saw it: their frames sent and received, summed.
    [[nodiscard]] dronecan::InterfaceCounters interfaceCounters(std::size_t i) const noexcept;
    /// The ESC node's safety state: true after SafetyState 255 (or without dronecan.esc_wait_safety).
    [[nodiscard]] bool escSafetyOff() const noexcept { return safetyOff_; }

private:
    static constexpr std::array kAhrsTypes{
        dronecan::messageType<dronecan::AttitudeTarget>(),
        dronecan::messageType<dronecan::DynamicNodeIdAllocation>(),
        dronecan::requestType<dronecan::GetNodeInfo>(),
    };
    static constexpr std::array kEscTypes{
        dronecan::messageType<dronecan::ActuatorArrayCommand>(),
        dronecan::messageType<dronecan::EscRawCommand>(),
        dronecan::messageType<dronecan::SafetyArmingStatus>(),
        dronecan::messageType<dronecan::IndicationSafetyState>(),
        dronecan::messageType<dronecan::DynamicNodeIdAllocation>(),
        dronecan::requestType<dronecan::GetNodeInfo>(),
    };
    static constexpr std::array kTimeTypes{
        dronecan::requestType<dronecan::GetNodeInfo>(),
    };
    [[nodiscard]] std::uint64_t micros(std::int64_t k) const noexcept;
    void setSilence(std::int64_t k) noexcept;
    void escOutputs(VehicleInbox& in, bool zero);
    /// SafetyState and ArmingStatus as the ESC node takes them (`in` null before the flight);
    /// false for another type.
    /// Decodes `t` into `v`; a payload the codec refuses is counted (decodeErrors) and false.
    template <class V>
    bool decoded(const dronecan::RxTransfer& t, V& v) noexcept {
        if (dronecan::decode(t.payload, v) == dronecan::Error::None) return true;
        ++counters_.decodeErrors;
        return false;
    }
    bool takeSafety(const dronecan::RxTransfer& t, VehicleInbox* in);
    void publishEscStatus(std::uint64_t now, const MotorModel& motors);
    void serviceTimeMaster(std::uint64_t now);
    /// The nodes' periodic part at step k (NodeStatus, the time master).
    void serviceNodes(std::uint64_t now);

    SilConfig cfg_;
    SharedBus share1_;
    std::optional<SharedBus> share2_;
    SimNode ahrs_;
    SimNode escNode_;
    std::optional<SimNode> time_;
    double dt_;
    double pitchLimit_;
    std::array<std::uint8_t, 3> actuatorIds_;  ///< FORCE (dronecan.actuator_id_*)
    std::array<std::uint8_t, 3> servoIds_;     ///< UNITLESS (dronecan.servo_id_*)
    std::array<double, 3> momentLimits_;
    std::uint32_t divider_;
    std::uint32_t escDivider_;
    std::uint64_t startUs_ = 0;
    // The ESC node (AP_Periph's behaviour).
    bool safetyOff_;
    bool commandSeen_ = false;
    bool timedOut_ = false;
    std::uint64_t lastCommandUs_ = 0;
    std::array<std::int16_t, control::kMotorCount> outputs_{};
    std::int64_t lastEscStepK_ = -1;
    EscTelemetryModel escModel_{};
    std::array<std::array<double, 4>, 4> escSent_{};
    bool escSentAny_ = false;
    // The time master.
    std::uint64_t nextSyncUs_ = 0;
    std::optional<std::uint64_t> previousSyncUs_;
    VehicleDronecanCounters counters_{};
    EscNodeCounters esc_{};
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
