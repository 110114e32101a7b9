// The flight controller's parameter schema: one entry per parameter the flight controller serves
// live over the bus, each the config.json key it is, with its range, its unit, whether fsmc-tune
// may tune it, which laws it acts on, where it lives in an FcConfig and the bus parameters it is
// (one per element, "fsmc.lambda_x" ... "fsmc.lambda_z": a ground station's names, at most 92
// characters). Its default is the member's in FcConfig{} (the paper's). Everything else follows
// from an entry: the bus table (kParams, by name and by index: the order here, a wire contract),
// the parameters a node serves (kServedParams), and on the host config.json's key (the field
// table of sim_host/core/src/sil_config.cpp takes the key, range, unit and member from here and
// adds the meaning; a static_assert holds every entry to one key), the docs' tables (docs/sil.md,
// docs/dronecan.md: fsmc-sil --print-keys, --print-params) and fsmc-tune's check of its sets.
// DroneCAN's param.GetSet serves the bus table (dronecan_fc_node.hpp).
//
// The schema itself (keys, units, flags) is compile-time data: the board links only the bus table
// of the law it flies (name, type, range, accessors).
#pragma once

#include "fsmc/can/protocol.hpp"
#include "fsmc/node/fc_config.hpp"

#include <array>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>
#include <string_view>
#include <utility>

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

/// The ranges of the schema's entries (below).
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
// The attitude estimator (estimation/, sensors imu): PX4's attitude_estimator_q ranges.
inline constexpr ParamRange kEstWeight{0.0, 1.0};         ///< ATT_W_ACC, ATT_W_MAG, ATT_W_GYRO_BIAS [1/s]
inline constexpr ParamRange kEstBiasLimit{0.0, 1.0};      ///< ATT_BIAS_MAX [rad/s]
inline constexpr ParamRange kEstGyroCutoff{0.0, 1000.0};  ///< IMU_GYRO_CUTOFF [Hz]; 0: none; < 0.4 / dt (estimatorInRange)
inline constexpr ParamRange kEstDeclination{-3.14159265358979323846, 3.14159265358979323846};  ///< [rad]
/// A vendor data type ID (Specification 2: 20000 .. 20999 are the vendors').
inline constexpr ParamRange kVendorTypeId{kVendorTypeIdLo, kVendorTypeIdHi, false, false, true};
}  // namespace range

enum class ParamType : std::uint8_t { Real, Integer };

/// Whether fsmc-tune may tune a parameter (sim_host/tune: some controller's set has it).
enum class Tune : std::uint8_t { No, Yes };

/// The laws a parameter acts on: a node serves it only while it flies one of them.
enum class ParamLaws : std::uint8_t { All, Pid };

/// Where a parameter lives in an FcConfig: `kind` says which accessor is set (the FSMC_AT_*
/// macros set both). The compile-time code tests `kind`, never a pointer against null: GCC's
/// UBSan (host-asan) makes such a comparison of a lambda's function pointer non-constant.
struct ParamAccess {
    enum class Kind : std::uint8_t { None, Real, Axes, Nine, Integer };
    Kind kind = Kind::None;
    double& (*real)(FcConfig&) noexcept = nullptr;                   ///< a number
    std::array<double, 3>& (*axes)(FcConfig&) noexcept = nullptr;    ///< [3]: x, y, z (l, m, n)
    std::array<double, 9>& (*nine)(FcConfig&) noexcept = nullptr;    ///< [9]
    std::int64_t (*getInteger)(const FcConfig&) noexcept = nullptr;  ///< an integer or an enumeration
    void (*setInteger)(FcConfig&, std::int64_t) noexcept = nullptr;
};

/// One parameter of the schema: a config.json key and the bus parameters it is.
struct ParamSpec {
    std::string_view key;  ///< config.json key, '.' between levels: "lambda", "mixer.c_t"
    ParamRange range;      ///< of the value, of each element
    std::string_view unit; ///< as config.json's table writes it: "rad/s²", "N·m"; "" for none
    std::array<std::string_view, 9> names;  ///< the bus parameters, one per element, in index order
    ParamAccess at;
    Tune tune = Tune::No;
    ParamLaws laws = ParamLaws::All;

