// The flight controller as a DroneCAN (UAVCAN v0) node: the same attitude loop and law as FcNode,
// with the bus protocol of the UAV world around them (docs/dronecan.md).
//
// Takes:   uavcan.equipment.ahrs.Solution (1000)   sensors state: the attitude sample: quaternion ->
//                                                   Euler (math/quaternion.hpp), angular velocity
//          uavcan.equipment.ahrs.RawIMU (1003)      sensors imu: the gyro and accelerometer's latest
//                                                   sample, one estimator update each (estimated_attitude.hpp)
//          uavcan.equipment.ahrs.MagneticFieldStrength2 (1002)  sensors imu: the estimator's heading
//                                                   (the other source's messages are ignored, counted)
//          uavcan.equipment.safety.ArmingStatus (1100)  255 arms, 0 disarms (from a command source)
//          fsmc.AttitudeTarget (vendor ID, dsdl/fsmc/)  the target attitude, checked as SETPOINT is
//                                                   (from a command source)
//          uavcan.protocol.GlobalTimeSync (4)       followed as a slave (dronecan/time_sync.hpp)
//          uavcan.protocol.dynamic_node_id.Allocation (1)  the allocator's requests (dronecan/dna_server.hpp)
//          uavcan.protocol.NodeStatus (341), GetNodeInfo responses  every node watched
//                                                   (dronecan/node_monitor.hpp)
//          uavcan.equipment.esc.Status (1034)       with motors: the ESCs' telemetry against their
//                                                   commands (dronecan/esc_monitor.hpp)
//          services: GetNodeInfo (1), RestartNode (5), param.ExecuteOpcode (10), param.GetSet (11)
// Sends:   uavcan.protocol.NodeStatus (341)         once a second, on its own timer
//          ardupilot.indication.SafetyState, uavcan.equipment.safety.ArmingStatus  2 Hz, own timer
//          uavcan.protocol.debug.LogMessage (16383) on a fault's appearance and clearing, rate-limited
//          uavcan.equipment.actuator.ArrayCommand (1010)  the moments, FORCE [N m] or UNITLESS, every tick
//          uavcan.equipment.esc.RawCommand (1030)   when motors are configured: the moments and the
//                                                   hover collective through the mixer, every tick
// Parameters are the table of fc_params.hpp, served through ParamService (param_service.hpp, shared
// with a ground station's MAVLink parameters: params()); a write is checked by ParamHooks::accept (the host:
// config.json's whole validation; the board: the table's ranges) and applied at once, between two
// ticks (poll() runs between them): the law is retuned keeping its state, converted as at start.
// Redundant interfaces: on two buses (the board's CAN1 and CAN2) every transfer goes out on both,
// a transfer is taken from one of them (NodeIo, Reassembler), and the node watches each one's
// health every tick: it marks one failed when its controller is error-passive or bus-off, when it
// refused frames in kRefusedTicksToFail ticks in a row, or when it received nothing for
// kSilenceToFailUs while the other received; it then sends on the other only and says so in
// NodeStatus (health WARNING, the interface bits in vendor_specific_status_code's upper byte).
// Nodes on the bus: the node allocates node IDs to anonymous nodes (dronecan.allocator), watches
// every node's NodeStatus and asks each new node's GetNodeInfo once; the node it takes
// ahrs.Solution (sensors imu: ahrs.RawIMU) from is required as the AHRS and the node that reports esc.Status as the ESCs: a
// required node silent for 3 s (nothing from it, NodeStatus or data) or in health ERROR puts the armed FC in the fail-safe (zero
// moments, as without a sample) and its NodeStatus in ERROR; an ESC that stops reporting or whose
// rpm does not follow its command, a second node on one node ID and any node in ERROR are
// faults (health WARNING, node_bits in vendor_specific_status_code, a LogMessage).
// Firmware rules: no heap, no exceptions; every frame is counted.
#pragma once

#include "fsmc/control/controller_config.hpp"
#include "fsmc/control/mixer.hpp"
#include "fsmc/dronecan/dna_server.hpp"
#include "fsmc/dronecan/esc_monitor.hpp"
#include "fsmc/dronecan/node_io.hpp"
#include "fsmc/dronecan/node_monitor.hpp"
#include "fsmc/dronecan/raw_imu.hpp"
#include "fsmc/dronecan/time_sync.hpp"
#include "fsmc/dronecan/types.hpp"
#include "fsmc/hal/attitude_sensor.hpp"
#include "fsmc/hal/can.hpp"
#include "fsmc/hal/clock.hpp"
#include "fsmc/loop/attitude_loop.hpp"
#include "fsmc/math/quaternion.hpp"
#include "fsmc/node/estimated_attitude.hpp"
#include "fsmc/node/fc_config.hpp"
#include "fsmc/node/fc_node.hpp"
#include "fsmc/node/fc_params.hpp"
#include "fsmc/node/ground_view.hpp"
#include "fsmc/node/param_service.hpp"
#include "fsmc/version.hpp"

#include <array>
#include <cstdint>
#include <optional>
#include <string_view>

