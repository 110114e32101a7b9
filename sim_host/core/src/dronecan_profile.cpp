#include "fsmc/sim/dronecan_profile.hpp"

#include "fsmc/control/sliding_mode.hpp"
#include "fsmc/math/quaternion.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace fsmc::sim {

namespace {

[[noreturn]] void fail(const std::string& msg) { throw std::invalid_argument("config: " + msg); }

std::string percent(double share) { return std::to_string(static_cast<int>(std::lround(share * 100))) + " %"; }

}  // namespace

node::NodeIdentity hostIdentity(std::uint8_t nodeId) noexcept {
    node::NodeIdentity id;
    // A host node's unique ID: "fsmc-sim" and its node ID (a board reports its 96-bit UID).
    constexpr std::string_view tag = "fsmc-sim";
    for (std::size_t i = 0; i < tag.size(); ++i) id.uniqueId[i] = static_cast<std::uint8_t>(tag[i]);
    id.uniqueId[15] = nodeId;
    return id;
}

// ---- the vehicle -------------------------------------------------------------------------------
DronecanVehicleIo::DronecanVehicleIo(hal::CanBus& bus, const SilConfig& cfg) : DronecanVehicleIo(bus, nullptr, cfg) {}

DronecanVehicleIo::DronecanVehicleIo(hal::CanBus& bus, hal::CanBus* bus2, const SilConfig& cfg)
    : io_(bus2 != nullptr ? dronecan::NodeIo<4, 64>(bus, *bus2, cfg.vehicleDronecan.nodeId, kTypes)
                          : dronecan::NodeIo<4, 64>(bus, cfg.vehicleDronecan.nodeId, kTypes)),
      dt_(cfg.dt()),
      pitchLimit_(cfg.controller().pitchLimit),
      actuatorIds_(cfg.fc.dronecan.actuatorIds),
      divider_(node::ticksPerFrame(cfg.dt(), cfg.vehicleDronecan.ahrsHz > 0 ? cfg.vehicleDronecan.ahrsHz : 1.0 / cfg.dt())),
      statusDivider_(node::ticksPerFrame(cfg.dt(), 1.0)) {}

std::uint64_t DronecanVehicleIo::micros(std::int64_t k) const noexcept {
    return static_cast<std::uint64_t>(std::llround(static_cast<double>(k) * dt_ * 1e6));
}

unsigned DronecanVehicleIo::publish(std::int64_t k, const Eigen::Vector3d& euler, const Eigen::Vector3d& rates) {
    // ahrs.Solution of step k (every divider_ steps), NodeStatus once a second.
    const std::uint64_t now = micros(k);
    unsigned failures = 0;
    if (divider_ != 0 && k % static_cast<std::int64_t>(divider_) == 0) {
        const auto q = math::quaternionFromEuler<double>({euler(0), euler(1), euler(2)});
        dronecan::AhrsSolution s{};
        s.timestamp.usec = now;
        s.orientation_xyzw = {static_cast<float>(q.x), static_cast<float>(q.y), static_cast<float>(q.z),
                              static_cast<float>(q.w)};
        s.angular_velocity = {static_cast<float>(rates(0)), static_cast<float>(rates(1)), static_cast<float>(rates(2))};
        if (io_.publish(s, 8, now)) {
            ++counters_.solutions;
        } else {
            ++failures;
        }
    }
    if (statusDivider_ != 0 && k > 0 && k % static_cast<std::int64_t>(statusDivider_) == 0) {
        dronecan::NodeStatus st{};
        st.uptime_sec = static_cast<std::uint32_t>(now / 1'000'000u);
        if (!io_.publish(st, 16, now)) ++failures;
    }
    return failures;
}

