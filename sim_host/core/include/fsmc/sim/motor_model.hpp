// The four motors of the simulated quadrotor as their ESCs drive them: each takes an
// esc.RawCommand value (0 .. 8191), turns it into a target thrust through the mixer's thrust curve
// (control::MixerConfig: t = (1 - e) c + e c^2, c = raw / 8191, f = t f_max), and reaches it as a
// first-order lag with time constant tau, discretised exactly per step:
//
//   f <- f + alpha (f_target - f),   alpha = 1 - exp(-dt / tau)   (tau = 0: alpha = 1, no lag)
//
// so the step response after any number of steps summing to t is 1 - exp(-t / tau); the mean
// thrust over the step, target + (f - target) alpha tau / dt, is what a plant holding its input
// over the step should see (meanMoments()). An ESC that
// has had no command for escTimeout seconds stops its motor (target 0) until the next command.
// The motors' body moments (Mx, My, Mz) and total thrust come from the same forward allocation
// matrix as the mixer's (control::allocationMatrix): those moments are the plant's input (l, m, n).
#pragma once

#include "fsmc/control/mixer.hpp"

#include <Eigen/Core>

#include <array>
#include <cstdint>

namespace fsmc::sim {

/// The motors' own dynamics (config.json `motors.*`).
struct MotorSettings {
    double tau = 0.02;        ///< thrust time constant [s] (a 10-inch propeller: 15-30 ms); 0: instantaneous
    double escTimeout = 0.1;  ///< an ESC stops its motor this long after its last command [s]; 0: never
    friend constexpr bool operator==(const MotorSettings&, const MotorSettings&) noexcept = default;
};

/// Everything the model is: the vehicle's geometry and thrust (the flight controller's mixer
/// configuration, `mixer.*`) and the motors' dynamics.
struct MotorModelConfig {
    control::MixerConfig mixer{};  ///< geometry, motor order, thrust curve, f_max
    double tau = 0.02;             ///< as MotorSettings::tau
    double escTimeout = 0.1;       ///< as MotorSettings::escTimeout
    friend constexpr bool operator==(const MotorModelConfig&, const MotorModelConfig&) noexcept = default;
};

class MotorModel {
public:
    /// Throws std::invalid_argument when the mixer configuration fails control::checkMixerConfig or
    /// tau / escTimeout are negative or not finite.
    explicit MotorModel(const MotorModelConfig& c);

    /// The ESCs receive one command each (raw esc.RawCommand values; below 0 counts as 0, above 8191
    /// as 8191). Their timeout clocks restart.
    void command(const std::array<std::int16_t, control::kMotorCount>& raw) noexcept;

    /// Advances the motors by dt [s] (dt >= 0): each ESC whose last command is escTimeout or more
    /// old at the start of the step targets 0; the thrust follows the target through the lag.
    void step(double dt) noexcept;

    /// Zero thrust, no command (every ESC as if timed out), clocks restarted.
    void reset() noexcept;

    /// The ESCs receive `raw` and the motors are already at its thrusts (a vehicle in flight at t = 0).
    void settle(const std::array<std::int16_t, control::kMotorCount>& raw) noexcept;

    /// The thrust a raw command asks for, after the curve and the limits [N].
    [[nodiscard]] double targetThrust(std::int16_t raw) const noexcept;

    /// The thrusts now (at the end of the last step) [N].
    [[nodiscard]] const std::array<double, control::kMotorCount>& thrust() const noexcept { return thrust_; }
    /// The mean thrusts over the last step [N] (the thrusts after settle() or reset()).
    [[nodiscard]] const std::array<double, control::kMotorCount>& meanThrust() const noexcept { return mean_; }
    /// The command each ESC currently acts on (0 after a timeout).
    [[nodiscard]] const std::array<std::int16_t, control::kMotorCount>& activeCommand() const noexcept { return active_; }
    /// Seconds since each ESC's last command.
    [[nodiscard]] const std::array<double, control::kMotorCount>& commandAge() const noexcept { return age_; }
    /// How many times an ESC stopped its motor for want of a command.
    [[nodiscard]] std::uint32_t timeouts() const noexcept { return timeouts_; }
    /// ... per ESC.
    [[nodiscard]] const std::array<std::uint32_t, control::kMotorCount>& escTimeouts() const noexcept { return escTimeouts_; }
    /// Rotor speed of motor i now [rad/s]: from its thrust, f = c_T w^2.
    [[nodiscard]] double rotorSpeed(std::size_t i) const noexcept;