namespace fsmc::node {

/// DroneCAN's control period [s]: 500 Hz. ahrs.Solution is 29 bytes, five frames: at the paper's
/// 1 kHz it alone would load a 1 Mbit/s bus to 76 % in the worst case; at 500 Hz everything the
/// flight controller, the vehicle and a tool send stays below 60 % (docs/dronecan.md, "Rates and
/// bus load"). The rate is stated here once: the board's DroneCAN images
/// (firmware/board/protocols/dronecan.hpp) and the host's DroneCAN profile take it from here.
inline constexpr double kDronecanPeriodS = 0.002;
/// DroneCAN's control period on raw samples (`sensors` "imu") [s]: 250 Hz, one ahrs.RawIMU a tick.
/// RawIMU's seven frames every 2 ms would load the bus with 77.6 % (docs/dronecan.md, the bus-load
/// table with sensors imu), above the 60 % rule validate() holds every DroneCAN configuration to;
/// every 4 ms it is 49.6 %. The board's DroneCAN -imu images fly it; the host flies the same with
/// `sensors` "imu" and `dt` 0.004 (fsmc-pil --dt 0.004).
inline constexpr double kDronecanImuPeriodS = 2.0 * kDronecanPeriodS;

// ParamHooks and the board's RangeCheckHooks: param_service.hpp.

/// Who the node says it is (GetNodeInfo).
struct NodeIdentity {
    std::string_view name = "org.fsmc.fc";
    std::array<std::uint8_t, 16> uniqueId{};  ///< the board's 96-bit UID, the host's derived one
    std::uint8_t hardwareMajor = 0, hardwareMinor = 0;
};

/// The DroneCAN node's own counters (the transport's are in rxCounters()/txCounters()).
struct DronecanFcCounters {
    std::uint64_t samples = 0;             ///< ahrs.Solution (sensors state) or ahrs.RawIMU (imu) taken as a sample
    std::uint64_t badSolutions = 0;        ///< ahrs.Solution with a zero or non-finite quaternion/rate
    std::uint64_t magSamples = 0;          ///< ahrs.MagneticFieldStrength2 taken (sensors imu)
    /// Sensor messages of the source not flown: ahrs.Solution with sensors imu, ahrs.RawIMU and
    /// MagneticFieldStrength2 with sensors state (not decoded).
    std::uint64_t sensorIgnored = 0;
    std::uint64_t estimatorFailsafeTicks = 0;  ///< ticks the estimator held a fail-safe fault (zero moments)
    std::uint64_t decodeErrors = 0;        ///< transfers whose payload the codec refused
    std::uint64_t armCommands = 0;         ///< ArmingStatus taken (0 or 255)
    std::uint64_t armIgnored = 0;          ///< ArmingStatus with another value
    std::uint64_t armRefused = 0;          ///< ArmingStatus from a node that is no command source
    std::uint64_t setpointsAccepted = 0;
    std::uint64_t setpointsRejected = 0;   ///< refused by the law's target check
    std::uint64_t setpointsRefusedSource = 0;  ///< AttitudeTarget from a node that is no command source
    std::uint64_t timeSyncs = 0;           ///< GlobalTimeSync taken (the slave's own counters: timeSync())
    std::uint64_t logMessages = 0;         ///< debug.LogMessage sent (a fault appeared or cleared)
    std::uint64_t logSuppressed = 0;       ///< ... not sent: over the rate limit
    std::uint64_t paramReads = 0;          ///< GetSet without a value
    std::uint64_t paramWrites = 0;         ///< GetSet writes applied
    std::uint64_t paramWritesRefused = 0;  ///< GetSet writes refused (range, type, validation)
    std::uint64_t paramUnknown = 0;        ///< GetSet for no such parameter
    std::uint64_t opcodes = 0;             ///< ExecuteOpcode requests answered
    std::uint64_t nodeInfoRequests = 0;
    std::uint64_t restarts = 0;            ///< RestartNode requests obeyed
    std::uint64_t restartsRefused = 0;     ///< RestartNode with a wrong magic number
    std::uint64_t otherTransfers = 0;      ///< transfers of types the node takes but not from this role
    std::uint64_t nodeTransfers = 0;       ///< NodeStatus, Allocation, GetNodeInfo responses, esc.Status taken
};

/// NodeStatus vendor_specific_status_code, upper byte: the interfaces (the lower byte is the
/// FC_STATUS fault bits). Bit 8 + i: interface i is marked failed; bit 10 + i: its controller is
/// error-passive or bus-off now; bit 15: the node has two interfaces.
namespace iface_bits {
inline constexpr std::uint16_t kFailed0 = 1u << 8;
inline constexpr std::uint16_t kFailed1 = 1u << 9;
inline constexpr std::uint16_t kPassive0 = 1u << 10;
inline constexpr std::uint16_t kPassive1 = 1u << 11;
inline constexpr std::uint16_t kRedundant = 1u << 15;
}  // namespace iface_bits

/// NodeStatus vendor_specific_status_code bits 12..14: the nodes on the bus (node_monitor.hpp,
/// esc_monitor.hpp, dna_server.hpp).
namespace node_bits {
inline constexpr std::uint16_t kRequiredNodeLost = 1u << 12;  ///< a required node offline or in ERROR: fail-safe
inline constexpr std::uint16_t kEscFault = 1u << 13;          ///< an ESC silent or not following its command
inline constexpr std::uint16_t kDuplicateNodeId = 1u << 14;   ///< two nodes answered for one node ID
}  // namespace iface_bits

/// Why an interface was last marked failed.
enum class InterfaceFailure : std::uint8_t { None = 0, ErrorPassive = 1, BusOff = 2, Refused = 3, Silent = 4 };

/// One interface as the node reports it (FSMC-STATS, summary.json's dronecan_interfaces).
struct InterfaceStatus {
    dronecan::InterfaceCounters io{};   ///< frames sent, refused, received, duplicates dropped, failures
    hal::BusErrorState errorState = hal::BusErrorState::Active;
    InterfaceFailure lastFailure = InterfaceFailure::None;
};

/// What the FC node sends, as a receive table: a tool's or a test's node that talks to the FC
/// takes these (the messages it publishes and the responses of its services).
inline constexpr std::array kFcNodeSentTypes{
    dronecan::messageType<dronecan::NodeStatus>(),
    dronecan::messageType<dronecan::ActuatorArrayCommand>(),
    dronecan::messageType<dronecan::EscRawCommand>(),
    dronecan::messageType<dronecan::SafetyArmingStatus>(),
    dronecan::messageType<dronecan::IndicationSafetyState>(),
    dronecan::messageType<dronecan::DebugLogMessage>(),
    dronecan::responseType<dronecan::GetNodeInfo>(),
    dronecan::responseType<dronecan::ParamGetSet>(),
    dronecan::responseType<dronecan::ParamExecuteOpcode>(),
    dronecan::responseType<dronecan::RestartNode>(),
};

template <class Controller>
class DronecanFcNode {
public:
    using T = typename Controller::Scalar;
    /// The parameters this node serves: those of the law it flies (fc_params.hpp).
    static constexpr const auto& kServed = kServedParams<control::kKindOf<Controller>>;
    static constexpr std::uint8_t kCommandPriority = 8;  ///< actuator and ESC commands (high)
    static constexpr std::uint8_t kStatusPriority = 16;  ///< NodeStatus (medium)
    /// Transmit timeouts (each frame's sendBy deadline is now + this): a command is superseded by
    /// the next period's, so it may wait one period (kDronecanPeriodS, 2 ms; the configured dt
    /// when another); NodeStatus is superseded by the next one a second later; a service response
    /// later than a second finds its requester gone (libuavcan's default request timeout).
    static constexpr std::uint64_t kStatusTimeoutUs = 1'000'000;
    static constexpr std::uint64_t kResponseTimeoutUs = 1'000'000;
    /// Interface health: failed after this long without a frame while the other received (ten
    /// periods of ahrs.Solution at 500 Hz), or after refused frames in this many ticks in a row.
    static constexpr std::uint64_t kSilenceToFailUs = 20'000;
    static constexpr std::uint32_t kRefusedTicksToFail = 3;
    /// A failed interface is taken back after this long of health (error-active or warning, frames
    /// received within kSilenceToFailUs the whole time): a bus that refuses frames shows it only
    /// when sent on, so it fails again kRefusedTicksToFail ticks later, at most once a second.
    static constexpr std::uint64_t kRestoreAfterUs = 1'000'000;
    /// debug.LogMessage: a fault is "cleared" once not seen for kFaultClearUs; messages are
    /// rate-limited by a bucket of kLogBurst, refilled one per kLogIntervalUs (at most 10 a second
    /// in the long run, a burst of 3 for faults that appear together); the rest are counted.
    static constexpr std::uint64_t kFaultClearUs = 100'000;
    static constexpr std::uint64_t kLogIntervalUs = 100'000;
    static constexpr std::uint32_t kLogBurst = 3;
    static constexpr std::uint8_t kLogPriority = 24;  ///< low, below the status messages
    static constexpr std::string_view kLogSource = "fsmc.fc";
    /// Receiver states (sender, type, kind): the AHRS's Solution, RawIMU and MagneticFieldStrength2
    /// (a real AHRS node sends all three; sensors imu takes the last two), a tool's or ground
    /// station's setpoints, parameters and arming, GetNodeInfo answers and the ESCs' Status, each
    /// kept to its 2 s timeout (a full table refuses a new multi-frame transfer).
    static constexpr std::size_t kRxSlots = 10;
    static constexpr std::size_t kAllocatorEntries = 32;  ///< node IDs the allocator remembers
    static constexpr std::size_t kMonitoredNodes = 16;    ///< nodes the monitor watches

    /// The ESC monitor's settings: the motors of the mixer, and the rpm a full command gives
    /// (full thrust f_max = c_T w^2: w = sqrt(f_max / c_T)); the other figures esc_monitor.hpp's.
    static dronecan::EscMonitorConfig escMonitorConfig(const FcConfig& c) noexcept {
        dronecan::EscMonitorConfig e{};
        e.escCount = static_cast<std::uint8_t>(control::kMotorCount);
        constexpr double kRadPerSecToRpm = 60.0 / (2.0 * 3.14159265358979323846);
        e.rpmAtFull = static_cast<float>(std::sqrt(c.mixer.maxThrust / c.mixer.thrustCoefficient) * kRadPerSecToRpm);
        return e;
    }

    /// `cfg`: the flight controller's configuration (fc.dronecan: node ID, actuator IDs, motors).
    DronecanFcNode(const FcConfig& cfg, hal::CanBus& bus, const hal::Clock& clock, Controller& ctl,
                   ParamHooks& hooks, const NodeIdentity& identity = {}) noexcept
        : DronecanFcNode(cfg, bus, nullptr, clock, ctl, hooks, identity) {}
    /// On two redundant buses (interface 0: `bus1`, the board's CAN1; interface 1: `bus2`, CAN2).
    DronecanFcNode(const FcConfig& cfg, hal::CanBus& bus1, hal::CanBus& bus2, const hal::Clock& clock,
                   Controller& ctl, ParamHooks& hooks, const NodeIdentity& identity = {}) noexcept
        : DronecanFcNode(cfg, bus1, &bus2, clock, ctl, hooks, identity) {}

    /// Take every waiting frame and serve what it asks. Returns how many new samples arrived.
    std::uint32_t poll() noexcept {
        std::uint32_t samples = 0;
        const std::uint64_t now = clock_.nowMicros();
        (void)io_.poll(now, [&](const dronecan::RxTransfer& t) noexcept { samples += dispatch(t); });
        if (restartPending_) {
            restartPending_ = false;
            restart();
        }
        counters_.samples += samples;
        serviceTimers(clock_.nowMicros());
        return samples;
    }

    /// One control period: the law, the commands, NodeStatus when due.
    void tick() noexcept {
        const std::uint64_t now = clock_.nowMicros();
        judgeNodes(now);
        // A required node lost: the law runs, the actuators get zero moments (as without a sample).
        loop_.setArmed(armed_ && !nodeFailsafe());
        loop_.updateWithoutFrame();  // no MOMENT_CMD: the commands are RawCommand and ArrayCommand
        ++ticks_;
        if (armed_) mode_ = loop_.lastTickHadSample() && !nodeFailsafe() ? FcMode::Armed : FcMode::Failsafe;
        watchInterfaces(now);
        sendCommands(now);
        sensor_.ageOneTick();
        std::uint8_t f = faultWatch_.update(loop_.status());
        if (flyingEstimate()) f |= watchEstimator(now);
        faults_ |= f;
        tickFaults_ |= f;
        logFaultTransitions(now);
        serviceTimers(now);
    }