bool DronecanVehicleIo::poll(std::int64_t k, VehicleInbox& in) {
    bool got = false;
    // The command digest sees every accepted frame of the command the vehicle flies on.
    const std::uint16_t commandType = in.motors != nullptr ? dronecan::EscRawCommand::kDataTypeId
                                                           : dronecan::ActuatorArrayCommand::kDataTypeId;
    auto tap = [&](const hal::CanFrame& f, const dronecan::RxResult& r) {
        if (r.accepted() && dronecan::parseId(f.id).dataTypeId == commandType &&
            dronecan::parseId(f.id).kind == dronecan::TransferKind::Message) {
            tapCommand(f);
        }
    };
    (void)io_.poll(micros(k), [&](const dronecan::RxTransfer& t) {
        using namespace dronecan;
        if (isMessage<ActuatorArrayCommand>(t)) {
            ActuatorArrayCommand a{};
            if (decode(t.payload, a) != Error::None) {
                ++counters_.decodeErrors;
                return;
            }
            ++counters_.arrayCommands;
            for (const ActuatorCommand& c : a.commands) {
                if (c.command_type != ActuatorCommand::kCommandTypeForce) continue;
                for (std::size_t i = 0; i < 3; ++i) {
                    if (c.actuator_id == actuatorIds_[i]) in.applied(static_cast<Eigen::Index>(i)) = c.command_value;
                }
            }
            if (in.motors == nullptr) {  // the moments are the command
                ++in.counters.commandsApplied;
                got = true;
            }
        } else if (isMessage<EscRawCommand>(t)) {
            EscRawCommand e{};
            if (decode(t.payload, e) != Error::None) {
                ++counters_.decodeErrors;
                return;
            }
            ++counters_.rawCommands;
            if (in.motors != nullptr && e.cmd.size >= control::kMotorCount) {
                std::array<std::int16_t, control::kMotorCount> raw{};
                for (std::size_t i = 0; i < raw.size(); ++i) raw[i] = e.cmd.items[i];
                in.motors->command(raw);  // the ESCs take it as it is: the FC mixed
                ++in.counters.commandsApplied;
                got = true;
            }
        } else if (isMessage<AttitudeTarget>(t)) {
            AttitudeTarget a{};
            if (decode(t.payload, a) != Error::None) {
                ++counters_.decodeErrors;
                return;
            }
            // The FC takes a target its law's check accepts; so does the row's reference.
            const Eigen::Vector3d v(a.roll, a.pitch, a.yaw);
            if (control::checkTarget<double>(v, pitchLimit_) == control::TargetCheck::Accepted) {
                in.view.ref = v;
                ++counters_.targets;
            }
        }
    }, tap);
    return got;
}

// ---- a ground station --------------------------------------------------------------------------
DronecanGroundIo::DronecanGroundIo(hal::CanBus& bus, const SilConfig& /*cfg*/) noexcept
    : io_(bus, DronecanProfile::kGroundNodeId, std::span<const dronecan::KnownType>{}) {}

void DronecanGroundIo::sendTarget(const Triple& target, std::uint64_t nowUs) {
    dronecan::AttitudeTarget t{};
    t.roll = static_cast<float>(target[0]);
    t.pitch = static_cast<float>(target[1]);
    t.yaw = static_cast<float>(target[2]);
    (void)io_.publish(t, 16, nowUs);
}

// ---- the rules ---------------------------------------------------------------------------------
void DronecanProfile::validate(const SilConfig& c) {
    if (c.transport != Transport::Can) {
        fail("protocol \"dronecan\" needs transport \"can\": DroneCAN's transfers travel as CAN frames, transport "
             "\"hal\" has none (leave 'transport' unset: the DroneCAN profile's default is \"can\")");
    }
    if (c.faults.anyButBusKill()) {
        fail("fault injection acts on the fsmc protocol's frames: not with protocol \"dronecan\" (which takes "
             "'faults.bus_kill' only)");
    }
    if (c.vehicleDronecan.nodeId == c.fc.dronecan.nodeId) {
        fail("'dronecan.vehicle_node_id' must differ from 'dronecan.node_id'");
    }
    if (!c.setpoints.empty() && (c.fc.dronecan.nodeId == kGroundNodeId || c.vehicleDronecan.nodeId == kGroundNodeId)) {
        fail("'setpoints' come from DroneCAN node 127 (the ground station): 'dronecan.node_id' and "
             "'dronecan.vehicle_node_id' must not be 127");
    }
    const auto& ids = c.fc.dronecan.actuatorIds;
    if (ids[0] == ids[1] || ids[1] == ids[2] || ids[0] == ids[2]) fail("the three 'dronecan.actuator_id_*' must differ");
    if (!(c.vehicleDronecan.ahrsHz <= 1.0 / c.dt() + 1e-9)) fail("'dronecan.ahrs_hz' must be in [0, 1/dt] Hz");
    if (!(c.fc.dronecan.monitorHz <= 1.0 / c.dt() + 1e-9)) fail("'dronecan.monitor_hz' must be in [0, 1/dt] Hz");
    const double load = dronecanBusLoad(c);
    if (!(load <= kMaxLoad)) {
        char dt[32];
        std::snprintf(dt, sizeof dt, "%g", c.dt());
        char fits[32];
        std::snprintf(fits, sizeof fits, "%g", node::kDronecanPeriodS);
        fail("DroneCAN at 'dt' " + std::string(dt) + " s and these rates loads a 1 Mbit/s bus to " + percent(load) +
             " in the worst case (docs/dronecan.md), above " + percent(kMaxLoad) +
             ": lengthen 'dt' (the DroneCAN profile's default " + fits + " s fits) or lower the rates");
    }
}

}  // namespace fsmc::sim
