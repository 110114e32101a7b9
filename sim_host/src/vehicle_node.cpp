#include "fsmc/sim/vehicle_node.hpp"

#include "fsmc/can/moment_frame.hpp"
#include "fsmc/can/protocol.hpp"
#include "fsmc/sim/sha256.hpp"

#include <cmath>

namespace fsmc::sim {

struct VehicleNode::Digest {
    Sha256 sha;
};

namespace {

Eigen::Vector3d toVector(const Triple& a) { return {a[0], a[1], a[2]}; }

PlantParams plantParams(const SilConfig& c) {
    PlantParams p;
    p.inertia = toVector(c.plantInertia);
    p.jxz = c.plantJxz;
    return p;
}

Eigen::Vector3d fromRaw(const std::array<std::int16_t, 3>& r, double lsb) {
    return {r[0] * lsb, r[1] * lsb, r[2] * lsb};
}

}  // namespace

VehicleNode::VehicleNode(const SilConfig& cfg, hal::CanBus& bus)
    : cfg_(cfg),
      bus_(bus),
      plant_(plantParams(cfg)),
      noise_(cfg.seed, cfg.noiseDbw),
      cmdRx_(can::kMomentCommandId, 2),
      sensorNoise_(faultStreamSeed(cfg.faults.seed, kSensorNoiseStream), 1.0),
      digest_(std::make_shared<Digest>()) {
    validate(cfg);
    Vector6d x0;
    x0 << toVector(cfg.initialAttitude), toVector(cfg.initialRates);
    plant_.setState(x0);
    rows_.reserve(static_cast<std::size_t>(tickCount(cfg)));
}

void VehicleNode::publishSensors() {
    const Vector6d& x = plant_.state();
    Eigen::Vector3d measured = x.head<3>();
    Eigen::Vector3d rates = x.tail<3>();
    const FaultConfig& fc = cfg_.faults;
    if (fc.sensorNoise.any() && (!fc.sensorNoise.window || tickInWindow(k_, cfg_.dt, *fc.sensorNoise.window))) {
        // Six draws per sample, always in the order phi, theta, psi, P, Q, R.
        for (Eigen::Index i = 0; i < 3; ++i) measured(i) += fc.sensorNoise.attitudeRad * sensorNoise_.next();
        for (Eigen::Index i = 0; i < 3; ++i) rates(i) += fc.sensorNoise.ratesRadS * sensorNoise_.next();
        ++counters_.sensorNoisySamples;
    }
    // Bank and heading go on the wire wrapped into [-pi, pi) (int16 at 1e-4 rad spans +-3.2767).
    Eigen::Vector3d euler(std::remainder(measured(0), 2.0 * M_PI), measured(1), std::remainder(measured(2), 2.0 * M_PI));
    const bool stuck = fc.sensorStuck && tickInWindow(k_, cfg_.dt, *fc.sensorStuck);
    if (!stuck || !haveLastSample_) {  // stuck from t = 0: frozen at the first sample
        lastEuler_ = euler;
        lastRates_ = rates;
        haveLastSample_ = true;
    }
    if (stuck) {
        euler = lastEuler_;
        rates = lastRates_;
        ++counters_.sensorStuckSamples;
    }
    if (bus_.send(can::encodeAttitude<double>(euler, sensorCounter_)) != hal::IoResult::Done) ++counters_.sendFailures;
    if (bus_.send(can::encodeRates<double>(rates, sensorCounter_)) != hal::IoResult::Done) ++counters_.sendFailures;
    sensorCounter_ = static_cast<std::uint8_t>((sensorCounter_ + 1) & 0x0F);
}

bool VehicleNode::poll() {
    hal::CanFrame f;
    bool got = false;
    while (bus_.receive(f) == hal::IoResult::Done) {
        if (f.id == can::kMomentCommandId) {
            if (!can::E2eReceiver::accept(cmdRx_.check(f))) {
                ++counters_.commandsRejected;
                continue;
            }
            if (const auto raw = can::decodeMomentCommand(f)) {
                for (std::size_t i = 0; i < 3; ++i) {
                    applied_(static_cast<Eigen::Index>(i)) = can::momentFromRaw(raw->moment[i]);
                }
                digest_->sha.update(f.data.data(), 6);
                ++counters_.commandsApplied;
                got = true;
            }
        } else if (f.id == can::kTelemSId) {
            if (const auto t = can::unpackTelemS(f)) {
                telemS_ = fromRaw(t->value, can::kSlidingLsb);
                ++counters_.telemetryFrames;
            }
        } else if (f.id == can::kTelemEtaId) {
            if (const auto t = can::unpackTelemEta(f)) {
                telemEta_ = fromRaw(t->value, can::kEtaLsb);
                ++counters_.telemetryFrames;
            }
        } else if (f.id == can::kTelemSdotId) {
            if (const auto t = can::unpackTelemSdot(f)) {
                telemSdot_ = fromRaw(t->value, can::kSdotLsb);
                ++counters_.telemetryFrames;
            }
        } else {
            ++counters_.otherFrames;
        }
    }
    gotCommand_ = gotCommand_ || got;
    return got;
}

void VehicleNode::step() {
    if (!gotCommand_) ++counters_.stepsWithoutCommand;
    const Eigen::Vector3d d = noise_.next();
    const Vector6d& x = plant_.state();
    TrajectoryRow row;
    row.t = time();
    row.euler = x.head<3>();
    row.rates = x.tail<3>();
    row.ref = toVector(cfg_.target);
    row.s = telemS_;
    row.sdot = telemSdot_;
    row.eta = telemEta_;
    row.cmd = applied_;  // what the bus carried: the vehicle never sees the unquantised command
    row.applied = applied_;
    row.d = d;
    rows_.push_back(row);
    plant_.step(cfg_.dt, cfg_.substeps, applied_, d);
    gotCommand_ = false;
    ++k_;
    ++counters_.steps;
}

void VehicleNode::finish() {
    if (sha_.empty()) sha_ = digest_->sha.hex();
}

void VehicleNode::exportTo(SilResult& res, bool keepRows) {
    finish();
    res.commandStreamSha256 = sha_;
    res.actuator.framesApplied = counters_.commandsApplied;
    res.actuator.ticksWithoutFrame = counters_.stepsWithoutCommand;
    res.actuator.commandsRejected = counters_.commandsRejected;
    res.actuator.commandsWrongCrc = cmdRx_.counters().wrongCrc;
    res.sensorFaults.stuckSamples = counters_.sensorStuckSamples;
    res.sensorFaults.noisySamples = counters_.sensorNoisySamples;
    res.sensorFaults.sendFailures = counters_.sendFailures;
    if (keepRows) res.rows = std::move(rows_);
}

}  // namespace fsmc::sim