    void setArmed(bool armed) noexcept {
        loop_.setArmed(armed && !nodeFailsafe());
        armed_ = armed;
        mode_ = armed ? FcMode::Armed : FcMode::Disarmed;
    }

    /// A new target, checked as a SETPOINT frame's.
    control::TargetCheck setTarget(const math::Vec3<T>& target) noexcept {
        const control::TargetCheck v = ctl_.checkTarget(target);
        if (v == control::TargetCheck::Accepted) {
            (void)ctl_.setTarget(target);
            ++counters_.setpointsAccepted;
        } else {
            ++counters_.setpointsRejected;
            faults_ |= fault::kSetpointRejected;
            tickFaults_ |= fault::kSetpointRejected;
        }
        return v;
    }

    /// The NodeStatus this node would send now.
    [[nodiscard]] dronecan::NodeStatus nodeStatus() const noexcept {
        using dronecan::NodeStatus;
        NodeStatus s{};
        s.uptime_sec = static_cast<std::uint32_t>((clock_.nowMicros() - startUs_) / 1'000'000u);
        // INITIALIZATION until the first attitude sample: the FC cannot fly without one.
        s.mode = haveSample_ ? NodeStatus::kModeOperational : NodeStatus::kModeInitialization;
        // sub_mode 0, as the DSDL asks ("should be zero unless specified otherwise"): the FC's
        // arming is its ArmingStatus, its failsafe the health ERROR.
        s.sub_mode = 0;
        const std::uint8_t f = faults_ | faultsShown_;
        // The estimator's fail-safe faults (a stuck or saturated gyro, a NaN) leave no attitude:
        // ERROR even while disarmed (the node cannot do its job); its other faults are WARNING.
        const std::uint16_t est = static_cast<std::uint16_t>(estFaults_ | estFaultsShown_);
        constexpr std::uint16_t kEstError = estimation::kEstFailsafeFaults & ~estimation::kEstAligning;
        if (mode_ == FcMode::Failsafe || (f & (fault::kNonFinite | fault::kArithmeticOverflow)) != 0 ||
            (est & kEstError) != 0) {
            s.health = NodeStatus::kHealthError;
        } else if ((f & (fault::kSensorTimeout | fault::kActuatorSaturated | fault::kPitchLimited |
                         fault::kSetpointRejected | fault::kLoopOverrun | kEstimatorFault)) != 0 ||
                   (interfaceBits() & 0x0F00u) != 0 || nodeBits_ != 0 || anyNodeError_) {
            // A failed or error-passive interface is a degraded link that still works (the node
            // flies on the other): WARNING, not ERROR, which says the node cannot do its job.
            s.health = NodeStatus::kHealthWarning;
        } else {
            s.health = NodeStatus::kHealthOk;
        }
        s.vendor_specific_status_code = static_cast<std::uint16_t>(f | interfaceBits() | nodeBits_);
        return s;
    }

    /// The upper byte of vendor_specific_status_code now (iface_bits).
    [[nodiscard]] std::uint16_t interfaceBits() const noexcept {
        std::uint16_t b = io_.interfaceCount() > 1 ? iface_bits::kRedundant : 0;
        for (std::uint8_t i = 0; i < io_.interfaceCount(); ++i) {
            if (io_.failed(i)) b = static_cast<std::uint16_t>(b | (iface_bits::kFailed0 << i));
            if (io_.bus(i).counters().errorState >= hal::BusErrorState::Passive) {
                b = static_cast<std::uint16_t>(b | (iface_bits::kPassive0 << i));
            }
        }
        return b;
    }
    [[nodiscard]] std::uint8_t interfaceCount() const noexcept { return io_.interfaceCount(); }
    /// Interface i (0 or 1): its counters, its controller's state, why it last failed.
    [[nodiscard]] InterfaceStatus interfaceStatus(std::size_t i) const noexcept {
        return {io_.interfaceCounters(i), io_.bus(i).counters().errorState, lastFailure_[i]};
    }

    void noteOverrun() noexcept {
        ++overruns_;
        faults_ |= fault::kLoopOverrun;
        tickFaults_ |= fault::kLoopOverrun;
    }

    /// The safety.ArmingStatus and ardupilot.indication.SafetyState this node sends now: armed,
    /// FULLY_ARMED (255) and SAFETY_OFF (255); disarmed, DISARMED (0) and SAFETY_ON (0). The FC
    /// has no safety switch: its safety is off exactly while it is armed, so an AP_Periph ESC or
    /// servo (which holds its output until SAFETY_OFF) drives its output only then.
    [[nodiscard]] dronecan::SafetyArmingStatus armingStatus() const noexcept {
        dronecan::SafetyArmingStatus a{};
        a.status = armed_ ? dronecan::SafetyArmingStatus::kStatusFullyArmed : dronecan::SafetyArmingStatus::kStatusDisarmed;
        return a;
    }
    [[nodiscard]] dronecan::IndicationSafetyState safetyState() const noexcept {
        dronecan::IndicationSafetyState s{};
        s.status = armed_ ? dronecan::IndicationSafetyState::kStatusSafetyOff : dronecan::IndicationSafetyState::kStatusSafetyOn;
        return s;
    }

    /// GlobalTimeSync as this node follows it (the master, the offset, its counters).
    [[nodiscard]] const dronecan::TimeSyncSlave& timeSync() const noexcept { return timeSync_; }
    /// The bus's time now [µs]: the node's clock plus the time master's offset; the node's clock
    /// while no offset was measured.
    [[nodiscard]] std::uint64_t busTimeUs() const noexcept { return timeSync_.busTimeUs(clock_.nowMicros()); }
    /// The nodes on the bus: the node monitor's table, the allocator's, the ESCs' telemetry.
    [[nodiscard]] const dronecan::NodeMonitor<kMonitoredNodes>& nodeMonitor() const noexcept { return nodes_; }
    [[nodiscard]] const dronecan::DnaServer<kAllocatorEntries>& allocator() const noexcept { return dna_; }
    [[nodiscard]] const dronecan::EscMonitor& escMonitor() const noexcept { return escs_; }
    /// The node's clock now [µs].
    [[nodiscard]] std::uint64_t nowMicros() const noexcept { return clock_.nowMicros(); }
    /// node_bits:: now (NodeStatus vendor code bits 12..14).
    [[nodiscard]] std::uint16_t nodeBits() const noexcept { return nodeBits_; }
    /// fsmc.AttitudeTarget's data type ID now (the configuration's, a GetSet write's).
    [[nodiscard]] std::uint16_t attitudeTargetTypeId() const noexcept { return attitudeTargetId_; }

    [[nodiscard]] FcMode mode() const noexcept { return mode_; }
    [[nodiscard]] const FcConfig& config() const noexcept { return cfg_; }
    [[nodiscard]] const DronecanFcCounters& counters() const noexcept { return counters_; }
    /// ahrs.Solution transfers taken as samples so far.
    [[nodiscard]] std::uint64_t samples() const noexcept { return counters_.samples; }
    [[nodiscard]] const dronecan::RxCounters& rxCounters() const noexcept { return io_.rxCounters(); }
    [[nodiscard]] const dronecan::TxCounters& txCounters() const noexcept { return io_.txCounters(); }
    [[nodiscard]] const loop::AttitudeLoop<Controller>& loop() const noexcept { return loop_; }
    [[nodiscard]] const control::MixerOutput<T>& lastMix() const noexcept { return lastMix_; }
    [[nodiscard]] std::uint64_t lastSampleStampUs() const noexcept {
        return flyingEstimate() ? estimated_.stampUs() : sensor_.stampUs();
    }
    /// The estimate for a trajectory row: valid false with sensors state.
    [[nodiscard]] EstimateReport estimate() const noexcept {
        if (!flyingEstimate()) return {};
        return estimated_.report();
    }
    /// The estimator as the node runs it (sensors imu): its output, faults and counters.
    [[nodiscard]] const EstimatedAttitude<T>& estimatedAttitude() const noexcept { return estimated_; }

    /// The parameters it serves (GetSet and ExecuteOpcode use them; so may a ground station's
    /// protocol): a write retunes the node between two ticks, as a GetSet write does.
    [[nodiscard]] ParamService& params() noexcept { return params_; }
    [[nodiscard]] const ParamService& params() const noexcept { return params_; }

