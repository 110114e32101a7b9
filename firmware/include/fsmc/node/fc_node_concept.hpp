// The one interface of a flight-controller node, whichever protocol it speaks: what the runners,
// the programs and the board call. FcNode (the fsmc protocol, fc_node.hpp) and DronecanFcNode
// (DroneCAN, dronecan_fc_node.hpp) both satisfy it. A caller is a template on the node type, so
// the call is resolved at compile time: no virtual dispatch in the control tick (firmware rules:
// no RTTI, no heap). How a node is built differs per protocol; a protocol profile builds it (the
// host: sim_host's protocol_profile.hpp; the board: firmware/board/protocols/<protocol>.hpp).
#pragma once

#include "fsmc/control/sliding_mode.hpp"
#include "fsmc/loop/attitude_loop.hpp"
#include "fsmc/math/scalar.hpp"
#include "fsmc/can/protocol.hpp"
#include "fsmc/node/estimated_attitude.hpp"
#include "fsmc/node/ground_view.hpp"
#include "fsmc/node/param_service.hpp"

#include <concepts>
#include <cstdint>

namespace fsmc::node {

using can::FcMode;

template <class N>
concept FlightControllerNode = requires(N& n, const N& c, bool armed, const math::Vec3<typename N::T>& target) {
    typename N::T;  ///< the law's scalar
    /// Take every waiting frame and serve what it asks (sensor samples, setpoints, arming, and
    /// the protocol's services, answered here, between two ticks). Returns how many new complete
    /// sensor samples arrived.
    { n.poll() } noexcept -> std::same_as<std::uint32_t>;
    /// One control period: the law, the command, and the status and telemetry frames when due.
    { n.tick() } noexcept -> std::same_as<void>;
    /// The caller's pacing found a tick that started late or ran past its period.
    { n.noteOverrun() } noexcept -> std::same_as<void>;
    { n.setArmed(armed) } noexcept -> std::same_as<void>;
    /// A new target, checked as a setpoint from the bus is.
    { n.setTarget(target) } noexcept -> std::same_as<control::TargetCheck>;
    { c.mode() } noexcept -> std::same_as<FcMode>;
    /// The attitude loop's counters.
    { c.loop().status() } noexcept -> std::same_as<const loop::LoopStatus&>;
    /// Complete sensor samples taken so far.
    { c.samples() } noexcept -> std::same_as<std::uint64_t>;
    /// Time stamp of the newest sample [µs on the bus's clock].
    { c.lastSampleStampUs() } noexcept -> std::same_as<std::uint64_t>;
    /// The FC's estimate for a trajectory row (valid false with sensors state).
    { c.estimate() } noexcept -> std::same_as<EstimateReport>;
    /// The parameters it serves, every way in (DroneCAN's GetSet, MAVLink's PARAM_*): a write is
    /// checked and applied between two ticks (param_service.hpp).
    { n.params() } noexcept -> std::same_as<ParamService&>;
    { c.params() } noexcept -> std::same_as<const ParamService&>;
    /// What a ground station shows (ground_view.hpp): built on request, outside the tick.
    { c.groundView() } noexcept -> std::same_as<GroundView>;
};

}  // namespace fsmc::node
