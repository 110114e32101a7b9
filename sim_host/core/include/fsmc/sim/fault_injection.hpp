// Fault injection on the (virtual) CAN bus and the sensor: per message type random loss, delay by
// whole ticks, duplication and corrupted payloads (one flipped bit, which the E2E CRC must catch),
// a sensor blackout window and bursts of bus-off (every send refused with IoResult::Error, and the
// bus's counters() in state BusOff). A FaultyBus decorates the send path of one node's bus (and
// its counters()). The sensor's own faults (stuck values, extra measurement noise) are applied by
// the sender, VehicleNode::publishSensors, since the E2E protection is computed there. Every
// decision comes from a seeded generator, so a faulty run is as reproducible as a clean one.
//
// Time windows are [t0, t1) in seconds of simulated time; control tick k (t = k dt) lies in the
// window when ceil(t0/dt) <= k < ceil(t1/dt) (with 1e-9 tick of slack for the rounding of t/dt).
#pragma once

#include "fsmc/hal/can.hpp"
#include "fsmc/sim/noise.hpp"

#include <cstdint>
#include <deque>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace fsmc::sim {

/// A time window [t0, t1) [s].
using TimeWindow = std::pair<double, double>;

/// True when control tick k of period dt [s] lies in the window w (see the top of this file).
[[nodiscard]] bool tickInWindow(std::int64_t k, double dt, const TimeWindow& w) noexcept;

/// Extra zero-mean Gaussian measurement noise on the sensed attitude and rates.
struct SensorNoiseConfig {
    double attitudeRad = 0.0;  ///< standard deviation on phi, theta, psi [rad]
    double ratesRadS = 0.0;    ///< standard deviation on P, Q, R [rad/s]
    std::optional<TimeWindow> window;  ///< only in [t0, t1) s; nullopt: the whole run
    [[nodiscard]] bool any() const noexcept { return attitudeRad > 0.0 || ratesRadS > 0.0; }
};

/// One bus of a redundant pair killed from time t on (DroneCAN with dronecan.interfaces 2): from
/// its first tick at or after t the bus delivers nothing either way (a cut cable: every node's
/// sends are lost, nothing is received, and its controller, without acknowledgements, reports
/// error-passive).
struct BusKill {
    int interface = 0;  ///< 1 or 2 (the FC's interface 0 or 1); 0: none
    double t = 0.0;     ///< [s]
    [[nodiscard]] bool any() const noexcept { return interface != 0; }
};

/// Which simulated DroneCAN node falls silent (faults.node_silence).
enum class SilentNode : std::uint8_t { None, Ahrs, Esc };

/// A simulated DroneCAN node that sends nothing for a while (DroneCAN only): in [start,
/// start + duration) s the node named puts no frame on the bus, its NodeStatus included; it still
/// receives (an ESC node keeps driving its motors on the commands it hears), a node whose transmitter
/// has failed.
struct NodeSilence {
    SilentNode node = SilentNode::None;
    double start = 0.0;     ///< [s]
    double duration = 0.0;  ///< [s]
    [[nodiscard]] bool any() const noexcept { return node != SilentNode::None && duration > 0.0; }
    /// True when control tick k (t = k dt) is silent: ceil(start/dt) <= k < ceil((start+duration)/dt).
    [[nodiscard]] bool silentAt(SilentNode n, std::int64_t k, double dt) const noexcept;
};