    /// What a ground station shows (ground_view.hpp), from what the node keeps: faults as NodeStatus
    /// carries them (since the last one, or'ed with what it said); with motors the last
    /// esc.RawCommand per motor over its full scale (0 .. 8191 -> 0 .. 1; 0 disarmed).
    [[nodiscard]] GroundView groundView() const noexcept {
        GroundView v;
        v.armed = armed_;
        v.mode = mode_;
        v.faults = static_cast<std::uint8_t>(faults_ | faultsShown_);
        v.hasSample = loop_.lastTickHadSample();
        fillFlightView<T>(v, flyingEstimate() ? &estimated_ : nullptr, sensor_.sample(), ctl_.target(),
                          loop_.lastCommand(), loop_.status());
        if (drivesMotors(cfg_)) setMotorView(v, lastMix_);
        v.overruns = overruns_;
        v.lastSampleStampUs = lastSampleStampUs();
        return v;
    }

private:
    /// On `bus1`, and on `bus2` too when it is not null (the node sends the commands itself; the
    /// loop, which never transmits here, is handed `bus1`).
    DronecanFcNode(const FcConfig& cfg, hal::CanBus& bus1, hal::CanBus* bus2, const hal::Clock& clock,
                   Controller& ctl, ParamHooks& hooks, const NodeIdentity& identity) noexcept
        : cfg_(cfg),
          startCfg_(cfg),
          defaultsCfg_(hooks.defaults(cfg)),
          clock_(clock),
          ctl_(ctl),
          hooks_(hooks),
          identity_(identity),
          rxTypes_(receiveTable(cfg.dronecan.attitudeTargetTypeId)),
          io_(bus1, bus2, cfg.dronecan.nodeId, rxTypes_),
          sensor_(cfg.sensorTimeoutTicks),
          estimated_(cfg.estimator, estimatorPeriodS(cfg), cfg.sensorTimeoutTicks),
          loop_(fcNodeConfig(cfg).loop, attitudeSource(cfg), bus1, clock, ctl),
          mixer_(control::makeMixer<T>(cfg.mixer)),
          dnaStorage_(hooks.nodeTable() != nullptr ? hooks.nodeTable() : &ramTable_),
          dna_(cfg.dronecan.nodeId, *dnaStorage_),
          escs_(escMonitorConfig(cfg)),
          attitudeTargetId_(cfg.dronecan.attitudeTargetTypeId),
          params_(kServed, cfg_, defaultsCfg_, &startCfg_, hooks, &DronecanFcNode::applyWritten, this) {
        setUnitlessScale();
        restartState();
    }

    /// The receive table: what the node takes. AttitudeTarget's row (kAttitudeTargetRow) carries
    /// the configured vendor ID and follows a GetSet write of it at once (apply()).
    /// The rows are looked up in order on every frame: the sensor messages, which come every tick
    /// (RawIMU's seven frames, MagneticFieldStrength2, or Solution's five), are the first rows.
    static constexpr std::size_t kAttitudeTargetRow = 4;
    static constexpr std::array<dronecan::KnownType, 14> receiveTable(std::uint16_t attitudeTargetId) noexcept {
        std::array<dronecan::KnownType, 14> t{
            // sensors imu: the raw samples the estimator takes; sensors state: the sample.
            dronecan::messageType<dronecan::AhrsRawIMU>(),
            dronecan::messageType<dronecan::AhrsMagneticFieldStrength2>(),
            dronecan::messageType<dronecan::AhrsSolution>(),
            dronecan::messageType<dronecan::SafetyArmingStatus>(),
            dronecan::messageType<dronecan::AttitudeTarget>(),
            dronecan::messageType<dronecan::GlobalTimeSync>(),
            dronecan::requestType<dronecan::GetNodeInfo>(),
            dronecan::requestType<dronecan::RestartNode>(),
            dronecan::requestType<dronecan::ParamExecuteOpcode>(),
            dronecan::requestType<dronecan::ParamGetSet>(),
            // The nodes on the bus: the allocator's requests, every node's NodeStatus, the
            // GetNodeInfo answers the node monitor asks for, the ESCs' telemetry.
            dronecan::messageType<dronecan::DynamicNodeIdAllocation>(),
            dronecan::messageType<dronecan::NodeStatus>(),
            dronecan::responseType<dronecan::GetNodeInfo>(),
            dronecan::messageType<dronecan::EscStatus>(),
        };
        t[kAttitudeTargetRow].dataTypeId = attitudeTargetId;
        return t;
    }
    static constexpr std::size_t kRxTypes = 14;

    /// What the loop reads: the held ahrs.Solution (sensors state) or the estimate (imu).
    hal::AttitudeSensor& attitudeSource(const FcConfig& c) noexcept {
        if (c.sensors == SensorSource::Imu) return estimated_;
        return sensor_;
    }
    [[nodiscard]] bool flyingEstimate() const noexcept { return cfg_.sensors == SensorSource::Imu; }

    std::uint32_t dispatch(const dronecan::RxTransfer& t) noexcept {
        using namespace dronecan;
        // A required node is alive while anything comes from it (the monitor's silence rule).
        if (t.source != kAnonymousNodeId && (t.source == ahrsNode_ || t.source == escNode_)) {
            nodes_.noteTransfer(t.source, t.timestampUs);
        }
        if (isMessage<AhrsRawIMU>(t)) return flyingEstimate() ? takeRawImu(t) : ignoreSensor();
        if (isMessage<AhrsSolution>(t)) return flyingEstimate() ? ignoreSensor() : takeSolution(t);
        if (isMessage<AhrsMagneticFieldStrength2>(t)) {
            if (!flyingEstimate()) return ignoreSensor();
            takeMag(t);
            return 0;
        }
        if (isMessage<DynamicNodeIdAllocation>(t) || isMessage<NodeStatus>(t) || isResponse<GetNodeInfo>(t) ||
            isMessage<EscStatus>(t)) {
            takeNodeTransfer(t);
            return 0;
        }
        if (isMessage<SafetyArmingStatus>(t)) {
            if (!cfg_.dronecan.isCommandSource(t.source)) {
                ++counters_.armRefused;
                return 0;
            }
            SafetyArmingStatus a{};
            if (!decoded(t, a)) return 0;
            if (a.status == SafetyArmingStatus::kStatusFullyArmed || a.status == SafetyArmingStatus::kStatusDisarmed) {
                ++counters_.armCommands;
                const bool arm = a.status == SafetyArmingStatus::kStatusFullyArmed;
                // A change is published at this poll's timer check, not up to half a second
                // later: an ESC node (AP_Periph) holds its outputs until SafetyState says SAFETY_OFF.
                if (arm != armed_) nextArmingUs_ = clock_.nowMicros();
                setArmed(arm);
            } else {
                ++counters_.armIgnored;
            }
        } else if (isMessageId(t, attitudeTargetId_)) {  // fsmc.AttitudeTarget
            if (!cfg_.dronecan.isCommandSource(t.source)) {
                ++counters_.setpointsRefusedSource;
                return 0;
            }
            AttitudeTarget a{};
            if (!decoded(t, a)) return 0;
            using Convert = math::ScalarConvert<T>;
            (void)setTarget(math::Vec3<T>(Convert::fromFloat(a.roll), Convert::fromFloat(a.pitch),
                                          Convert::fromFloat(a.yaw)));
        } else if (isMessage<GlobalTimeSync>(t)) {
            GlobalTimeSync m{};
            if (t.source == 0 || !decoded(t, m)) return 0;
            ++counters_.timeSyncs;
            // One interface: the reassembler takes each sender's transfers from one interface and
            // switches only after silence, which the slave sees as a broken pair at worst.
            timeSync_.take(t.source, t.transferId, 0, t.timestampUs, m.previous_transmission_timestamp_usec);
        } else if (isRequest<GetNodeInfo>(t)) {
            ++counters_.nodeInfoRequests;
            (void)io_.template respond<GetNodeInfo>(t, nodeInfo(), clock_.nowMicros(), kResponseTimeoutUs);
        } else if (isRequest<RestartNode>(t)) {
            RestartNode::Request q{};
            if (!decoded(t, q)) return 0;
            RestartNode::Response a{};
            a.ok = q.magic_number == RestartNode::Request::kMagicNumber;
            ++(a.ok ? counters_.restarts : counters_.restartsRefused);
            (void)io_.template respond<RestartNode>(t, a, clock_.nowMicros(), kResponseTimeoutUs);
            // After this poll, once the response is out; a refused request later in the same
            // poll does not take back the restart an earlier one was promised.
            if (a.ok) restartPending_ = true;
        } else if (isRequest<ParamExecuteOpcode>(t)) {
            ParamExecuteOpcode::Request q{};
            if (!decoded(t, q)) return 0;
            ++counters_.opcodes;
            ParamExecuteOpcode::Response a{};
            if (q.opcode == ParamExecuteOpcode::Request::kOpcodeSave) {
                a.ok = params_.save();  // stored: what a restart returns to (startCfg_)
            } else if (q.opcode == ParamExecuteOpcode::Request::kOpcodeErase) {
                // Nothing stored: a restart returns to the defaults (Specification 6, "Node
                // configuration": ERASE resets the configuration to the default settings).
                a.ok = params_.erase();
            }
            (void)io_.template respond<ParamExecuteOpcode>(t, a, clock_.nowMicros(), kResponseTimeoutUs);
        } else if (isRequest<ParamGetSet>(t)) {
            ParamGetSet::Request q{};
            if (!decoded(t, q)) return 0;
            (void)io_.template respond<ParamGetSet>(t, getSet(q), clock_.nowMicros(), kResponseTimeoutUs);
        } else {
            ++counters_.otherTransfers;
        }
        return 0;
    }

