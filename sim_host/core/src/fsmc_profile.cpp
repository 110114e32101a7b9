#include "fsmc/sim/fsmc_profile.hpp"

#include "fsmc/can/protocol.hpp"
#include "fsmc/math/scalar.hpp"

#include <algorithm>
#include <cmath>
#include <string>

namespace fsmc::sim {

FsmcVehicleIo::FsmcVehicleIo(hal::CanBus& bus, const SilConfig& cfg)
    : bus_(bus),
      cmdRx_(can::kMomentCommandId, 2),
      gyroRange_(cfg.imu.errors ? static_cast<float>(cfg.imu.gyro.range) : 0.0f),
      accelRange_(cfg.imu.errors ? static_cast<float>(cfg.imu.accel.range) : 0.0f),
      magRange_(cfg.imu.errors ? static_cast<float>(cfg.mag.range) : 0.0f) {}

namespace {

/// The clip flags (bit i: axis i) of the axes at the sensor's full scale (0: no range).
std::uint8_t clipFlags(const std::array<float, 3>& v, float range) noexcept {
    std::uint8_t f = 0;
    if (range <= 0.0f) return f;
    // A saturated 16-bit sensor reads +32767 or -32768 steps: within one step of the range.
    const float edge = range * (1.0f - 1.5f / 32768.0f);
    for (std::size_t i = 0; i < 3; ++i) {
        if (std::fabs(v[i]) >= edge) f = static_cast<std::uint8_t>(f | (1u << i));
    }
    return f;
}

}  // namespace

unsigned FsmcVehicleIo::publishImu(std::int64_t /*k*/, const hal::ImuSample& s) {
    const std::uint8_t c = imuCounter_.take();  // one value for the pair
    unsigned failures = 0;
    if (bus_.send(can::encodeImuGyro(s.gyro, c, clipFlags(s.gyro, gyroRange_))) != hal::IoResult::Done) ++failures;
    if (bus_.send(can::encodeImuAccel(s.accel, c, clipFlags(s.accel, accelRange_))) != hal::IoResult::Done) ++failures;
    return failures;
}

unsigned FsmcVehicleIo::publishMag(std::int64_t /*k*/, const hal::MagSample& s) {
    return bus_.send(can::encodeMag(s.field, magCounter_.take(), clipFlags(s.field, magRange_))) != hal::IoResult::Done ? 1u : 0u;
}

unsigned FsmcVehicleIo::publish(std::int64_t /*k*/, const Eigen::Vector3d& measured, const Eigen::Vector3d& rates) {
    // Bank and heading go on the wire wrapped into [-pi, pi) (int16 at 1e-4 rad spans +-3.2767).
    const Eigen::Vector3d euler(std::remainder(measured(0), 2.0 * M_PI), measured(1),
                                std::remainder(measured(2), 2.0 * M_PI));
    const std::uint8_t c = sensorCounter_.take();  // one value for the pair
    unsigned failures = 0;
    if (bus_.send(can::encodeAttitude<double>(euler, c)) != hal::IoResult::Done) ++failures;
    if (bus_.send(can::encodeRates<double>(rates, c)) != hal::IoResult::Done) ++failures;
    return failures;
}

bool FsmcVehicleIo::poll(std::int64_t /*k*/, VehicleInbox& in) {
    hal::CanFrame f;
    bool got = false;
    VehicleCounters& counters = in.counters;
    while (bus_.receive(f) == hal::IoResult::Done) {
        switch (f.id) {
            case can::kMomentCommandId:
                if (!can::E2eReceiver::accept(cmdRx_.check(f))) {
                    ++counters.commandsRejected;
                } else if (const auto raw = can::unpackMomentCommand(f)) {
                    for (std::size_t i = 0; i < 3; ++i) {
                        in.applied(static_cast<Eigen::Index>(i)) = can::momentFromRaw(raw->moment[i]);
                    }
                    tapCommand(f);
                    ++counters.commandsApplied;
                    got = true;
                }
                break;
            case can::kFcTargetId:
                if (const auto t = can::unpackFcTarget(f)) {
                    // Divided, not multiplied by the LSB: a decimal target reads back exactly (0.7, not 0.7000000000000001).
                    for (std::size_t i = 0; i < 3; ++i) {
                        in.view.ref(static_cast<Eigen::Index>(i)) =
                            can::fromScaledInt16<double>(t->value[i], can::kTargetRawPerRad);
                    }
                    ++counters.targetFrames;
                }
                break;
            case can::kTelemSId:
                if (const auto t = can::unpackTelemS(f)) {
                    in.view.s = can::physicalOf<double>(*t, can::kSlidingLsb);
                    ++counters.telemetryFrames;
                }
                break;
            case can::kTelemEtaId:
                if (const auto t = can::unpackTelemEta(f)) {
                    in.view.eta = can::physicalOf<double>(*t, can::kEtaLsb);
                    ++counters.telemetryFrames;
                }
                break;
            case can::kTelemSdotId:
                if (const auto t = can::unpackTelemSdot(f)) {
                    in.view.sdot = can::physicalOf<double>(*t, can::kSdotLsb);
                    ++counters.telemetryFrames;
                }
                break;
            default: ++counters.otherFrames; break;
        }
    }
    return got;
}

FsmcGroundIo::FsmcGroundIo(hal::CanBus& bus, const SilConfig& /*cfg*/) noexcept : bus_(bus) {}

void FsmcGroundIo::sendTarget(const Triple& target, std::uint64_t /*nowUs*/) {
    const math::Vec3<double> v(target[0], target[1], target[2]);
    (void)bus_.send(can::encodeSetpoint(v, counter_));
    counter_ = static_cast<std::uint8_t>((counter_ + 1) & 15u);
}

std::vector<BusLoadRow> FsmcProfile::busLoad(const SilConfig& c) {
    const double dt = c.dt();
    // Every fsmc frame has 8 data bytes. A frame sent every n ticks: (1/dt) / n per second.
    const auto row = [&](std::string what, double hz) {
        BusLoadRow r;
        r.what = std::move(what);
        r.hz = hz;
        r.payload = can::kFrameDlc;
        r.frames = 1;
        r.bits = standardFrameBitsWorst(can::kFrameDlc);
        r.share = hz * static_cast<double>(r.bits) / kBusBitRate;
        return r;
    };
    const auto every = [&](double hz) {
        const std::uint32_t n = node::ticksPerFrame(dt, hz);
        return n == 0 ? 0.0 : 1.0 / dt / static_cast<double>(n);
    };
    std::vector<BusLoadRow> t;
    if (c.fc.sensors == node::SensorSource::Imu) {
        // The raw samples instead of the attitude: the IMU pair every tick, MAG at the
        // magnetometer's rate (`mag.rate_hz`, at most 1/dt: a sample on the first tick at or
        // after each 1/rate, so on average the rate itself).
        t.push_back(row("IMU_GYRO (vehicle)", 1.0 / dt));
        t.push_back(row("IMU_ACCEL (vehicle)", 1.0 / dt));
        t.push_back(row("MAG (vehicle)", std::min(c.mag.rateHz, 1.0 / dt)));
    } else {
        t.push_back(row("ATTITUDE (vehicle)", 1.0 / dt));
        t.push_back(row("RATES (vehicle)", 1.0 / dt));
    }
    t.push_back(row("MOMENT_CMD (FC)", 1.0 / dt));
    // FC_STATUS, FC_E2E, FC_HEALTH, FC_CAN and FC_TARGET go out together at the status rate (at
    // least every tick: fcNodeConfig's divider is never 0).
    const double status = 1.0 / dt / static_cast<double>(std::max(1u, node::ticksPerFrame(dt, c.fc.statusHz)));
    for (const char* name : {"FC_STATUS (FC)", "FC_E2E (FC)", "FC_HEALTH (FC)", "FC_CAN (FC)", "FC_TARGET (FC)"}) {
        t.push_back(row(name, status));
    }
    if (c.fc.telemetryHz > 0) {
        for (const char* name : {"TELEM_S (FC)", "TELEM_ETA (FC)", "TELEM_SDOT (FC)"}) t.push_back(row(name, every(c.fc.telemetryHz)));
    }
    // A tool sending a setpoint and an arming command 10 times a second (their budget).
    t.push_back(row("SETPOINT (tool, 10/s)", 10.0));
    t.push_back(row("ARM_CMD (tool, 10/s)", 10.0));
    return t;
}

}  // namespace fsmc::sim
