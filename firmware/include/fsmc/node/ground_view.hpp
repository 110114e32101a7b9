// What a ground station shows of the flight controller (MAVLink's HEARTBEAT, SYS_STATUS,
// ATTITUDE, ATTITUDE_QUATERNION, ATTITUDE_TARGET, SERVO_OUTPUT_RAW: gcs_endpoint.hpp), the same
// for both nodes (FcNode, DronecanFcNode: groundView()). Plain floats in SI units, built on
// request from what the node already keeps: groundView() runs outside the tick (the endpoint's
// sendDue, after a tick), never adds work to it.
#pragma once

#include "fsmc/can/protocol.hpp"
#include "fsmc/control/mixer.hpp"
#include "fsmc/loop/attitude_loop.hpp"
#include "fsmc/math/quaternion.hpp"
#include "fsmc/node/estimated_attitude.hpp"

#include <array>
#include <cmath>
#include <cstdint>

namespace fsmc::node {

struct GroundView {
    bool armed = false;
    can::FcMode mode = can::FcMode::Init;
    /// FC_STATUS's fault bits (can::fault:: and kEstimatorFault) since the node's last status
    /// (FC_STATUS on the fsmc protocol, NodeStatus on DroneCAN), or'ed with what that status said:
    /// a fault stays visible for at least one status period.
    std::uint8_t faults = 0;
    /// The estimator's estimation::kEst* bits of its last update (sensors imu; 0 with sensors state).
    std::uint16_t estimatorFaults = 0;
    bool sensorsImu = false;  ///< the FC flies its own estimate (sensors imu)
    bool hasSample = false;   ///< the last tick had a usable sample (flew the law)
    /// The attitude (phi, theta, psi) [rad] and body rates (p, q, r) [rad/s] the loop reads: the
    /// newest sample (sensors state) or estimate (sensors imu), the one its last tick flew unless a
    /// newer one came since. Zero before the first.
    std::array<float, 3> euler{};
    std::array<float, 3> rates{};
    /// w, x, y, z: the rotation body to NED of `euler` (Z-Y-X), w >= 0 (quaternionOfEuler).
    std::array<float, 4> quaternion{1.0f, 0.0f, 0.0f, 0.0f};
    std::array<float, 3> target{};  ///< the law's target (phi0, theta0, psi0) [rad]
    std::array<float, 3> moment{};  ///< the last command (l, m, n) [N m], after the limits (0 disarmed)
    /// With actuators motors: the motors' outputs, 0 (stopped) .. 1 (full), motorCount of them in
    /// the mixer's order; motorCount 0 otherwise (the array then all 0).
    std::uint8_t motorCount = 0;
    std::array<float, 8> motors{};
    std::uint64_t ticks = 0;              ///< the loop's ticks
    std::uint64_t sensorMisses = 0;       ///< ticks without a usable sample (LoopStatus)
    std::uint64_t overruns = 0;           ///< ticks the caller's pacing reported late (noteOverrun)
    std::uint64_t lastSampleStampUs = 0;  ///< the newest sample's time stamp [µs on the bus's clock]
};

/// The unit quaternion (w, x, y, z) of the Z-Y-X Euler angles `euler` (the rotation from the body
/// frame to the local NED frame, MAVLink's ATTITUDE_QUATERNION), in float (single precision: the
/// board's FPU; within a few 1e-8 of the exact one), sign chosen w >= 0.
[[nodiscard]] inline std::array<float, 4> quaternionOfEuler(const std::array<float, 3>& euler) noexcept {
    const math::Quaternion<float> q = math::quaternionFromEuler(math::EulerAngles<float>{euler[0], euler[1], euler[2]});
    const float s = q.w < 0.0f ? -1.0f : 1.0f;
    return {s * q.w, s * q.x, s * q.y, s * q.z};
}

/// A vector of the law's scalar as three floats (floatOfFixed: no float arithmetic on Q16).
template <class T>
[[nodiscard]] std::array<float, 3> floatsOf(const math::Vec3<T>& x) noexcept {
    return {floatOfFixed(x(0)), floatOfFixed(x(1)), floatOfFixed(x(2))};
}

/// What both nodes fill alike from what they keep: the attitude the loop reads (`estimate`'s with
/// sensors imu, else the held sample `held`) and its quaternion, the law's target, the loop's last
/// command and counters. The node adds its mode, faults, motors and its own counts.
template <class T>
void fillFlightView(GroundView& v, const EstimatedAttitude<T>* estimate, const hal::AttitudeSample& held,
                    const math::Vec3<T>& target, const math::Vec3<T>& moment, const loop::LoopStatus& ls) noexcept {
    v.sensorsImu = estimate != nullptr;
    if (estimate != nullptr) {
        const auto& o = estimate->estimate();
        v.estimatorFaults = o.faults;
        v.euler = floatsOf(o.euler);
        v.rates = floatsOf(o.rates);
    } else {
        v.euler = {held.phi, held.theta, held.psi};
        v.rates = {held.p, held.q, held.r};
    }
    v.quaternion = quaternionOfEuler(v.euler);
    v.target = floatsOf(target);
    v.moment = floatsOf(moment);
    v.ticks = ls.ticks;
    v.sensorMisses = ls.sensorMisses;
}

/// With actuators motors: each motor's ESC command over its full scale (0 .. 8191 -> 0 .. 1).
template <class T>
void setMotorView(GroundView& v, const control::MixerOutput<T>& mix) noexcept {
    v.motorCount = static_cast<std::uint8_t>(control::kMotorCount);
    for (std::size_t i = 0; i < control::kMotorCount; ++i) {
        v.motors[i] = static_cast<float>(mix.command[i]) / static_cast<float>(control::kEscRawMax);
    }
}

}  // namespace fsmc::node