    /// The nodes' transfers: the allocator, the node monitor and (with motors) the ESC monitor
    /// each see what they take; the node that reports esc.Status is required as the ESCs.
    void takeNodeTransfer(const dronecan::RxTransfer& t) noexcept {
        using namespace dronecan;
        ++counters_.nodeTransfers;
        const std::uint64_t now = t.timestampUs;
        if (cfg_.dronecan.allocator) (void)dna_.handle(t, now);
        (void)nodes_.handle(t, now);
        if (isMessage<EscStatus>(t) && drivesMotors(cfg_)) {
            if (escs_.handle(t, now) && t.source != escNode_ && t.source != kAnonymousNodeId &&
                nodes_.require(t.source, NodeRole::Esc, now)) {
                escNode_ = t.source;
            }
        }
    }

    /// Before each tick: the monitors' verdicts as the fail-safe, the vendor code's node bits and
    /// a LogMessage for each change.
    void judgeNodes(std::uint64_t now) noexcept {
        const dronecan::NodeFaults nf = nodes_.faults(now);
        const dronecan::EscFaults ef = drivesMotors(cfg_) ? escs_.faults(now) : dronecan::EscFaults{};
        std::uint16_t b = 0;
        if (nf.failsafe) b |= node_bits::kRequiredNodeLost;
        if (ef.any()) b |= node_bits::kEscFault;
        if (cfg_.dronecan.allocator && dna_.duplicateDetected()) b |= node_bits::kDuplicateNodeId;
        const std::uint16_t appeared = static_cast<std::uint16_t>(b & ~nodeBits_);
        const std::uint16_t cleared = static_cast<std::uint16_t>(nodeBits_ & ~b);
        anyNodeError_ = (nf.bits & dronecan::node_faults::kAnyNodeError) != 0;
        nodeBits_ = b;
        if ((appeared & node_bits::kRequiredNodeLost) != 0) {
            logNode(now, dronecan::DebugLogLevel::kError, (nf.bits & dronecan::node_faults::kAhrs) != 0 ? "AHRS node " : "ESC node ", nf.nodeId, " lost: fail-safe");
        }
        if ((cleared & node_bits::kRequiredNodeLost) != 0) logNode(now, dronecan::DebugLogLevel::kInfo, "required nodes", 0, " back");
        if ((appeared & node_bits::kEscFault) != 0) {
            logNode(now, dronecan::DebugLogLevel::kWarning, ef.silent != 0 ? "ESC silent, mask " : "ESC rpm off command, mask ",
                    static_cast<std::uint8_t>(ef.silent != 0 ? ef.silent : ef.rpm), "");
        }
        if ((cleared & node_bits::kEscFault) != 0) logNode(now, dronecan::DebugLogLevel::kInfo, "ESC telemetry", 0, " back");
        if ((appeared & node_bits::kDuplicateNodeId) != 0) {
            logNode(now, dronecan::DebugLogLevel::kError, "duplicate node ID ", dna_.duplicateNodeId().value_or(0), "");
        }
    }

    /// A required node lost or in ERROR (the monitor's verdict of the last judgeNodes).
    [[nodiscard]] bool nodeFailsafe() const noexcept { return (nodeBits_ & node_bits::kRequiredNodeLost) != 0; }

    /// A LogMessage "<what><n><tail>" (n omitted when 0), through sendLog's rate limit.
    void logNode(std::uint64_t now, std::uint8_t level, std::string_view what, std::uint8_t n, std::string_view tail) noexcept {
        char text[64];
        std::size_t k = 0;
        for (char c : what) text[k++] = c;
        if (n != 0) {
            if (n >= 100) text[k++] = static_cast<char>('0' + n / 100);
            if (n >= 10) text[k++] = static_cast<char>('0' + (n / 10) % 10);
            text[k++] = static_cast<char>('0' + n % 10);
        }
        for (char c : tail) text[k++] = c;
        sendLogText(now, level, std::string_view(text, k));
    }

    template <class V>
    bool decoded(const dronecan::RxTransfer& t, V& v) noexcept {
        if (dronecan::decode(t.payload, v) == dronecan::Error::None) return true;
        ++counters_.decodeErrors;
        return false;
    }

    std::uint32_t takeSolution(const dronecan::RxTransfer& t) noexcept {
        dronecan::AhrsSolution s{};
        if (!decoded(t, s)) return 0;
        const math::Quaternion<float> q{s.orientation_xyzw[0], s.orientation_xyzw[1], s.orientation_xyzw[2],
                                        s.orientation_xyzw[3]};
        const auto e = sampleEuler(q);
        const auto& w = s.angular_velocity;
        if (!e || !std::isfinite(w[0]) || !std::isfinite(w[1]) || !std::isfinite(w[2])) {
            ++counters_.badSolutions;
            return 0;
        }
        hal::AttitudeSample x{};
        x.phi = e->phi;
        x.theta = e->theta;
        x.psi = e->psi;
        x.p = w[0];
        x.q = w[1];
        x.r = w[2];
        x.stampUs = t.timestampUs;
        sensor_.take(x);
        haveSample_ = true;
        if (t.source != ahrsNode_ && t.source != dronecan::kAnonymousNodeId && nodes_.require(t.source, dronecan::NodeRole::Ahrs, t.timestampUs)) {
            ahrsNode_ = t.source;  // the node the flight needs for its attitude
        }
        return 1;
    }

    std::uint32_t ignoreSensor() noexcept {
        ++counters_.sensorIgnored;
        return 0;
    }

    /// ahrs.RawIMU (sensors imu): the latest gyro and accelerometer sample, one estimator update.
    /// A NaN/Inf sample is the estimator's to refuse (kEstNonFinite: no attitude for that tick).
    std::uint32_t takeRawImu(const dronecan::RxTransfer& t) noexcept {
        // The latest samples alone (raw_imu.hpp), checked as the generated decoder checks the
        // whole message: the timestamp, the integrals and the covariance are not decoded.
        dronecan::RawImuLatest m;
        if (dronecan::decodeRawImuLatest(t.payload, m) != dronecan::Error::None) {
            ++counters_.decodeErrors;
            return 0;
        }
        hal::ImuSample s{};
        s.gyro = m.gyro;
        s.accel = m.accel;
        s.stampUs = t.timestampUs;
        estimated_.takeImu(s);
        if (estimated_.usable()) haveSample_ = true;
        if (t.source != ahrsNode_ && t.source != dronecan::kAnonymousNodeId && nodes_.require(t.source, dronecan::NodeRole::Ahrs, t.timestampUs)) {
            ahrsNode_ = t.source;  // the node the flight needs for its raw samples
        }
        return 1;
    }

    /// ahrs.MagneticFieldStrength2 (sensors imu): the estimator's heading correction. Any sensor_id
    /// (the FC takes one magnetometer; a second one's samples would be interleaved).
    void takeMag(const dronecan::RxTransfer& t) noexcept {
        dronecan::AhrsMagneticFieldStrength2 m{};
        if (!decoded(t, m)) return;
        hal::MagSample s{};
        s.field = m.magnetic_field_ga;
        s.stampUs = t.timestampUs;
        estimated_.takeMag(s);
        ++counters_.magSamples;
    }