struct FaultConfig {
    std::map<std::string, double> loss;       ///< message name (DBC) -> probability a frame is dropped
    std::map<std::string, int> delayTicks;    ///< message name -> whole control ticks of delay
    std::map<std::string, double> duplicate;  ///< message name -> probability a frame is sent twice
    std::map<std::string, double> corrupt;    ///< message name -> probability one payload bit flips
    std::optional<TimeWindow> sensorBlackout;  ///< [t0, t1) s without ATTITUDE/RATES
    std::vector<TimeWindow> busOff;            ///< [t0, t1) s windows in which every send is refused
    std::optional<TimeWindow> sensorStuck;     ///< [t0, t1) s of ATTITUDE/RATES frozen at the last sample before t0
    SensorNoiseConfig sensorNoise{};           ///< extra measurement noise (seeded from `seed`)
    BusKill busKill{};                         ///< one bus of two killed from a time on
    NodeSilence nodeSilence{};                 ///< a simulated DroneCAN node silent for a while
    std::uint64_t seed = 1;
    [[nodiscard]] bool any() const noexcept {
        return !loss.empty() || !delayTicks.empty() || !duplicate.empty() || !corrupt.empty() || sensorBlackout ||
               !busOff.empty() || sensorStuck || sensorNoise.any() || busKill.any() || nodeSilence.any();
    }
    /// Faults other than DroneCAN's own (the bus kill and the node silence: DroneCAN takes these only).
    [[nodiscard]] bool anyButDronecan() const noexcept {
        FaultConfig c = *this;
        c.busKill = {};
        c.nodeSilence = {};
        return c.any();
    }
    /// Faults acting on the bus (a FaultyBus); the others act in the vehicle's sensor path.
    [[nodiscard]] bool anyOnBus() const noexcept {
        return !loss.empty() || !delayTicks.empty() || !duplicate.empty() || !corrupt.empty() || sensorBlackout ||
               !busOff.empty() || busKill.any();
    }
    /// True when control tick k lies in one of the bus-off windows.
    [[nodiscard]] bool busOffAt(std::int64_t k, double dt) const noexcept;
};

/// Generator stream of the sensor noise (the buses of a run use streams 1 and 2).
inline constexpr std::uint64_t kSensorNoiseStream = 3;

/// Seed of the generator of stream `stream` of a run with fault seed `seed`.
[[nodiscard]] constexpr std::uint64_t faultStreamSeed(std::uint64_t seed, std::uint64_t stream) noexcept {
    return seed * 0x9E3779B97F4A7C15ull + stream;
}

struct FaultCounters {
    std::uint64_t sent = 0, dropped = 0, delayed = 0, duplicated = 0, corrupted = 0, blackedOut = 0;
    std::uint64_t busOffRefused = 0;  ///< sends refused with IoResult::Error during bus-off (not delivered)
    std::uint64_t busOffLost = 0;     ///< delayed frames that came due during bus-off and were lost
    std::uint64_t killedSent = 0;     ///< frames sent on a killed bus (lost)
    std::uint64_t killedReceived = 0; ///< frames that reached a killed bus's port and were not handed over
};

class FaultyBus final : public hal::CanBus {
public:
    /// `stream` separates the generators of the buses of one run; `busIndex` is the bus it is on
    /// (1 or 2: what faults.bus_kill names).
    FaultyBus(hal::CanBus& inner, const FaultConfig& cfg, std::uint64_t stream, double dt, int busIndex = 1);

    /// The start of control tick k: frames delayed until k go out now (lost during bus-off).
    void beginTick(std::int64_t k);

    /// IoResult::Error during bus-off (the frame is not delivered), otherwise Done.
    hal::IoResult send(const hal::CanFrame& frame) noexcept override;
    /// Nothing once the bus is killed (what reached the port is taken away and counted).
    hal::IoResult receive(hal::CanFrame& frame) noexcept override;
    /// The inner bus's counters, with the controller's state as the faults make it: BusOff
    /// (errorState) in a bus-off window, one busOffEntries per window entered (two windows that
    /// touch are one), Active again after it (recovery takes no time here); Passive with TEC 128
    /// once the bus is killed (no acknowledgement); otherwise TEC and REC are the inner bus's.
    [[nodiscard]] const hal::BusCounters& counters() const noexcept override;
    /// True from the tick the bus is killed (faults.bus_kill).
    [[nodiscard]] bool killed() const noexcept { return killed_; }
    [[nodiscard]] const FaultCounters& faults() const noexcept { return faults_; }

private:
    bool roll(const std::map<std::string, double>& table, const std::string& name) noexcept;

    hal::CanBus& inner_;
    FaultConfig cfg_;
    Xoshiro256ss rng_;
    double dt_;
    std::int64_t tick_ = 0;
    bool busOff_ = false;                  ///< tick_ lies in a bus-off window
    std::uint64_t busOffEntries_ = 0;      ///< bus-off windows entered so far
    mutable hal::BusCounters counters_{};  ///< what counters() last returned
    std::deque<std::pair<std::int64_t, hal::CanFrame>> delayed_;
    FaultCounters faults_{};
    int busIndex_ = 1;
    std::int64_t killTick_ = -1;  ///< -1: never
    bool killed_ = false;
};

}  // namespace fsmc::sim
