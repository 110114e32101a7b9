// The flight controller's MAVLink 2 endpoint: what a ground station (QGroundControl, Mission
// Planner, MAVProxy) connects to, over any hal::ByteLink (a telemetry radio on a USART on the
// board, UDP on the host). One class for both FC nodes (FlightControllerNode: static dispatch).
//
// Out:  HEARTBEAT, SYS_STATUS, ATTITUDE, ATTITUDE_QUATERNION, ATTITUDE_TARGET, SERVO_OUTPUT_RAW
//       (only with motors) at the rates of GcsConfig (SET_MESSAGE_INTERVAL changes them live),
//       STATUSTEXT on every fault's appearance and clearing, AUTOPILOT_VERSION on request,
//       COMMAND_ACK, PARAM_VALUE, MESSAGE_INTERVAL as answers.
// In:   COMMAND_LONG (ARM_DISARM, REQUEST_MESSAGE, REQUEST_AUTOPILOT_CAPABILITIES,
//       SET_MESSAGE_INTERVAL, GET_MESSAGE_INTERVAL, PREFLIGHT_STORAGE; any other: UNSUPPORTED),
//       SET_ATTITUDE_TARGET (the attitude only, through node.setTarget(): checked as every target
//       is), PARAM_REQUEST_LIST, PARAM_REQUEST_READ, PARAM_SET (node.params(): the same table,
//       ranges and hooks as DroneCAN's GetSet), HEARTBEAT (the ground station's, counted).
// Parameter names: the 16-character MAVLink id of each bus name (mavlinkParamName: "fsmc."
// dropped, upper case, '.' and '-' as '_', a stated abbreviation where that is longer than 16;
// unique and within 16 for every parameter of node::kParams, static_assert'ed below).
// Values: REAL32 for real parameters, INT32 for integer ones, encoded bytewise (the int32's bits
// in param_value, MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE, as PX4 does).
// The link's budget: every sendDue() sends at most maxMessagesPerSendDue messages and only what a
// byte bucket of linkBytesPerS allows (answers sent from poll() draw on the same bucket); a due
// message held back is sent by a later call (counted deferred), its schedule kept.
// docs/mavlink.md is the user's page. Firmware rules: no heap, no exceptions, every byte counted.
#pragma once

#include "fsmc/can/protocol.hpp"
#include "fsmc/control/sliding_mode.hpp"
#include "fsmc/estimation/estimator_config.hpp"
#include "fsmc/hal/byte_link.hpp"
#include "fsmc/hal/clock.hpp"
#include "fsmc/math/quaternion.hpp"
#include "fsmc/math/scalar.hpp"
#include "fsmc/mavlink/messages.hpp"
#include "fsmc/mavlink/packet.hpp"
#include "fsmc/node/fc_node_concept.hpp"
#include "fsmc/node/fc_params.hpp"
#include "fsmc/node/ground_view.hpp"
#include "fsmc/node/param_service.hpp"
#include "fsmc/version.hpp"

#include <array>
#include <bit>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string_view>