    /// The sample's Euler angles as the law's scalar computes them: the float law in float; the
    /// Q-format law with integers only (math::eulerFromQuaternionFixed), so that its input, and
    /// with it the whole Q16 node, has the same bits on every processor. The fixed-point angles
    /// travel in the float sample exactly (|angle| <= pi needs 18 bits in Q16) and the loop's
    /// ScalarConvert gives back the same raw values.
    static std::optional<math::EulerAngles<float>> sampleEuler(const math::Quaternion<float>& q) noexcept {
        if constexpr (fixed::isFixed<T>) {
            static_assert(T::fracBits <= 21, "pi * 2^F must fit float's 24-bit significand");
            const auto e = math::eulerFromQuaternionFixed<T>(q);
            if (!e) return std::nullopt;
            return math::EulerAngles<float>{toFloat(e->phi), toFloat(e->theta), toFloat(e->psi)};
        } else {
            return math::eulerFromQuaternion<float>(q);
        }
    }

    [[nodiscard]] dronecan::GetNodeInfo::Response nodeInfo() const noexcept {
        dronecan::GetNodeInfo::Response r{};
        r.status = nodeStatus();
        r.software_version.major = version::kMajor;
        r.software_version.minor = version::kMinor;
        r.software_version.optional_field_flags = dronecan::SoftwareVersion::kOptionalFieldFlagVcsCommit;
        r.software_version.vcs_commit = version::kVcsCommit;
        r.hardware_version.major = identity_.hardwareMajor;
        r.hardware_version.minor = identity_.hardwareMinor;
        r.hardware_version.unique_id = identity_.uniqueId;
        (void)dronecan::assignText(r.name, identity_.name);
        return r;
    }

    /// The value `v` of parameter `p` on the wire.
    static dronecan::ParamValue wireValue(const ParamInfo& p, double v) noexcept {
        if (p.type == ParamType::Integer) return dronecan::ParamValue::makeIntegerValue(static_cast<std::int64_t>(v));
        return dronecan::ParamValue::makeRealValue(static_cast<float>(v));
    }
    static dronecan::ParamNumericValue wireBound(const ParamInfo& p, double v) noexcept {
        if (!std::isfinite(v)) return dronecan::ParamNumericValue::makeEmpty();  // unbounded
        if (p.type == ParamType::Integer) {
            return dronecan::ParamNumericValue::makeIntegerValue(static_cast<std::int64_t>(v));
        }
        return dronecan::ParamNumericValue::makeRealValue(static_cast<float>(v));
    }

    dronecan::ParamGetSet::Response getSet(const dronecan::ParamGetSet::Request& q) noexcept {
        dronecan::ParamGetSet::Response r{};
        const std::optional<std::size_t> index =
            q.name.empty() ? (q.index < params_.count() ? std::optional<std::size_t>(q.index) : std::nullopt)
                           : params_.find(dronecan::textView(q.name));
        if (!index) {
            ++counters_.paramUnknown;
            return r;  // empty value, empty name: no such parameter
        }
        const ParamInfo& p = params_.info(*index);
        using Tag = dronecan::ParamValue::Tag;
        if (q.value.tag == Tag::Empty) {
            ++counters_.paramReads;
            (void)params_.read(*index);
        } else {
            // The service's checks (param_service.hpp); a real_value read as float32 and written
            // back unchanged keeps its double (writeReal).
            ParamWrite w = ParamWrite::WrongType;  // a boolean or a string
            if (q.value.tag == Tag::IntegerValue) w = params_.writeInteger(*index, q.value.integer_value);
            if (q.value.tag == Tag::RealValue) w = params_.writeReal(*index, q.value.real_value);
            // Refused: the response carries the unchanged value.
            ++(w == ParamWrite::Ok ? counters_.paramWrites : counters_.paramWritesRefused);
        }
        r.value = wireValue(p, params_.value(*index));
        r.default_value = wireValue(p, params_.defaultValue(*index));  // what ERASE and a restart give
        r.min_value = wireBound(p, p.range.lo);
        r.max_value = wireBound(p, p.range.hi);
        (void)dronecan::assignText(r.name, p.name);
        return r;
    }

    /// ParamService's apply step (a write between two ticks).
    static void applyWritten(void* self, const FcConfig& c) noexcept { static_cast<DronecanFcNode*>(self)->apply(c); }

    /// Fly `c` from the next tick: the law retuned (state kept), the loop's limits, the sensor
    /// timeout, the mixer.
    void apply(const FcConfig& c) noexcept {
        cfg_ = c;
        control::retuneController(ctl_, cfg_.controller);
        loop_.setConfig(fcNodeConfig(cfg_).loop);
        sensor_.setTimeout(cfg_.sensorTimeoutTicks);
        estimated_.setTimeout(cfg_.sensorTimeoutTicks);
        if (!(cfg_.estimator == estimatorCfg_) || estimatorPeriodS(cfg_) != estimatorDt_) {
            // A retune keeps the estimate (attitude, bias, filter state): configure, not reset.
            estimatorDt_ = estimatorPeriodS(cfg_);
            estimated_.configure(cfg_.estimator, estimatorDt_);
            estimatorCfg_ = cfg_.estimator;
        }
        mixer_ = control::makeMixer<T>(cfg_.mixer);
        attitudeTargetId_ = cfg_.dronecan.attitudeTargetTypeId;
        rxTypes_[kAttitudeTargetRow].dataTypeId = attitudeTargetId_;  // NodeIo's table: at once
        setUnitlessScale();
    }

    /// 1 / each moment's limit in force, for ArrayMode::Unitless.
    void setUnitlessScale() noexcept {
        const std::array<double, 3> lim = momentLimitsInForce(cfg_);
        for (std::size_t i = 0; i < 3; ++i) unitScale_[i] = lim[i] > 0.0 ? static_cast<float>(1.0 / lim[i]) : 0.0f;
    }

    void sendCommands(std::uint64_t now) noexcept {
        const math::Vec3<T>& m = loop_.lastCommand();  // zero when disarmed or without a sample
        // With motors the ArrayCommand only reports the moments, at its own rate.
        const bool arrayDue = !drivesMotors(cfg_) || (monitorDivider_ != 0 && ticks_ % monitorDivider_ == 0);
        if (arrayDue) sendArray(m, now);
        if (!drivesMotors(cfg_)) return;
        dronecan::EscRawCommand& e = escCmd_;  // reused, not zeroed per tick: only its pushed items are sent
        e.cmd.clear();
        if (armed_) {
            lastMix_ = mixer_.mix(m);
            for (std::int16_t v : lastMix_.command) (void)e.cmd.push_back(v);
            // What each motor should do, for the ESC monitor (armed only: a disarmed FC's zeros
            // are what an ESC with safety on does anyway, and need no telemetry to be checked).
            for (std::size_t i = 0; i < control::kMotorCount; ++i) {
                escs_.noteCommand(static_cast<std::uint8_t>(i), lastMix_.command[i], now);
            }
        } else {
            lastMix_ = {};
            for (std::size_t i = 0; i < control::kMotorCount; ++i) (void)e.cmd.push_back(0);  // motors stopped
        }
        (void)io_.publish(e, kCommandPriority, now, std::nullopt, commandTimeoutUs());
    }

    void sendArray(const math::Vec3<T>& m, std::uint64_t now) noexcept {
        dronecan::ActuatorArrayCommand a{};
        const bool unitless = cfg_.dronecan.arrayMode == ArrayMode::Unitless;
        for (std::size_t i = 0; i < 3; ++i) {
            dronecan::ActuatorCommand c{};
            const float v = toFloat(m(static_cast<Eigen::Index>(i)));
            if (unitless) {
                // ArduPilot's servo output: actuator_id = servo index + 1, UNITLESS in -1 .. 1.
                c.actuator_id = cfg_.dronecan.servoIds[i];
                c.command_type = dronecan::ActuatorCommand::kCommandTypeUnitless;
                const float u = v * unitScale_[i];
                c.command_value = u > 1.0f ? 1.0f : u < -1.0f ? -1.0f : u;
            } else {
                c.actuator_id = cfg_.dronecan.actuatorIds[i];
                c.command_type = dronecan::ActuatorCommand::kCommandTypeForce;
                c.command_value = v;
            }
            (void)a.commands.push_back(c);
        }
        (void)io_.publish(a, kCommandPriority, now, std::nullopt, commandTimeoutUs());
    }

    void sendStatus(std::uint64_t now) noexcept {
        (void)io_.publish(nodeStatus(), kStatusPriority, now, std::nullopt, kStatusTimeoutUs);
    }

    /// A rate's period [µs]: 0 (never) for hz <= 0.
    static std::uint64_t periodUsOf(double hz) noexcept {
        if (!(hz > 0.0)) return 0;
        const double us = std::round(1e6 / hz);
        return us < 1.0 ? 1u : static_cast<std::uint64_t>(us);
    }

