#include "fsmc/sim/dronecan_load.hpp"

#include "fsmc/dronecan/frame.hpp"
#include "fsmc/dronecan/types.hpp"
#include "fsmc/node/fc_params.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace fsmc::sim {

namespace dc = fsmc::dronecan;

std::vector<std::size_t> transferFrameBytes(std::size_t payload) {
    if (payload <= dc::kFramePayload) return {payload + 1};
    std::vector<std::size_t> out;
    std::size_t left = payload + dc::kCrcBytes;
    while (left > 0) {
        const std::size_t n = std::min(left, dc::kFramePayload);
        out.push_back(n + 1);
        left -= n;
    }
    return out;
}

namespace {

template <class V>
std::size_t payloadOf(const V& v) {
    dc::Payload<V> p;
    (void)dc::encode(v, p);
    return p.size;
}

BusLoadRow row(std::string what, double hz, std::size_t payload) {
    BusLoadRow r;
    r.what = std::move(what);
    r.hz = hz;
    r.payload = payload;
    for (std::size_t b : transferFrameBytes(payload)) {
        ++r.frames;
        r.bits += extendedFrameBitsWorst(b);
    }
    r.share = hz * static_cast<double>(r.bits) / kBusBitRate;
    return r;
}

double rateOr(double hz, double dt) { return hz > 0 ? std::min(hz, 1.0 / dt) : 1.0 / dt; }

}  // namespace

std::vector<BusLoadRow> dronecanBusLoadTable(const SilConfig& c) {
    const double dt = c.dt();
    std::vector<BusLoadRow> t;
    if (c.fc.sensors == node::SensorSource::Imu) {
        // The AHRS node's raw samples instead of its solution, at the same rate (`dronecan.ahrs_hz`):
        // RawIMU with an empty covariance (47 bytes, 7 frames) and MagneticFieldStrength2 with an
        // empty covariance (7 bytes, one frame) at the magnetometer's rate (`mag.rate_hz`).
        t.push_back(row("ahrs.RawIMU (vehicle)", rateOr(c.vehicleDronecan.ahrsHz, dt), payloadOf(dc::AhrsRawIMU{})));
        t.push_back(row("ahrs.MagneticFieldStrength2 (vehicle)", rateOr(c.mag.rateHz, dt),
                        payloadOf(dc::AhrsMagneticFieldStrength2{})));
    } else {
        t.push_back(row("ahrs.Solution (vehicle)", rateOr(c.vehicleDronecan.ahrsHz, dt), payloadOf(dc::AhrsSolution{})));
    }
    dc::ActuatorArrayCommand a{};
    for (int i = 0; i < 3; ++i) (void)a.commands.push_back(dc::ActuatorCommand{});
    if (node::drivesMotors(c.fc)) {
        dc::EscRawCommand e{};
        for (int i = 0; i < 4; ++i) (void)e.cmd.push_back(0);
        t.push_back(row("esc.RawCommand (FC)", 1.0 / dt, payloadOf(e)));
        if (c.fc.dronecan.monitorHz > 0) {
            t.push_back(row("actuator.ArrayCommand (FC, report)", std::min(c.fc.dronecan.monitorHz, 1.0 / dt), payloadOf(a)));
        }
    } else {
        t.push_back(row("actuator.ArrayCommand (FC)", 1.0 / dt, payloadOf(a)));
    }
    t.push_back(row("NodeStatus (FC)", c.fc.dronecan.nodeStatusHz, payloadOf(dc::NodeStatus{})));
    // The FC's arming and safety state at 2 Hz (ArduPilot's rate): single frames.
    t.push_back(row("safety.ArmingStatus (FC)", 2.0, payloadOf(dc::SafetyArmingStatus{})));
    t.push_back(row("ardupilot SafetyState (FC)", 2.0, payloadOf(dc::IndicationSafetyState{})));
    t.push_back(row("NodeStatus (AHRS node)", 1.0, payloadOf(dc::NodeStatus{})));
    t.push_back(row("NodeStatus (ESC node)", 1.0, payloadOf(dc::NodeStatus{})));
    const auto& v = c.vehicleDronecan;
    if (node::drivesMotors(c.fc) && v.escStatusHz > 0) {
        // One esc.Status per ESC (14 bytes: 3 frames each), four ESCs, at the ESC node's rate.
        t.push_back(row("esc.Status x4 (ESC node)", 4.0 * std::min(v.escStatusHz, 1.0 / dt), payloadOf(dc::EscStatus{})));
    }
    if (v.timeMasterNodeId != 0) {
        t.push_back(row("GlobalTimeSync (time master)", 1.0, payloadOf(dc::GlobalTimeSync{})));
        t.push_back(row("NodeStatus (time master)", 1.0, payloadOf(dc::NodeStatus{})));
    }
    // A ground station reading or writing one parameter every 100 ms, the longest name.
    std::size_t longest = 0;
    for (const auto& p : node::kParams) longest = std::max(longest, p.name.size());
    dc::ParamGetSet::Request q{};
    q.value = dc::ParamValue::makeRealValue(0);
    q.name.size = longest;
    dc::ParamGetSet::Response r{};
    r.value = r.default_value = dc::ParamValue::makeRealValue(0);
    r.min_value = r.max_value = dc::ParamNumericValue::makeRealValue(0);
    r.name.size = longest;
    t.push_back(row("param.GetSet request (tool, 10/s)", 10.0, payloadOf(q)));
    t.push_back(row("param.GetSet response (FC, 10/s)", 10.0, payloadOf(r)));
    t.push_back(row("fsmc.AttitudeTarget (tool, 10/s)", 10.0, payloadOf(dc::AttitudeTarget{})));
    // The FC's debug.LogMessage (a fault appearing or clearing): at most 10 a second in the long run
    // (its token bucket), source "fsmc.fc" (7 bytes) and a text of at most 48 characters.
    dc::DebugLogMessage log{};
    log.source.size = kFcLogSourceBytes;
    log.text.size = kFcLogTextBytes;
    t.push_back(row("debug.LogMessage (FC, <= 10/s)", kFcLogHz, payloadOf(log)));
    if (v.dynamicIds) {
        // During the start only (the flight begins once the AHRS node has its ID): two allocatees,
        // each request a single anonymous frame at most every 600 ms with its two follow-ups, and the
        // allocator's three answers (the longest with all 16 bytes of unique ID).
        dc::DynamicNodeIdAllocation request{};
        request.unique_id.size = 6;
        dc::DynamicNodeIdAllocation answer{};
        answer.unique_id.size = 16;
        t.push_back(row("dynamic_node_id.Allocation requests (start, 2 nodes)", 2.0 * 3.0 / 0.6, payloadOf(request)));
        t.push_back(row("dynamic_node_id.Allocation answers (start, FC)", 2.0 * 3.0 / 0.6, payloadOf(answer)));
    }
    return t;
}

double dronecanBusLoad(const SilConfig& c) { return totalLoad(dronecanBusLoadTable(c)); }

std::string dronecanBusLoadMarkdown(const SilConfig& c) { return busLoadMarkdown(dronecanBusLoadTable(c), "transfer"); }

}  // namespace fsmc::sim