    /// The number of elements: 1, 3 or 9.
    [[nodiscard]] constexpr std::size_t count() const noexcept {
        std::size_t n = 0;
        while (n < names.size() && !names[n].empty()) ++n;
        return n;
    }
    [[nodiscard]] constexpr ParamType type() const noexcept {
        return at.kind == ParamAccess::Kind::Integer ? ParamType::Integer : ParamType::Real;
    }
};

// EXPR is a member path (controller.lambda), which cannot be parenthesised.
// NOLINTBEGIN(bugprone-macro-parentheses)
#define FSMC_AT_REAL(EXPR) ParamAccess{.kind = ParamAccess::Kind::Real, .real = [](FcConfig& c) noexcept -> double& { return c.EXPR; }}
#define FSMC_AT_AXES(EXPR) ParamAccess{.kind = ParamAccess::Kind::Axes, .axes = [](FcConfig& c) noexcept -> std::array<double, 3>& { return c.EXPR; }}
#define FSMC_AT_NINE(EXPR) ParamAccess{.kind = ParamAccess::Kind::Nine, .nine = [](FcConfig& c) noexcept -> std::array<double, 9>& { return c.EXPR; }}
#define FSMC_AT_INTEGER(EXPR, T)                                                                      \
    ParamAccess {                                                                                     \
        .kind = ParamAccess::Kind::Integer,                                                           \
        .getInteger = [](const FcConfig& c) noexcept { return static_cast<std::int64_t>(c.EXPR); },   \
        .setInteger = [](FcConfig& c, std::int64_t v) noexcept { c.EXPR = static_cast<T>(v); }        \
    }
#define FSMC_XYZ(PREFIX) {PREFIX "_x", PREFIX "_y", PREFIX "_z"}
#define FSMC_LMN(PREFIX) {PREFIX "_l", PREFIX "_m", PREFIX "_n"}