    /// The periodic messages, each on its own due time from the node's clock (next = last +
    /// period: no drift; a node more than a period late sends once and takes the next due time
    /// from now), checked in poll() and tick(): a node polled without ticks (no AHRS) still
    /// publishes NodeStatus, ArmingStatus and SafetyState.
    void serviceTimers(std::uint64_t now) noexcept {
        // The node monitor's GetNodeInfo requests (a node that never answers is entered in the
        // allocator's table as taken) and the allocator's answers.
        nodes_.poll(io_, now, [this](std::uint8_t id) noexcept { dna_.noteNodeInfoFailed(id); });
        if (cfg_.dronecan.allocator) dna_.poll(io_, now);
        if (statusPeriodUs_ != 0 && now >= nextStatusUs_) {
            sendStatus(now);
            faultsShown_ = faults_;
            faults_ = 0;
            estFaultsShown_ = estFaults_;
            estFaults_ = 0;
            nextStatusUs_ = nextDue(nextStatusUs_, statusPeriodUs_, now);
        }
        if (armingPeriodUs_ != 0 && now >= nextArmingUs_) {
            // ArduPilot's order: SafetyState, then ArmingStatus.
            (void)io_.publish(safetyState(), kStatusPriority, now, std::nullopt, armingPeriodUs_);
            (void)io_.publish(armingStatus(), kStatusPriority, now, std::nullopt, armingPeriodUs_);
            nextArmingUs_ = nextDue(nextArmingUs_, armingPeriodUs_, now);
        }
    }
    static std::uint64_t nextDue(std::uint64_t due, std::uint64_t period, std::uint64_t now) noexcept {
        const std::uint64_t next = due + period;
        return next > now ? next : now + period;
    }

    /// The name of fault bit `bit` in a LogMessage.
    static std::string_view faultName(std::uint8_t bit) noexcept {
        switch (bit) {
            case fault::kSensorTimeout: return "sensor timeout";
            case fault::kSetpointRejected: return "setpoint refused";
            case fault::kArithmeticOverflow: return "arithmetic overflow";
            case fault::kActuatorSaturated: return "moment clamped";
            case fault::kPitchLimited: return "pitch limited";
            case fault::kLoopOverrun: return "loop overrun";
            case fault::kNonFinite: return "non-finite value";
            default: return "fault";
        }
    }

    /// After each tick: a LogMessage for each fault that appeared (seen this tick, not active) and
    /// each that cleared (active, not seen for kFaultClearUs). Level ERROR for a non-finite value
    /// and an arithmetic overflow (health ERROR), WARNING for the others; a clearing is INFO.
    void logFaultTransitions(std::uint64_t now) noexcept {
        const std::uint8_t seen = tickFaults_;
        tickFaults_ = 0;
        for (std::uint8_t i = 0; i < 7; ++i) {
            const auto bit = static_cast<std::uint8_t>(1u << i);
            if ((seen & bit) != 0) {
                faultSeenUs_[i] = now;
                if ((activeFaults_ & bit) == 0) {
                    activeFaults_ = static_cast<std::uint8_t>(activeFaults_ | bit);
                    const bool error = (bit & (fault::kNonFinite | fault::kArithmeticOverflow)) != 0;
                    sendFaultLog(now, error ? dronecan::DebugLogLevel::kError : dronecan::DebugLogLevel::kWarning,
                                 faultName(bit), " appeared");
                }
            } else if ((activeFaults_ & bit) != 0 && now - faultSeenUs_[i] >= kFaultClearUs) {
                activeFaults_ = static_cast<std::uint8_t>(activeFaults_ & ~bit);
                sendFaultLog(now, dronecan::DebugLogLevel::kInfo, faultName(bit), " cleared");
            }
        }
    }

    /// "<name><what>" as a LogMessage: a fault's name (faultName, estFaultName) and what it did.
    void sendFaultLog(std::uint64_t now, std::uint8_t level, std::string_view name, std::string_view what) noexcept {
        char text[64];
        std::size_t n = 0;
        for (char c : name) {
            if (n < sizeof text) text[n++] = c;
        }
        for (char c : what) {
            if (n < sizeof text) text[n++] = c;
        }
        sendLogText(now, level, std::string_view(text, n));
    }

    void sendLogText(std::uint64_t now, std::uint8_t level, std::string_view text) noexcept {
        // The bucket: one token per kLogIntervalUs since the last refill, at most kLogBurst.
        if (logTokens_ < kLogBurst) {
            const std::uint64_t add = (now - logRefillUs_) / kLogIntervalUs;
            if (add > 0) {
                logTokens_ = static_cast<std::uint32_t>(add >= kLogBurst - logTokens_ ? kLogBurst : logTokens_ + add);
                logRefillUs_ = logTokens_ == kLogBurst ? now : logRefillUs_ + add * kLogIntervalUs;
            }
        } else {
            logRefillUs_ = now;
        }
        if (logTokens_ == 0) {
            ++counters_.logSuppressed;
            return;
        }
        --logTokens_;
        dronecan::DebugLogMessage m{};
        m.level.value = level;
        (void)dronecan::assignText(m.source, kLogSource);
        (void)dronecan::assignText(m.text, text);
        if (io_.publish(m, kLogPriority, now, std::nullopt, kStatusTimeoutUs)) ++counters_.logMessages;
    }

    static constexpr std::size_t kEstFaultBits = 10;  ///< estimation::kEstAligning .. kEstMagInvalid

    /// The name of the estimator's fault bit `bit` in a LogMessage.
    static std::string_view estFaultName(std::uint16_t bit) noexcept {
        switch (bit) {
            case estimation::kEstAligning: return "estimator aligning";
            case estimation::kEstAccelNorm: return "estimator accel norm off 1 g";
            case estimation::kEstGyroSaturated: return "estimator gyro saturated";
            case estimation::kEstAccelSaturated: return "estimator accel saturated";
            case estimation::kEstGyroStuck: return "estimator gyro stuck";
            case estimation::kEstAccelStuck: return "estimator accel stuck";
            case estimation::kEstMagStuck: return "estimator mag stuck";
            case estimation::kEstMagMissing: return "estimator mag missing";
            case estimation::kEstNonFinite: return "estimator non-finite sample";
            case estimation::kEstMagInvalid: return "estimator mag sample invalid";
            default: return "estimator fault";
        }
    }

    /// Each tick with sensors imu: the estimator's bits since the last NodeStatus, its fail-safe
    /// ticks counted, a LogMessage for each bit that appeared (ERROR for a fail-safe one, WARNING
    /// otherwise; aligning not: every start aligns) or cleared (INFO, after kFaultClearUs unseen;
    /// aligning's clearing says "estimator aligning cleared": the estimate flies). Returns
    /// kEstimatorFault when a bit other than aligning is set.
    std::uint8_t watchEstimator(std::uint64_t now) noexcept {
        const std::uint16_t bits = estimated_.faults();
        estFaults_ = static_cast<std::uint16_t>(estFaults_ | bits);
        if ((bits & estimation::kEstFailsafeFaults) != 0 && armed_) ++counters_.estimatorFailsafeTicks;
        if (bits == 0 && estActive_ == 0) return 0;  // the usual tick: nothing to log
        for (std::size_t i = 0; i < kEstFaultBits; ++i) {
            const auto bit = static_cast<std::uint16_t>(1u << i);
            if ((bits & bit) != 0) {
                estSeenUs_[i] = now;
                if ((estActive_ & bit) == 0) {
                    estActive_ = static_cast<std::uint16_t>(estActive_ | bit);
                    if (bit != estimation::kEstAligning) {
                        const bool error = (bit & estimation::kEstFailsafeFaults) != 0;
                        sendFaultLog(now, error ? dronecan::DebugLogLevel::kError : dronecan::DebugLogLevel::kWarning,
                                     estFaultName(bit), error ? " appeared: fail-safe" : " appeared");
                    }
                }
            } else if ((estActive_ & bit) != 0 && now - estSeenUs_[i] >= kFaultClearUs) {
                estActive_ = static_cast<std::uint16_t>(estActive_ & ~bit);
                sendFaultLog(now, dronecan::DebugLogLevel::kInfo, estFaultName(bit), " cleared");
            }
        }
        return (bits & ~estimation::kEstAligning) != 0 ? kEstimatorFault : std::uint8_t{0};
    }


    /// A command's transmit timeout: one control period [µs], the loop's command deadline
    /// (fcNodeConfig: set with the configuration, not computed per command).
    [[nodiscard]] std::uint64_t commandTimeoutUs() const noexcept { return loop_.config().commandDeadlineUs; }

