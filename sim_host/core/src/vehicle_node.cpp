#include "fsmc/sim/vehicle_node.hpp"

#include "fsmc/sim/protocol_profile.hpp"

#include <cmath>
#include <type_traits>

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

/// The vehicle's side of `bus` in the protocol of `cfg`.
/// `bus2`: the second bus of a redundant pair (a profile whose VehicleIo takes one), else null.
std::unique_ptr<VehicleIo> makeVehicleIo(hal::CanBus& bus, hal::CanBus* bus2, const SilConfig& cfg) {
    return withProfile(cfg.protocol, [&]<class Profile>(Profile) -> std::unique_ptr<VehicleIo> {
        using Io = typename Profile::VehicleIo;
        if constexpr (std::is_constructible_v<Io, hal::CanBus&, hal::CanBus*, const SilConfig&>) {
            return std::make_unique<Io>(bus, bus2, cfg);
        } else {
            return std::make_unique<Io>(bus, cfg);
        }
    });
}

}  // namespace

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

unsigned HalSensorOutput::publishImu(std::int64_t /*k*/, const hal::ImuSample& s) {
    hal::ImuSample out = s;
    out.stampUs = clock_.nowMicros();
    imu_.publishImu(out);
    return 0;
}

unsigned HalSensorOutput::publishMag(std::int64_t /*k*/, const hal::MagSample& s) {
    hal::MagSample out = s;
    out.stampUs = clock_.nowMicros();
    imu_.publishMag(out);
    return 0;
}

VehicleNode::~VehicleNode() = default;

VehicleNode::VehicleNode(const SilConfig& cfg, hal::CanBus& bus, SensorOutput* sensor, hal::CanBus* bus2)
    : cfg_(validated(cfg)),
      io_(makeVehicleIo(bus, bus2, cfg_)),
      sensor_(sensor != nullptr ? sensor : io_.get()),
      plant_(plantParams(cfg)),
      noise_(cfg.seed, cfg.noiseDbw),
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
    if (cfg.fc.sensors == node::SensorSource::Imu) {
        // The rotors' hover speed (f = c_T w^2 at m g / 4) and spins for the vibration.
        const control::MixerConfig& m = cfg.fc.mixer;
        double hover = 0.0;
        std::array<int, 4> spins{1, -1, 1, -1};
        if (motors_) {
            hover = std::sqrt(m.mass * m.gravity / 4.0 / m.thrustCoefficient);
            const auto layout = control::motorLayout(m);
            for (std::size_t i = 0; i < spins.size(); ++i) spins[i] = layout[i].spin;
        }
        sensors_.emplace(cfg.imu, cfg.mag, cfg.dt(), cfg.seed, hover, spins);
    }
}

void VehicleNode::publishSensors() {
    if (sensors_) {
        publishRaw();
        return;
    }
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

void VehicleNode::publishRaw() {
    const Vector6d& x = plant_.state();
    const Eigen::Vector3d euler = x.head<3>();
    std::array<double, 4> speeds{};
    if (motors_) {
        for (std::size_t i = 0; i < speeds.size(); ++i) speeds[i] = motors_->rotorSpeed(i);
    }
    hal::ImuSample imu = sensors_->imu(euler, x.tail<3>(), motors_ ? &speeds : nullptr);
    std::optional<hal::MagSample> mag = sensors_->mag(k_, euler);
    const std::uint64_t stamp = static_cast<std::uint64_t>(std::llround(time() * 1e6));
    imu.stampUs = stamp;
    if (mag) mag->stampUs = stamp;
    const FaultConfig& fc = cfg_.faults;
    const double dt = cfg_.dt();
    if (fc.sensorNoise.any() && (!fc.sensorNoise.window || tickInWindow(k_, dt, *fc.sensorNoise.window))) {
        // Six draws per sample, as with sensors state: the attitude's three (a tilt error of σ rad
        // moves the specific force by g σ: on the accelerometer), then the rates' (on the gyro).
        for (std::size_t i = 0; i < 3; ++i) {
            imu.accel[i] += static_cast<float>(kStandardGravity * fc.sensorNoise.attitudeRad * sensorNoise_.next());
        }
        for (std::size_t i = 0; i < 3; ++i) imu.gyro[i] += static_cast<float>(fc.sensorNoise.ratesRadS * sensorNoise_.next());
        ++counters_.sensorNoisySamples;
    }
    const bool stuck = fc.sensorStuck && tickInWindow(k_, dt, *fc.sensorStuck);
    if (!stuck || !haveLastImu_) {
        lastImu_ = imu;
        haveLastImu_ = true;
        if (mag) lastMag_ = mag;
    }
    if (stuck) {
        imu.gyro = lastImu_.gyro;
        imu.accel = lastImu_.accel;
        if (mag && lastMag_) mag->field = lastMag_->field;
        ++counters_.sensorStuckSamples;
    }
    if (mag) {
        counters_.sendFailures += sensor_->publishMag(k_, *mag);
        ++counters_.magSamples;
    }
    counters_.sendFailures += sensor_->publishImu(k_, imu);
    ++counters_.imuSamples;
}

void VehicleNode::setEstimate(const node::EstimateReport& e) noexcept {
    if (e.valid) estimate_ = e;
}

bool VehicleNode::poll() {
    VehicleInbox in{applied_, busView_, counters_, motors_ ? &*motors_ : nullptr};
    const bool got = io_->poll(k_, in);
    gotCommand_ = gotCommand_ || got;
    return got;
}

void VehicleNode::setFcView(const FcView& view) noexcept { directView_ = view; }

void VehicleNode::step() {
    if (!gotCommand_) ++counters_.stepsWithoutCommand;
    const Eigen::Vector3d d = noise_.next();
    Eigen::Vector3d u = applied_;
    if (motors_) {
        // A protocol that carries moments (fsmc's MOMENT_CMD): the vehicle mixes them; one whose
        // flight controller mixes (DroneCAN's esc.RawCommand): the ESCs took the FC's mix.
        if (gotCommand_ && io_->vehicleMixes()) motors_->command(mixer_->mix(applied_.cast<float>()).command);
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
        if (estimate_) {
            row.estEuler = Eigen::Vector3d(estimate_->phi, estimate_->theta, estimate_->psi);
            row.estBias = Eigen::Vector3d(estimate_->bp, estimate_->bq, estimate_->br);
            row.hasEstimate = true;
        }
        if (sensors_) row.gyroBias = sensors_->gyroBias();
        if (const auto* esc = io_->escTelemetry()) {
            row.esc = *esc;
            row.hasEsc = true;
        }
        if (rows_.capacity() == 0) rows_.reserve(static_cast<std::size_t>(tickCount(cfg_)));
        rows_.push_back(row);
    }
    directView_.reset();
    estimate_.reset();
    plant_.step(cfg_.dt(), cfg_.substeps, u, d);
    gotCommand_ = false;
    ++k_;
    ++counters_.steps;
}

}  // namespace fsmc::sim