// clang-format off
/// Every parameter served live, in the bus's index order: an entry's elements take the next
/// indices. New ones go at the end of their group (the PID's, which only a PID node serves, last).
inline constexpr std::array kParamSchema{
    ParamSpec{"lambda", range::kLambda, "1/s", FSMC_XYZ("fsmc.lambda"), FSMC_AT_AXES(controller.lambda)},
    ParamSpec{"epsilon", range::kEpsilon, "rad/s²", FSMC_XYZ("fsmc.epsilon"), FSMC_AT_AXES(controller.epsilon), Tune::Yes},
    ParamSpec{"delta", range::kDelta, "rad/s", {"fsmc.delta"}, FSMC_AT_REAL(controller.delta), Tune::Yes},
    ParamSpec{"eta_const", range::kEtaConst, "rad/s²", FSMC_XYZ("fsmc.eta_const"), FSMC_AT_AXES(controller.etaConst), Tune::Yes},
    ParamSpec{"fuzzy.s_gain", range::kFuzzyGain, "1/(rad/s)", FSMC_XYZ("fsmc.s_gain"), FSMC_AT_AXES(controller.fuzzy.sGain), Tune::Yes},
    ParamSpec{"fuzzy.sdot_gain", range::kFuzzyGain, "1/(rad/s²)", FSMC_XYZ("fsmc.sdot_gain"), FSMC_AT_AXES(controller.fuzzy.sdotGain), Tune::Yes},
    ParamSpec{"fuzzy.centres", range::kFuzzyCentre, "rad/s²",
              {"fsmc.centre_ph", "fsmc.centre_pb", "fsmc.centre_pm", "fsmc.centre_ps", "fsmc.centre_ze",
               "fsmc.centre_ns", "fsmc.centre_nm", "fsmc.centre_nb", "fsmc.centre_nh"},
              FSMC_AT_NINE(controller.fuzzy.centres), Tune::Yes},
    ParamSpec{"sdot_filter_tau", range::kSdotFilterTau, "s", {"fsmc.sdot_filter_tau"}, FSMC_AT_REAL(controller.sdotFilterTau)},
    ParamSpec{"moment_limit", range::kMomentLimit, "N·m", FSMC_LMN("fsmc.moment_limit"), FSMC_AT_AXES(momentLimit)},
    ParamSpec{"sensor_timeout_ticks", range::kSensorTimeoutTicks, "ticks", {"fsmc.sensor_timeout_ticks"},
              FSMC_AT_INTEGER(sensorTimeoutTicks, std::uint32_t)},
    ParamSpec{"mixer.geometry", range::kMixerGeometry, "", {"fsmc.mixer.geometry"}, FSMC_AT_INTEGER(mixer.geometry, control::MixerGeometry)},
    ParamSpec{"mixer.order", range::kMotorOrder, "", {"fsmc.mixer.order"}, FSMC_AT_INTEGER(mixer.order, control::MotorOrder)},
    ParamSpec{"mixer.arm_length", range::kArmLength, "m", {"fsmc.mixer.arm_length"}, FSMC_AT_REAL(mixer.armLength)},
    ParamSpec{"mixer.c_t", range::kRotorCoefficient, "N/(rad/s)²", {"fsmc.mixer.thrust_coefficient"}, FSMC_AT_REAL(mixer.thrustCoefficient)},
    ParamSpec{"mixer.c_q", range::kRotorCoefficient, "N·m/(rad/s)²", {"fsmc.mixer.torque_coefficient"}, FSMC_AT_REAL(mixer.torqueCoefficient)},
    ParamSpec{"mixer.max_thrust", range::kMaxThrust, "N", {"fsmc.mixer.max_thrust"}, FSMC_AT_REAL(mixer.maxThrust)},
    ParamSpec{"mixer.mass", range::kMass, "kg", {"fsmc.mixer.mass"}, FSMC_AT_REAL(mixer.mass)},
    ParamSpec{"mixer.thrust_expo", range::kThrustExpo, "", {"fsmc.mixer.thrust_expo"}, FSMC_AT_REAL(mixer.thrustExpo)},
    // The specification's name for a data type ID parameter (6, "Standard configuration
    // parameters": uavcan.dtid-X, X the full type name); 31 characters of GetSet's 92.
    ParamSpec{"dronecan.type_id.attitude_target", range::kVendorTypeId, "", {"uavcan.dtid-fsmc.AttitudeTarget"},
              FSMC_AT_INTEGER(dronecan.attitudeTargetTypeId, std::uint16_t)},
    // The attitude estimator (sensors imu): a write retunes it keeping its estimate.
    ParamSpec{"estimator.accel_weight", range::kEstWeight, "1/s", {"fsmc.est.accel_weight"}, FSMC_AT_REAL(estimator.accelWeight)},
    ParamSpec{"estimator.mag_weight", range::kEstWeight, "1/s", {"fsmc.est.mag_weight"}, FSMC_AT_REAL(estimator.magWeight)},
    ParamSpec{"estimator.gyro_bias_weight", range::kEstWeight, "1/s", {"fsmc.est.gyro_bias_weight"}, FSMC_AT_REAL(estimator.gyroBiasWeight)},
    ParamSpec{"estimator.bias_limit", range::kEstBiasLimit, "rad/s", {"fsmc.est.bias_limit"}, FSMC_AT_REAL(estimator.biasLimit)},
    ParamSpec{"estimator.gyro_cutoff_hz", range::kEstGyroCutoff, "Hz", {"fsmc.est.gyro_cutoff"}, FSMC_AT_REAL(estimator.gyroCutoffHz)},
    ParamSpec{"estimator.mag_declination", range::kEstDeclination, "rad", {"fsmc.est.mag_declination"}, FSMC_AT_REAL(estimator.magDeclination)},
    // The cascaded PID (control/cascaded_pid.hpp): they act when the law flown is the PID.
    ParamSpec{"pid.attitude_p", range::kPidGain, "1/s", FSMC_XYZ("fsmc.pid.attitude_p"), FSMC_AT_AXES(controller.pid.attitudeP), Tune::Yes, ParamLaws::Pid},
    ParamSpec{"pid.yaw_weight", range::kPidYawWeight, "", {"fsmc.pid.yaw_weight"}, FSMC_AT_REAL(controller.pid.yawWeight), Tune::No, ParamLaws::Pid},
    ParamSpec{"pid.rate_limit", range::kPidRateLimit, "rad/s", FSMC_XYZ("fsmc.pid.rate_limit"), FSMC_AT_AXES(controller.pid.rateLimit), Tune::No, ParamLaws::Pid},
    ParamSpec{"pid.rate_p", range::kPidGain, "1/s", FSMC_XYZ("fsmc.pid.rate_p"), FSMC_AT_AXES(controller.pid.rateP), Tune::Yes, ParamLaws::Pid},
    ParamSpec{"pid.rate_i", range::kPidGain, "1/s²", FSMC_XYZ("fsmc.pid.rate_i"), FSMC_AT_AXES(controller.pid.rateI), Tune::Yes, ParamLaws::Pid},
    ParamSpec{"pid.rate_d", range::kPidGain, "", FSMC_XYZ("fsmc.pid.rate_d"), FSMC_AT_AXES(controller.pid.rateD), Tune::Yes, ParamLaws::Pid},
    ParamSpec{"pid.rate_ff", range::kPidGain, "1/s", FSMC_XYZ("fsmc.pid.rate_ff"), FSMC_AT_AXES(controller.pid.rateFf), Tune::Yes, ParamLaws::Pid},
    ParamSpec{"pid.integrator_limit", range::kPidGain, "rad/s²", FSMC_XYZ("fsmc.pid.integrator_limit"), FSMC_AT_AXES(controller.pid.integratorLimit), Tune::Yes, ParamLaws::Pid},
    ParamSpec{"pid.dterm_cutoff", range::kPidDtermCutoff, "Hz", {"fsmc.pid.dterm_cutoff"}, FSMC_AT_REAL(controller.pid.dtermCutoff), Tune::No, ParamLaws::Pid},
};
// clang-format on
#undef FSMC_LMN
#undef FSMC_XYZ
#undef FSMC_AT_INTEGER
#undef FSMC_AT_NINE
#undef FSMC_AT_AXES
#undef FSMC_AT_REAL
// NOLINTEND(bugprone-macro-parentheses)

