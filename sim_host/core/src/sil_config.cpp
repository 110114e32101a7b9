// SilConfig's field table and its validation: the one place where a parameter's key, range and
// meaning are written (for the flight controller's live parameters the key, range, unit and member
// are the parameter schema's, fc_params.hpp, and only the meaning is written here), and where every
// check of config.json and the command line is made.
#include "fsmc/sim/sil_config.hpp"

#include "fsmc/can/protocol.hpp"
#include "fsmc/control/sliding_mode.hpp"
#include "fsmc/node/fc_params.hpp"
#include "fsmc/sim/config_fields.hpp"
#include "fsmc/sim/protocol_profile.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <type_traits>

namespace fsmc::sim {

namespace {

using control::Conjunction;
using control::ControllerKind;
using control::Switching;
using Nine = std::array<double, 9>;
using ProbTable = std::map<std::string, double>;
using TickTable = std::map<std::string, int>;
using OptWindow = std::optional<TimeWindow>;
using Windows = std::vector<TimeWindow>;
using Targets = std::vector<TimedTarget>;

constexpr double kInf = std::numeric_limits<double>::infinity();

// Names of the enumerations, indexed by their values.
constexpr std::array<std::string_view, 3> kControllerNames{"fsmc", "smc", "pid"};
constexpr std::array<std::string_view, 2> kNumericNames{"float", "q16"};
constexpr std::array<std::string_view, 2> kTransportNames{"hal", "can"};
constexpr std::array<std::string_view, 2> kProtocolNames{FsmcProfile::kName, DronecanProfile::kName};
constexpr std::array<std::string_view, 2> kArrayModeNames{"force", "unitless"};
static_assert(static_cast<int>(node::ArrayMode::Force) == 0 && static_cast<int>(node::ArrayMode::Unitless) == 1);
using NodeIds = std::array<std::uint8_t, node::kMaxCommandSources>;
constexpr std::array<std::string_view, 2> kSwitchingNames{"tanh", "sign"};
constexpr std::array<std::string_view, 2> kConjunctionNames{"product", "min"};
constexpr std::array<std::string_view, 3> kActuatorsNames{"moments", "airframe", "motors"};
constexpr std::array<std::string_view, 2> kSensorsNames{"state", "imu"};
static_assert(static_cast<int>(node::SensorSource::Imu) == 1);
constexpr std::array<std::string_view, 3> kSilentNodeNames{"none", "ahrs", "esc"};
constexpr std::array<std::string_view, 2> kGeometryNames{"x", "plus"};
constexpr std::array<std::string_view, 3> kMotorOrderNames{"ardupilot", "px4", "betaflight"};
static_assert(static_cast<int>(ControllerKind::Smc) == 1 && static_cast<int>(ControllerKind::Pid) == 2 && static_cast<int>(Numeric::Q16) == 1 &&
              static_cast<int>(Transport::Can) == 1 && static_cast<int>(FsmcProfile::kProtocol) == 0 &&
              static_cast<int>(DronecanProfile::kProtocol) == 1 && static_cast<int>(Switching::Sign) == 1 &&
              static_cast<int>(Conjunction::Min) == 1);
static_assert(static_cast<int>(node::Actuators::Airframe) == 1 && static_cast<int>(node::Actuators::Motors) == 2 && static_cast<int>(control::MixerGeometry::QuadPlus) == 1 &&
              static_cast<int>(control::MotorOrder::Px4) == 1 && static_cast<int>(control::MotorOrder::Betaflight) == 2);

[[noreturn]] void fail(const std::string& msg) { throw std::invalid_argument("config: " + msg); }

constexpr Interval positive() { return {0.0, kInf, true, false}; }
constexpr Interval nonNegative() { return {0.0, kInf, false, false}; }
constexpr Interval closed(double lo, double hi) { return {lo, hi, false, false}; }
constexpr Interval integers(double lo, double hi) { return {lo, hi, false, false, true}; }
constexpr Interval any() { return {}; }
/// A live parameter's range: the one the flight controller checks a parameter write with.
constexpr Interval from(const node::ParamRange& r) { return {r.lo, r.hi, r.loOpen, r.hiOpen, r.integer}; }

/// Where the live parameter S (node::kParamSchema[S]) lives in a SilConfig, in its JSON shape: a
/// number, [3], [9], an integer, or with `names` a choice among them (the enumeration's values).
template <std::size_t S>
constexpr FieldRef liveRef(std::span<const std::string_view> names) {
    constexpr node::ParamAccess at = node::kParamSchema[S].at;
    if constexpr (at.kind == node::ParamAccess::Kind::Real) {
        return field::Number{[](SilConfig& c) -> double& { return node::kParamSchema[S].at.real(c.fc); }};
    } else if constexpr (at.kind == node::ParamAccess::Kind::Axes) {
        return field::Array3{[](SilConfig& c) -> Triple& { return node::kParamSchema[S].at.axes(c.fc); }};
    } else if constexpr (at.kind == node::ParamAccess::Kind::Nine) {
        return field::Array9{[](SilConfig& c) -> Nine& { return node::kParamSchema[S].at.nine(c.fc); }};
    } else {
        if (!names.empty()) {
            return field::Choice{
                [](const SilConfig& c) { return static_cast<int>(node::kParamSchema[S].at.getInteger(c.fc)); },
                [](SilConfig& c, int v) { node::kParamSchema[S].at.setInteger(c.fc, v); }, names};
        }
        return field::Integer{[](const SilConfig& c) { return node::kParamSchema[S].at.getInteger(c.fc); },
                              [](SilConfig& c, std::int64_t v) { node::kParamSchema[S].at.setInteger(c.fc, v); }};
    }
}

/// The key of the flight controller's live parameter S: the key, range, unit and member are the
/// schema's (fc_params.hpp), the meaning (a choice's names, a range note) what only the host needs.
template <std::size_t S>
constexpr ConfigField liveField(std::string_view meaning, std::string_view rangeNote = {},
                                std::span<const std::string_view> names = {}) {
    static_assert(S < node::kParamSchema.size(), "FSMC_LIVE: no such key in node::kParamSchema (fc_params.hpp)");
    const node::ParamSpec& s = node::kParamSchema[S];
    return ConfigField{s.key, liveRef<S>(names), from(s.range), s.unit, meaning, rangeNote, &s, S};
}

// A member of SilConfig as the table's accessor type (T a type, expr a member path: neither can be
// parenthesised).
#define FSMC_AT(T, expr) static_cast<Member<T>>([](SilConfig& c) -> T& { return c.expr; })  // NOLINT(bugprone-macro-parentheses)
// An enumeration member as a choice among `names`.
#define FSMC_CHOICE(expr, Enum, names)                                              \
    field::Choice {                                                                 \
        [](const SilConfig& c) { return static_cast<int>(c.expr); },               \
            [](SilConfig& c, int v) { c.expr = static_cast<Enum>(v); }, names      \
    }
// An integer member (any integral type) through int64.
#define FSMC_INTEGER(expr, Int)                                                         \
    field::Integer {                                                                    \
        [](const SilConfig& c) { return static_cast<std::int64_t>(c.expr); },          \
            [](SilConfig& c, std::int64_t v) { c.expr = static_cast<Int>(v); }       \
    }

// A live parameter's key (fc_params.hpp's kParamSchema): FSMC_LIVE(key, meaning[, range note]),
// a choice FSMC_LIVE_CHOICE(key, names, meaning).
#define FSMC_LIVE(key, ...) liveField<node::findParamSpec(key).value_or(node::kParamSchema.size())>(__VA_ARGS__)
#define FSMC_LIVE_CHOICE(key, names, meaning) \
    liveField<node::findParamSpec(key).value_or(node::kParamSchema.size())>(meaning, {}, names)

// clang-format off
constexpr std::array kFields{
    ConfigField{"dt", field::Number{FSMC_AT(double, fc.controller.dt)}, closed(1e-5, 0.1), "s",
                "control period; noise sample period"},
    ConfigField{"substeps", FSMC_INTEGER(substeps, int), integers(1, 1000), "", "RK4 steps per period"},
    ConfigField{"duration", field::Number{FSMC_AT(double, duration)}, {0.0, 3600.0, true, false}, "s",
                "simulated time"},
    ConfigField{"controller", FSMC_CHOICE(fc.controller.kind, ControllerKind, kControllerNames), any(), "",
                "the law: `fsmc` (the fuzzy bound (15)), `smc` (the constant `eta_const`) or `pid` (the cascaded "
                "PX4-style attitude and rate controller, `pid.*`)"},
    ConfigField{"numeric", FSMC_CHOICE(numeric, Numeric, kNumericNames), any(), "",
                "scalar type of the control law ([q-format.md](q-format.md))"},
    ConfigField{"inertia", field::Array3{FSMC_AT(Triple, fc.controller.inertia)}, positive(), "kg·m²",
                "nominal Jx, Jy, Jz of the law"},
    FSMC_LIVE("lambda", "sliding-surface slopes"),
    FSMC_LIVE("epsilon", "reaching margins"),
    FSMC_LIVE("delta", "tanh boundary layer"),
    ConfigField{"switching", FSMC_CHOICE(fc.controller.switching, Switching, kSwitchingNames), any(), "",
                "switching function"},
    FSMC_LIVE("eta_const", "the SMC's constant bound"),
    FSMC_LIVE("fuzzy.s_gain", "S → universe [−8, 8]"),
    FSMC_LIVE("fuzzy.sdot_gain", "Ṡ → universe [−8, 8]"),
    FSMC_LIVE("fuzzy.centres", "output centres PH, PB, PM, PS, ZE, NS, NM, NB, NH"),
    ConfigField{"fuzzy.conjunction", FSMC_CHOICE(fc.controller.fuzzy.conjunction, Conjunction, kConjunctionNames),
                any(), "", "rule conjunction"},
    FSMC_LIVE("sdot_filter_tau", "Ṡ low-pass time constant (0: none)"),
    ConfigField{"pitch_limit", field::Number{FSMC_AT(double, fc.controller.pitchLimit)},
                {0.0, 1.5707963267948966, true, true}, "rad", "θ limit inside the law", "(0, π/2)"},
    FSMC_LIVE("pid.attitude_p", "PID: rate setpoint per attitude error (PX4 `MC_ROLL_P`, `MC_PITCH_P`, `MC_YAW_P`); default 6.5, 6.5, 2.8"),
    FSMC_LIVE("pid.yaw_weight", "PID: yaw's share of the reduced attitude (`MC_YAW_WEIGHT`); default 0.4"),
    FSMC_LIVE("pid.rate_limit", "PID: rate setpoint limits (`MC_*RATE_MAX`); default 220, 220, 200 deg/s"),
    FSMC_LIVE("pid.rate_p", "PID: angular acceleration per rate error; default PX4's 0.15, 0.15, 0.2 carried over on PX4's torque scale (docs/design-choices.md): 28.65, 16.24, 2.256"),
    FSMC_LIVE("pid.rate_i", "PID: integrator gain; default (0.2, 0.2, 0.1) carried over: 38.19, 21.65, 1.128"),
    FSMC_LIVE("pid.rate_d", "PID: gain on the measured, filtered angular acceleration; default (0.003, 0.003, 0) carried over: 0.573, 0.325, 0"),
    FSMC_LIVE("pid.rate_ff", "PID: feed-forward of the rate setpoint; default 0 (off)"),
    FSMC_LIVE("pid.integrator_limit", "PID: \\|integrator\\| limit; default PX4's 0.3 carried over: 57.29, 32.48, 3.385"),
    FSMC_LIVE("pid.dterm_cutoff", "PID: first-order low-pass on the angular acceleration (`IMU_DGYRO_CUTOFF`); 0: none; default 30"),
    ConfigField{"plant_inertia", field::Array3{FSMC_AT(Triple, plant.inertia)}, positive(), "kg·m²",
                "the simulated vehicle's Jx, Jy, Jz"},
    ConfigField{"plant_jxz", field::Number{FSMC_AT(double, plant.jxz)}, any(), "kg·m²",
                "product of inertia (0: the paper's model)", "Jxz² < Jx·Jz"},
    ConfigField{"initial_attitude", field::Array3{FSMC_AT(Triple, plant.initialAttitude)}, any(), "rad",
                "φ, θ, ψ at t = 0", "\\|θ\\| < π/2"},
    ConfigField{"initial_rates", field::Array3{FSMC_AT(Triple, plant.initialRates)}, any(), "rad/s",
                "P, Q, R at t = 0"},
    ConfigField{"target", field::Array3{FSMC_AT(Triple, fc.controller.target)}, any(), "rad",
                "the target attitude φ0, θ0, ψ0 at start (a `SETPOINT` frame changes it in flight)",
                "\\|θ0\\| < `pitch_limit`; \\|φ0\\|, \\|ψ0\\| ≤ 3.1416"},
    ConfigField{"setpoints", field::TargetList{FSMC_AT(Targets, setpoints)}, any(), "s, rad",
                "the setpoint schedule: at each time t the target becomes φ0, θ0, ψ0 (transport `hal`: in the law; "
                "`can`: a `SETPOINT` frame, or `fsmc.AttitudeTarget` from node 127 in DroneCAN, as a ground station "
                "sends it; fsmc-sil in process only: `--bus`, fsmc-plant and fsmc-pil refuse them, `fsmc-send --schedule` "
                "plays them there); `summary.json` `segments` has each step's settling; default none",
                "0 < t < `duration`, increasing; each target as `target`"},
    ConfigField{"noise_dbw", field::OptionalNumber{FSMC_AT(std::optional<double>, noiseDbw)}, closed(-200.0, 60.0),
                "dBW", "disturbance power; null = off"},
    ConfigField{"seed", field::Unsigned64{FSMC_AT(std::uint64_t, seed)}, any(), "", "disturbance seed",
                "0 … 2⁶⁴−1"},
    ConfigField{"transport", FSMC_CHOICE(transport, Transport, kTransportNames), any(), "",
                "see `--transport`"},
    ConfigField{"protocol", FSMC_CHOICE(protocol, Protocol, kProtocolNames), any(), "",
                "the frames' protocol: the project's own (`fsmc`) or DroneCAN ([dronecan.md](dronecan.md)); "
                "its profile gives the keys the configuration does not set (DroneCAN: `transport` `can`, `dt` 0.002, "
                "`substeps` 2; [Protocol profiles](#protocol-profiles))"},
    ConfigField{"dronecan.node_id", FSMC_INTEGER(fc.dronecan.nodeId, std::uint8_t), integers(1, 127), "",
                "the flight controller's DroneCAN node ID"},
    ConfigField{"dronecan.actuator_id_l", FSMC_INTEGER(fc.dronecan.actuatorIds[0], std::uint8_t), integers(0, 255), "",
                "`actuator.ArrayCommand` ID of the roll moment l"},
    ConfigField{"dronecan.actuator_id_m", FSMC_INTEGER(fc.dronecan.actuatorIds[1], std::uint8_t), integers(0, 255), "",
                "… of the pitch moment m"},
    ConfigField{"dronecan.actuator_id_n", FSMC_INTEGER(fc.dronecan.actuatorIds[2], std::uint8_t), integers(0, 255), "",
                "… of the yaw moment n", "0 … 255, the three distinct"},
    ConfigField{"dronecan.servo_id_l", FSMC_INTEGER(fc.dronecan.servoIds[0], std::uint8_t), integers(1, 255), "",
                "`actuator.ArrayCommand` ID of the roll moment l with `dronecan.array_mode` `unitless` "
                "(ArduPilot: servo output n is actuator ID n)"},
    ConfigField{"dronecan.servo_id_m", FSMC_INTEGER(fc.dronecan.servoIds[1], std::uint8_t), integers(1, 255), "",
                "… of the pitch moment m"},
    ConfigField{"dronecan.servo_id_n", FSMC_INTEGER(fc.dronecan.servoIds[2], std::uint8_t), integers(1, 255), "",
                "… of the yaw moment n", "1 … 255, the three distinct"},
    ConfigField{"dronecan.array_mode", FSMC_CHOICE(fc.dronecan.arrayMode, node::ArrayMode, kArrayModeNames), any(), "",
                "how `actuator.ArrayCommand` carries the moments: `force` (FORCE [N·m], IDs `dronecan.actuator_id_*`) "
                "or `unitless` (ArduPilot's servo convention: UNITLESS, moment / its limit in force clamped to "
                "−1 … 1, IDs `dronecan.servo_id_*`); default `force`"},
    ConfigField{"dronecan.command_sources", field::NodeIdList{FSMC_AT(NodeIds, fc.dronecan.commandSources)},
                integers(1, 127), "",
                "the nodes whose `safety.ArmingStatus` and `fsmc.AttitudeTarget` the FC obeys (others refused and "
                "counted); default [127], the ground station", "1 to 4 of 1 … 127, distinct"},
    FSMC_LIVE("dronecan.type_id.attitude_target",
              "`fsmc.AttitudeTarget`'s data type ID, a vendor ID (parameter `uavcan.dtid-fsmc.AttitudeTarget`); "
              "the FC's receive table follows a write at once"),
    ConfigField{"dronecan.vehicle_node_id", FSMC_INTEGER(vehicleDronecan.nodeId, std::uint8_t), integers(1, 127), "",
                "the simulated AHRS node's ID (`ahrs.Solution`; the preferred ID with `dronecan.dynamic_ids`)",
                "1 … 127, ≠ `dronecan.node_id`"},
    ConfigField{"dronecan.interfaces", FSMC_INTEGER(dronecanInterfaces, int), integers(1, 2), "",
                "DroneCAN's redundant transport: the FC and the vehicle's nodes on 1 or 2 buses, every transfer "
                "sent on each, one copy taken ([dronecan.md](dronecan.md)); protocol `dronecan` only; default 1"},
    ConfigField{"dronecan.ahrs_hz", field::Number{FSMC_AT(double, vehicleDronecan.ahrsHz)}, nonNegative(), "Hz",
                "rate of the vehicle's `ahrs.Solution` (0: every period); the FC ticks every period and holds "
                "the last sample up to `sensor_timeout_ticks`", "[0, 1/dt]"},
    ConfigField{"dronecan.monitor_hz", field::Number{FSMC_AT(double, fc.dronecan.monitorHz)}, nonNegative(), "Hz",
                "rate of the FC's `actuator.ArrayCommand` when `actuators` is `motors` (then it only reports; "
                "otherwise it is the command, every period)", "[0, 1/dt]"},
    ConfigField{"dronecan.esc_node_id", FSMC_INTEGER(vehicleDronecan.escNodeId, std::uint8_t), integers(1, 127), "",
                "the simulated ESC node's ID (AP_Periph-like: takes `esc.RawCommand`, or the moments' "
                "`actuator.ArrayCommand` without motors; `esc.Status` per ESC); the preferred ID with "
                "`dronecan.dynamic_ids`", "1 … 127, ≠ the other nodes'"},
    ConfigField{"dronecan.esc_status_hz", field::Number{FSMC_AT(double, vehicleDronecan.escStatusHz)}, nonNegative(),
                "Hz", "rate of the ESC node's `esc.Status`, each of the four ESCs, with `actuators` `motors`; default "
                "25 (AP_Periph's `ESC_TELEM_RATE` 50 would load the bus to 61.8 % in the worst case, above the 60 % "
                "rule); 0: none", "[0, 1/dt]"},
    ConfigField{"dronecan.esc_command_timeout", field::Number{FSMC_AT(double, vehicleDronecan.escCommandTimeout)},
                closed(0.0, 10.0), "s", "the ESC node zeroes its outputs this long after the last `esc.RawCommand`; "
                "default 0.2 (AP_Periph's `ESC_CMD_TIMO`, 200 ms); 0: never"},
    ConfigField{"dronecan.esc_wait_safety", field::Boolean{FSMC_AT(bool, vehicleDronecan.escWaitSafety)}, any(), "",
                "the ESC node's outputs stay off (motors commanded 0) until it hears `ardupilot.indication.SafetyState` "
                "255 (SAFETY_OFF), and go off again at any other status, as AP_Periph's; false: on from the start; "
                "default true", "`true`, `false`"},
    ConfigField{"dronecan.dynamic_ids", field::Boolean{FSMC_AT(bool, vehicleDronecan.dynamicIds)}, any(), "",
                "the AHRS and ESC nodes start anonymous (node ID 0) and ask the FC's allocator for an ID "
                "(`dronecan.vehicle_node_id`, `dronecan.esc_node_id` preferred); the flight starts when the AHRS "
                "has one (fsmc-sil in process only: fsmc-plant, fsmc-pil and `--bus` refuse it); default false",
                "`true`, `false`"},
    ConfigField{"dronecan.time_master_node_id", FSMC_INTEGER(vehicleDronecan.timeMasterNodeId, std::uint8_t),
                integers(0, 127), "", "a simulated `uavcan.protocol.GlobalTimeSync` master (every 1 s, with "
                "NodeStatus); 0: none (default)", "0 … 127, ≠ the other nodes'"},
    ConfigField{"dronecan.time_master_offset_us", FSMC_INTEGER(vehicleDronecan.timeMasterOffsetUs, std::int64_t),
                integers(0, 1e15), "µs", "the time master's clock: the simulation's time plus this; default 0"},
    ConfigField{"telemetry_hz", field::Number{FSMC_AT(double, fc.telemetryHz)}, nonNegative(), "Hz",
                "rate of the FC's TELEM_* frames (transport `can`, `fsmc-fc`); 0 = off", "[0, 1/dt]"},
    FSMC_LIVE("moment_limit", "actuator limits \\|l\\|, \\|m\\|, \\|n\\| with `actuators` `moments`: the loop clamps every law's "
              "command to it, sets its `Sat` flag in `MOMENT_CMD`, counts it (`summary.json` "
              "`loop.saturated_ticks_per_axis`, `FC_HEALTH.SaturatedFrames`) and flags it in `FC_STATUS`; default "
              "3.2767, the frame's range (the paper has no actuator limit). With `airframe` or `motors` the limits are "
              "the airframe's (`actuators`) and this key must stay unset; the limits in force: `summary.json` "
              "`actuator_limits`, `--print-config`'s `in_force`"),
    FSMC_LIVE("sensor_timeout_ticks", "the FC uses a sample for this many ticks after it arrived, then commands zero moments until "
              "a fresh one comes (`FC_STATUS` bit 0, mode failsafe); default 3"),
    ConfigField{"actuators", FSMC_CHOICE(fc.actuators, node::Actuators, kActuatorsNames), any(), "",
                "`moments`: the commanded moments act on the plant, limited only by `moment_limit` (the paper); "
                "`airframe`: they act on the plant, each limited to what the airframe's four rotors give about that "
                "axis with the collective at hover (from `mixer.*`: 1.7336, 1.7336, 0.15691 N·m by default); "
                "`motors`: four motors (`motors.*`, geometry and thrust `mixer.*`) make them, driven through the mixer "
                "(roll/pitch before yaw before thrust): by the vehicle from `MOMENT_CMD` (protocol `fsmc`), by the FC "
                "as `esc.RawCommand` (protocol `dronecan`); the motors start at hover and the loop holds every law to "
                "the airframe's limits, as with `airframe`"},
    ConfigField{"sensors", FSMC_CHOICE(fc.sensors, node::SensorSource, kSensorsNames), any(), "",
                "what the FC flies on: `state`, the plant's attitude and rates as a ready sample (`ATTITUDE` + "
                "`RATES`, or `ahrs.Solution`; the paper's full-state feedback, the default); `imu`, raw gyro, "
                "accelerometer and magnetometer samples from the vehicle's sensor models (`imu.*`, `mag.*`), "
                "from which the FC's estimator (`estimator.*`) makes the attitude (docs/estimator.md)"},
    ConfigField{"imu.errors", field::Boolean{FSMC_AT(bool, imu.errors)}, any(), "",
                "`sensors` `imu`: the sensor models' errors on (default, the figures of docs/sensors.md) or off "
                "(`false`: the ideal IMU and magnetometer, exactly the truth; `imu.latency_ticks` still applies); "
                "`--no-noise` switches off the disturbance only, never these"},
    ConfigField{"imu.gyro.noise_density", field::Number{FSMC_AT(double, imu.gyro.noiseDensity)}, closed(0.0, 1.0),
                "rad/s/√Hz", "gyro white noise density; σ per sample = density·√(1/(2·dt)) (ICM-42688-P: 0.0028 dps/√Hz)"},
    ConfigField{"imu.gyro.bias", field::Array3{FSMC_AT(Triple, imu.gyro.bias)}, closed(-1.0, 1.0), "rad/s",
                "gyro initial bias per axis (ICM-42688-P zero-rate output ±0.5 dps)"},
    ConfigField{"imu.gyro.bias_random_walk", field::Number{FSMC_AT(double, imu.gyro.biasRandomWalk)}, closed(0.0, 1.0),
                "rad/s/√s", "gyro bias random walk: a step of rw·√dt per sample, variance rw²·t"},
    ConfigField{"imu.gyro.scale", field::Array3{FSMC_AT(Triple, imu.gyro.scale)}, closed(-0.1, 0.1), "",
                "gyro scale-factor error per axis (0.005: +0.5 %)"},
    ConfigField{"imu.gyro.misalignment", field::Array3{FSMC_AT(Triple, imu.gyro.misalignment)}, closed(-0.1, 0.1), "",
                "gyro cross-axis sensitivity m_xy, m_xz, m_yz (the symmetric off-diagonal of the gain matrix)"},
    ConfigField{"imu.gyro.range", field::Number{FSMC_AT(double, imu.gyro.range)}, {0.0, 100.0, true, false}, "rad/s",
                "gyro full scale ±range: saturation and the 16-bit step range/32768 (±2000 dps = 34.907)"},
    ConfigField{"imu.gyro.quantize", field::Boolean{FSMC_AT(bool, imu.gyro.quantize)}, any(), "",
                "round the gyro to its 16-bit step"},
    ConfigField{"imu.accel.noise_density", field::Number{FSMC_AT(double, imu.accel.noiseDensity)}, closed(0.0, 1.0),
                "m/s²/√Hz", "accelerometer white noise density (ICM-42688-P: 70 µg/√Hz)"},
    ConfigField{"imu.accel.bias", field::Array3{FSMC_AT(Triple, imu.accel.bias)}, closed(-5.0, 5.0), "m/s²",
                "accelerometer initial bias per axis (ICM-42688-P zero-g offset ±20 mg)"},
    ConfigField{"imu.accel.bias_random_walk", field::Number{FSMC_AT(double, imu.accel.biasRandomWalk)},
                closed(0.0, 1.0), "m/s²/√s", "accelerometer bias random walk"},
    ConfigField{"imu.accel.scale", field::Array3{FSMC_AT(Triple, imu.accel.scale)}, closed(-0.1, 0.1), "",
                "accelerometer scale-factor error per axis"},
    ConfigField{"imu.accel.misalignment", field::Array3{FSMC_AT(Triple, imu.accel.misalignment)}, closed(-0.1, 0.1),
                "", "accelerometer cross-axis sensitivity m_xy, m_xz, m_yz"},
    ConfigField{"imu.accel.range", field::Number{FSMC_AT(double, imu.accel.range)}, {0.0, 2000.0, true, false}, "m/s²",
                "accelerometer full scale ±range (±16 g = 156.91)"},
    ConfigField{"imu.accel.quantize", field::Boolean{FSMC_AT(bool, imu.accel.quantize)}, any(), "",
                "round the accelerometer to its 16-bit step"},
    ConfigField{"imu.vibration", field::Number{FSMC_AT(double, imu.vibration)}, closed(0.0, 50.0), "m/s²",
                "with `actuators` `motors`: each rotor's vibration amplitude on the accelerometer at hover, "
                "∝ ω² (a sinusoid at the rotor's frequency in the body x-y plane); 0: none"},
    ConfigField{"imu.latency_ticks", FSMC_INTEGER(imu.latencyTicks, int), integers(0, 100), "ticks",
                "the IMU's sample reaches the FC this many ticks after it was measured"},
    ConfigField{"mag.rate_hz", field::Number{FSMC_AT(double, mag.rateHz)}, positive(), "Hz",
                "magnetometer output data rate (first tick at or after each 1/rate)", "(0, 1/dt] with `sensors` `imu`"},
    ConfigField{"mag.field", field::Number{FSMC_AT(double, mag.field)}, {0.0, 10.0, true, false}, "G",
                "the Earth's field strength at the vehicle (1 G = 100 µT)"},
    ConfigField{"mag.inclination", field::Number{FSMC_AT(double, mag.inclination)}, closed(-1.5707963267948966, 1.5707963267948966),
                "rad", "the field's dip below the horizon, positive down (northern hemisphere); default 60°"},
    ConfigField{"mag.declination", field::Number{FSMC_AT(double, mag.declination)}, closed(-3.141592653589793, 3.141592653589793),
                "rad", "magnetic north east of true north"},
    ConfigField{"mag.hard_iron", field::Array3{FSMC_AT(Triple, mag.hardIron)}, closed(-10.0, 10.0), "G",
                "hard-iron offset added in the body frame"},
    ConfigField{"mag.soft_iron", field::Array9{FSMC_AT(Nine, mag.softIron)}, closed(-10.0, 10.0), "",
                "soft-iron matrix S (row-major): m = S·m_body + hard iron", "each in [-10, 10]; det S > 0 with `sensors` `imu`"},
    ConfigField{"mag.noise", field::Number{FSMC_AT(double, mag.noise)}, closed(0.0, 1.0), "G",
                "magnetometer white noise σ per axis per sample (RM3100 at cycle count 200: 15 nT)"},
    ConfigField{"mag.range", field::Number{FSMC_AT(double, mag.range)}, {0.0, 100.0, true, false}, "G",
                "magnetometer full scale ±range per axis (RM3100: ±800 µT)"},
    ConfigField{"mag.resolution", field::Number{FSMC_AT(double, mag.resolution)}, closed(0.0, 1.0), "G",
                "magnetometer quantisation step (RM3100 at cycle count 200: 13 nT); 0: none"},
    ConfigField{"motors.tau", field::Number{FSMC_AT(double, motors.tau)}, closed(0.0, 1.0), "s",
                "first-order lag of each motor's thrust (0: none)"},
    ConfigField{"motors.esc_timeout", field::Number{FSMC_AT(double, motors.escTimeout)}, closed(0.0, 10.0), "s",
                "an ESC stops its motor this long after the last command (0: never)"},
    FSMC_LIVE_CHOICE("mixer.geometry", kGeometryNames, "quad X or quad + (the FC's mixer and the simulated motors)"),
    FSMC_LIVE_CHOICE("mixer.order", kMotorOrderNames, "motor numbering and spin directions (ArduPilot = PX4; Betaflight quad X only)"),
    FSMC_LIVE("mixer.arm_length", "centre of mass to motor axis"),
    FSMC_LIVE("mixer.c_t", "thrust coefficient: f = c_T ω²"),
    FSMC_LIVE("mixer.c_q", "drag-torque coefficient: yaw moment ±(c_Q / c_T) f", "> 0, c_Q / c_T ≤ 1 m"),
    FSMC_LIVE("mixer.max_thrust", "full thrust of one motor", "(0, 1000], ≥ m·g / 4"),
    FSMC_LIVE("mixer.mass", "vehicle mass: the collective is m·g (hover)"),
    FSMC_LIVE("mixer.thrust_expo", "thrust curve t = (1 − e)·c + e·c² of the command c (ArduPilot's `MOT_THST_EXPO`)"),
    ConfigField{"faults.loss", field::MessageTable{FSMC_AT(ProbTable, faults.loss)}, closed(0.0, 1.0), "",
                "probability that a frame of that message (DBC name, e.g. `MOMENT_CMD`) is dropped"},
    ConfigField{"faults.delay_ticks", field::MessageTicks{FSMC_AT(TickTable, faults.delayTicks)},
                integers(0, 1000), "ticks", "delay of every frame of that message"},
    ConfigField{"faults.duplicate", field::MessageTable{FSMC_AT(ProbTable, faults.duplicate)}, closed(0.0, 1.0),
                "", "probability that a frame is sent twice"},
    ConfigField{"faults.corrupt", field::MessageTable{FSMC_AT(ProbTable, faults.corrupt)}, closed(0.0, 1.0), "",
                "probability that one payload bit of a frame flips"},
    ConfigField{"faults.sensor_blackout", field::Window{FSMC_AT(OptWindow, faults.sensorBlackout)}, any(), "s",
                "no ATTITUDE/RATES frames in [t0, t1)"},
    ConfigField{"faults.bus_off", field::WindowList{FSMC_AT(Windows, faults.busOff)}, any(), "s",
                "bursts of bus-off: in each window every send on every node returns `IoResult::Error` and the "
                "frame is not delivered; the node's bus reports BusOff (errorState) and one bus-off entry per "
                "window (FC_CAN)"},
    ConfigField{"faults.sensor_stuck", field::Window{FSMC_AT(OptWindow, faults.sensorStuck)}, any(), "s",
                "ATTITUDE/RATES keep coming (fresh alive counters, valid CRCs) with the values of the last "
                "sample before t0"},
    ConfigField{"faults.sensor_noise.attitude_rad", field::Number{FSMC_AT(double, faults.sensorNoise.attitudeRad)},
                closed(0.0, 1.0), "rad", "σ of extra zero-mean Gaussian noise on the sensed φ, θ, ψ"},
    ConfigField{"faults.sensor_noise.rates_rad_s", field::Number{FSMC_AT(double, faults.sensorNoise.ratesRadS)},
                closed(0.0, 10.0), "rad/s", "σ of extra noise on the sensed P, Q, R"},
    ConfigField{"faults.sensor_noise.window", field::Window{FSMC_AT(OptWindow, faults.sensorNoise.window)}, any(),
                "s", "the extra noise only in [t0, t1); null: the whole run"},
    ConfigField{"faults.bus_kill.interface", FSMC_INTEGER(faults.busKill.interface, int), integers(0, 2), "",
                "the bus killed at `faults.bus_kill.t` (1 or 2; `dronecan.interfaces` 2): from then it delivers "
                "nothing either way and its controllers report error-passive; 0: none (default)"},
    ConfigField{"faults.bus_kill.t", field::Number{FSMC_AT(double, faults.busKill.t)}, nonNegative(), "s",
                "when the bus dies (its first tick at or after t)"},
    ConfigField{"faults.node_silence.node", FSMC_CHOICE(faults.nodeSilence.node, SilentNode, kSilentNodeNames), any(), "",
                "DroneCAN: the simulated node that falls silent: `ahrs` or `esc` (`none`: no fault, the default); "
                "in the window it sends nothing (NodeStatus too), it still receives"},
    ConfigField{"faults.node_silence.start", field::Number{FSMC_AT(double, faults.nodeSilence.start)}, nonNegative(),
                "s", "when the node falls silent (its first tick at or after it)"},
    ConfigField{"faults.node_silence.duration", field::Number{FSMC_AT(double, faults.nodeSilence.duration)},
                nonNegative(), "s", "how long it stays silent"},
    ConfigField{"faults.seed", field::Unsigned64{FSMC_AT(std::uint64_t, faults.seed)}, any(), "",
                "seed of the fault decisions and of the sensor noise", "0 … 2⁶⁴−1"},
};
// clang-format on
#undef FSMC_AT
#undef FSMC_CHOICE
#undef FSMC_INTEGER
#undef FSMC_LIVE
#undef FSMC_LIVE_CHOICE

/// The first parameter of node::kParamSchema that is not exactly one key of kFields; the schema's
/// size when each is.
constexpr std::size_t firstParamNotOneKey() {
    for (std::size_t i = 0; i < node::kParamSchema.size(); ++i) {
        int keys = 0;
        for (const ConfigField& f : kFields) keys += f.liveIndex == i ? 1 : 0;
        if (keys != 1) return i;
    }
    return node::kParamSchema.size();
}
static_assert(firstParamNotOneKey() == node::kParamSchema.size(),
              "every parameter the flight controller serves live (node::kParamSchema, fc_params.hpp) is one key "
              "of kFields: FSMC_LIVE(key, meaning) where its row of docs/sil.md goes");

/// s without the exponent's plus sign and leading zeros: 1e-05 -> 1e-5.
std::string trimExponent(std::string s) {
    if (const auto e = s.find('e'); e != std::string::npos) {
        std::size_t d = e + 1;
        if (d < s.size() && (s[d] == '+' || s[d] == '-')) {
            if (s[d] == '+') s.erase(d, 1); else ++d;
        }
        while (d + 1 < s.size() && s[d] == '0') s.erase(d, 1);
    }
    return s;
}

/// Shortest round-trip text of v, exponents without padding: 1e-5, 0.1, 3600, 3.2767.
std::string shortNumber(double v) {
    if (std::isinf(v)) return v > 0 ? "∞" : "−∞";
    char buf[32];
    const auto r = std::to_chars(buf, buf + sizeof buf, v);
    return trimExponent(std::string(buf, r.ptr));
}

/// v to six significant digits: 28.6479, 1e-5.
std::string sixDigits(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.6g", v);
    return trimExponent(buf);
}

std::string withUnit(const std::string& s, std::string_view unit) {
    return unit.empty() ? s : s + " " + std::string(unit);
}

void checkInterval(const ConfigField& f, double v, const std::string& what) {
    if (!f.range.contains(v)) fail(what + " must be " + withUnit(f.range.requirement(), f.unit));
}

std::string messageList() {
    std::string list;
    for (const auto& m : can::kFrames) list += (list.empty() ? "" : ", ") + std::string(m.name);
    return list;
}

void checkMessageName(std::string_view key, const std::string& name) {
    for (const auto& m : can::kFrames) {
        if (m.name == name) return;
    }
    fail("unknown message '" + name + "' in '" + std::string(key) + "' (messages: " + messageList() + ")");
}

void checkWindow(const TimeWindow& w, const std::string& what) {
    if (!(std::isfinite(w.first) && std::isfinite(w.second) && w.first >= 0.0 && w.second > w.first)) {
        fail("'" + what + "' must be a window [t0, t1] s with 0 <= t0 < t1");
    }
}

/// The field's own checks: its range (of each element or entry), window shapes, message names.
void checkField(const ConfigField& f, const SilConfig& c) {
    const std::string key(f.key);
    const std::string quoted = "'" + key + "'";
    std::visit(
        [&](const auto& ref) {
            using R = std::decay_t<decltype(ref)>;
            if constexpr (std::is_same_v<R, field::Number>) {
                checkInterval(f, valueAt(ref.at, c), quoted);
            } else if constexpr (std::is_same_v<R, field::OptionalNumber>) {
                const auto& v = valueAt(ref.at, c);
                if (v && !f.range.contains(*v)) {
                    fail(quoted + " must be " + withUnit(f.range.requirement(), f.unit) + ", or null for none");
                }
            } else if constexpr (std::is_same_v<R, field::Integer>) {
                checkInterval(f, static_cast<double>(ref.get(c)), quoted);
            } else if constexpr (std::is_same_v<R, field::Array3> || std::is_same_v<R, field::Array9>) {
                for (const double v : valueAt(ref.at, c)) checkInterval(f, v, "every element of " + quoted);
            } else if constexpr (std::is_same_v<R, field::Choice>) {
                const int v = ref.get(c);
                if (v < 0 || static_cast<std::size_t>(v) >= ref.names.size()) fail(quoted + " has no valid value");
            } else if constexpr (std::is_same_v<R, field::MessageTable> || std::is_same_v<R, field::MessageTicks>) {
                for (const auto& [name, v] : valueAt(ref.at, c)) {
                    checkMessageName(f.key, name);
                    checkInterval(f, static_cast<double>(v), "'" + key + "." + name + "'");
                }
            } else if constexpr (std::is_same_v<R, field::Window>) {
                if (const auto& w = valueAt(ref.at, c)) checkWindow(*w, key);
            } else if constexpr (std::is_same_v<R, field::WindowList>) {
                const auto& ws = valueAt(ref.at, c);
                for (std::size_t i = 0; i < ws.size(); ++i) checkWindow(ws[i], key + "[" + std::to_string(i) + "]");
            } else if constexpr (std::is_same_v<R, field::TargetList>) {
                const auto& ts = valueAt(ref.at, c);
                for (std::size_t i = 0; i < ts.size(); ++i) {
                    const std::string what = "'" + key + "[" + std::to_string(i) + "]'";
                    if (!(std::isfinite(ts[i].t) && ts[i].t > 0.0 && ts[i].t < c.duration)) {
                        fail(what + " must take effect at a time t with 0 < t < duration s");
                    }
                    if (i > 0 && !(ts[i].t > ts[i - 1].t)) fail(what + " must come after the setpoint before it");
                }
            } else if constexpr (std::is_same_v<R, field::NodeIdList>) {
                const auto& ids = valueAt(ref.at, c);
                std::size_t n = 0;
                for (std::size_t i = 0; i < ids.size(); ++i) {
                    if (ids[i] == 0) continue;
                    ++n;
                    checkInterval(f, static_cast<double>(ids[i]), "every element of " + quoted);
                    for (std::size_t j = 0; j < i; ++j) {
                        if (ids[j] == ids[i]) fail(quoted + " names node " + std::to_string(ids[i]) + " twice");
                    }
                }
                if (n == 0) fail(quoted + " must name at least one node");
            } else {
                static_assert(std::is_same_v<R, field::Unsigned64> || std::is_same_v<R, field::Boolean>,
                              "every field type is checked");
            }
        },
        f.ref);
}

std::string typeText(const FieldRef& ref) {
    return std::visit(
        [](const auto& r) -> std::string {
            using R = std::decay_t<decltype(r)>;
            if constexpr (std::is_same_v<R, field::Number>) return "number";
            if constexpr (std::is_same_v<R, field::OptionalNumber>) return "number or null";
            if constexpr (std::is_same_v<R, field::Integer> || std::is_same_v<R, field::Unsigned64>) return "integer";
            if constexpr (std::is_same_v<R, field::Boolean>) return "boolean";
            if constexpr (std::is_same_v<R, field::Array3>) return "[3]";
            if constexpr (std::is_same_v<R, field::Array9>) return "[9]";
            if constexpr (std::is_same_v<R, field::Choice>) return "string";
            if constexpr (std::is_same_v<R, field::MessageTable>) return "{message: number}";
            if constexpr (std::is_same_v<R, field::MessageTicks>) return "{message: integer}";
            if constexpr (std::is_same_v<R, field::Window>) return "[t0, t1] or null";
            if constexpr (std::is_same_v<R, field::WindowList>) return "[[t0, t1], …]";
            if constexpr (std::is_same_v<R, field::TargetList>) return "[[t, φ0, θ0, ψ0], …]";
            if constexpr (std::is_same_v<R, field::NodeIdList>) return "[node ID, …]";
        },
        ref);
}

std::string rangeText(const ConfigField& f) {
    if (!f.rangeNote.empty()) return std::string(f.rangeNote);
    if (const auto* ch = std::get_if<field::Choice>(&f.ref)) {
        std::string s;
        for (const auto n : ch->names) s.append(s.empty() ? "`" : ", `").append(n).append("`");
        return s;
    }
    if (std::holds_alternative<field::Window>(f.ref)) return "0 ≤ t0 < t1";
    if (std::holds_alternative<field::WindowList>(f.ref)) return "0 ≤ t0 < t1 each";
    const bool each = std::holds_alternative<field::Array3>(f.ref) && f.range.lo > -kInf;
    return f.range.text() + (each ? " each" : "");
}

template <class E, std::size_t N>
std::string_view nameIn(E v, const std::array<std::string_view, N>& names) noexcept {
    const auto i = static_cast<std::size_t>(v);
    return i < N ? names[i] : std::string_view("?");
}

}  // namespace

// ---- Interval ----------------------------------------------------------------------------------
bool Interval::contains(double v) const noexcept {
    if (!std::isfinite(v)) return false;
    if (loOpen ? !(v > lo) : !(v >= lo)) return false;
    if (hiOpen ? !(v < hi) : !(v <= hi)) return false;
    return !integer || v == std::floor(v);
}

std::string Interval::text() const {
    const bool lower = std::isfinite(lo), upper = std::isfinite(hi);
    if (!lower && !upper) return "any";
    std::string s;
    if (integer && lower && upper) return s.append(shortNumber(lo)).append(" … ").append(shortNumber(hi));
    if (!upper) return s.append(loOpen ? "> " : "≥ ").append(shortNumber(lo));
    if (!lower) return s.append(hiOpen ? "< " : "≤ ").append(shortNumber(hi));
    return s.append(loOpen ? "(" : "[").append(shortNumber(lo)).append(", ").append(shortNumber(hi)).append(hiOpen ? ")" : "]");
}

std::string Interval::requirement() const {
    const std::string t = text();
    const bool interval = std::isfinite(lo) && std::isfinite(hi);
    return interval ? "in " + t : t;
}

// ---- the table ---------------------------------------------------------------------------------
std::span<const ConfigField> configFields() noexcept { return kFields; }

const ConfigField* findConfigField(std::string_view key) noexcept {
    for (const ConfigField& f : kFields) {
        if (f.key == key) return &f;
    }
    return nullptr;
}

std::span<const std::string_view> choiceNames(std::string_view key) {
    const ConfigField* f = findConfigField(key);
    const auto* ch = f != nullptr ? std::get_if<field::Choice>(&f->ref) : nullptr;
    if (ch == nullptr) throw std::logic_error("config: '" + std::string(key) + "' is not a choice");
    return ch->names;
}

std::string_view nameOf(ControllerKind v) noexcept { return nameIn(v, kControllerNames); }
std::string_view nameOf(Numeric v) noexcept { return nameIn(v, kNumericNames); }
std::string_view nameOf(Transport v) noexcept { return nameIn(v, kTransportNames); }
std::string_view nameOf(Protocol v) noexcept { return nameIn(v, kProtocolNames); }
std::string_view nameOf(Switching v) noexcept { return nameIn(v, kSwitchingNames); }
std::string_view nameOf(Conjunction v) noexcept { return nameIn(v, kConjunctionNames); }
int choiceIndex(const ConfigField& f, std::string_view text) {
    const auto* ch = std::get_if<field::Choice>(&f.ref);
    if (ch == nullptr) throw std::logic_error("config: '" + std::string(f.key) + "' is not a choice");
    for (std::size_t i = 0; i < ch->names.size(); ++i) {
        if (ch->names[i] == text) return static_cast<int>(i);
    }
    std::string msg = "'";
    msg.append(f.key).append("' must be ");
    for (std::size_t i = 0; i < ch->names.size(); ++i) {
        msg.append(i == 0 ? "\"" : (i + 1 == ch->names.size() ? " or \"" : ", \"")).append(ch->names[i]).append("\"");
    }
    fail(msg.append(", not \"").append(text).append("\""));
}

ControllerKind parseControllerKind(std::string_view text) {
    return static_cast<ControllerKind>(choiceIndex(*findConfigField("controller"), text));
}
Numeric parseNumeric(std::string_view text) {
    return static_cast<Numeric>(choiceIndex(*findConfigField("numeric"), text));
}
Protocol parseProtocol(std::string_view text) {
    return static_cast<Protocol>(choiceIndex(*findConfigField("protocol"), text));
}

std::string configKeyTableMarkdown() {
    std::string s = "| key | type | unit | range | meaning |\n|---|---|---|---|---|\n";
    for (const ConfigField& f : kFields) {
        s.append("| `").append(f.key).append("` | ").append(typeText(f.ref)).append(" | ");
        s.append(f.unit.empty() ? std::string_view("–") : f.unit).append(" | ").append(rangeText(f)).append(" | ");
        s.append(f.meaning).append(" |\n");
    }
    return s;
}

std::string liveParamTableMarkdown() {
    std::string s = "| index | name | config.json key | unit | range | default |\n|---|---|---|---|---|---|\n";
    const node::FcConfig defaults{};
    for (std::size_t i = 0; i < node::kParams.size(); ++i) {
        const node::ParamInfo& p = node::kParams[i];
        const node::ParamSlot at = node::paramSlot(i);
        const node::ParamSpec& spec = node::kParamSchema[at.spec];
        const ConfigField& f = *findConfigField(spec.key);  // every parameter is a key (static_assert)
        std::string key("`");
        key.append(spec.key).append("`");
        if (spec.count() > 1) key.append("[").append(std::to_string(at.element)).append("]");
        const double d = p.get(defaults);
        std::string range, value = p.type == node::ParamType::Integer ? std::to_string(static_cast<std::int64_t>(d))
                                                                      : sixDigits(d);
        if (const auto* ch = std::get_if<field::Choice>(&f.ref)) {
            // The bus carries the enumeration's value.
            for (std::size_t k = 0; k < ch->names.size(); ++k) {
                range.append(k == 0 ? "" : ", ").append(std::to_string(k)).append(" (`").append(ch->names[k]).append("`)");
            }
            value.append(" (`").append(ch->names[static_cast<std::size_t>(d)]).append("`)");
        } else {
            range = f.rangeNote.empty() ? f.range.text() : std::string(f.rangeNote);
        }
        s.append("| ").append(std::to_string(i)).append(" | `").append(p.name).append("` | ").append(key).append(" | ");
        s.append(spec.unit.empty() ? std::string_view("–") : spec.unit).append(" | ").append(range).append(" | ");
        s.append(value).append(" |\n");
    }
    return s;
}

// ---- SilConfig ---------------------------------------------------------------------------------
SilConfig defaultConfig() { return SilConfig{}; }

void requireNoSetpoints(const SilConfig& c, const std::string& where) {
    if (c.dronecanInterfaces != 1) {
        fail("'dronecan.interfaces' 2 runs only in fsmc-sil's in-process run (two virtual buses), not " + where +
             ": a real node's second interface is its own (leave the key at 1)");
    }
    if (c.vehicleDronecan.dynamicIds) {
        fail("'dronecan.dynamic_ids' runs only in fsmc-sil's in-process run (its flight starts once the AHRS node "
             "has its ID), not " + where + ": leave the key false for static IDs");
    }
    if (c.setpoints.empty()) return;
    fail("'setpoints' are played only by fsmc-sil in process (transport hal or can), not " + where +
         ": send them with fsmc-send --schedule");
}

std::int64_t tickCount(const SilConfig& c) { return std::llround(c.duration / c.dt()); }

void validate(const SilConfig& c) {
    for (const ConfigField& f : kFields) checkField(f, c);
    // What one key cannot say alone.
    const control::ControllerConfig& ctl = c.controller();
    if (tickCount(c) < 1) fail("'duration' must cover at least one tick of 'dt'");
    // Interim (issue 24 in progress): the fsmc protocol's FC node does not take IMU_GYRO/IMU_ACCEL/MAG
    // yet; refuse rather than fly without a sample. Transport hal (the bare loop on the estimate) and
    // DroneCAN (ahrs.RawIMU) fly it.
    if (c.fc.sensors == node::SensorSource::Imu && c.protocol == Protocol::Fsmc && c.transport == Transport::Can) {
        fail("'sensors' \"imu\" on protocol \"fsmc\" needs transport \"hal\" in this build (the fsmc FC node "
             "does not take IMU_GYRO, IMU_ACCEL and MAG yet)");
    }
    if (c.fc.sensors == node::SensorSource::Imu) {
        if (c.mag.rateHz * c.dt() > 1.0 + 1e-9) fail("'mag.rate_hz' must be at most 1/dt with 'sensors' \"imu\" (the magnetometer samples on a tick)");
        const auto& m = c.mag.softIron;
        const double det = m[0] * (m[4] * m[8] - m[5] * m[7]) - m[1] * (m[3] * m[8] - m[5] * m[6]) +
                           m[2] * (m[3] * m[7] - m[4] * m[6]);
        if (!(det > 1e-6)) {
            fail("'mag.soft_iron' must have a positive determinant with 'sensors' \"imu\" (a distortion, not a reflection or a collapse)");
        }
    }
    const auto checkTargetOf = [&](const Triple& t, const std::string& what) {
        switch (control::checkTarget<double>(Eigen::Vector3d(t[0], t[1], t[2]), ctl.pitchLimit)) {
            case control::TargetCheck::Accepted: break;
            case control::TargetCheck::NonFinite: fail(what + "the target must be finite");
            case control::TargetCheck::PitchAtLimit: fail(what + "the pitch target must lie strictly inside +-pitch_limit");
            case control::TargetCheck::OutOfRange: fail(what + "the bank and heading targets must lie in [-pi, pi] rad");
        }
    };
    checkTargetOf(ctl.target, "");
    for (std::size_t i = 0; i < c.setpoints.size(); ++i) {
        checkTargetOf(c.setpoints[i].target, "'setpoints[" + std::to_string(i) + "]': ");
    }
    if (!(std::abs(c.plant.initialAttitude[1]) < 1.5707963267948966)) {
        fail("the initial pitch must lie strictly inside +-pi/2");
    }
    if (!(c.plant.jxz * c.plant.jxz < c.plant.inertia[0] * c.plant.inertia[2])) {
        fail("'plant_jxz' must satisfy plant_jxz^2 < Jx * Jz");
    }
    if (!(c.fc.telemetryHz <= 1.0 / c.dt() + 1e-9)) fail("'telemetry_hz' must be in [0, 1/dt] Hz");
    // The mixer is the flight controller's (DroneCAN motors) and the simulated motors': always checked.
    switch (control::checkMixerConfig(c.fc.mixer)) {
        case control::MixerCheck::Ok: break;
        case control::MixerCheck::Coefficients: fail("'mixer.c_q' / 'mixer.c_t' must be in (0, 1] m");
        case control::MixerCheck::HoverAboveMax:
            fail("'mixer.max_thrust' must be at least mixer.mass * g / 4 (the vehicle must hover)");
        case control::MixerCheck::OrderNotForFrame: fail("'mixer.order' \"betaflight\" needs 'mixer.geometry' \"x\"");
        default: fail("'mixer.*' do not describe a mixer");  // the per-key ranges catch the rest
    }
    if (c.fc.actuators != node::Actuators::Moments && c.fc.momentLimit != node::FcConfig{}.momentLimit) {
        const std::array<double, 3> a = node::momentLimitsInForce(c.fc);
        char buf[160];
        std::snprintf(buf, sizeof buf, "%.5g, %.5g, %.5g N m", a[0], a[1], a[2]);
        fail(std::string("'moment_limit' applies with 'actuators' \"moments\" only: with \"") +
             std::string(kActuatorsNames[static_cast<std::size_t>(c.fc.actuators)]) +
             "\" the limits are the airframe's at hover, from 'mixer.*' (" + buf + ")");
    }
    if (c.faults.nodeSilence.node != SilentNode::None && c.protocol != Protocol::Dronecan) {
        fail("'faults.node_silence' needs protocol \"dronecan\": it silences one of the simulated DroneCAN nodes "
             "(the AHRS or the ESC node)");
    }
    // The protocol's own rules (DroneCAN's transport, IDs and bus load), each refusal saying why.
    withProfile(c.protocol, [&]<class Profile>(Profile) { Profile::validate(c); });
    if (c.dronecanInterfaces != 1 && c.protocol != Protocol::Dronecan) {
        fail("'dronecan.interfaces' 2 needs protocol \"dronecan\": the fsmc protocol's nodes have one CAN "
             "interface (its E2E receivers would refuse every frame's second copy as a repeated alive counter)");
    }
    if (c.faults.busKill.any() && c.dronecanInterfaces < 2) {
        fail("'faults.bus_kill' needs 'dronecan.interfaces' 2: killing the only bus leaves nothing to fly on "
             "('faults.bus_off' models a dead bus of one)");
    }
    if (c.faults.any() && c.transport != Transport::Can) {
        fail("fault injection needs transport \"can\" (--transport can: the faults act on CAN frames)");
    }
}

}  // namespace fsmc::sim
