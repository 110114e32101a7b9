#include "fsmc/sim/vehicle_node.hpp"

#include "fsmc/can/protocol.hpp"
#include "fsmc/control/sliding_mode.hpp"
#include "fsmc/dronecan/node_io.hpp"
#include "fsmc/math/quaternion.hpp"

#include <cmath>

namespace fsmc::sim {

namespace {

Eigen::Vector3d toVector(const Triple& a) { return {a[0], a[1], a[2]}; }

PlantParams plantParams(const SilConfig& c) {
    PlantParams p;
    p.inertia = toVector(c.plant.inertia);
    p.jxz = c.plant.jxz;
    return p;
}

const SilConfig& validated(const SilConfig& c) {
    validate(c);
    return c;
}

}  // namespace

unsigned CanSensorOutput::publish(std::int64_t /*k*/, const Eigen::Vector3d& measured, const Eigen::Vector3d& rates) {
    // Bank and heading go on the wire wrapped into [-pi, pi) (int16 at 1e-4 rad spans +-3.2767).
    const Eigen::Vector3d euler(std::remainder(measured(0), 2.0 * M_PI), measured(1),
                                std::remainder(measured(2), 2.0 * M_PI));
    const std::uint8_t c = counter_.take();  // one value for the pair
    unsigned failures = 0;
    if (bus_.send(can::encodeAttitude<double>(euler, c)) != hal::IoResult::Done) ++failures;
    if (bus_.send(can::encodeRates<double>(rates, c)) != hal::IoResult::Done) ++failures;
    return failures;
}

unsigned HalSensorOutput::publish(std::int64_t /*k*/, const Eigen::Vector3d& euler, const Eigen::Vector3d& rates) {
    hal::AttitudeSample s;
    s.phi = static_cast<float>(euler(0));
    s.theta = static_cast<float>(euler(1));
    s.psi = static_cast<float>(euler(2));
    s.p = static_cast<float>(rates(0));
    s.q = static_cast<float>(rates(1));
    s.r = static_cast<float>(rates(2));
    s.stampUs = clock_.nowMicros();
    sensor_.publish(s);
    return 0;
}

/// Protocol dronecan: the vehicle's AHRS (ahrs.Solution out) and ESCs (esc.RawCommand in, or the
/// moments' actuator.ArrayCommand without motors) as one node on its bus.
class DronecanVehicleIo final : public SensorOutput {
public:
    static constexpr std::array kTypes{
        dronecan::messageType<dronecan::ActuatorArrayCommand>(),
        dronecan::messageType<dronecan::EscRawCommand>(),
        dronecan::messageType<dronecan::AttitudeTarget>(),
    };
    DronecanVehicleIo(hal::CanBus& bus, const SilConfig& cfg)
        : io(bus, cfg.vehicleDronecan.nodeId, kTypes),
          dt_(cfg.dt()),
          divider_(node::ticksPerFrame(cfg.dt(), cfg.vehicleDronecan.ahrsHz > 0 ? cfg.vehicleDronecan.ahrsHz : 1.0 / cfg.dt())),
          statusDivider_(node::ticksPerFrame(cfg.dt(), 1.0)) {}

    /// ahrs.Solution of step k (every divider_ steps), NodeStatus once a second.
    unsigned publish(std::int64_t k, const Eigen::Vector3d& euler, const Eigen::Vector3d& rates) override {
        const std::uint64_t now = micros(k);
        unsigned failures = 0;
        if (divider_ != 0 && k % static_cast<std::int64_t>(divider_) == 0) {
            const auto q = math::quaternionFromEuler<double>({euler(0), euler(1), euler(2)});
            dronecan::AhrsSolution s{};
            s.timestamp.usec = now;
            s.orientation_xyzw = {static_cast<float>(q.x), static_cast<float>(q.y), static_cast<float>(q.z),
                                  static_cast<float>(q.w)};
            s.angular_velocity = {static_cast<float>(rates(0)), static_cast<float>(rates(1)),
                                  static_cast<float>(rates(2))};
            if (io.publish(s, 8, now)) {
                ++counters.solutions;
            } else {
                ++failures;
            }
        }
        if (statusDivider_ != 0 && k > 0 && k % static_cast<std::int64_t>(statusDivider_) == 0) {
            dronecan::NodeStatus st{};
            st.uptime_sec = static_cast<std::uint32_t>(now / 1'000'000u);
            if (!io.publish(st, 16, now)) ++failures;
        }
        return failures;
    }
    [[nodiscard]] std::uint64_t micros(std::int64_t k) const noexcept {
        return static_cast<std::uint64_t>(std::llround(static_cast<double>(k) * dt_ * 1e6));
    }