namespace fsmc::node {

// ---- Parameter names ---------------------------------------------------------------------------

/// A MAVLink parameter id: up to 16 characters, NUL-padded (no terminator at 16).
struct MavParamName {
    std::array<char, 16> id{};
    std::size_t size = 0;  ///< 0: the bus name has no MAVLink id (too long, a bad character)
    [[nodiscard]] constexpr std::string_view view() const noexcept { return {id.data(), size}; }
};

/// A bus-name prefix and what it becomes in the MAVLink id; the rest of the name follows upper-cased.
struct ParamNameRule {
    std::string_view busPrefix;
    std::string_view mavPrefix;
};

/// The abbreviations (first match wins), then the general rule: "fsmc." dropped. Each
/// abbreviation is there because the general rule would give more than 16 characters
/// (static_assert'ed: none is stale); they follow PX4's names where PX4 has the parameter.
inline constexpr std::array kParamNameRules{
    ParamNameRule{"fsmc.sensor_timeout_ticks", "SENSOR_TIMEOUT"},      // 20 -> 14
    ParamNameRule{"fsmc.mixer.thrust_coefficient", "MIXER_C_T"},       // config.json's mixer.c_t
    ParamNameRule{"fsmc.mixer.torque_coefficient", "MIXER_C_Q"},       // mixer.c_q
    ParamNameRule{"fsmc.mixer.thrust_expo", "MIXER_THST_EXPO"},        // PX4's THR_MDL_FAC / MOT_THST_EXPO spelling
    ParamNameRule{"fsmc.est.gyro_bias_weight", "EST_GBIAS_WEIGHT"},    // PX4's ATT_W_GYRO_BIAS
    ParamNameRule{"fsmc.est.mag_declination", "EST_MAG_DECL"},         // PX4's ATT_MAG_DECL
    ParamNameRule{"fsmc.pid.integrator_limit", "PID_INT_LIMIT"},       // PX4's MC_*RATE_INT_LIM
    ParamNameRule{"uavcan.dtid-fsmc.AttitudeTarget", "DTID_ATT_TARGET"},  // DroneCAN's data type ID
    ParamNameRule{"fsmc.", ""},
};

namespace detail {
[[nodiscard]] constexpr bool startsWith(std::string_view s, std::string_view prefix) noexcept {
    return s.size() >= prefix.size() && s.substr(0, prefix.size()) == prefix;
}
/// The id character of a bus-name character: upper case, '.' and '-' as '_'; 0 for any other.
[[nodiscard]] constexpr char idChar(char c) noexcept {
    if (c >= 'a' && c <= 'z') return static_cast<char>(c - 'a' + 'A');
    if ((c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_') return c;
    if (c == '.' || c == '-') return '_';
    return 0;
}
/// The id's length under the general rule alone ("fsmc." dropped).
[[nodiscard]] constexpr std::size_t generalLength(std::string_view bus) noexcept {
    return startsWith(bus, "fsmc.") ? bus.size() - 5 : bus.size();
}
}  // namespace detail

/// The MAVLink id of the bus parameter `bus` (size 0 when it has none).
[[nodiscard]] constexpr MavParamName mavlinkParamName(std::string_view bus) noexcept {
    std::string_view head, tail = bus;
    for (const ParamNameRule& r : kParamNameRules) {
        if (detail::startsWith(bus, r.busPrefix)) {
            head = r.mavPrefix;
            tail = bus.substr(r.busPrefix.size());
            break;
        }
    }
    MavParamName n{};
    if (head.size() + tail.size() > n.id.size() || head.size() + tail.size() == 0) return n;
    std::size_t k = 0;
    for (char c : head) n.id[k++] = c;
    for (char c : tail) {
        const char m = detail::idChar(c);
        if (m == 0) return MavParamName{};
        n.id[k++] = m;
    }
    n.size = k;
    return n;
}

/// The MAVLink id of every bus parameter of node::kParams, by index.
namespace detail {
[[nodiscard]] constexpr std::array<MavParamName, kParamCount> mavlinkParamNames() noexcept {
    std::array<MavParamName, kParamCount> n{};
    for (std::size_t i = 0; i < kParamCount; ++i) n[i] = mavlinkParamName(kParams[i].name);
    return n;
}
}  // namespace detail
inline constexpr std::array<MavParamName, kParamCount> kMavlinkParamNames = detail::mavlinkParamNames();

namespace detail {
[[nodiscard]] constexpr bool everyParamHasAName() noexcept {
    for (const MavParamName& n : kMavlinkParamNames) {
        if (n.size == 0) return false;
    }
    return true;
}
[[nodiscard]] constexpr bool paramNamesUnique() noexcept {
    for (std::size_t a = 0; a < kMavlinkParamNames.size(); ++a) {
        for (std::size_t b = 0; b < a; ++b) {
            if (kMavlinkParamNames[a].view() == kMavlinkParamNames[b].view()) return false;
        }
    }
    return true;
}
/// Every abbreviation names a parameter the general rule could not (longer than 16).
[[nodiscard]] constexpr bool noStaleRule() noexcept {
    for (std::size_t r = 0; r + 1 < kParamNameRules.size(); ++r) {
        bool needed = false;
        for (const ParamInfo& p : kParams) {
            if (startsWith(p.name, kParamNameRules[r].busPrefix) && generalLength(p.name) > 16) needed = true;
        }
        if (!needed) return false;
    }
    return kParamNameRules.back().busPrefix == "fsmc." && kParamNameRules.back().mavPrefix.empty();
}
}  // namespace detail

static_assert(detail::everyParamHasAName(), "a bus parameter has no MAVLink id of at most 16 characters: add a rule");
static_assert(detail::paramNamesUnique(), "two bus parameters share a MAVLink id: change a rule");
static_assert(detail::noStaleRule(), "kParamNameRules: an abbreviation no parameter needs");

// ---- The endpoint ------------------------------------------------------------------------------

/// common.xml's FIRMWARE_VERSION_TYPE_DEV and _OFFICIAL (AUTOPILOT_VERSION.flight_sw_version's
/// low byte; no field names the enum, so the definitions in mavlink/ need not carry it).
inline constexpr std::uint32_t kFirmwareVersionTypeDev = 0;
inline constexpr std::uint32_t kFirmwareVersionTypeOfficial = 255;

/// The endpoint's settings. Rates in Hz, 0 = off; the defaults are PX4's "normal" telemetry-radio
/// set (mavlink_main.cpp, streams_mode_normal): 1,202 B/s on the wire, 1,226 with motors
/// (docs/mavlink.md).
struct GcsConfig {
    std::uint8_t systemId = 1;     ///< MAVLink system ID (1..255; QGC ignores 0)
    std::uint8_t componentId = 1;  ///< MAV_COMP_ID_AUTOPILOT1
    float heartbeatHz = 1.0f;
    float sysStatusHz = 1.0f;
    float attitudeHz = 15.0f;
    float attitudeQuaternionHz = 10.0f;
    float attitudeTargetHz = 2.0f;
    float servoOutputHz = 1.0f;  ///< SERVO_OUTPUT_RAW, only when the node drives motors
    /// PARAM_VALUE per second while a PARAM_REQUEST_LIST streams: 37 B each, 1,850 B/s at 50 (a
    /// third of a 57600-baud radio, the parameter protocol's "30 - 50 percent").
    float paramRateHz = 50.0f;
    /// The link's capacity [B/s]: 5,760 for a 57600-baud 8N1 radio; 0: no limit.
    std::uint32_t linkBytesPerS = 5760;
    std::uint8_t maxMessagesPerSendDue = 4;  ///< at most this many messages per sendDue()
    /// The board's unique ID (the DroneCAN node's NodeIdentity::uniqueId): AUTOPILOT_VERSION's uid
    /// (its first 8 bytes, little-endian) and uid2 (all 16).
    std::array<std::uint8_t, 16> uniqueId{};
};

/// The messages the endpoint sends, for its per-message counters.
enum class GcsMessage : std::uint8_t {
    Heartbeat,
    SysStatus,
    Attitude,
    AttitudeQuaternion,
    AttitudeTarget,
    ServoOutputRaw,
    Statustext,
    AutopilotVersion,
    CommandAck,
    ParamValue,
    MessageInterval,
    Count
};
inline constexpr std::size_t kGcsMessageCount = static_cast<std::size_t>(GcsMessage::Count);

/// Everything the endpoint counts (the parser's own counts: parserCounters()).
struct GcsCounters {
    std::uint64_t bytesIn = 0;          ///< bytes read from the link
    std::uint64_t framesIn = 0;         ///< complete, checked frames
    std::uint64_t unknownMessages = 0;  ///< frames of message IDs the codec lacks (the parser's unknownId)
    std::uint64_t badCrc = 0;           ///< the parser's bad checksums
    std::uint64_t ignored = 0;          ///< frames of known messages the FC does not take (another's ATTITUDE ...)
    std::uint64_t notForUs = 0;         ///< requests addressed to another system or component
    std::uint64_t gcsHeartbeats = 0;    ///< HEARTBEATs of other systems (the ground station's)
    std::uint64_t commands = 0;         ///< COMMAND_LONG for us
    std::uint64_t commandsUnsupported = 0;  ///< answered MAV_RESULT_UNSUPPORTED
    std::uint64_t commandsDenied = 0;       ///< answered MAV_RESULT_DENIED (invalid parameters)
    std::uint64_t commandsFailed = 0;       ///< answered MAV_RESULT_FAILED (a save that did not store)
    std::uint64_t armCommands = 0;          ///< ARM_DISARM applied
    std::uint64_t setAttitudeTargets = 0;   ///< SET_ATTITUDE_TARGET taken as the target
    std::uint64_t setAttitudeRefused = 0;   ///< refused: the target check, a bad quaternion, attitude ignored
    std::uint64_t paramLists = 0;           ///< PARAM_REQUEST_LIST started
    std::uint64_t paramReads = 0;           ///< PARAM_REQUEST_READ answered
    std::uint64_t paramWrites = 0;          ///< PARAM_SET applied
    std::uint64_t paramWritesRefused = 0;   ///< PARAM_SET refused (range, type, hooks): the unchanged value answered
    std::uint64_t paramUnknown = 0;         ///< a read or a set of no such parameter (a STATUSTEXT says so)
    std::uint64_t statustextsSuppressed = 0;  ///< STATUSTEXTs the rate limit held back
    std::uint64_t deferred = 0;             ///< due messages a sendDue() held back for the budget (sent later)
    std::uint64_t bytesOut = 0;             ///< bytes the link took
    std::uint64_t linkDrops = 0;            ///< packets the link did not take whole (lost, its txDropped has the bytes)
    std::array<std::uint64_t, kGcsMessageCount> sent{};  ///< packets sent whole, per GcsMessage

    [[nodiscard]] std::uint64_t sentOf(GcsMessage m) const noexcept { return sent[static_cast<std::size_t>(m)]; }
};

/// Node: FcNode or DronecanFcNode (the concept's params() and groundView() are what it serves).
template <FlightControllerNode Node>
class GcsEndpoint {
public:
    using T = typename Node::T;
    /// A fault is "cleared" once not seen for this long (the node's fault bits say what happened
    /// since its last status frame; a second keeps a recurring fault one fault).
    static constexpr std::uint64_t kFaultClearUs = 1'000'000;
    /// The fault bits are looked at every this long (a bit stays visible a status period, 100 ms
    /// on the fsmc protocol, 1 s on DroneCAN).
    static constexpr std::uint64_t kFaultWatchUs = 10'000;
    /// STATUSTEXT's rate limit: a bucket of kTextBurst, one more per kTextIntervalUs.
    static constexpr std::uint32_t kTextBurst = 5;
    static constexpr std::uint64_t kTextIntervalUs = 200'000;
    /// The most bytes one poll() reads (the rest waits in the link for the next).
    static constexpr std::size_t kMaxPollBytes = 1024;
    /// The streams SET_MESSAGE_INTERVAL may set, in the order a sendDue() serves them.
    enum class Stream : std::uint8_t { Heartbeat, SysStatus, AttitudeTarget, Attitude, AttitudeQuaternion, ServoOutputRaw, Count };
    static constexpr std::size_t kStreamCount = static_cast<std::size_t>(Stream::Count);

    GcsEndpoint(const GcsConfig& cfg, Node& node, hal::ByteLink& link, const hal::Clock& clock) noexcept
        : cfg_(cfg), node_(node), link_(link), clock_(clock) {
        const std::uint64_t now = clock_.nowMicros();
        for (std::size_t s = 0; s < kStreamCount; ++s) {
            intervalUs_[s] = defaultIntervalUs(static_cast<Stream>(s));
            nextDueUs_[s] = now;
        }
        refillUs_ = now;
        textRefillUs_ = now;
        nextWatchUs_ = now;
        tokens_ = burstMicroBytes();
        textTokens_ = kTextBurst;
    }

    /// Read the link, parse, serve (call after node.poll(), before node.tick()).
    void poll() noexcept {
        refill(clock_.nowMicros());
        std::array<std::uint8_t, 64> buf{};
        std::size_t left = kMaxPollBytes;
        while (left > 0) {
            const std::size_t n = link_.read(buf.data(), left < buf.size() ? left : buf.size());
            if (n == 0) break;
            left -= n;
            counters_.bytesIn += n;
            parser_.feed(buf.data(), n, [this](const mavlink::Frame& f) noexcept { handle(f); });
        }
        counters_.unknownMessages = parser_.counters().unknownId;
        counters_.badCrc = parser_.counters().badCrc;
    }

    /// After node.tick(): fault transitions as STATUSTEXT, then every stream whose interval is due
    /// and the next PARAM_VALUE of a list, within the budget.
    void sendDue() noexcept {
        const std::uint64_t now = clock_.nowMicros();
        refill(now);
        // The node's view only when something needs it (it mixes and rotates: not every tick).
        GroundView v{};
        bool haveView = false;
        auto view = [&]() noexcept -> const GroundView& {
            if (!haveView) {
                v = node_.groundView();
                haveView = true;
            }
            return v;
        };
        if (now >= nextWatchUs_) {
            watchFaults(view(), now);
            nextWatchUs_ = nextDue(nextWatchUs_, kFaultWatchUs, now);
        }
        std::uint32_t sent = 0;
        for (std::size_t s = 0; s < kStreamCount; ++s) {
            if (intervalUs_[s] == 0 || now < nextDueUs_[s]) continue;
            if (static_cast<Stream>(s) == Stream::ServoOutputRaw && view().motorCount == 0) continue;
            if (sent >= cfg_.maxMessagesPerSendDue || !sendStream(static_cast<Stream>(s), view(), now, true)) {
                ++counters_.deferred;  // still due: a later call sends it
                continue;
            }
            ++sent;
            nextDueUs_[s] = nextDue(nextDueUs_[s], intervalUs_[s], now);
        }
        if (listNext_ < listEnd_ && now >= nextParamUs_) {
            if (sent < cfg_.maxMessagesPerSendDue && sendParamValue(listNext_, true)) {
                ++listNext_;
                nextParamUs_ = nextDue(nextParamUs_, periodUsOf(cfg_.paramRateHz), now);
            } else {
                ++counters_.deferred;
            }
        }
    }

    /// The caller's measure of the loop's load [permille of the period] (SYS_STATUS.load).
    void noteLoad(std::uint16_t permille) noexcept { load_ = permille > 1000 ? 1000 : permille; }

    [[nodiscard]] const GcsCounters& counters() const noexcept { return counters_; }
    [[nodiscard]] const mavlink::ParserCounters& parserCounters() const noexcept { return parser_.counters(); }
    /// The interval a stream flies at now [µs]; 0: off.
    [[nodiscard]] std::uint64_t intervalUs(Stream s) const noexcept { return intervalUs_[static_cast<std::size_t>(s)]; }
    /// A PARAM_REQUEST_LIST is still streaming.
    [[nodiscard]] bool listing() const noexcept { return listNext_ < listEnd_; }
    /// Time of the last HEARTBEAT of another system (the ground station's) [µs]; 0: none yet.
    [[nodiscard]] std::uint64_t lastGcsHeartbeatUs() const noexcept { return lastGcsUs_; }

    /// The MAVLink message ID of a stream.
    static constexpr std::uint32_t messageIdOf(Stream s) noexcept {
        switch (s) {
            case Stream::Heartbeat: return mavlink::Heartbeat::kId;
            case Stream::SysStatus: return mavlink::SysStatus::kId;
            case Stream::AttitudeTarget: return mavlink::AttitudeTarget::kId;
            case Stream::Attitude: return mavlink::Attitude::kId;
            case Stream::AttitudeQuaternion: return mavlink::AttitudeQuaternion::kId;
            case Stream::ServoOutputRaw: return mavlink::ServoOutputRaw::kId;
            case Stream::Count: break;
        }
        return 0xFFFFFFFFu;
    }

private:
    // ---- receive ----------------------------------------------------------------------------
    void handle(const mavlink::Frame& f) noexcept {
        ++counters_.framesIn;
        if (f.h.sysid == cfg_.systemId && f.h.compid == cfg_.componentId) {
            ++counters_.ignored;  // our own packet echoed back (a broadcast link)
            return;
        }
        switch (f.h.msgid) {
            case mavlink::Heartbeat::kId: {
                ++counters_.gcsHeartbeats;
                lastGcsUs_ = clock_.nowMicros();
                return;
            }
            case mavlink::CommandLong::kId: {
                mavlink::CommandLong c{};
                if (!mavlink::decodeFrame(f, c)) break;
                if (!commandForUs(c.target_system, c.target_component)) {
                    ++counters_.notForUs;
                    return;
                }
                command(c, f.h);
                return;
            }
            case mavlink::SetAttitudeTarget::kId: {
                mavlink::SetAttitudeTarget m{};
                if (!mavlink::decodeFrame(f, m)) break;
                if (!forUs(m.target_system, m.target_component)) {
                    ++counters_.notForUs;
                    return;
                }
                setAttitudeTarget(m);
                return;
            }
            case mavlink::ParamRequestList::kId: {
                mavlink::ParamRequestList m{};
                if (!mavlink::decodeFrame(f, m)) break;
                if (!forUs(m.target_system, m.target_component)) {
                    ++counters_.notForUs;
                    return;
                }
                ++counters_.paramLists;
                listNext_ = 0;  // a new request starts the list again
                listEnd_ = node_.params().count();
                nextParamUs_ = clock_.nowMicros();
                return;
            }
            case mavlink::ParamRequestRead::kId: {
                mavlink::ParamRequestRead m{};
                if (!mavlink::decodeFrame(f, m)) break;
                if (!forUs(m.target_system, m.target_component)) {
                    ++counters_.notForUs;
                    return;
                }
                paramRead(m);
                return;
            }
            case mavlink::ParamSet::kId: {
                mavlink::ParamSet m{};
                if (!mavlink::decodeFrame(f, m)) break;
                if (!forUs(m.target_system, m.target_component)) {
                    ++counters_.notForUs;
                    return;
                }
                paramSet(m);
                return;
            }
            default: break;
        }
        ++counters_.ignored;
    }

    /// Parameter and setpoint messages: our system, our component or MAV_COMP_ID_ALL (0).
    [[nodiscard]] bool forUs(std::uint8_t system, std::uint8_t component) const noexcept {
        return system == cfg_.systemId && (component == cfg_.componentId || component == 0);
    }
    /// Commands may be broadcast to every system as well (target_system 0).
    [[nodiscard]] bool commandForUs(std::uint8_t system, std::uint8_t component) const noexcept {
        return (system == cfg_.systemId || system == 0) && (component == cfg_.componentId || component == 0);
    }

    void command(const mavlink::CommandLong& c, const mavlink::FrameHeader& from) noexcept {
        ++counters_.commands;
        std::uint8_t result = mavlink::MAV_RESULT_ACCEPTED;
        switch (c.command) {
            case mavlink::MAV_CMD_COMPONENT_ARM_DISARM:
                if (c.param1 == 1.0f || c.param1 == 0.0f) {
                    node_.setArmed(c.param1 == 1.0f);
                    ++counters_.armCommands;
                } else {
                    result = mavlink::MAV_RESULT_DENIED;
                }
                ack(c.command, result, from);
                return;
            case mavlink::MAV_CMD_REQUEST_MESSAGE: {
                const std::optional<std::uint32_t> id = wholeId(c.param1);
                if (!id || !canSendOnRequest(*id)) {
                    ack(c.command, mavlink::MAV_RESULT_DENIED, from);
                    return;
                }
                ack(c.command, mavlink::MAV_RESULT_ACCEPTED, from);
                sendOnRequest(*id, c.param2);
                return;
            }
            case mavlink::MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
                if (c.param1 != 1.0f) {
                    ack(c.command, mavlink::MAV_RESULT_DENIED, from);
                    return;
                }
                ack(c.command, mavlink::MAV_RESULT_ACCEPTED, from);
                sendAutopilotVersion();
                return;
            case mavlink::MAV_CMD_SET_MESSAGE_INTERVAL:
                ack(c.command, setInterval(c.param1, c.param2), from);
                return;
            case mavlink::MAV_CMD_GET_MESSAGE_INTERVAL: {
                const std::optional<std::uint32_t> id = wholeId(c.param1);
                if (!id) {
                    ack(c.command, mavlink::MAV_RESULT_DENIED, from);
                    return;
                }
                ack(c.command, mavlink::MAV_RESULT_ACCEPTED, from);
                sendMessageInterval(*id);
                return;
            }
            case mavlink::MAV_CMD_PREFLIGHT_STORAGE:
                // param1: 0 read from storage, 1 write to it, 2 reset to defaults; only 1 is offered.
                if (c.param1 != 1.0f) {
                    result = mavlink::MAV_RESULT_DENIED;
                } else if (!node_.params().save()) {
                    result = mavlink::MAV_RESULT_FAILED;  // no storage (the board) or it failed
                }
                ack(c.command, result, from);
                return;
            default: ack(c.command, mavlink::MAV_RESULT_UNSUPPORTED, from); return;
        }
    }

    /// A message ID carried in a float parameter: a whole number 0 .. 2^24.
    static std::optional<std::uint32_t> wholeId(float v) noexcept {
        if (!(v >= 0.0f && v <= 16777215.0f) || std::floor(v) != v) return std::nullopt;
        return static_cast<std::uint32_t>(v);
    }

    void ack(std::uint16_t command, std::uint8_t result, const mavlink::FrameHeader& from) noexcept {
        switch (result) {
            case mavlink::MAV_RESULT_UNSUPPORTED: ++counters_.commandsUnsupported; break;
            case mavlink::MAV_RESULT_DENIED: ++counters_.commandsDenied; break;
            case mavlink::MAV_RESULT_FAILED: ++counters_.commandsFailed; break;
            default: break;
        }
        mavlink::CommandAck a{};
        a.command = command;
        a.result = result;
        a.target_system = from.sysid;
        a.target_component = from.compid;
        (void)emit(a, GcsMessage::CommandAck, false);
    }

    [[nodiscard]] std::optional<Stream> streamOf(std::uint32_t id) const noexcept {
        for (std::size_t s = 0; s < kStreamCount; ++s) {
            if (messageIdOf(static_cast<Stream>(s)) == id) return static_cast<Stream>(s);
        }
        return std::nullopt;
    }

    [[nodiscard]] bool canSendOnRequest(std::uint32_t id) const noexcept {
        if (id == mavlink::AutopilotVersion::kId || id == mavlink::MessageInterval::kId) return true;
        const std::optional<Stream> s = streamOf(id);
        if (!s) return false;
        return *s != Stream::ServoOutputRaw || node_.groundView().motorCount > 0;
    }

    /// REQUEST_MESSAGE's answer, right after its COMMAND_ACK (param2: MESSAGE_INTERVAL's message).
    void sendOnRequest(std::uint32_t id, float param2) noexcept {
        if (id == mavlink::AutopilotVersion::kId) {
            sendAutopilotVersion();
        } else if (id == mavlink::MessageInterval::kId) {
            sendMessageInterval(wholeId(param2).value_or(0xFFFFFFFFu));
        } else if (const std::optional<Stream> s = streamOf(id)) {
            (void)sendStream(*s, node_.groundView(), clock_.nowMicros(), false);
        }
    }

    /// SET_MESSAGE_INTERVAL: param1 the message, param2 the interval [µs] (-1 off, 0 the default).
    std::uint8_t setInterval(float param1, float param2) noexcept {
        const std::optional<std::uint32_t> id = wholeId(param1);
        const std::optional<Stream> s = id ? streamOf(*id) : std::nullopt;
        if (!s || !(param2 >= -1.0f) || !std::isfinite(param2) || std::floor(param2) != param2) {
            return mavlink::MAV_RESULT_DENIED;
        }
        const auto i = static_cast<std::size_t>(*s);
        if (param2 == -1.0f) {
            intervalUs_[i] = 0;
        } else if (param2 == 0.0f) {
            intervalUs_[i] = defaultIntervalUs(*s);
        } else {
            intervalUs_[i] = static_cast<std::uint64_t>(param2);
        }
        nextDueUs_[i] = clock_.nowMicros();  // a changed stream starts now
        return mavlink::MAV_RESULT_ACCEPTED;
    }

    void sendMessageInterval(std::uint32_t id) noexcept {
        mavlink::MessageInterval m{};
        m.message_id = static_cast<std::uint16_t>(id);
        const std::optional<Stream> s = streamOf(id);
        // -1: this stream is off; 0: not available (a message this FC does not stream).
        if (!s || (*s == Stream::ServoOutputRaw && node_.groundView().motorCount == 0)) {
            m.interval_us = 0;
        } else {
            const std::uint64_t us = intervalUs_[static_cast<std::size_t>(*s)];
            m.interval_us = us == 0 ? -1 : static_cast<std::int32_t>(us > 0x7FFFFFFFu ? 0x7FFFFFFFu : us);
        }
        (void)emit(m, GcsMessage::MessageInterval, false);
    }

    void setAttitudeTarget(const mavlink::SetAttitudeTarget& m) noexcept {
        if ((m.type_mask & mavlink::ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE) != 0) {
            ++counters_.setAttitudeRefused;
            text(mavlink::MAV_SEVERITY_WARNING, "SET_ATTITUDE_TARGET refused: the FC takes the attitude only", "");
            return;
        }
        // MAVLink's q is w, x, y, z (body to NED); math's Quaternion is x, y, z, w.
        const std::optional<math::EulerAngles<float>> e =
            math::eulerFromQuaternion<float>(math::Quaternion<float>{m.q[1], m.q[2], m.q[3], m.q[0]});
        if (!e) {
            ++counters_.setAttitudeRefused;
            text(mavlink::MAV_SEVERITY_WARNING, "SET_ATTITUDE_TARGET refused: ", "zero or non-finite quaternion");
            return;
        }
        using C = math::ScalarConvert<T>;
        const control::TargetCheck verdict =
            node_.setTarget(math::Vec3<T>(C::fromFloat(e->phi), C::fromFloat(e->theta), C::fromFloat(e->psi)));
        switch (verdict) {
            case control::TargetCheck::Accepted: ++counters_.setAttitudeTargets; return;
            case control::TargetCheck::NonFinite:
                text(mavlink::MAV_SEVERITY_WARNING, "SET_ATTITUDE_TARGET refused: ", "non-finite");
                break;
            case control::TargetCheck::PitchAtLimit:
                text(mavlink::MAV_SEVERITY_WARNING, "SET_ATTITUDE_TARGET refused: ", "pitch at the limit");
                break;
            case control::TargetCheck::OutOfRange:
                text(mavlink::MAV_SEVERITY_WARNING, "SET_ATTITUDE_TARGET refused: ", "angle beyond pi");
                break;
        }
        ++counters_.setAttitudeRefused;
    }

    // ---- parameters -------------------------------------------------------------------------
    /// The id on the wire as a string: up to its first NUL, at most 16 characters.
    static std::string_view idView(const std::array<char, 16>& id) noexcept {
        std::size_t n = 0;
        while (n < id.size() && id[n] != '\0') ++n;
        return {id.data(), n};
    }

    /// The MAVLink id of the node's parameter `i`: the table's (the served table is kParams'
    /// first entries, the same indices), built from its name otherwise.
    [[nodiscard]] MavParamName nameOf(std::size_t i) noexcept {
        const std::string_view bus = node_.params().info(i).name;
        if (i < kParams.size() && kParams[i].name == bus) return kMavlinkParamNames[i];
        return mavlinkParamName(bus);
    }

    [[nodiscard]] std::optional<std::size_t> findByMavName(std::string_view id) noexcept {
        for (std::size_t i = 0; i < node_.params().count(); ++i) {
            if (nameOf(i).view() == id) return i;
        }
        return std::nullopt;
    }

    void unknownParam(std::string_view id) noexcept {
        ++counters_.paramUnknown;
        text(mavlink::MAV_SEVERITY_WARNING, "unknown parameter ", id);
    }

    void paramRead(const mavlink::ParamRequestRead& m) noexcept {
        std::optional<std::size_t> i;
        if (m.param_index == -1) {
            i = findByMavName(idView(m.param_id));
            if (!i) {
                unknownParam(idView(m.param_id));
                return;
            }
        } else if (m.param_index >= 0 && static_cast<std::size_t>(m.param_index) < node_.params().count()) {
            i = static_cast<std::size_t>(m.param_index);
        } else {
            ++counters_.paramUnknown;
            text(mavlink::MAV_SEVERITY_WARNING, "unknown parameter index", "");
            return;
        }
        ++counters_.paramReads;
        (void)sendParamValue(*i, false);
    }

    void paramSet(const mavlink::ParamSet& m) noexcept {
        const std::string_view id = idView(m.param_id);
        const std::optional<std::size_t> i = findByMavName(id);
        if (!i) {
            unknownParam(id);
            return;
        }
        ParamService& ps = node_.params();
        const bool integer = ps.info(*i).type == ParamType::Integer;
        // REAL32 for a real parameter (a value read and written back unchanged keeps its double:
        // writeReal), INT32 bytewise for an integer one; any other pairing is the wrong type.
        ParamWrite r = ParamWrite::WrongType;
        if (m.param_type == mavlink::MAV_PARAM_TYPE_REAL32) {
            r = ps.writeReal(*i, m.param_value);
        } else if (m.param_type == mavlink::MAV_PARAM_TYPE_INT32 && integer) {
            r = ps.writeInteger(*i, std::bit_cast<std::int32_t>(m.param_value));
        }
        if (r == ParamWrite::Ok) {
            ++counters_.paramWrites;
        } else {
            ++counters_.paramWritesRefused;
            text(mavlink::MAV_SEVERITY_WARNING, id, writeRefusal(r));
        }
        (void)sendParamValue(*i, false);  // the new value, or the unchanged one (the protocol's answer)
    }

    static std::string_view writeRefusal(ParamWrite r) noexcept {
        switch (r) {
            case ParamWrite::Ok: return " set";
            case ParamWrite::UnknownParam: return " refused: unknown";
            case ParamWrite::WrongType: return " refused: wrong type";
            case ParamWrite::OutOfRange: return " refused: out of range";
            case ParamWrite::Refused: return " refused by the FC's check";
        }
        return " refused";
    }

    /// PARAM_VALUE of parameter `i`: REAL32, or INT32 bytewise.
    bool sendParamValue(std::size_t i, bool budgeted) noexcept {
        ParamService& ps = node_.params();
        const ParamInfo& p = ps.info(i);
        mavlink::ParamValue m{};
        m.param_id = nameOf(i).id;
        const double v = ps.value(i);
        if (p.type == ParamType::Integer) {
            const double c = v > 2147483647.0 ? 2147483647.0 : v < -2147483648.0 ? -2147483648.0 : v;
            m.param_value = std::bit_cast<float>(static_cast<std::int32_t>(c));
            m.param_type = mavlink::MAV_PARAM_TYPE_INT32;
        } else {
            m.param_value = static_cast<float>(v);
            m.param_type = mavlink::MAV_PARAM_TYPE_REAL32;
        }
        m.param_count = static_cast<std::uint16_t>(ps.count());
        m.param_index = static_cast<std::uint16_t>(i);
        return emit(m, GcsMessage::ParamValue, budgeted);
    }

    // ---- send -------------------------------------------------------------------------------
    [[nodiscard]] std::uint32_t timeBootMs(std::uint64_t now) const noexcept {
        return static_cast<std::uint32_t>(now / 1000u);
    }

    bool sendStream(Stream s, const GroundView& v, std::uint64_t now, bool budgeted) noexcept {
        switch (s) {
            case Stream::Heartbeat: return emit(heartbeat(v), GcsMessage::Heartbeat, budgeted);
            case Stream::SysStatus: return emit(sysStatus(v), GcsMessage::SysStatus, budgeted);
            case Stream::Attitude: {
                mavlink::Attitude a{};
                a.time_boot_ms = timeBootMs(now);
                a.roll = v.euler[0];
                a.pitch = v.euler[1];
                a.yaw = v.euler[2];
                a.rollspeed = v.rates[0];
                a.pitchspeed = v.rates[1];
                a.yawspeed = v.rates[2];
                return emit(a, GcsMessage::Attitude, budgeted);
            }
            case Stream::AttitudeQuaternion: {
                mavlink::AttitudeQuaternion a{};
                a.time_boot_ms = timeBootMs(now);
                a.q1 = v.quaternion[0];
                a.q2 = v.quaternion[1];
                a.q3 = v.quaternion[2];
                a.q4 = v.quaternion[3];
                a.rollspeed = v.rates[0];
                a.pitchspeed = v.rates[1];
                a.yawspeed = v.rates[2];
                return emit(a, GcsMessage::AttitudeQuaternion, budgeted);
            }
            case Stream::AttitudeTarget: {
                mavlink::AttitudeTarget a{};
                a.time_boot_ms = timeBootMs(now);
                a.q = quaternionOfEuler(v.target);
                // The FC holds an attitude: no body-rate target, no throttle of its own.
                a.type_mask = static_cast<std::uint8_t>(
                    mavlink::ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE | mavlink::ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE |
                    mavlink::ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE | mavlink::ATTITUDE_TARGET_TYPEMASK_THROTTLE_IGNORE);
                return emit(a, GcsMessage::AttitudeTarget, budgeted);
            }
            case Stream::ServoOutputRaw: {
                mavlink::ServoOutputRaw o{};
                o.time_usec = static_cast<std::uint32_t>(now);  // wraps after 71 minutes, as the field does
                std::array<std::uint16_t, 8> pwm{};
                for (std::size_t i = 0; i < v.motorCount && i < pwm.size(); ++i) {
                    float u = v.motors[i];
                    u = u < 0.0f ? 0.0f : u > 1.0f ? 1.0f : u;
                    pwm[i] = static_cast<std::uint16_t>(std::lround(1000.0f + 1000.0f * u));
                }
                o.servo1_raw = pwm[0];
                o.servo2_raw = pwm[1];
                o.servo3_raw = pwm[2];
                o.servo4_raw = pwm[3];
                o.servo5_raw = pwm[4];
                o.servo6_raw = pwm[5];
                o.servo7_raw = pwm[6];
                o.servo8_raw = pwm[7];
                return emit(o, GcsMessage::ServoOutputRaw, budgeted);
            }
            case Stream::Count: break;
        }
        return false;
    }

    [[nodiscard]] mavlink::Heartbeat heartbeat(const GroundView& v) const noexcept {
        mavlink::Heartbeat h{};
        h.type = mavlink::MAV_TYPE_QUADROTOR;
        h.autopilot = mavlink::MAV_AUTOPILOT_GENERIC;  // neither PX4 nor ArduPilot: docs/mavlink.md
        h.base_mode = static_cast<std::uint8_t>(mavlink::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED |
                                                (v.armed ? mavlink::MAV_MODE_FLAG_SAFETY_ARMED : 0));
        h.custom_mode = static_cast<std::uint32_t>(v.mode);
        h.system_status = systemStatus(v);
        h.mavlink_version = 3;
        return h;
    }

    /// MAV_STATE of the FC: CRITICAL in the fail-safe, BOOT before the first mode and while the
    /// estimator aligns, ACTIVE armed, STANDBY disarmed.
    static std::uint8_t systemStatus(const GroundView& v) noexcept {
        if (v.mode == FcMode::Failsafe) return mavlink::MAV_STATE_CRITICAL;
        if (v.mode == FcMode::Init || (v.estimatorFaults & estimation::kEstAligning) != 0) return mavlink::MAV_STATE_BOOT;
        return v.armed ? mavlink::MAV_STATE_ACTIVE : mavlink::MAV_STATE_STANDBY;
    }

    [[nodiscard]] mavlink::SysStatus sysStatus(const GroundView& v) const noexcept {
        using namespace estimation;
        std::uint32_t present = mavlink::MAV_SYS_STATUS_AHRS | mavlink::MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION;
        if (v.sensorsImu) {
            present |= mavlink::MAV_SYS_STATUS_SENSOR_3D_GYRO | mavlink::MAV_SYS_STATUS_SENSOR_3D_ACCEL |
                        mavlink::MAV_SYS_STATUS_SENSOR_3D_MAG;
        }
        if (v.motorCount > 0) present |= mavlink::MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS;
        std::uint32_t enabled = present;
        if (!v.armed) {
            enabled &= ~static_cast<std::uint32_t>(mavlink::MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION |
                                                   mavlink::MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS);
        }
        std::uint32_t unhealthy = 0;
        const std::uint16_t e = v.estimatorFaults;
        if ((e & (kEstGyroStuck | kEstGyroSaturated | kEstNonFinite)) != 0) unhealthy |= mavlink::MAV_SYS_STATUS_SENSOR_3D_GYRO;
        if ((e & (kEstAccelStuck | kEstAccelSaturated | kEstNonFinite)) != 0) unhealthy |= mavlink::MAV_SYS_STATUS_SENSOR_3D_ACCEL;
        if ((e & (kEstMagStuck | kEstMagMissing | kEstMagInvalid)) != 0) unhealthy |= mavlink::MAV_SYS_STATUS_SENSOR_3D_MAG;
        if ((e & kEstFailsafeFaults) != 0 || (v.faults & can::fault::kSensorTimeout) != 0 || !v.hasSample) {
            unhealthy |= mavlink::MAV_SYS_STATUS_AHRS;
        }
        if (v.mode == FcMode::Failsafe || (v.faults & (can::fault::kNonFinite | can::fault::kArithmeticOverflow)) != 0) {
            unhealthy |= mavlink::MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION;
        }
        if ((v.faults & can::fault::kActuatorSaturated) != 0) unhealthy |= mavlink::MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS;
        mavlink::SysStatus s{};
        s.onboard_control_sensors_present = present;
        s.onboard_control_sensors_enabled = enabled;
        s.onboard_control_sensors_health = present & ~unhealthy;
        s.load = load_;
        s.voltage_battery = 0xFFFF;  // no battery monitor
        s.current_battery = -1;
        s.battery_remaining = -1;
        const mavlink::ParserCounters& pc = parser_.counters();
        const std::uint64_t seen = pc.frames + pc.badCrc;
        s.drop_rate_comm = static_cast<std::uint16_t>(seen == 0 ? 0 : (pc.badCrc * 10000u) / seen);  // [c%]
        s.errors_comm = static_cast<std::uint16_t>(pc.badCrc > 0xFFFF ? 0xFFFF : pc.badCrc);
        return s;
    }

    void sendAutopilotVersion() noexcept {
        mavlink::AutopilotVersion a{};
        a.capabilities = mavlink::MAV_PROTOCOL_CAPABILITY_MAVLINK2 | mavlink::MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE |
                         mavlink::MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET;
        // major.minor.patch.type as PX4 packs it; type DEV for a tree with uncommitted changes.
        a.flight_sw_version = (std::uint32_t{version::kMajor} << 24) | (std::uint32_t{version::kMinor} << 16) |
                              (version::kDirty ? kFirmwareVersionTypeDev : kFirmwareVersionTypeOfficial);
        // The commit's first 8 hex digits, as bytes in reading order.
        for (std::size_t i = 0; i < 4; ++i) {
            a.flight_custom_version[i] = static_cast<std::uint8_t>(version::kVcsCommit >> (24 - 8 * i));
        }
        std::uint64_t uid = 0;
        for (std::size_t i = 0; i < 8; ++i) uid |= std::uint64_t{cfg_.uniqueId[i]} << (8 * i);
        a.uid = uid;
        for (std::size_t i = 0; i < cfg_.uniqueId.size(); ++i) a.uid2[i] = cfg_.uniqueId[i];
        (void)emit(a, GcsMessage::AutopilotVersion, false);
    }

    // ---- faults as STATUSTEXT ---------------------------------------------------------------
    static std::string_view faultName(std::uint8_t bit) noexcept {
        switch (bit) {
            case can::fault::kSensorTimeout: return "sensor timeout";
            case can::fault::kSetpointRejected: return "setpoint refused";
            case can::fault::kArithmeticOverflow: return "arithmetic overflow";
            case can::fault::kActuatorSaturated: return "moment clamped";
            case can::fault::kPitchLimited: return "pitch limited";
            case can::fault::kLoopOverrun: return "loop overrun";
            case can::fault::kNonFinite: return "non-finite value";
            default: return "fault";
        }
    }
    static std::string_view estFaultName(std::uint16_t bit) noexcept {
        using namespace estimation;
        switch (bit) {
            case kEstAligning: return "estimator aligning";
            case kEstAccelNorm: return "estimator accel norm off 1 g";
            case kEstGyroSaturated: return "estimator gyro saturated";
            case kEstAccelSaturated: return "estimator accel saturated";
            case kEstGyroStuck: return "estimator gyro stuck";
            case kEstAccelStuck: return "estimator accel stuck";
            case kEstMagStuck: return "estimator mag stuck";
            case kEstMagMissing: return "estimator mag missing";
            case kEstNonFinite: return "estimator non-finite sample";
            case kEstMagInvalid: return "estimator mag sample invalid";
            default: return "estimator fault";
        }
    }

    static constexpr std::size_t kFaultBits = 7;     ///< fault:: bits 0..6 (bit 7: the estimator's own, below)
    static constexpr std::size_t kEstFaultBits = 10;  ///< kEstAligning .. kEstMagInvalid

    /// A STATUSTEXT for each fault bit that appeared (seen, not active) and each that cleared
    /// (active, unseen for kFaultClearUs): ERROR for a non-finite value, an arithmetic overflow
    /// and the estimator's fail-safe faults, WARNING for the others, INFO for a clearing (and for
    /// the estimator's aligning, which every start has).
    void watchFaults(const GroundView& v, std::uint64_t now) noexcept {
        for (std::size_t i = 0; i < kFaultBits + kEstFaultBits; ++i) {
            const bool est = i >= kFaultBits;
            const auto bit = static_cast<std::uint16_t>(1u << (est ? i - kFaultBits : i));
            const bool seen = est ? (v.estimatorFaults & bit) != 0 : (v.faults & bit) != 0;
            const std::uint32_t mask = 1u << i;
            const std::string_view name = est ? estFaultName(bit) : faultName(static_cast<std::uint8_t>(bit));
            if (seen) {
                faultSeenUs_[i] = now;
                if ((activeFaults_ & mask) == 0) {
                    activeFaults_ |= mask;
                    std::uint8_t sev = mavlink::MAV_SEVERITY_WARNING;
                    if (est ? (bit & estimation::kEstFailsafeFaults & ~estimation::kEstAligning) != 0
                            : (bit & (can::fault::kNonFinite | can::fault::kArithmeticOverflow)) != 0) {
                        sev = mavlink::MAV_SEVERITY_ERROR;
                    }
                    if (est && bit == estimation::kEstAligning) sev = mavlink::MAV_SEVERITY_INFO;
                    text(sev, "fault: ", name);
                }
            } else if ((activeFaults_ & mask) != 0 && now - faultSeenUs_[i] >= kFaultClearUs) {
                activeFaults_ &= ~mask;
                text(mavlink::MAV_SEVERITY_INFO, "cleared: ", name);
            }
        }
    }

    /// STATUSTEXT "<a><b>" (at most 50 characters), rate-limited; the rest are counted.
    void text(std::uint8_t severity, std::string_view a, std::string_view b) noexcept {
        const std::uint64_t now = clock_.nowMicros();
        if (textTokens_ < kTextBurst) {
            const std::uint64_t add = (now - textRefillUs_) / kTextIntervalUs;
            if (add > 0) {
                textTokens_ = static_cast<std::uint32_t>(add >= kTextBurst - textTokens_ ? kTextBurst : textTokens_ + add);
                textRefillUs_ = textTokens_ == kTextBurst ? now : textRefillUs_ + add * kTextIntervalUs;
            }
        } else {
            textRefillUs_ = now;
        }
        if (textTokens_ == 0) {
            ++counters_.statustextsSuppressed;
            return;
        }
        --textTokens_;
        mavlink::Statustext s{};
        s.severity = severity;
        std::size_t n = 0;
        for (char c : a) {
            if (n < s.text.size()) s.text[n++] = c;
        }
        for (char c : b) {
            if (n < s.text.size()) s.text[n++] = c;
        }
        (void)emit(s, GcsMessage::Statustext, false);
    }

    // ---- the link and its budget ------------------------------------------------------------
    [[nodiscard]] std::int64_t burstMicroBytes() const noexcept {
        const std::int64_t burst = cfg_.linkBytesPerS / 10 < 280 ? 280 : cfg_.linkBytesPerS / 10;
        return burst * 1'000'000;
    }
    void refill(std::uint64_t now) noexcept {
        if (cfg_.linkBytesPerS == 0) return;
        const std::uint64_t dt = now - refillUs_;
        refillUs_ = now;
        const std::int64_t cap = burstMicroBytes();
        tokens_ += static_cast<std::int64_t>(dt > 10'000'000 ? 10'000'000 : dt) * cfg_.linkBytesPerS;
        if (tokens_ > cap) tokens_ = cap;
    }

    /// Encode `m` and write it. `budgeted` (a sendDue stream): only when the bucket holds its bytes;
    /// an answer always goes and draws the bucket down. False: not sent (budget) or not taken whole.
    template <class M>
    bool emit(const M& m, GcsMessage which, bool budgeted) noexcept {
        const std::size_t len = mavlink::encodeFrame(m, seq_, cfg_.systemId, cfg_.componentId, tx_.data());
        const std::int64_t cost = static_cast<std::int64_t>(len) * 1'000'000;
        if (budgeted && cfg_.linkBytesPerS != 0 && tokens_ < cost) return false;
        if (cfg_.linkBytesPerS != 0) tokens_ -= cost;
        ++seq_;
        const std::size_t took = link_.write(tx_.data(), len);
        counters_.bytesOut += took;
        if (took != len) {
            ++counters_.linkDrops;
            return budgeted;  // lost on the link: not retried (its schedule moves on)
        }
        ++counters_.sent[static_cast<std::size_t>(which)];
        return true;
    }

    static std::uint64_t periodUsOf(float hz) noexcept {
        if (!(hz > 0.0f)) return 0;
        const double us = std::round(1e6 / static_cast<double>(hz));
        return us < 1.0 ? 1u : static_cast<std::uint64_t>(us);
    }
    [[nodiscard]] std::uint64_t defaultIntervalUs(Stream s) const noexcept {
        switch (s) {
            case Stream::Heartbeat: return periodUsOf(cfg_.heartbeatHz);
            case Stream::SysStatus: return periodUsOf(cfg_.sysStatusHz);
            case Stream::AttitudeTarget: return periodUsOf(cfg_.attitudeTargetHz);
            case Stream::Attitude: return periodUsOf(cfg_.attitudeHz);
            case Stream::AttitudeQuaternion: return periodUsOf(cfg_.attitudeQuaternionHz);
            case Stream::ServoOutputRaw: return periodUsOf(cfg_.servoOutputHz);
            case Stream::Count: break;
        }
        return 0;
    }
    /// next = due + period (no drift); more than a period late: once now, then a period on.
    static std::uint64_t nextDue(std::uint64_t due, std::uint64_t period, std::uint64_t now) noexcept {
        const std::uint64_t next = due + period;
        return next > now ? next : now + period;
    }

    GcsConfig cfg_;
    Node& node_;
    hal::ByteLink& link_;
    const hal::Clock& clock_;
    mavlink::Parser parser_{};
    std::array<std::uint8_t, mavlink::kMaxFrameLen> tx_{};
    std::uint8_t seq_ = 0;
    GcsCounters counters_{};
    std::array<std::uint64_t, kStreamCount> intervalUs_{};
    std::array<std::uint64_t, kStreamCount> nextDueUs_{};
    std::size_t listNext_ = 0, listEnd_ = 0;  ///< the PARAM_REQUEST_LIST in progress: [next, end)
    std::uint64_t nextParamUs_ = 0;
    std::int64_t tokens_ = 0;  ///< the link's bucket [µB: bytes x 10^6]
    std::uint64_t refillUs_ = 0;
    std::uint32_t textTokens_ = 0;
    std::uint64_t textRefillUs_ = 0;
    std::uint64_t nextWatchUs_ = 0;
    std::uint32_t activeFaults_ = 0;  ///< bits 0..6 fault::, 7..16 the estimator's
    std::array<std::uint64_t, kFaultBits + kEstFaultBits> faultSeenUs_{};
    std::uint16_t load_ = 0;
    std::uint64_t lastGcsUs_ = 0;
};

}  // namespace fsmc::node
