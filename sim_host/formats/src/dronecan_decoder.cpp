// DroneCAN transfers -> named fields (see the header).
#include "fsmc/sim/dronecan_decoder.hpp"

#include "fsmc/dronecan/node_io.hpp"
#include "fsmc/dronecan/types.hpp"

#include <array>
#include <charconv>
#include <cinttypes>
#include <cstdio>

namespace fsmc::sim {

namespace dc = fsmc::dronecan;

namespace {

/// The receive table; row 13 is fsmc.AttitudeTarget, whose ID is configurable.
constexpr std::size_t kAttitudeTargetRow = 13;
constexpr std::array<dc::KnownType, kDronecanLogTypeCount> kLogTypes{
    dc::messageType<dc::NodeStatus>(),
    dc::requestType<dc::GetNodeInfo>(),
    dc::responseType<dc::GetNodeInfo>(),
    dc::requestType<dc::RestartNode>(),
    dc::responseType<dc::RestartNode>(),
    dc::requestType<dc::ParamGetSet>(),
    dc::responseType<dc::ParamGetSet>(),
    dc::requestType<dc::ParamExecuteOpcode>(),
    dc::responseType<dc::ParamExecuteOpcode>(),
    dc::messageType<dc::AhrsSolution>(),
    dc::messageType<dc::ActuatorArrayCommand>(),
    dc::messageType<dc::EscRawCommand>(),
    dc::messageType<dc::SafetyArmingStatus>(),
    dc::messageType<dc::AttitudeTarget>(),
    dc::messageType<dc::EscStatus>(),
    dc::messageType<dc::IndicationSafetyState>(),
    dc::messageType<dc::DynamicNodeIdAllocation>(),
    dc::messageType<dc::DebugLogMessage>(),
    dc::messageType<dc::GlobalTimeSync>(),
    dc::messageType<dc::AhrsRawIMU>(),
    dc::messageType<dc::AhrsMagneticFieldStrength2>(),
};
static_assert(kLogTypes[kAttitudeTargetRow].dataTypeId == dc::AttitudeTarget::kDataTypeId);

class Fields {
public:
    explicit Fields(std::vector<DronecanField>& out) : out_(out) {}
    void u(std::string name, std::uint64_t v) { out_.push_back({std::move(name), std::to_string(v)}); }
    void i(std::string name, std::int64_t v) { out_.push_back({std::move(name), std::to_string(v)}); }
    void f(std::string name, double v) {
        char buf[40];
        std::snprintf(buf, sizeof buf, "%.9g", v);
        out_.push_back({std::move(name), buf});
    }
    void s(std::string name, std::string v) { out_.push_back({std::move(name), std::move(v)}); }

private:
    std::vector<DronecanField>& out_;
};

/// Text as received, bytes outside printable ASCII (and the backslash) as \xHH.
template <std::size_t N>
std::string text(const dc::BoundedArray<std::uint8_t, N>& a) {
    std::string out;
    for (const char c : dc::textView(a)) {
        const auto b = static_cast<unsigned char>(c);
        if (b >= 0x20 && b < 0x7F && b != '\\') {
            out += c;
        } else {
            char buf[8];
            std::snprintf(buf, sizeof buf, "\\x%02X", b);
            out += buf;
        }
    }
    return out;
}

std::string_view valueType(dc::ParamValue::Tag t) {
    switch (t) {
        case dc::ParamValue::Tag::Empty: return "empty";
        case dc::ParamValue::Tag::IntegerValue: return "integer";
        case dc::ParamValue::Tag::RealValue: return "real";
        case dc::ParamValue::Tag::BooleanValue: return "boolean";
        case dc::ParamValue::Tag::StringValue: return "string";
    }
    return "?";
}

std::string valueText(const dc::ParamValue& v) {
    char buf[40];
    switch (v.tag) {
        case dc::ParamValue::Tag::Empty: return "";
        case dc::ParamValue::Tag::IntegerValue: return std::to_string(v.integer_value);
        case dc::ParamValue::Tag::RealValue: std::snprintf(buf, sizeof buf, "%.9g", double{v.real_value}); return buf;
        case dc::ParamValue::Tag::BooleanValue: return std::to_string(unsigned{v.boolean_value});
        case dc::ParamValue::Tag::StringValue: return text(v.string_value);
    }
    return "";
}

std::string numericText(const dc::ParamNumericValue& v) {
    char buf[40];
    switch (v.tag) {
        case dc::ParamNumericValue::Tag::Empty: return "";
        case dc::ParamNumericValue::Tag::IntegerValue: return std::to_string(v.integer_value);
        case dc::ParamNumericValue::Tag::RealValue: std::snprintf(buf, sizeof buf, "%.9g", double{v.real_value}); return buf;
    }
    return "";
}

void fieldsOf(Fields& o, const dc::NodeStatus& v, const std::string& prefix = "") {
    o.u(prefix + "uptime_sec", v.uptime_sec);
    o.u(prefix + "health", v.health);
    o.u(prefix + "mode", v.mode);
    o.u(prefix + "sub_mode", v.sub_mode);
    o.u(prefix + "vendor_specific_status_code", v.vendor_specific_status_code);
}

void fieldsOf(Fields&, const dc::GetNodeInfo::Request&) {}

void fieldsOf(Fields& o, const dc::GetNodeInfo::Response& v) {
    o.s("name", text(v.name));
    const auto& sw = v.software_version;
    o.s("software_version", std::to_string(unsigned{sw.major}) + "." + std::to_string(unsigned{sw.minor}));
    o.u("software_version.optional_field_flags", sw.optional_field_flags);
    char buf[24];
    std::snprintf(buf, sizeof buf, "%08" PRIx32, sw.vcs_commit);
    o.s("vcs_commit", buf);
    std::snprintf(buf, sizeof buf, "%016" PRIx64, sw.image_crc);
    o.s("image_crc", buf);
    const auto& hw = v.hardware_version;
    o.s("hardware_version", std::to_string(unsigned{hw.major}) + "." + std::to_string(unsigned{hw.minor}));
    std::string uid;
    for (const auto b : hw.unique_id) {
        std::snprintf(buf, sizeof buf, "%02x", unsigned{b});
        uid += buf;
    }
    o.s("unique_id", uid);
    o.u("certificate_of_authenticity.size", hw.certificate_of_authenticity.size);
    fieldsOf(o, v.status, "status.");
}

void fieldsOf(Fields& o, const dc::RestartNode::Request& v) { o.u("magic_number", v.magic_number); }
void fieldsOf(Fields& o, const dc::RestartNode::Response& v) { o.u("ok", v.ok ? 1 : 0); }

void fieldsOf(Fields& o, const dc::ParamGetSet::Request& v) {
    o.u("index", v.index);
    o.s("name", text(v.name));
    o.s("value_type", std::string(valueType(v.value.tag)));
    o.s("value", valueText(v.value));
}

void fieldsOf(Fields& o, const dc::ParamGetSet::Response& v) {
    o.s("name", text(v.name));
    o.s("value_type", std::string(valueType(v.value.tag)));
    o.s("value", valueText(v.value));
    o.s("default_value", valueText(v.default_value));
    o.s("min_value", numericText(v.min_value));
    o.s("max_value", numericText(v.max_value));
}

void fieldsOf(Fields& o, const dc::ParamExecuteOpcode::Request& v) {
    o.u("opcode", v.opcode);
    o.i("argument", v.argument);
}
void fieldsOf(Fields& o, const dc::ParamExecuteOpcode::Response& v) {
    o.i("argument", v.argument);
    o.u("ok", v.ok ? 1 : 0);
}

template <std::size_t N>
void covariance(Fields& o, const std::string& name, const dc::BoundedArray<float, N>& a) {
    for (std::size_t k = 0; k < a.size && k < N; ++k) o.f(name + "[" + std::to_string(k) + "]", a.items[k]);
}

void fieldsOf(Fields& o, const dc::AhrsSolution& v) {
    o.u("timestamp_usec", v.timestamp.usec);
    static constexpr std::array<const char*, 4> kXyzw{"x", "y", "z", "w"};
    for (std::size_t k = 0; k < 4; ++k) o.f(std::string("orientation.") + kXyzw[k], v.orientation_xyzw[k]);
    covariance(o, "orientation_covariance", v.orientation_covariance);
    for (std::size_t k = 0; k < 3; ++k) o.f(std::string("angular_velocity.") + kXyzw[k], v.angular_velocity[k]);
    covariance(o, "angular_velocity_covariance", v.angular_velocity_covariance);
    for (std::size_t k = 0; k < 3; ++k) o.f(std::string("linear_acceleration.") + kXyzw[k], v.linear_acceleration[k]);
    covariance(o, "linear_acceleration_covariance", v.linear_acceleration_covariance);
}

/// Three components as name.x, name.y, name.z (body frame: x forward, y right, z down).
void xyz(Fields& o, const std::string& name, const std::array<float, 3>& v) {
    static constexpr std::array<const char*, 3> kXyz{".x", ".y", ".z"};
    for (std::size_t k = 0; k < 3; ++k) o.f(name + kXyz[k], v[k]);
}

// ahrs.RawIMU: the latest samples are float16 (rad/s, m/s^2: 11 significant bits, 2^-10 relative,
// e.g. 0.0078 m/s^2 at 9.8); the integrals float32 over integration_interval seconds (non-positive:
// none, the integrals are then meaningless and printed as sent).
void fieldsOf(Fields& o, const dc::AhrsRawIMU& v) {
    o.u("timestamp_usec", v.timestamp.usec);
    o.f("integration_interval", v.integration_interval);
    xyz(o, "rate_gyro_latest", v.rate_gyro_latest);
    xyz(o, "rate_gyro_integral", v.rate_gyro_integral);
    xyz(o, "accelerometer_latest", v.accelerometer_latest);
    xyz(o, "accelerometer_integral", v.accelerometer_integral);
    covariance(o, "covariance", v.covariance);
}

// ahrs.MagneticFieldStrength2: the field in gauss (float16), body frame.
void fieldsOf(Fields& o, const dc::AhrsMagneticFieldStrength2& v) {
    o.u("sensor_id", v.sensor_id);
    xyz(o, "magnetic_field_ga", v.magnetic_field_ga);
    covariance(o, "magnetic_field_covariance", v.magnetic_field_covariance);
}

void fieldsOf(Fields& o, const dc::ActuatorArrayCommand& v) {
    for (std::size_t k = 0; k < v.commands.size && k < dc::ActuatorArrayCommand::kMaxCommands; ++k) {
        const std::string p = "commands[" + std::to_string(k) + "].";
        const auto& c = v.commands.items[k];
        o.u(p + "actuator_id", c.actuator_id);
        o.u(p + "command_type", c.command_type);
        o.f(p + "command_value", c.command_value);
    }
}

void fieldsOf(Fields& o, const dc::EscRawCommand& v) {
    for (std::size_t k = 0; k < v.cmd.size && k < dc::EscRawCommand::kMaxCmd; ++k) {
        o.i("cmd" + std::to_string(k), v.cmd.items[k]);
    }
}

void fieldsOf(Fields& o, const dc::AttitudeTarget& v) {
    o.f("roll", v.roll);
    o.f("pitch", v.pitch);
    o.f("yaw", v.yaw);
}

std::string hexBytes(const dc::BoundedArray<std::uint8_t, 16>& a) {
    std::string out;
    char buf[4];
    for (std::size_t k = 0; k < a.size && k < 16; ++k) {
        std::snprintf(buf, sizeof buf, "%02x", unsigned{a.items[k]});
        out += buf;
    }
    return out;
}

// esc.Status: one field set per ESC, named by its index ("esc3.rpm"), so that a table of the CSV
// by field has the columns of each ESC side by side, as cmd0..cmdN are for RawCommand.
void fieldsOf(Fields& o, const dc::EscStatus& v, const DronecanDecodeContext&) {
    const std::string p = "esc" + std::to_string(unsigned{v.esc_index}) + ".";
    o.u("esc_index", v.esc_index);
    o.u(p + "error_count", v.error_count);
    o.f(p + "voltage", v.voltage);                     // V
    o.f(p + "current", v.current);                     // A
    o.f(p + "temperature", v.temperature);             // K, as sent
    o.f(p + "temperature_c", double{v.temperature} - 273.15);  // °C
    o.i(p + "rpm", v.rpm);
    o.u(p + "power_rating_pct", v.power_rating_pct);
}

std::string_view armingName(std::uint8_t s) {
    if (s == dc::SafetyArmingStatus::kStatusDisarmed) return "DISARMED";
    if (s == dc::SafetyArmingStatus::kStatusFullyArmed) return "FULLY_ARMED";
    return "other";
}

void fieldsOf(Fields& o, const dc::SafetyArmingStatus& v, const DronecanDecodeContext&) {
    o.u("status", v.status);
    o.s("status_name", std::string(armingName(v.status)));
}

void fieldsOf(Fields& o, const dc::IndicationSafetyState& v, const DronecanDecodeContext&) {
    o.u("status", v.status);
    o.s("status_name", v.status == dc::IndicationSafetyState::kStatusSafetyOn    ? "SAFETY_ON"
                       : v.status == dc::IndicationSafetyState::kStatusSafetyOff ? "SAFETY_OFF"
                                                                                 : "other");
}

// dynamic_node_id.Allocation (specification 6, "Dynamic node ID allocation"): an anonymous one is
// a node's request (node_id its preferred ID, 0 none; stage 1 with first_part_of_unique_id, else
// the follow-up after the allocator echoed 6 (stage 2) or 12 (stage 3) bytes); one from a node is
// the allocator's answer (node_id the allocated ID, 0 until the whole unique ID has been received;
// unique_id the bytes received so far).
void fieldsOf(Fields& o, const dc::DynamicNodeIdAllocation& v, const DronecanDecodeContext& ctx) {
    if (ctx.anonymous) {
        const unsigned stage = v.first_part_of_unique_id ? 1u : (ctx.allocatorUidBytes >= 12 ? 3u : 2u);
        o.s("role", "request");
        o.u("stage", stage);
        o.u("preferred_node_id", v.node_id);
        o.u("first_part_of_unique_id", v.first_part_of_unique_id ? 1 : 0);
        o.s("unique_id", hexBytes(v.unique_id));
    } else {
        o.s("role", "allocator");
        o.u("allocated_node_id", v.node_id);
        o.s("unique_id", hexBytes(v.unique_id));
        o.u("unique_id_bytes", v.unique_id.size);
    }
}

std::string_view levelName(std::uint8_t v) {
    switch (v) {
        case dc::DebugLogLevel::kDebug: return "DEBUG";
        case dc::DebugLogLevel::kInfo: return "INFO";
        case dc::DebugLogLevel::kWarning: return "WARNING";
        case dc::DebugLogLevel::kError: return "ERROR";
        default: return "other";
    }
}

void fieldsOf(Fields& o, const dc::DebugLogMessage& v, const DronecanDecodeContext&) {
    o.u("level", v.level.value);
    o.s("level_name", std::string(levelName(v.level.value)));
    o.s("source", text(v.source));
    o.s("text", text(v.text));
}

void fieldsOf(Fields& o, const dc::GlobalTimeSync& v, const DronecanDecodeContext&) {
    o.u("previous_transmission_timestamp_usec", v.previous_transmission_timestamp_usec);
}

/// The types whose fields need no context.
template <class T>
void fieldsOf(Fields& o, const T& v, const DronecanDecodeContext&) {
    fieldsOf(o, v);
}

template <class T>
DronecanDecoded run(std::string_view name, std::span<const std::uint8_t> payload, const DronecanDecodeContext& ctx) {
    DronecanDecoded d;
    d.typeName = name;
    T value{};
    const dc::Error e = dc::decode(payload, value);
    if (e != dc::Error::None) {
        d.error = std::string(dc::errorName(e));
        return d;
    }
    Fields o(d.fields);
    fieldsOf(o, value, ctx);
    return d;
}

/// Calls `fn.template operator()<T>(name)` for the codec type of (data type ID, kind).
template <class Fn>
auto dispatch(std::uint16_t id, dc::TransferKind kind, const DronecanTypeIds& ids, Fn&& fn)
    -> std::optional<decltype(fn.template operator()<dc::NodeStatus>(std::string_view{}))> {
    using K = dc::TransferKind;
    const bool req = kind == K::Request, resp = kind == K::Response, msg = kind == K::Message;
    // The configurable type first: a configured ID is refused when it is another decoded type's.
    if (msg && id == ids.attitudeTarget) return fn.template operator()<dc::AttitudeTarget>(dc::AttitudeTarget::kFullName);
    if (msg && id == dc::EscStatus::kDataTypeId) return fn.template operator()<dc::EscStatus>(dc::EscStatus::kFullName);
    if (msg && id == dc::IndicationSafetyState::kDataTypeId) {
        return fn.template operator()<dc::IndicationSafetyState>(dc::IndicationSafetyState::kFullName);
    }
    if (msg && id == dc::DynamicNodeIdAllocation::kDataTypeId) {
        return fn.template operator()<dc::DynamicNodeIdAllocation>(dc::DynamicNodeIdAllocation::kFullName);
    }
    if (msg && id == dc::DebugLogMessage::kDataTypeId) return fn.template operator()<dc::DebugLogMessage>(dc::DebugLogMessage::kFullName);
    if (msg && id == dc::GlobalTimeSync::kDataTypeId) return fn.template operator()<dc::GlobalTimeSync>(dc::GlobalTimeSync::kFullName);
    if (msg && id == dc::NodeStatus::kDataTypeId) return fn.template operator()<dc::NodeStatus>(dc::NodeStatus::kFullName);
    if (msg && id == dc::AhrsSolution::kDataTypeId) return fn.template operator()<dc::AhrsSolution>(dc::AhrsSolution::kFullName);
    if (msg && id == dc::AhrsRawIMU::kDataTypeId) return fn.template operator()<dc::AhrsRawIMU>(dc::AhrsRawIMU::kFullName);
    if (msg && id == dc::AhrsMagneticFieldStrength2::kDataTypeId) {
        return fn.template operator()<dc::AhrsMagneticFieldStrength2>(dc::AhrsMagneticFieldStrength2::kFullName);
    }
    if (msg && id == dc::ActuatorArrayCommand::kDataTypeId) {
        return fn.template operator()<dc::ActuatorArrayCommand>(dc::ActuatorArrayCommand::kFullName);
    }
    if (msg && id == dc::EscRawCommand::kDataTypeId) return fn.template operator()<dc::EscRawCommand>(dc::EscRawCommand::kFullName);
    if (msg && id == dc::SafetyArmingStatus::kDataTypeId) return fn.template operator()<dc::SafetyArmingStatus>(dc::SafetyArmingStatus::kFullName);
    if (req && id == dc::GetNodeInfo::kDataTypeId) return fn.template operator()<dc::GetNodeInfo::Request>(dc::GetNodeInfo::kFullName);
    if (resp && id == dc::GetNodeInfo::kDataTypeId) return fn.template operator()<dc::GetNodeInfo::Response>(dc::GetNodeInfo::kFullName);
    if (req && id == dc::RestartNode::kDataTypeId) return fn.template operator()<dc::RestartNode::Request>(dc::RestartNode::kFullName);
    if (resp && id == dc::RestartNode::kDataTypeId) return fn.template operator()<dc::RestartNode::Response>(dc::RestartNode::kFullName);
    if (req && id == dc::ParamGetSet::kDataTypeId) return fn.template operator()<dc::ParamGetSet::Request>(dc::ParamGetSet::kFullName);
    if (resp && id == dc::ParamGetSet::kDataTypeId) return fn.template operator()<dc::ParamGetSet::Response>(dc::ParamGetSet::kFullName);
    if (req && id == dc::ParamExecuteOpcode::kDataTypeId) {
        return fn.template operator()<dc::ParamExecuteOpcode::Request>(dc::ParamExecuteOpcode::kFullName);
    }
    if (resp && id == dc::ParamExecuteOpcode::kDataTypeId) {
        return fn.template operator()<dc::ParamExecuteOpcode::Response>(dc::ParamExecuteOpcode::kFullName);
    }
    return std::nullopt;
}

}  // namespace

DronecanTypeIds::DronecanTypeIds() noexcept : attitudeTarget(dc::AttitudeTarget::kDataTypeId) {}

bool parseDronecanTypeId(const std::string& assignment, DronecanTypeIds& ids, std::string& error) {
    const auto eq = assignment.find('=');
    const std::string name = assignment.substr(0, eq);
    if (eq == std::string::npos || name != dc::AttitudeTarget::kFullName) {
        error = "--dronecan-type-id '" + assignment + "': want fsmc.AttitudeTarget=ID (the one configurable type)";
        return false;
    }
    const std::string num = assignment.substr(eq + 1);
    unsigned long v = 0;
    const auto [end, ec] = std::from_chars(num.data(), num.data() + num.size(), v);
    if (num.empty() || ec != std::errc{} || end != num.data() + num.size() || v > 65535) {
        error = "--dronecan-type-id '" + assignment + "': the ID must be a message data type ID 0..65535";
        return false;
    }
    const auto id = static_cast<std::uint16_t>(v);
    for (std::size_t k = 0; k < kLogTypes.size(); ++k) {
        const dc::KnownType& r = kLogTypes[k];
        if (k != kAttitudeTargetRow && r.kind == dc::TransferKind::Message && r.dataTypeId == id) {
            DronecanTypeIds defaults;
            error = "--dronecan-type-id '" + assignment + "': " + std::to_string(id) + " is " +
                    std::string(*dronecanTypeName(id, dc::TransferKind::Message, defaults)) + "'s ID";
            return false;
        }
    }
    ids.attitudeTarget = id;
    return true;
}

std::array<dc::KnownType, kDronecanLogTypeCount> dronecanLogTypes(const DronecanTypeIds& ids) {
    auto rows = kLogTypes;
    rows[kAttitudeTargetRow].dataTypeId = ids.attitudeTarget;
    return rows;
}

dc::TypeTable dronecanLogTable() noexcept { return dc::TypeTable{kLogTypes}; }

std::optional<std::string_view> dronecanTypeName(std::uint16_t dataTypeId, dc::TransferKind kind,
                                                 const DronecanTypeIds& ids) {
    return dispatch(dataTypeId, kind, ids, []<class T>(std::string_view name) { return name; });
}

std::optional<DronecanDecoded> decodeDronecanTransfer(std::uint16_t dataTypeId, dc::TransferKind kind,
                                                      std::span<const std::uint8_t> payload,
                                                      const DronecanTypeIds& ids, const DronecanDecodeContext& ctx) {
    return dispatch(dataTypeId, kind, ids,
                    [payload, &ctx]<class T>(std::string_view name) { return run<T>(name, payload, ctx); });
}

std::string_view transferKindName(dc::TransferKind kind) noexcept {
    switch (kind) {
        case dc::TransferKind::Message: return "message";
        case dc::TransferKind::Request: return "request";
        case dc::TransferKind::Response: return "response";
    }
    return "?";
}

}  // namespace fsmc::sim