namespace detail {
/// An entry is well formed: one accessor, as many names as it has elements, an integer's range
/// in whole numbers, names of "fsmc." parameters (or the specification's "uavcan." ones).
[[nodiscard]] constexpr bool wellFormed(const ParamSpec& s) noexcept {
    const ParamAccess& a = s.at;
    if (a.kind == ParamAccess::Kind::None) return false;
    const std::size_t n = a.kind == ParamAccess::Kind::Axes ? 3 : a.kind == ParamAccess::Kind::Nine ? 9 : 1;
    if (s.count() != n || s.key.empty()) return false;
    for (std::size_t i = n; i < s.names.size(); ++i) {
        if (!s.names[i].empty()) return false;
    }
    for (std::size_t i = 0; i < n; ++i) {
        if ((s.names[i].substr(0, 5) != "fsmc." && s.names[i].substr(0, 7) != "uavcan.") || s.names[i].size() > 92) {
            return false;
        }
    }
    return (s.type() == ParamType::Integer) == s.range.integer;
}

/// Every key and every bus name once; the PID's parameters last (a node flying another law
/// serves the table up to them).
[[nodiscard]] constexpr bool schemaWellFormed() noexcept {
    bool pidSeen = false;
    for (std::size_t i = 0; i < kParamSchema.size(); ++i) {
        const ParamSpec& s = kParamSchema[i];
        if (!wellFormed(s)) return false;
        if (pidSeen && s.laws != ParamLaws::Pid) return false;
        pidSeen = pidSeen || s.laws == ParamLaws::Pid;
        for (std::size_t j = 0; j < i; ++j) {
            const ParamSpec& o = kParamSchema[j];
            if (o.key == s.key) return false;
            for (std::size_t a = 0; a < o.count(); ++a) {
                for (std::size_t b = 0; b < s.count(); ++b) {
                    if (o.names[a] == s.names[b]) return false;
                }
            }
        }
        for (std::size_t a = 0; a < s.count(); ++a) {
            for (std::size_t b = 0; b < a; ++b) {
                if (s.names[a] == s.names[b]) return false;
            }
        }
    }
    return true;
}
}  // namespace detail

static_assert(detail::schemaWellFormed(), "kParamSchema: one accessor per entry, names as its elements, "
                                          "keys and names unique, the PID's parameters last");

/// The schema entry of the config.json key `key`, or nullopt.
[[nodiscard]] constexpr std::optional<std::size_t> findParamSpec(std::string_view key) noexcept {
    for (std::size_t i = 0; i < kParamSchema.size(); ++i) {
        if (kParamSchema[i].key == key) return i;
    }
    return std::nullopt;
}

/// The number of bus parameters: every element of every entry.
inline constexpr std::size_t kParamCount = [] {
    std::size_t n = 0;
    for (const ParamSpec& s : kParamSchema) n += s.count();
    return n;
}();

/// A bus parameter's place in the schema: its entry and the element of it.
struct ParamSlot {
    std::size_t spec = 0;
    std::size_t element = 0;
};

