// Every parameter of a software-in-the-loop run, its defaults (the paper's scenario and the
// project's documented choices, docs/design-choices.md), and its JSON form.
#pragma once

#include "fsmc/sim/fault_injection.hpp"

#include <nlohmann/json_fwd.hpp>

#include <array>
#include <cstdint>
#include <optional>
#include <string>

namespace fsmc::sim {

using Triple = std::array<double, 3>;

struct FuzzyConfig {
    Triple sGain{4.0, 4.0, 4.0};        ///< S scaling into [-8, 8] [1/(rad/s)]
    Triple sdotGain{1.0, 1.0, 1.0};     ///< Sdot scaling into [-8, 8] [1/(rad/s^2)]
    std::array<double, 9> centres{};    ///< PH, PB, PM, PS, ZE, NS, NM, NB, NH [rad/s^2]
    std::string conjunction = "product";  ///< "product" | "min"
};

struct SilConfig {
    // Timing
    double dt = 0.001;        ///< control period [s] (1 kHz)
    int substeps = 1;         ///< RK4 steps per control period (1 is converged: docs/design-choices.md)
    double duration = 10.0;   ///< simulated time [s]
    // Controller (nominal model and gains)
    std::string controller = "fsmc";  ///< "fsmc" | "smc"
    std::string numeric = "float";    ///< scalar of the control arithmetic: "float" | "q16"
    Triple inertia{0.0144, 0.0254, 0.0312};  ///< nominal Jx, Jy, Jz the law cancels [kg m^2]
    Triple lambda{5.0, 5.0, 5.0};            ///< sliding-surface slopes [1/s]
    Triple epsilon{0.5, 0.5, 0.5};           ///< reaching margins [rad/s^2]
    double delta = 0.1;                      ///< tanh boundary layer [rad/s]
    std::string switching = "tanh";          ///< "tanh" | "sign"
    Triple etaConst{0.05, 0.05, 0.05};       ///< constant bound of the comparison SMC [rad/s^2]
    FuzzyConfig fuzzy{};
    double sdotFilterTau = 0.02;             ///< low-pass time constant on Sdot [s]
    double pitchLimit = 1.3962634015954636;  ///< |theta| limit in the law, 80 deg [rad]
    // Plant (the "real" vehicle; may differ from the nominal model)
    Triple plantInertia{0.0144, 0.0254, 0.0312};  ///< [kg m^2]
    double plantJxz = 0.0;                        ///< [kg m^2]
    Triple initialAttitude{0.0, 0.0, 0.0};        ///< [rad]
    Triple initialRates{0.0, 0.0, 0.0};           ///< [rad/s]
    // Scenario
    Triple target{0.3, 0.7, 1.2};           ///< constant target attitude [rad]
    std::optional<double> noiseDbw = 1.0;   ///< disturbance power [dBW]; nullopt = off
    std::uint64_t seed = 1;                 ///< disturbance seed
    // Transport
    std::string transport = "hal";  ///< "hal": sensor through the host HAL, commands as frames;
                                    ///< "can": sensors, commands and telemetry all as CAN frames
    double telemetryHz = 100.0;     ///< TELEM_* rate of the flight controller [Hz]; 0 = off
    // Fail-safes of the flight controller
    /// Actuator limits |l|, |m|, |n| [N m], (0, 3.2767]; the default is the MOMENT_CMD frame's range
    /// (can::kMomentFrameHi, not included here to keep this header free of Eigen).
    Triple momentLimit{3.2767, 3.2767, 3.2767};
    int sensorTimeoutTicks = 3;     ///< a sample older than this many ticks is not used (zero moments)
    FaultConfig faults{};           ///< fault injection (transport "can" only)
};

/// The project's default configuration: the paper's Section 4 scenario.
[[nodiscard]] SilConfig defaultConfig();

/// Every parameter, with the key names of docs/sil.md.
[[nodiscard]] nlohmann::json toJson(const SilConfig& c);

/// Parameters from JSON, on top of `base`: keys present override, keys absent keep base's value.
/// Throws std::invalid_argument with one clear sentence on an unknown key, a wrong type or an
/// out-of-range value.
[[nodiscard]] SilConfig fromJson(const nlohmann::json& j, const SilConfig& base = defaultConfig());

/// Throws std::invalid_argument when a parameter is outside its documented range.
void validate(const SilConfig& c);

/// Number of control ticks of a run: round(duration / dt).
[[nodiscard]] std::int64_t tickCount(const SilConfig& c);

}  // namespace fsmc::sim
