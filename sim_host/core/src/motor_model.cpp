#include "fsmc/sim/motor_model.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

namespace fsmc::sim {

namespace {

const char* mixerCheckText(control::MixerCheck c) {
    switch (c) {
        case control::MixerCheck::Ok: return "ok";
        case control::MixerCheck::ArmLength: return "the arm length must be in (0, 10] m";
        case control::MixerCheck::Coefficients: return "c_T and c_Q must be > 0 with c_Q / c_T in (0, 1] m";
        case control::MixerCheck::MaxThrust: return "the maximum thrust must be in (0, 1000] N";
        case control::MixerCheck::Mass: return "mass and gravity must be > 0";
        case control::MixerCheck::HoverAboveMax: return "m g exceeds four times the maximum thrust";
        case control::MixerCheck::Expo: return "the thrust expo must be in [0, 1]";
        case control::MixerCheck::OrderNotForFrame: return "the motor order has no numbering for this geometry";
    }
    return "invalid";
}

}  // namespace

MotorModel::MotorModel(const MotorModelConfig& c) : config_(c), allocation_(control::allocationMatrix(c.mixer)) {
    const control::MixerCheck check = control::checkMixerConfig(c.mixer);
    if (check != control::MixerCheck::Ok) {
        throw std::invalid_argument(std::string("motor model: ") + mixerCheckText(check));
    }
    if (!(std::isfinite(c.tau) && c.tau >= 0.0)) throw std::invalid_argument("motor model: tau must be >= 0 s");
    if (!(std::isfinite(c.escTimeout) && c.escTimeout >= 0.0)) {
        throw std::invalid_argument("motor model: the ESC timeout must be >= 0 s");
    }
    reset();
}

void MotorModel::reset() noexcept {
    thrust_.fill(0.0);
    mean_.fill(0.0);
    commanded_.fill(0);
    active_.fill(0);
    age_.fill(0.0);
    timedOut_.fill(true);
    escTimeouts_.fill(0);
}

void MotorModel::command(const std::array<std::int16_t, control::kMotorCount>& raw) noexcept {
    for (std::size_t i = 0; i < control::kMotorCount; ++i) {
        const std::int16_t r = raw[i] < 0 ? std::int16_t{0} : (raw[i] > control::kEscRawMax ? control::kEscRawMax : raw[i]);
        commanded_[i] = r;
        active_[i] = r;
        age_[i] = 0.0;
        timedOut_[i] = false;
    }
}

void MotorModel::settle(const std::array<std::int16_t, control::kMotorCount>& raw) noexcept {
    command(raw);
    for (std::size_t i = 0; i < control::kMotorCount; ++i) thrust_[i] = mean_[i] = targetThrust(active_[i]);
}

double MotorModel::targetThrust(std::int16_t raw) const noexcept {
    const double c = static_cast<double>(raw) / static_cast<double>(control::kEscRawMax);
    const double f = control::normalisedThrust(c, config_.mixer.thrustExpo) * config_.mixer.maxThrust;
    return std::clamp(f, 0.0, config_.mixer.maxThrust);
}

void MotorModel::step(double dt) noexcept {
    if (!(dt > 0.0)) return;
    const double alpha = config_.tau > 0.0 ? -std::expm1(-dt / config_.tau) : 1.0;
    const double meanGain = config_.tau > 0.0 ? alpha * config_.tau / dt : 0.0;  // mean of e^(-s/tau) over the step
    for (std::size_t i = 0; i < control::kMotorCount; ++i) {
        if (!timedOut_[i] && config_.escTimeout > 0.0 && age_[i] >= config_.escTimeout) {
            timedOut_[i] = true;
            active_[i] = 0;
            ++timeouts_;
            ++escTimeouts_[i];
        }
        const double target = timedOut_[i] ? 0.0 : targetThrust(active_[i]);
        mean_[i] = std::clamp(target + meanGain * (thrust_[i] - target), 0.0, config_.mixer.maxThrust);
        thrust_[i] += alpha * (target - thrust_[i]);
        thrust_[i] = std::clamp(thrust_[i], 0.0, config_.mixer.maxThrust);
        age_[i] += dt;
    }
}

Eigen::Vector3d MotorModel::moments() const noexcept {
    const Eigen::Vector4d f(thrust_[0], thrust_[1], thrust_[2], thrust_[3]);
    return (allocation_ * f).head<3>();
}

Eigen::Vector3d MotorModel::meanMoments() const noexcept {
    const Eigen::Vector4d f(mean_[0], mean_[1], mean_[2], mean_[3]);
    return (allocation_ * f).head<3>();
}

double MotorModel::rotorSpeed(std::size_t i) const noexcept {
    return std::sqrt(std::max(thrust_[i], 0.0) / config_.mixer.thrustCoefficient);
}

EscTelemetryModel::EscTelemetryModel(const EscTelemetrySettings& s) noexcept : s_(s) { temperature_.fill(s.ambientK); }

void EscTelemetryModel::electrical(const MotorModel& motors, std::array<double, control::kMotorCount>& shaft,
                                   std::array<double, control::kMotorCount>& elec, double& voltage) const noexcept {
    const double cq = motors.config().mixer.torqueCoefficient;
    double total = 0.0;
    for (std::size_t i = 0; i < control::kMotorCount; ++i) {
        const double w = motors.rotorSpeed(i);
        shaft[i] = cq * w * w * w;
        elec[i] = shaft[i] / s_.efficiency;
        total += elec[i];
    }
    const double v0 = s_.batteryVoltage;
    const double disc = v0 * v0 - 4.0 * s_.batteryResistance * total;
    voltage = disc > 0.0 ? 0.5 * (v0 + std::sqrt(disc)) : 0.5 * v0;
}

void EscTelemetryModel::step(const MotorModel& motors, double dt) noexcept {
    if (!(dt > 0.0)) return;
    std::array<double, control::kMotorCount> shaft{}, elec{};
    double v = 0.0;
    electrical(motors, shaft, elec, v);
    const double alpha = s_.thermalTau > 0.0 ? -std::expm1(-dt / s_.thermalTau) : 1.0;
    for (std::size_t i = 0; i < control::kMotorCount; ++i) {
        const double steady = s_.ambientK + s_.thermalResistance * (elec[i] - shaft[i]);
        temperature_[i] += alpha * (steady - temperature_[i]);
    }
}

EscReading EscTelemetryModel::reading(const MotorModel& motors, std::size_t i) const noexcept {
    std::array<double, control::kMotorCount> shaft{}, elec{};
    double v = 0.0;
    electrical(motors, shaft, elec, v);
    EscReading r;
    r.rpm = motors.rotorSpeed(i) * 60.0 / (2.0 * std::numbers::pi);
    r.voltage = v;
    r.current = elec[i] / v;
    r.temperature = temperature_[i];
    r.powerPct = 100.0 * static_cast<double>(motors.activeCommand()[i]) / static_cast<double>(control::kEscRawMax);
    r.errorCount = motors.escTimeouts()[i];
    return r;
}

double MotorModel::totalThrust() const noexcept {
    return thrust_[0] + thrust_[1] + thrust_[2] + thrust_[3];
}

}  // namespace fsmc::sim
