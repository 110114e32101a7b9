// The vehicle's raw sensors (sensors "imu"): a 3-axis gyro and accelerometer (one IMU, TDK
// ICM-42688-P class) and a 3-axis magnetometer (PNI RM3100 class), each error switchable and
// seeded, so a run stays reproducible. docs/sensors.md states every formula and figure.
//
// Per IMU sample (one per control tick: the output data rate is 1/dt, the FC ticks on it):
//   y = Q(sat((I + diag(scale) + M) x + b_k + sigma n_k)),   n_k ~ N(0, I),
//   sigma = noise_density * sqrt(ODR / 2)       (white noise of a one-sided density over the
//                                                sensor's bandwidth, the Nyquist band ODR / 2),
//   b_k = bias + sum_{j<k} bias_random_walk * sqrt(dt) n'_j   (variance grows as rw^2 t),
//   M = [[0, m_xy, m_xz], [m_xy, 0, m_yz], [m_xz, m_yz, 0]]   (cross-axis sensitivity),
//   sat: each axis clamped to [-range, range]; Q: rounded to the 16-bit step range / 32768 and
//   held in [-32768, 32767] steps;
//   the gyro's x the body rates (P, Q, R), the accelerometer's the specific force
//   f = R_bn^T (0, 0, -g) (+ the rotors' vibration): the plant holds its position, so the only
//   force besides gravity is the thrust that cancels it;
//   latency: the sample handed over at tick k is the one measured at tick k - latency_ticks.
// Per magnetometer sample (at mag.rate_hz, on the first tick at or after each 1/rate):
//   m = Q_mag(sat(S (R_bn^T m_n) + h + sigma_m n)),  m_n = B (cos I cos D, cos I sin D, sin I)
//   (NED; inclination I positive down, the northern hemisphere), S the soft-iron matrix, h the
//   hard-iron offset.
// Each random error draws from its own stream (seeded from the run's seed and the stream's
// number), so switching one error off leaves the others' draws unchanged.
#pragma once

#include "fsmc/hal/imu.hpp"
#include "fsmc/sim/noise.hpp"

#include <Eigen/Core>

#include <array>
#include <cstdint>
#include <deque>
#include <optional>