    /// (Mx, My, Mz) [N m] of the current thrusts: rows 0..2 of B f.
    [[nodiscard]] Eigen::Vector3d moments() const noexcept;
    /// (Mx, My, Mz) [N m] of the mean thrusts over the last step: the plant's input for that step.
    [[nodiscard]] Eigen::Vector3d meanMoments() const noexcept;
    /// Sum of the thrusts [N].
    [[nodiscard]] double totalThrust() const noexcept;

    [[nodiscard]] const MotorModelConfig& config() const noexcept { return config_; }

private:
    MotorModelConfig config_;
    Eigen::Matrix4d allocation_;
    std::array<double, control::kMotorCount> thrust_{};
    std::array<double, control::kMotorCount> mean_{};
    std::array<std::int16_t, control::kMotorCount> commanded_{};
    std::array<std::int16_t, control::kMotorCount> active_{};
    std::array<double, control::kMotorCount> age_{};
    std::array<bool, control::kMotorCount> timedOut_{};
    std::uint32_t timeouts_ = 0;
    std::array<std::uint32_t, control::kMotorCount> escTimeouts_{};
};

/// What an ESC's telemetry (uavcan.equipment.esc.Status) reports, from the motor model and a
/// battery and thermal model (EscTelemetryModel).
struct EscReading {
    double rpm = 0.0;           ///< rotor speed [1/min]
    double voltage = 0.0;       ///< the battery's terminal voltage [V]
    double current = 0.0;       ///< this ESC's input current [A]
    double temperature = 0.0;   ///< this ESC's temperature [K]
    double powerPct = 0.0;      ///< the command's share of full scale, 0 .. 100 [%]
    std::uint32_t errorCount = 0;  ///< times the ESC stopped its motor for want of a command
};

/// The figures of EscTelemetryModel (docs/dronecan.md, "The simulated nodes").
struct EscTelemetrySettings {
    double batteryVoltage = 14.8;     ///< open-circuit voltage [V]: a 4S LiPo at its nominal 3.7 V a cell
    double batteryResistance = 0.05;  ///< the pack's internal resistance [ohm]
    double efficiency = 0.7;          ///< shaft power / electrical power of motor and ESC
    double ambientK = 298.15;         ///< 25 degC [K]
    double thermalResistance = 2.0;   ///< steady rise per watt of loss [K/W]
    double thermalTau = 60.0;         ///< thermal time constant [s]
};

/// Battery and ESC temperatures around the four motors. Each motor's shaft power is
/// P = Q w = c_Q w^3 (w from its thrust), its electrical power P / efficiency; the battery's
/// terminal voltage V solves V = V0 - R I with I = (sum of the electrical powers) / V, i.e.
/// V = (V0 + sqrt(V0^2 - 4 R P_total)) / 2 (V0 / 2 when the pack cannot deliver the power); each
/// ESC's current is its electrical power / V. Each ESC's temperature rises first-order towards
/// ambient + thermalResistance * loss (loss = electrical - shaft power), discretised exactly:
/// T <- T + (T_ss - T)(1 - exp(-dt / tau)).
class EscTelemetryModel {
public:
    explicit EscTelemetryModel(const EscTelemetrySettings& s = {}) noexcept;
    /// Advance by dt [s] with the motors as they are now.
    void step(const MotorModel& motors, double dt) noexcept;
    /// ESC i as it would report now (after the last step).
    [[nodiscard]] EscReading reading(const MotorModel& motors, std::size_t i) const noexcept;
    [[nodiscard]] const EscTelemetrySettings& settings() const noexcept { return s_; }

private:
    void electrical(const MotorModel& motors, std::array<double, control::kMotorCount>& shaft,
                    std::array<double, control::kMotorCount>& elec, double& voltage) const noexcept;
    EscTelemetrySettings s_;
    std::array<double, control::kMotorCount> temperature_{};
};

}  // namespace fsmc::sim
