// The fsmc protocol's profile: everything the host does differently on the project's own frames
// (docs/can-protocol.md, tools/fsmc.dbc), in one type. protocol_profile.hpp says what a profile
// carries and is the one place that picks one; dronecan_profile.hpp is the other profile.
#pragma once

#include "fsmc/can/e2e.hpp"
#include "fsmc/can/protocol.hpp"
#include "fsmc/hal/can.hpp"
#include "fsmc/hal/clock.hpp"
#include "fsmc/node/dronecan_fc_node.hpp"
#include "fsmc/node/fc_config.hpp"
#include "fsmc/node/fc_node.hpp"
#include "fsmc/sim/bus_load.hpp"
#include "fsmc/sim/profile_default.hpp"
#include "fsmc/sim/sil_config.hpp"
#include "fsmc/sim/vehicle_io.hpp"

#include <Eigen/Core>

#include <span>
#include <string_view>
#include <vector>

namespace fsmc::sim {

class FsmcLogDecoder;  // sim_host/formats (log_decoders.hpp): fsmc-log's CSV of the frames
struct FsmcSendTool;   // sim_host/cli (send_tools.hpp): fsmc-send's SETPOINT and ARM_CMD frames

/// The vehicle on the fsmc protocol: ATTITUDE + RATES out (one alive counter for the pair, the
/// FC pairs them by it; bank and heading wrapped into [-pi, pi), the frame spans +-3.2767 rad);
/// MOMENT_CMD (end-to-end checked), FC_TARGET and the TELEM_* frames in. It carries moments only:
/// with motors the vehicle mixes them.
class FsmcVehicleIo final : public VehicleIo {
public:
    FsmcVehicleIo(hal::CanBus& bus, const SilConfig& cfg);
    unsigned publish(std::int64_t k, const Eigen::Vector3d& euler, const Eigen::Vector3d& rates) override;
    /// IMU_GYRO + IMU_ACCEL (one alive counter for the pair, as ATTITUDE + RATES), clip flags on
    /// the axes at the sensor model's range.
    unsigned publishImu(std::int64_t k, const hal::ImuSample& s) override;
    /// MAG (its own alive counter).
    unsigned publishMag(std::int64_t k, const hal::MagSample& s) override;
    bool poll(std::int64_t k, VehicleInbox& in) override;
    [[nodiscard]] bool vehicleMixes() const noexcept override { return true; }
    [[nodiscard]] const can::E2eCounters& commandE2e() const noexcept override { return cmdRx_.counters(); }

private:
    hal::CanBus& bus_;
    can::AliveCounter sensorCounter_{};
    can::AliveCounter imuCounter_{};
    can::AliveCounter magCounter_{};
    can::E2eReceiver cmdRx_;
    float gyroRange_, accelRange_, magRange_;  ///< the sensor models' full scale (clip flags); 0: none
};

/// A ground station's setpoints on the fsmc protocol: SETPOINT frames with their alive counter.
class FsmcGroundIo {
public:
    FsmcGroundIo(hal::CanBus& bus, const SilConfig& cfg) noexcept;
    /// Send the target (phi, theta, psi) [rad] at `nowUs`.
    void sendTarget(const Triple& target, std::uint64_t nowUs);

private:
    hal::CanBus& bus_;
    std::uint8_t counter_ = 0;
};

struct FsmcProfile {
    static constexpr Protocol kProtocol = Protocol::Fsmc;
    static constexpr std::string_view kName = "fsmc";
    /// What each node's bus takes: the lists the virtual bus, SocketCAN and the bxCAN banks install.
    static constexpr std::span<const hal::IdFilter> kFcFilters{can::kFcNodeFilters};
    static constexpr std::span<const hal::IdFilter> kVehicleFilters{can::kVehicleNodeFilters};
    /// The configuration's own defaults are this protocol's (the paper's 1 kHz): no key of its own.
    static constexpr std::span<const ProfileDefault> kDefaults{};
    /// Transport hal works: the bare loop's MOMENT_CMD is this protocol's frame.
    static constexpr bool kHalTransport = true;
    /// What the flight controller commands, as the programs name it in a message.
    static constexpr std::string_view kCommandName = "MOMENT_CMD";
    /// What a program's command line adds to speak this protocol (it is the default).
    static constexpr std::string_view kOption = "";
    /// The board images that speak it (fsmc-pil's hint).
    static constexpr std::string_view kImages = "fsmc-fw-float, fsmc-fw-q16";

    template <class Controller>
    using FcNode = node::FcNode<Controller>;
    /// The flight-controller node of `fc` (built in place: `auto fc = FsmcProfile::makeFcNode(...)`).
    /// Its parameters (params(): a ground station's MAVLink PARAM_*) are checked by `hooks`, as
    /// DroneCAN's GetSet is.
    template <class Controller>
    static FcNode<Controller> makeFcNode(const node::FcConfig& fc, hal::CanBus& bus, const hal::Clock& clock,
                                         Controller& ctl, node::ParamHooks& hooks) noexcept {
        return FcNode<Controller>(fc, bus, clock, ctl, hooks);
    }
    using VehicleIo = FsmcVehicleIo;
    using GroundIo = FsmcGroundIo;
    using LogDecoder = FsmcLogDecoder;
    using SendTool = FsmcSendTool;

    /// Its rules on a configuration: none beyond the field table's.
    static void validate(const SilConfig& /*c*/) {}
    /// The worst-case bus load of the configuration's frames (docs/can-protocol.md, "Bus load").
    [[nodiscard]] static std::vector<BusLoadRow> busLoad(const SilConfig& c);
    static constexpr std::string_view kBusLoadUnit = "frame";
};

}  // namespace fsmc::sim