namespace fsmc::sim {

using SensorTriple = std::array<double, 3>;

/// Standard gravity [m/s^2] (the accelerometer's 1 g; the mixer's default gravity).
inline constexpr double kStandardGravity = 9.80665;

/// The errors of one 3-axis inertial sensor (a gyro or an accelerometer), in its unit u
/// (rad/s for the gyro, m/s^2 for the accelerometer).
struct InertialErrors {
    double noiseDensity = 0.0;         ///< white noise density [u/√Hz]; 0: none
    SensorTriple bias{};               ///< initial offset per axis [u]
    double biasRandomWalk = 0.0;       ///< bias random walk [u/√s] (per-sample step rw·√dt); 0: constant bias
    SensorTriple scale{};              ///< scale-factor error per axis [-] (0.005 = +0.5 %)
    SensorTriple misalignment{};       ///< cross-axis sensitivity m_xy, m_xz, m_yz [-] (0.01 = 1 %)
    double range = 0.0;                ///< full scale ±range [u]: saturation and the 16-bit step
    bool quantize = true;              ///< round to the 16-bit step range / 32768
    friend bool operator==(const InertialErrors&, const InertialErrors&) noexcept = default;
};

/// The IMU: TDK ICM-42688-P figures by default (datasheet DS-000347, section 3.1 "Gyroscope
/// specifications" and 3.2 "Accelerometer specifications"; docs/sensors.md).
struct ImuModelConfig {
    /// Master switch: false is the ideal IMU (truth exactly, no noise, bias, scale, range,
    /// quantisation or vibration), whatever the other keys say; latency still applies.
    bool errors = true;
    /// Gyro at FS ±2000 dps: rate noise spectral density 0.0028 dps/√Hz, zero-rate output
    /// tolerance ±0.5 dps (the initial bias here: 0.5, -0.3, 0.2 dps), sensitivity tolerance ±0.5 %,
    /// cross-axis sensitivity ±1.25 % (here 0.5 %); the random walk is not a datasheet figure
    /// (the part gives none): 1e-4 rad/s/√s, a consumer MEMS gyro's drift of a few °/h order.
    InertialErrors gyro{
        0.0028 * 0.017453292519943295,                                              // 4.887e-5 rad/s/√Hz
        {0.5 * 0.017453292519943295, -0.3 * 0.017453292519943295, 0.2 * 0.017453292519943295},  // rad/s
        1.0e-4,
        {0.005, -0.003, 0.002},
        {0.005, -0.004, 0.003},
        2000.0 * 0.017453292519943295,                                             // 34.907 rad/s
        true};
    /// Accelerometer at FS ±16 g: noise spectral density 70 µg/√Hz, zero-g offset ±20 mg (here
    /// 0.1, -0.1, 0.15 m/s^2), sensitivity tolerance ±0.5 %, cross-axis ±1 % (here 0.5 %); random
    /// walk 1e-4 m/s^2/√s (no datasheet figure; stated as such).
    InertialErrors accel{
        70.0e-6 * kStandardGravity,  // 6.865e-4 m/s^2/√Hz
        {0.1, -0.1, 0.15},
        1.0e-4,
        {0.004, -0.005, 0.003},
        {0.005, 0.003, -0.004},
        16.0 * kStandardGravity,      // 156.9 m/s^2
        true};
    /// Amplitude of each rotor's vibration on the accelerometer at the hover rotor speed [m/s^2]
    /// (actuators "motors" only; it scales with (ω/ω_hover)², the force of the propeller's
    /// imbalance m·e·ω²): a sinusoid at the rotor's rotation frequency, rotating in the body's x-y
    /// plane with the rotor's spin. 0.5 m/s^2: a balanced propeller on a stiff frame (an
    /// assumption; set it from a flight log's accelerometer spectrum); 0: none.
    double vibration = 0.5;
    int latencyTicks = 0;  ///< whole control ticks between the measurement and its delivery, 0 .. 100
    friend bool operator==(const ImuModelConfig&, const ImuModelConfig&) noexcept = default;
};

/// The magnetometer: PNI RM3100 class (datasheet "RM3100 Geomagnetic Sensor", characteristics
/// at cycle count 200: noise 15 nT, resolution 13 nT, range ±800 µT, about 150 Hz with three axes
/// in continuous mode) and the Earth's field where the vehicle flies.
struct MagModelConfig {
    double rateHz = 100.0;          ///< output data rate [Hz], at most 1/dt
    double field = 0.5;             ///< the Earth's field strength |m_n| [gauss] (0.5 G = 50 µT, mid-latitudes)
    double inclination = 1.0471975511965976;  ///< dip below the horizon [rad] (60°: central Europe's 64°, rounded)
    double declination = 0.0;       ///< magnetic north east of true north [rad]
    SensorTriple hardIron{};        ///< hard-iron offset [gauss] (0: calibrated)
    std::array<double, 9> softIron{1, 0, 0, 0, 1, 0, 0, 0, 1};  ///< soft-iron matrix S, row-major [-]
    double noise = 0.15e-3;         ///< white noise std per axis per sample [gauss] (15 nT = 0.15 mG)
    double range = 8.0;             ///< ±range per axis [gauss] (800 µT)
    double resolution = 0.13e-3;    ///< quantisation step [gauss] (13 nT); 0: none
    friend bool operator==(const MagModelConfig&, const MagModelConfig&) noexcept = default;
};

/// The random streams of the sensor models (seed: the run's `seed`, as the disturbance's).
enum class SensorStream : std::uint64_t {
    GyroNoise = 16,
    GyroBiasWalk = 17,
    AccelNoise = 18,
    AccelBiasWalk = 19,
    MagNoise = 20,
    VibrationPhase = 21,
};

/// Seed of sensor stream `s` of a run with seed `seed` (the fault streams' rule, other numbers).
[[nodiscard]] std::uint64_t sensorStreamSeed(std::uint64_t seed, SensorStream s) noexcept;

/// The magnetic field at the vehicle in NED [gauss]: B (cos I cos D, cos I sin D, sin I).
[[nodiscard]] Eigen::Vector3d earthField(const MagModelConfig& c) noexcept;

/// R_bn (body to NED) of the ZYX Euler angles (phi, theta, psi) [rad].
[[nodiscard]] Eigen::Matrix3d bodyToNed(const Eigen::Vector3d& euler) noexcept;

/// Per-sample white-noise standard deviation of a density [u/√Hz] at output data rate `odrHz`:
/// density · sqrt(odrHz / 2).
[[nodiscard]] double whiteNoiseSigma(double density, double odrHz) noexcept;

/// One 3-axis inertial sensor: scale and misalignment, bias with its random walk, white noise,
/// saturation and 16-bit quantisation, one sample per period dt.
class InertialSensorModel {
public:
    /// `errors` false: the ideal sensor (measure() returns the truth).
    InertialSensorModel(const InertialErrors& e, bool errors, double dt, std::uint64_t noiseSeed,
                        std::uint64_t walkSeed) noexcept;
    /// The sample of the true value `x` [u]; advances the bias's random walk by one period.
    [[nodiscard]] Eigen::Vector3d measure(const Eigen::Vector3d& x) noexcept;
    /// The bias in force for the next sample [u].
    [[nodiscard]] const Eigen::Vector3d& bias() const noexcept { return bias_; }
    [[nodiscard]] double noiseSigma() const noexcept { return sigma_; }
    /// The quantisation step [u] (range / 32768), 0 when not quantised.
    [[nodiscard]] double step() const noexcept { return step_; }
    /// (I + diag(scale) + M).
    [[nodiscard]] const Eigen::Matrix3d& gain() const noexcept { return gain_; }

private:
    bool errors_;
    Eigen::Matrix3d gain_ = Eigen::Matrix3d::Identity();
    Eigen::Vector3d bias_ = Eigen::Vector3d::Zero();
    double sigma_ = 0.0, walkStep_ = 0.0, range_ = 0.0, step_ = 0.0;
    GaussianNoise noise_, walk_;
};

/// The rotors' vibration on the accelerometer: per rotor i, a·(ω_i/ω_h)² (cos φ_i, spin_i sin φ_i, 0),
/// φ_i advancing by ω_i dt each tick from a seeded random start.
class VibrationModel {
public:
    /// amplitude [m/s^2] at the hover speed `hoverSpeed` [rad/s]; spins ±1 per rotor.
    VibrationModel(double amplitude, double hoverSpeed, const std::array<int, 4>& spins, std::uint64_t seed) noexcept;
    /// This tick's vibration [m/s^2] for the rotor speeds [rad/s]; then the phases advance by dt.
    [[nodiscard]] Eigen::Vector3d next(const std::array<double, 4>& speeds, double dt) noexcept;

private:
    double amplitude_, hoverSpeed_;
    std::array<int, 4> spins_;
    std::array<double, 4> phase_{};
};

/// The vehicle's sensors: the IMU (gyro, accelerometer, vibration, latency) and the magnetometer.
class SensorModels {
public:
    /// dt: the control period (the IMU's sample period) [s]; seed: the run's seed; hoverSpeed and
    /// spins: the rotors' (for the vibration; hoverSpeed 0: no vibration). Does not validate.
    SensorModels(const ImuModelConfig& imu, const MagModelConfig& mag, double dt, std::uint64_t seed,
                 double hoverSpeed = 0.0, const std::array<int, 4>& spins = {1, -1, 1, -1}) noexcept;

