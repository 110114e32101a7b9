#include "fsmc/sim/sensor_models.hpp"

#include "fsmc/sim/fault_injection.hpp"

#include <algorithm>
#include <cmath>

namespace fsmc::sim {

namespace {

constexpr double kTwoPi = 6.283185307179586;
constexpr double kSteps16 = 32768.0;  ///< a signed 16-bit output: ±range is ±32768 steps

Eigen::Vector3d toVec(const SensorTriple& a) { return {a[0], a[1], a[2]}; }

/// Clamp to ±range (0: no range) and round to `step` (0: none), held within the 16-bit codes.
double saturateQuantize(double v, double range, double step) noexcept {
    if (range > 0.0) v = std::clamp(v, -range, range);
    if (step > 0.0) {
        const double code = std::clamp(std::nearbyint(v / step), -kSteps16, kSteps16 - 1.0);
        v = code * step;
    }
    return v;
}

}  // namespace

std::uint64_t sensorStreamSeed(std::uint64_t seed, SensorStream s) noexcept {
    return faultStreamSeed(seed, static_cast<std::uint64_t>(s));
}

Eigen::Vector3d earthField(const MagModelConfig& c) noexcept {
    const double ci = std::cos(c.inclination);
    return c.field * Eigen::Vector3d(ci * std::cos(c.declination), ci * std::sin(c.declination), std::sin(c.inclination));
}

Eigen::Matrix3d bodyToNed(const Eigen::Vector3d& e) noexcept {
    const double cf = std::cos(e(0)), sf = std::sin(e(0));
    const double ct = std::cos(e(1)), st = std::sin(e(1));
    const double cp = std::cos(e(2)), sp = std::sin(e(2));
    Eigen::Matrix3d r;
    r << ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp,  //
        ct * sp, sf * st * sp + cf * cp, cf * st * sp - sf * cp,   //
        -st, sf * ct, cf * ct;
    return r;
}

double whiteNoiseSigma(double density, double odrHz) noexcept { return density * std::sqrt(odrHz / 2.0); }

InertialSensorModel::InertialSensorModel(const InertialErrors& e, bool errors, double dt, std::uint64_t noiseSeed,
                                         std::uint64_t walkSeed) noexcept
    : errors_(errors), noise_(noiseSeed, 1.0), walk_(walkSeed, 1.0) {
    if (!errors_) return;
    const auto& m = e.misalignment;
    gain_ << 1.0 + e.scale[0], m[0], m[1],  //
        m[0], 1.0 + e.scale[1], m[2],        //
        m[1], m[2], 1.0 + e.scale[2];
    bias_ = toVec(e.bias);
    sigma_ = whiteNoiseSigma(e.noiseDensity, 1.0 / dt);
    walkStep_ = e.biasRandomWalk * std::sqrt(dt);
    range_ = e.range;
    step_ = e.quantize && e.range > 0.0 ? e.range / kSteps16 : 0.0;
}

Eigen::Vector3d InertialSensorModel::measure(const Eigen::Vector3d& x) noexcept {
    if (!errors_) return x;
    Eigen::Vector3d y = gain_ * x + bias_;
    // Three draws per sample from each stream, x, y, z; a zero density or walk still draws, so
    // the streams stay aligned with the tick whatever is switched off.
    for (Eigen::Index i = 0; i < 3; ++i) y(i) += sigma_ * noise_.next();
    for (Eigen::Index i = 0; i < 3; ++i) y(i) = saturateQuantize(y(i), range_, step_);
    for (Eigen::Index i = 0; i < 3; ++i) bias_(i) += walkStep_ * walk_.next();
    return y;
}

VibrationModel::VibrationModel(double amplitude, double hoverSpeed, const std::array<int, 4>& spins,
                               std::uint64_t seed) noexcept
    : amplitude_(amplitude), hoverSpeed_(hoverSpeed), spins_(spins) {
    Xoshiro256ss rng(seed);
    for (double& p : phase_) p = kTwoPi * rng.uniform01();
}

Eigen::Vector3d VibrationModel::next(const std::array<double, 4>& speeds, double dt) noexcept {
    Eigen::Vector3d a = Eigen::Vector3d::Zero();
    for (std::size_t i = 0; i < speeds.size(); ++i) {
        const double ratio = speeds[i] / hoverSpeed_;
        const double amp = amplitude_ * ratio * ratio;
        a(0) += amp * std::cos(phase_[i]);
        a(1) += amp * static_cast<double>(spins_[i]) * std::sin(phase_[i]);
        phase_[i] = std::fmod(phase_[i] + speeds[i] * dt, kTwoPi);
    }
    return a;
}

SensorModels::SensorModels(const ImuModelConfig& imu, const MagModelConfig& mag, double dt, std::uint64_t seed,
                           double hoverSpeed, const std::array<int, 4>& spins) noexcept
    : imuCfg_(imu),
      magCfg_(mag),
      dt_(dt),
      gyro_(imu.gyro, imu.errors, dt, sensorStreamSeed(seed, SensorStream::GyroNoise),
            sensorStreamSeed(seed, SensorStream::GyroBiasWalk)),
      accel_(imu.accel, imu.errors, dt, sensorStreamSeed(seed, SensorStream::AccelNoise),
             sensorStreamSeed(seed, SensorStream::AccelBiasWalk)),
      magNoise_(sensorStreamSeed(seed, SensorStream::MagNoise), imu.errors ? mag.noise : 0.0),
      fieldNed_(earthField(mag)) {
    if (imu.errors && imu.vibration > 0.0 && hoverSpeed > 0.0) {
        vibration_.emplace(imu.vibration, hoverSpeed, spins, sensorStreamSeed(seed, SensorStream::VibrationPhase));
    }
    if (imu.errors) {
        softIron_ = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(mag.softIron.data());
        hardIron_ = toVec(mag.hardIron);
    } else {
        softIron_.setIdentity();
        hardIron_.setZero();
    }
}

hal::ImuSample SensorModels::imu(const Eigen::Vector3d& euler, const Eigen::Vector3d& rates,
                                 const std::array<double, 4>* rotorSpeeds) noexcept {
    Eigen::Vector3d f = bodyToNed(euler).transpose() * Eigen::Vector3d(0.0, 0.0, -kStandardGravity);
    if (vibration_ && rotorSpeeds != nullptr) f += vibration_->next(*rotorSpeeds, dt_);
    const Eigen::Vector3d g = gyro_.measure(rates);
    const Eigen::Vector3d a = accel_.measure(f);
    hal::ImuSample s;
    for (Eigen::Index i = 0; i < 3; ++i) {
        s.gyro[static_cast<std::size_t>(i)] = static_cast<float>(g(i));
        s.accel[static_cast<std::size_t>(i)] = static_cast<float>(a(i));
    }
    pipeline_.push_back(s);
    while (pipeline_.size() > static_cast<std::size_t>(imuCfg_.latencyTicks) + 1) pipeline_.pop_front();
    return pipeline_.front();
}

bool SensorModels::magDue(std::int64_t k) const noexcept {
    if (k <= 0) return true;
    // The first tick at or after each multiple of 1/rate: floor(t_k * rate) > floor(t_{k-1} * rate).
    const double r = magCfg_.rateHz * dt_;
    return std::floor(static_cast<double>(k) * r + 1e-9) > std::floor(static_cast<double>(k - 1) * r + 1e-9);
}

std::optional<hal::MagSample> SensorModels::mag(std::int64_t k, const Eigen::Vector3d& euler) noexcept {
    if (!magDue(k)) return std::nullopt;
    const Eigen::Vector3d body = bodyToNed(euler).transpose() * fieldNed_;
    Eigen::Vector3d m = softIron_ * body + hardIron_;
    hal::MagSample s;
    for (Eigen::Index i = 0; i < 3; ++i) {
        double v = m(i) + magNoise_.next();  // three draws per sample (zero std with the errors off)
        if (imuCfg_.errors) v = saturateQuantize(v, magCfg_.range, 0.0);
        if (imuCfg_.errors && magCfg_.resolution > 0.0) v = std::nearbyint(v / magCfg_.resolution) * magCfg_.resolution;
        s.field[static_cast<std::size_t>(i)] = static_cast<float>(v);
    }
    return s;
}

}  // namespace fsmc::sim