/// The entry and element of bus parameter `index` (< kParamCount).
[[nodiscard]] constexpr ParamSlot paramSlot(std::size_t index) noexcept {
    std::size_t s = 0;
    while (s + 1 < kParamSchema.size() && index >= kParamSchema[s].count()) index -= kParamSchema[s++].count();
    return {s, index};
}

/// One bus parameter: its name, type, range and where it lives in an FcConfig.
struct ParamInfo {
    std::string_view name;
    ParamType type;
    ParamRange range;
    double (*get)(const FcConfig&) noexcept;
    void (*set)(FcConfig&, double) noexcept;
};

namespace detail {
template <std::size_t S, std::size_t E>
[[nodiscard]] double paramGet(const FcConfig& c) noexcept {
    constexpr ParamAccess at = kParamSchema[S].at;
    auto& m = const_cast<FcConfig&>(c);  // NOLINT(cppcoreguidelines-pro-type-const-cast): the accessors only locate a member
    if constexpr (at.kind == ParamAccess::Kind::Real) {
        return at.real(m);
    } else if constexpr (at.kind == ParamAccess::Kind::Axes) {
        return at.axes(m)[E];
    } else if constexpr (at.kind == ParamAccess::Kind::Nine) {
        return at.nine(m)[E];
    } else {
        return static_cast<double>(at.getInteger(c));
    }
}

template <std::size_t S, std::size_t E>
void paramSet(FcConfig& c, double v) noexcept {
    constexpr ParamAccess at = kParamSchema[S].at;
    if constexpr (at.kind == ParamAccess::Kind::Real) {
        at.real(c) = v;
    } else if constexpr (at.kind == ParamAccess::Kind::Axes) {
        at.axes(c)[E] = v;
    } else if constexpr (at.kind == ParamAccess::Kind::Nine) {
        at.nine(c)[E] = v;
    } else {
        at.setInteger(c, static_cast<std::int64_t>(v));
    }
}

template <std::size_t I>
[[nodiscard]] constexpr ParamInfo paramInfo() noexcept {
    constexpr ParamSlot at = paramSlot(I);
    constexpr const ParamSpec& s = kParamSchema[at.spec];
    return {s.names[at.element], s.type(), s.range, &paramGet<at.spec, at.element>, &paramSet<at.spec, at.element>};
}

template <std::size_t... I>
[[nodiscard]] constexpr std::array<ParamInfo, sizeof...(I)> paramTable(std::index_sequence<I...> /*unused*/) noexcept {
    return {paramInfo<I>()...};
}
}  // namespace detail

/// Every bus parameter, in index order: the schema's entries element by element.
inline constexpr std::array<ParamInfo, kParamCount> kParams = detail::paramTable(std::make_index_sequence<kParamCount>{});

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

/// The first of the PID's parameters (the table's last group), kParamCount without any.
inline constexpr std::size_t kPidParamsFirst = [] {
    std::size_t i = 0;
    while (i < kParamCount && kParamSchema[paramSlot(i).spec].laws != ParamLaws::Pid) ++i;
    return i;
}();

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


/// The estimator's cross rule with sensors imu: the gyro low-pass's cut-off below 0.4 / dt (the
/// Butterworth's design limit, below the IMU's Nyquist frequency 0.5 / dt: one IMU sample per
/// tick), or 0 (none). With sensors state no estimator runs and its settings bind nothing (a dt
/// of 0.1 s flies with the default 40 Hz).
[[nodiscard]] constexpr bool estimatorInRange(const FcConfig& c) noexcept {
    const double f = c.estimator.gyroCutoffHz;
    return c.sensors != SensorSource::Imu || f == 0.0 || f * c.controller.dt < 0.4;
}

/// Every parameter of `table` in its range in `c`, and the mixer's and the estimator's cross rules.
template <std::size_t N>
[[nodiscard]] bool paramsInRange(const FcConfig& c, const std::array<ParamInfo, N>& table) noexcept {
    for (const ParamInfo& p : table) {
        if (!p.range.contains(p.get(c))) return false;
    }
    return control::checkMixerConfig(c.mixer) == control::MixerCheck::Ok && estimatorInRange(c);
}

/// Every parameter of `c` in its range (the check the board applies to a write; the host applies
/// config.json's whole validation, which includes these ranges).
[[nodiscard]] inline bool paramsInRange(const FcConfig& c) noexcept { return paramsInRange(c, kParams); }

}  // namespace fsmc::node
