// The flight controller's tunable values as parameters: one table, by name and by index, over an
// FcConfig, each with its unit, its default (the paper's, FcConfig{}), and its range. The range
// constants are the ones config.json's field table checks the same keys with
// (sim_host/core/src/sil_config.cpp uses range::k*), so a value refused in a file is refused on
// the bus. DroneCAN's param.GetSet serves this table (dronecan_fc_node.hpp); the names are what a
// ground station shows ("fsmc.lambda_x"; at most 92 characters).
#pragma once

#include "fsmc/can/protocol.hpp"
#include "fsmc/node/fc_config.hpp"

#include <array>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>
#include <string_view>

namespace fsmc::node {

/// An interval a value must lie in; an infinite end is unbounded. NaN is never inside.
struct ParamRange {
    double lo = -std::numeric_limits<double>::infinity();
    double hi = std::numeric_limits<double>::infinity();
    bool loOpen = false;
    bool hiOpen = false;
    bool integer = false;  ///< whole numbers only

    [[nodiscard]] constexpr bool contains(double v) const noexcept {
        if (!(v == v) || v == std::numeric_limits<double>::infinity() ||
            v == -std::numeric_limits<double>::infinity()) {
            return false;
        }
        if (loOpen ? !(v > lo) : !(v >= lo)) return false;
        if (hiOpen ? !(v < hi) : !(v <= hi)) return false;
        if (integer && static_cast<double>(static_cast<std::int64_t>(v)) != v) return false;
        return true;
    }
};

/// The ranges of the tunable keys, shared with config.json's field table.
namespace range {
inline constexpr double kInf = std::numeric_limits<double>::infinity();
inline constexpr ParamRange kPositive{0.0, kInf, true, false};
inline constexpr ParamRange kNonNegative{0.0, kInf, false, false};
inline constexpr ParamRange kAny{};
inline constexpr ParamRange kLambda = kPositive;          ///< [1/s]
inline constexpr ParamRange kEpsilon = kPositive;         ///< [rad/s^2]
inline constexpr ParamRange kDelta = kPositive;           ///< [rad/s]
inline constexpr ParamRange kEtaConst = kNonNegative;     ///< [rad/s^2]
inline constexpr ParamRange kFuzzyGain = kPositive;       ///< S and Sdot gains
inline constexpr ParamRange kFuzzyCentre = kAny;          ///< [rad/s^2]
inline constexpr ParamRange kSdotFilterTau{0.0, 1.0};     ///< [s]
inline constexpr ParamRange kPidGain{0.0, 10000.0};       ///< the PID's gains and limits (fits Q16)
inline constexpr ParamRange kPidYawWeight{0.0, 1.0};      ///< MC_YAW_WEIGHT
inline constexpr ParamRange kPidRateLimit{0.0, 100.0, true, false};  ///< [rad/s]
inline constexpr ParamRange kPidDtermCutoff{0.0, 10000.0};           ///< [Hz]; 0: no filter
inline constexpr ParamRange kMomentLimit{0.0, can::kMomentFrameHi<double>, true, false};  ///< [N m]
inline constexpr ParamRange kSensorTimeoutTicks{0.0, 1000.0, false, false, true};        ///< [ticks]
// The mixer (control/mixer.hpp; checkMixerConfig() adds the cross rules: hover within 4 f_max,
// k_yaw = c_Q / c_T in (0, 1] m, Betaflight order only on quad X).
inline constexpr ParamRange kMixerGeometry{0.0, 1.0, false, false, true};  ///< 0 quad X, 1 quad +
inline constexpr ParamRange kMotorOrder{0.0, 2.0, false, false, true};     ///< 0 ArduPilot, 1 PX4, 2 Betaflight
inline constexpr ParamRange kArmLength{0.0, 10.0, true, false};            ///< [m]
inline constexpr ParamRange kRotorCoefficient = kPositive;                 ///< c_T [N/(rad/s)^2], c_Q [N m/(rad/s)^2]
inline constexpr ParamRange kMaxThrust{0.0, 1000.0, true, false};          ///< [N] per motor
inline constexpr ParamRange kMass = kPositive;                             ///< [kg]
inline constexpr ParamRange kThrustExpo{0.0, 1.0};                         ///< MOT_THST_EXPO
}  // namespace range

enum class ParamType : std::uint8_t { Real, Integer };

/// One parameter: where it lives in an FcConfig, its range and what it is.
struct ParamInfo {
    std::string_view name;
    ParamType type;
    ParamRange range;
    std::string_view unit;
    double (*get)(const FcConfig&) noexcept;
    void (*set)(FcConfig&, double) noexcept;
};

// EXPR is a member path (controller.lambda[0]), which cannot be parenthesised.
// NOLINTBEGIN(bugprone-macro-parentheses)
#define FSMC_PARAM_REAL(NAME, RANGE, UNIT, EXPR)                                          \
    ParamInfo {                                                                            \
        NAME, ParamType::Real, RANGE, UNIT, [](const FcConfig& c) noexcept { return c.EXPR; }, \
            [](FcConfig& c, double v) noexcept { c.EXPR = v; }                             \
    }
#define FSMC_PARAM_AXES(PREFIX, RANGE, UNIT, EXPR)                                           \
    FSMC_PARAM_REAL(PREFIX "_x", RANGE, UNIT, EXPR[0]), FSMC_PARAM_REAL(PREFIX "_y", RANGE, UNIT, EXPR[1]), \
        FSMC_PARAM_REAL(PREFIX "_z", RANGE, UNIT, EXPR[2])

// clang-format off
/// Every parameter, in index order (the index is the position here; new ones go at the end of
/// their group and the table's documentation, docs/dronecan.md, follows it).
inline constexpr std::array kParams{
    FSMC_PARAM_AXES("fsmc.lambda", range::kLambda, "1/s", controller.lambda),
    FSMC_PARAM_AXES("fsmc.epsilon", range::kEpsilon, "rad/s^2", controller.epsilon),
    FSMC_PARAM_REAL("fsmc.delta", range::kDelta, "rad/s", controller.delta),
    FSMC_PARAM_AXES("fsmc.eta_const", range::kEtaConst, "rad/s^2", controller.etaConst),
    FSMC_PARAM_AXES("fsmc.s_gain", range::kFuzzyGain, "1/(rad/s)", controller.fuzzy.sGain),
    FSMC_PARAM_AXES("fsmc.sdot_gain", range::kFuzzyGain, "1/(rad/s^2)", controller.fuzzy.sdotGain),
    FSMC_PARAM_REAL("fsmc.centre_ph", range::kFuzzyCentre, "rad/s^2", controller.fuzzy.centres[0]),
    FSMC_PARAM_REAL("fsmc.centre_pb", range::kFuzzyCentre, "rad/s^2", controller.fuzzy.centres[1]),
    FSMC_PARAM_REAL("fsmc.centre_pm", range::kFuzzyCentre, "rad/s^2", controller.fuzzy.centres[2]),
    FSMC_PARAM_REAL("fsmc.centre_ps", range::kFuzzyCentre, "rad/s^2", controller.fuzzy.centres[3]),
    FSMC_PARAM_REAL("fsmc.centre_ze", range::kFuzzyCentre, "rad/s^2", controller.fuzzy.centres[4]),
    FSMC_PARAM_REAL("fsmc.centre_ns", range::kFuzzyCentre, "rad/s^2", controller.fuzzy.centres[5]),
    FSMC_PARAM_REAL("fsmc.centre_nm", range::kFuzzyCentre, "rad/s^2", controller.fuzzy.centres[6]),
    FSMC_PARAM_REAL("fsmc.centre_nb", range::kFuzzyCentre, "rad/s^2", controller.fuzzy.centres[7]),
    FSMC_PARAM_REAL("fsmc.centre_nh", range::kFuzzyCentre, "rad/s^2", controller.fuzzy.centres[8]),
    FSMC_PARAM_REAL("fsmc.sdot_filter_tau", range::kSdotFilterTau, "s", controller.sdotFilterTau),
    FSMC_PARAM_REAL("fsmc.moment_limit_l", range::kMomentLimit, "N m", momentLimit[0]),
    FSMC_PARAM_REAL("fsmc.moment_limit_m", range::kMomentLimit, "N m", momentLimit[1]),
    FSMC_PARAM_REAL("fsmc.moment_limit_n", range::kMomentLimit, "N m", momentLimit[2]),
    ParamInfo{"fsmc.sensor_timeout_ticks", ParamType::Integer, range::kSensorTimeoutTicks, "ticks",
              [](const FcConfig& c) noexcept { return static_cast<double>(c.sensorTimeoutTicks); },
              [](FcConfig& c, double v) noexcept { c.sensorTimeoutTicks = static_cast<std::uint32_t>(v); }},
    ParamInfo{"fsmc.mixer.geometry", ParamType::Integer, range::kMixerGeometry, "",
              [](const FcConfig& c) noexcept { return static_cast<double>(c.mixer.geometry); },
              [](FcConfig& c, double v) noexcept { c.mixer.geometry = static_cast<control::MixerGeometry>(static_cast<int>(v)); }},
    ParamInfo{"fsmc.mixer.order", ParamType::Integer, range::kMotorOrder, "",
              [](const FcConfig& c) noexcept { return static_cast<double>(c.mixer.order); },
              [](FcConfig& c, double v) noexcept { c.mixer.order = static_cast<control::MotorOrder>(static_cast<int>(v)); }},
    FSMC_PARAM_REAL("fsmc.mixer.arm_length", range::kArmLength, "m", mixer.armLength),
    FSMC_PARAM_REAL("fsmc.mixer.thrust_coefficient", range::kRotorCoefficient, "N/(rad/s)^2", mixer.thrustCoefficient),
    FSMC_PARAM_REAL("fsmc.mixer.torque_coefficient", range::kRotorCoefficient, "N m/(rad/s)^2", mixer.torqueCoefficient),
    FSMC_PARAM_REAL("fsmc.mixer.max_thrust", range::kMaxThrust, "N", mixer.maxThrust),
    FSMC_PARAM_REAL("fsmc.mixer.mass", range::kMass, "kg", mixer.mass),
    FSMC_PARAM_REAL("fsmc.mixer.thrust_expo", range::kThrustExpo, "", mixer.thrustExpo),
    // The cascaded PID (control/cascaded_pid.hpp): they act when the law flown is the PID.
    FSMC_PARAM_AXES("fsmc.pid.attitude_p", range::kPidGain, "1/s", controller.pid.attitudeP),
    FSMC_PARAM_REAL("fsmc.pid.yaw_weight", range::kPidYawWeight, "", controller.pid.yawWeight),
    FSMC_PARAM_AXES("fsmc.pid.rate_limit", range::kPidRateLimit, "rad/s", controller.pid.rateLimit),
    FSMC_PARAM_AXES("fsmc.pid.rate_p", range::kPidGain, "1/s", controller.pid.rateP),
    FSMC_PARAM_AXES("fsmc.pid.rate_i", range::kPidGain, "1/s^2", controller.pid.rateI),
    FSMC_PARAM_AXES("fsmc.pid.rate_d", range::kPidGain, "", controller.pid.rateD),
    FSMC_PARAM_AXES("fsmc.pid.rate_ff", range::kPidGain, "1/s", controller.pid.rateFf),
    FSMC_PARAM_AXES("fsmc.pid.integrator_limit", range::kPidGain, "rad/s^2", controller.pid.integratorLimit),
    FSMC_PARAM_REAL("fsmc.pid.dterm_cutoff", range::kPidDtermCutoff, "Hz", controller.pid.dtermCutoff),
};
// clang-format on
#undef FSMC_PARAM_AXES
#undef FSMC_PARAM_REAL
// NOLINTEND(bugprone-macro-parentheses)

/// The index of the parameter `name` in `table`, or nullopt.
template <std::size_t N>
[[nodiscard]] constexpr std::optional<std::size_t> findParamIn(const std::array<ParamInfo, N>& table,
                                                               std::string_view name) noexcept {
    for (std::size_t i = 0; i < N; ++i) {
        if (table[i].name == name) return i;
    }
    return std::nullopt;
}

/// The index of the parameter `name`, or nullopt.
[[nodiscard]] constexpr std::optional<std::size_t> findParam(std::string_view name) noexcept {
    return findParamIn(kParams, name);
}

/// The first of the PID's parameters (fsmc.pid.*, the table's last group).
inline constexpr std::size_t kPidParamsFirst = *findParam("fsmc.pid.attitude_p_x");

/// The table's first N entries, as a table of their own.
template <std::size_t N>
[[nodiscard]] constexpr std::array<ParamInfo, N> firstParams() noexcept {
    static_assert(N <= kParams.size());
    std::array<ParamInfo, N> t{};
    for (std::size_t i = 0; i < N; ++i) t[i] = kParams[i];
    return t;
}

/// The parameters a node flying a law of `Kind` serves: every one for the PID; without the
/// PID's (they would act on no law) for the FSMC and the SMC. The indices are the table's, so a
/// tool's index means the same parameter on every node; the board links only this table.
template <control::ControllerKind Kind>
inline constexpr auto kServedParams = firstParams<Kind == control::ControllerKind::Pid ? kParams.size() : kPidParamsFirst>();


/// Every parameter of `table` in its range in `c`, and the mixer's cross rules.
template <std::size_t N>
[[nodiscard]] bool paramsInRange(const FcConfig& c, const std::array<ParamInfo, N>& table) noexcept {
    for (const ParamInfo& p : table) {
        if (!p.range.contains(p.get(c))) return false;
    }
    return control::checkMixerConfig(c.mixer) == control::MixerCheck::Ok;
}

/// Every parameter of `c` in its range (the check the board applies to a write; the host applies
/// config.json's whole validation, which includes these ranges).
[[nodiscard]] inline bool paramsInRange(const FcConfig& c) noexcept { return paramsInRange(c, kParams); }

}  // namespace fsmc::node