    dronecan::NodeIo<4, 64> io;
    VehicleDronecanCounters counters{};

private:
    double dt_;
    std::uint32_t divider_;
    std::uint32_t statusDivider_;
};

VehicleNode::~VehicleNode() = default;

VehicleDronecanCounters VehicleNode::dronecanCounters() const noexcept {
    if (!dronecan_) return {};
    VehicleDronecanCounters c = dronecan_->counters;
    c.rxFramesAccepted = dronecan_->io.rxCounters().accepted;
    c.rxFramesRefused = dronecan_->io.rxCounters().refused();
    return c;
}

bool VehicleNode::pollDronecan() {
    bool got = false;
    DronecanVehicleIo& d = *dronecan_;
    const auto& ids = cfg_.fc.dronecan.actuatorIds;
    // The command digest sees every accepted frame of the command the vehicle flies on.
    const std::uint16_t commandType = motors_ ? dronecan::EscRawCommand::kDataTypeId
                                              : dronecan::ActuatorArrayCommand::kDataTypeId;
    auto tap = [&](const hal::CanFrame& f, const dronecan::RxResult& r) {
        if (commandTap_ && r.accepted() && dronecan::parseId(f.id).dataTypeId == commandType &&
            dronecan::parseId(f.id).kind == dronecan::TransferKind::Message) {
            commandTap_(f);
        }
    };
    (void)d.io.poll(d.micros(k_), [&](const dronecan::RxTransfer& t) {
        using namespace dronecan;
        if (isMessage<ActuatorArrayCommand>(t)) {
            ActuatorArrayCommand a{};
            if (decode(t.payload, a) != Error::None) {
                ++d.counters.decodeErrors;
                return;
            }
            ++d.counters.arrayCommands;
            for (const ActuatorCommand& c : a.commands) {
                if (c.command_type != ActuatorCommand::kCommandTypeForce) continue;
                for (std::size_t i = 0; i < 3; ++i) {
                    if (c.actuator_id == ids[i]) applied_(static_cast<Eigen::Index>(i)) = c.command_value;
                }
            }
            if (!motors_) {  // the moments are the command
                ++counters_.commandsApplied;
                got = true;
            }
        } else if (isMessage<EscRawCommand>(t)) {
            EscRawCommand e{};
            if (decode(t.payload, e) != Error::None) {
                ++d.counters.decodeErrors;
                return;
            }
            ++d.counters.rawCommands;
            if (motors_ && e.cmd.size >= control::kMotorCount) {
                std::array<std::int16_t, control::kMotorCount> raw{};
                for (std::size_t i = 0; i < raw.size(); ++i) raw[i] = e.cmd.items[i];
                motors_->command(raw);  // the ESCs take it as it is: the FC mixed
                ++counters_.commandsApplied;
                got = true;
            }
        } else if (isMessage<AttitudeTarget>(t)) {
            AttitudeTarget a{};
            if (decode(t.payload, a) != Error::None) {
                ++d.counters.decodeErrors;
                return;
            }
            // The FC takes a target its law's check accepts; so does the row's reference.
            const Eigen::Vector3d v(a.roll, a.pitch, a.yaw);
            if (control::checkTarget<double>(v, cfg_.controller().pitchLimit) == control::TargetCheck::Accepted) {
                busView_.ref = v;
                ++d.counters.targets;
            }
        }
    }, tap);
    gotCommand_ = gotCommand_ || got;
    return got;
}

VehicleNode::VehicleNode(const SilConfig& cfg, hal::CanBus& bus, SensorOutput* sensor)
    : cfg_(validated(cfg)),
      bus_(bus),
      ownSensor_(sensor == nullptr && cfg.protocol == Protocol::Fsmc ? std::make_unique<CanSensorOutput>(bus) : nullptr),
      sensor_(sensor != nullptr ? sensor : ownSensor_.get()),
      plant_(plantParams(cfg)),
      noise_(cfg.seed, cfg.noiseDbw),
      cmdRx_(can::kMomentCommandId, 2),
      sensorNoise_(faultStreamSeed(cfg.faults.seed, kSensorNoiseStream), 1.0) {
    Vector6d x0;
    x0 << toVector(cfg.plant.initialAttitude), toVector(cfg.plant.initialRates);
    plant_.setState(x0);
    // Until the flight controller says otherwise (FC_TARGET), the target is the configured one.
    busView_.ref = toVector(cfg.controller().target);
    if (node::drivesMotors(cfg.fc)) {
        mixer_.emplace(control::makeMixer<float>(cfg.fc.mixer));
        motors_.emplace(MotorModelConfig{cfg.fc.mixer, cfg.motors.tau, cfg.motors.escTimeout});
        // In flight at t = 0: the motors hold the hover thrust.
        motors_->settle(mixer_->mix(math::Vec3<float>::Zero()).command);
    }
    if (cfg.protocol == Protocol::Dronecan) {
        dronecan_ = std::make_unique<DronecanVehicleIo>(bus, cfg);
        if (sensor == nullptr) sensor_ = dronecan_.get();
    }
}

void VehicleNode::publishSensors() {
    const Vector6d& x = plant_.state();
    Eigen::Vector3d euler = x.head<3>();
    Eigen::Vector3d rates = x.tail<3>();
    const FaultConfig& fc = cfg_.faults;
    const double dt = cfg_.dt();
    if (fc.sensorNoise.any() && (!fc.sensorNoise.window || tickInWindow(k_, dt, *fc.sensorNoise.window))) {
        // Six draws per sample, always in the order phi, theta, psi, P, Q, R.
        for (Eigen::Index i = 0; i < 3; ++i) euler(i) += fc.sensorNoise.attitudeRad * sensorNoise_.next();
        for (Eigen::Index i = 0; i < 3; ++i) rates(i) += fc.sensorNoise.ratesRadS * sensorNoise_.next();
        ++counters_.sensorNoisySamples;
    }
    const bool stuck = fc.sensorStuck && tickInWindow(k_, dt, *fc.sensorStuck);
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
    counters_.sendFailures += sensor_->publish(k_, euler, rates);
}

bool VehicleNode::poll() {
    if (dronecan_) return pollDronecan();
    hal::CanFrame f;
    bool got = false;
    while (bus_.receive(f) == hal::IoResult::Done) {
        switch (f.id) {
            case can::kMomentCommandId:
                if (!can::E2eReceiver::accept(cmdRx_.check(f))) {
                    ++counters_.commandsRejected;
                } else if (const auto raw = can::unpackMomentCommand(f)) {
                    for (std::size_t i = 0; i < 3; ++i) {
                        applied_(static_cast<Eigen::Index>(i)) = can::momentFromRaw(raw->moment[i]);
                    }
                    if (commandTap_) commandTap_(f);
                    ++counters_.commandsApplied;
                    got = true;
                }
                break;
            case can::kFcTargetId:
                if (const auto t = can::unpackFcTarget(f)) {
                    // Divided, not multiplied by the LSB: a decimal target reads back exactly (0.7, not 0.7000000000000001).
                    for (std::size_t i = 0; i < 3; ++i) {
                        busView_.ref(static_cast<Eigen::Index>(i)) =
                            can::fromScaledInt16<double>(t->value[i], can::kTargetRawPerRad);
                    }
                    ++counters_.targetFrames;
                }
                break;
            case can::kTelemSId:
                if (const auto t = can::unpackTelemS(f)) {
                    busView_.s = can::physicalOf<double>(*t, can::kSlidingLsb);
                    ++counters_.telemetryFrames;
                }
                break;
            case can::kTelemEtaId:
                if (const auto t = can::unpackTelemEta(f)) {
                    busView_.eta = can::physicalOf<double>(*t, can::kEtaLsb);
                    ++counters_.telemetryFrames;
                }
                break;
            case can::kTelemSdotId:
                if (const auto t = can::unpackTelemSdot(f)) {
                    busView_.sdot = can::physicalOf<double>(*t, can::kSdotLsb);
                    ++counters_.telemetryFrames;
                }
                break;
            default: ++counters_.otherFrames; break;
        }
    }
    gotCommand_ = gotCommand_ || got;
    return got;
}

void VehicleNode::setFcView(const FcView& view) noexcept { directView_ = view; }

void VehicleNode::step() {
    if (!gotCommand_) ++counters_.stepsWithoutCommand;
    const Eigen::Vector3d d = noise_.next();
    Eigen::Vector3d u = applied_;
    if (motors_) {
        // Native protocol: the vehicle mixes the MOMENT_CMD; DroneCAN: the ESCs took the FC's mix.
        if (gotCommand_ && !dronecan_) motors_->command(mixer_->mix(applied_.cast<float>()).command);
        motors_->step(cfg_.dt());
        u = motors_->meanMoments();
    }
    if (keepRows_) {
        const Vector6d& x = plant_.state();
        FcView v = busView_;
        v.cmd = applied_;  // what the bus carried: the vehicle never sees the unquantised command
        if (directView_) v = *directView_;
        TrajectoryRow row;
        row.t = time();
        row.euler = x.head<3>();
        row.rates = x.tail<3>();
        row.ref = v.ref;
        row.s = v.s;
        row.sdot = v.sdot;
        row.eta = v.eta;
        row.cmd = v.cmd;
        row.applied = u;
        row.d = d;
        if (rows_.capacity() == 0) rows_.reserve(static_cast<std::size_t>(tickCount(cfg_)));
        rows_.push_back(row);
    }
    directView_.reset();
    plant_.step(cfg_.dt(), cfg_.substeps, u, d);
    gotCommand_ = false;
    ++k_;
    ++counters_.steps;
}

}  // namespace fsmc::sim