    /// The IMU sample handed over at this tick (the one measured latency_ticks ago; the first
    /// ticks repeat the first measurement) from the truth now: Euler angles [rad], body rates
    /// [rad/s], rotor speeds [rad/s] (null: no rotors). stampUs is the caller's.
    [[nodiscard]] hal::ImuSample imu(const Eigen::Vector3d& euler, const Eigen::Vector3d& rates,
                                     const std::array<double, 4>* rotorSpeeds) noexcept;
    /// The magnetometer's sample at tick k (null when the magnetometer has none at this tick).
    [[nodiscard]] std::optional<hal::MagSample> mag(std::int64_t k, const Eigen::Vector3d& euler) noexcept;
    /// True when the magnetometer samples at tick k (k = 0, then the first tick of each 1/rate).
    [[nodiscard]] bool magDue(std::int64_t k) const noexcept;

    /// The gyro's and the accelerometer's bias in force now [rad/s], [m/s^2] (the truth an
    /// estimator's bias estimate is held against).
    [[nodiscard]] const Eigen::Vector3d& gyroBias() const noexcept { return gyro_.bias(); }
    [[nodiscard]] const Eigen::Vector3d& accelBias() const noexcept { return accel_.bias(); }
    [[nodiscard]] const InertialSensorModel& gyroModel() const noexcept { return gyro_; }
    [[nodiscard]] const InertialSensorModel& accelModel() const noexcept { return accel_; }

private:
    ImuModelConfig imuCfg_;
    MagModelConfig magCfg_;
    double dt_;
    InertialSensorModel gyro_, accel_;
    std::optional<VibrationModel> vibration_;
    GaussianNoise magNoise_;
    Eigen::Matrix3d softIron_;
    Eigen::Vector3d hardIron_, fieldNed_;
    std::deque<hal::ImuSample> pipeline_;  ///< the measured samples not handed over yet (latency)
};

}  // namespace fsmc::sim