    /// Each tick, with two interfaces: mark one failed (error-passive or bus-off, frames refused
    /// in kRefusedTicksToFail ticks in a row, or silent for kSilenceToFailUs while the other
    /// received), never the last one in use; take a failed one back after kRestoreAfterUs of
    /// health.
    void watchInterfaces(std::uint64_t now) noexcept {
        const std::uint8_t n = io_.interfaceCount();
        if (n < 2) return;
        for (std::uint8_t i = 0; i < n; ++i) {
            const auto& c = io_.interfaceCounters(i);
            refusedTicks_[i] = c.framesRefused != lastRefused_[i] ? refusedTicks_[i] + 1 : 0;
            lastRefused_[i] = c.framesRefused;
        }
        for (std::uint8_t i = 0; i < n; ++i) {
            const std::uint8_t other = static_cast<std::uint8_t>(1 - i);
            const auto& c = io_.interfaceCounters(i);
            const auto& o = io_.interfaceCounters(other);
            const hal::BusErrorState st = io_.bus(i).counters().errorState;
            const bool silent = o.everReceived && now - o.lastRxUs <= kSilenceToFailUs &&
                                (!c.everReceived || now - c.lastRxUs > kSilenceToFailUs);
            InterfaceFailure why = InterfaceFailure::None;
            if (st == hal::BusErrorState::BusOff) {
                why = InterfaceFailure::BusOff;
            } else if (st == hal::BusErrorState::Passive) {
                why = InterfaceFailure::ErrorPassive;
            } else if (refusedTicks_[i] >= kRefusedTicksToFail) {
                why = InterfaceFailure::Refused;
            } else if (silent) {
                why = InterfaceFailure::Silent;
            }
            if (!io_.failed(i)) {
                if (why != InterfaceFailure::None && !io_.failed(other)) {
                    io_.markFailed(i, now);
                    lastFailure_[i] = why;
                    healthySince_[i].reset();
                }
            } else if (why == InterfaceFailure::None && c.everReceived && now - c.lastRxUs <= kSilenceToFailUs) {
                if (!healthySince_[i]) healthySince_[i] = now;
                if (now - *healthySince_[i] >= kRestoreAfterUs) {
                    io_.restore(i);
                    healthySince_[i].reset();
                }
            } else {
                healthySince_[i].reset();
            }
        }
    }

    /// A moment on the wire (float16 through float): Q16 -> float is exact to float's 24 bits.
    static float toFloat(T v) noexcept { return static_cast<float>(v); }

    /// The state at power-on: the configuration a start reads (startCfg_), the law's history
    /// cleared, the configured arming, uptime from now.
    void restartState() noexcept {
        startUs_ = clock_.nowMicros();
        statusPeriodUs_ = periodUsOf(cfg_.dronecan.nodeStatusHz);
        nextStatusUs_ = startUs_ + statusPeriodUs_;
        armingPeriodUs_ = periodUsOf(cfg_.dronecan.armingStatusHz);
        // SafetyState and ArmingStatus at once, then every period: an ESC node (AP_Periph) keeps
        // its outputs off until it hears SAFETY_OFF, so an FC armed at start must say so at start.
        nextArmingUs_ = startUs_;
        monitorDivider_ = ticksPerFrame(cfg_.controller.dt, cfg_.dronecan.monitorHz);
        haveSample_ = false;
        activeFaults_ = tickFaults_ = 0;
        estFaults_ = estFaultsShown_ = estActive_ = 0;
        logTokens_ = kLogBurst;
        logRefillUs_ = startUs_;
        timeSync_.reset();
        setArmed(cfg_.armAtStart);
    }
    void restart() noexcept {
        // As at power-on: no node known (the allocator's table is reloaded from its storage).
        nodes_ = dronecan::NodeMonitor<kMonitoredNodes>{};
        escs_ = dronecan::EscMonitor(escMonitorConfig(startCfg_));
        dna_ = dronecan::DnaServer<kAllocatorEntries>(startCfg_.dronecan.nodeId, *dnaStorage_);
        ahrsNode_ = escNode_ = 0;
        anyNodeError_ = false;
        nodeBits_ = 0;
        apply(startCfg_);
        ctl_.reset();
        (void)ctl_.setTarget(control::toVec3<T>(cfg_.controller.target));
        sensor_.clear();
        estimated_.reset();  // aligning again, from the next RawIMU
        faults_ = faultsShown_ = 0;
        ticks_ = 0;
        restartState();
    }

    FcConfig cfg_;
    FcConfig startCfg_;  ///< what a restart returns to: the last SAVE, the defaults after ERASE, else the one built with
    FcConfig defaultsCfg_;  ///< the defaults (ParamHooks::defaults): after ERASE, GetSet's default_value
    const hal::Clock& clock_;
    Controller& ctl_;
    ParamHooks& hooks_;  ///< the platform's (the service, params_, calls it); kept here: the members' offsets
    NodeIdentity identity_;
    std::array<dronecan::KnownType, kRxTypes> rxTypes_;  ///< before io_, which keeps a view of it
    dronecan::NodeIo<kRxSlots, dronecan::ParamGetSet::Request::kMaxBytes> io_;
    HeldSample sensor_;  ///< the newest ahrs.Solution, as the loop reads it (sensors state)
    EstimatedAttitude<T> estimated_;  ///< the estimate from RawIMU and Mag2, as the loop reads it (imu)
    estimation::EstimatorConfig estimatorCfg_ = cfg_.estimator;  ///< what estimated_ was configured with
    double estimatorDt_ = estimatorPeriodS(cfg_);
    loop::AttitudeLoop<Controller> loop_;
    control::Mixer<T> mixer_;
    control::MixerOutput<T> lastMix_{};
    dronecan::EscRawCommand escCmd_{};  ///< sendCommands' RawCommand (its cmd refilled each tick)
    DronecanFcCounters counters_{};
    LoopFaultWatch faultWatch_{};
    dronecan::TimeSyncSlave timeSync_{};
    dronecan::RamDnaStorage<kAllocatorEntries> ramTable_{};  ///< the table when the hooks keep none
    dronecan::DnaStorage* dnaStorage_;
    dronecan::DnaServer<kAllocatorEntries> dna_;
    dronecan::NodeMonitor<kMonitoredNodes> nodes_{};
    dronecan::EscMonitor escs_;
    std::uint64_t statusPeriodUs_ = 0, nextStatusUs_ = 0;
    std::uint64_t armingPeriodUs_ = 0, nextArmingUs_ = 0;
    std::uint64_t logRefillUs_ = 0;
    std::uint64_t ticks_ = 0;
    std::uint64_t startUs_ = 0;
    std::array<std::uint64_t, 7> faultSeenUs_{};
    std::array<std::uint64_t, kEstFaultBits> estSeenUs_{};
    std::array<std::uint64_t, dronecan::kMaxInterfaces> lastRefused_{};
    std::array<std::optional<std::uint64_t>, dronecan::kMaxInterfaces> healthySince_{};
    std::array<float, 3> unitScale_{};
    std::uint32_t monitorDivider_ = 10;
    std::uint32_t logTokens_ = kLogBurst;
    std::array<std::uint32_t, dronecan::kMaxInterfaces> refusedTicks_{};
    std::uint16_t attitudeTargetId_;
    std::uint16_t nodeBits_ = 0;  ///< node_bits:: now
    FcMode mode_ = FcMode::Init;
    std::uint8_t ahrsNode_ = 0;   ///< the required AHRS (0: none yet)
    std::uint8_t escNode_ = 0;    ///< the required ESC node (0: none yet)
    bool anyNodeError_ = false;   ///< some node reports ERROR or CRITICAL
    bool armed_ = false;
    bool restartPending_ = false;
    bool haveSample_ = false;
    std::uint8_t faults_ = 0;        ///< since the last NodeStatus
    std::uint8_t faultsShown_ = 0;   ///< what the last NodeStatus said
    std::uint8_t tickFaults_ = 0;    ///< fault bits seen since the last tick's log check
    std::uint8_t activeFaults_ = 0;  ///< faults a LogMessage said appeared and not yet cleared
    std::uint16_t estFaults_ = 0;        ///< the estimator's kEst* bits since the last NodeStatus
    std::uint16_t estFaultsShown_ = 0;   ///< ... what the last NodeStatus said
    std::uint16_t estActive_ = 0;        ///< kEst* bits a LogMessage said appeared and not yet cleared
    std::array<InterfaceFailure, dronecan::kMaxInterfaces> lastFailure_{};
    /// The parameters served (GetSet, ExecuteOpcode, a ground station's): last, so the tick's
    /// members keep their offsets (the board's instruction budget).
    ParamService params_;
    std::uint64_t overruns_ = 0;  ///< noteOverrun() calls (GroundView::overruns)
};

}  // namespace fsmc::node
