// The MAVLink codec (fsmc/mavlink/): the checksum, the generated layouts and CRC_EXTRAs against
// MAVLink's own figures, example packets byte for byte, v2 truncation and zero-extension, v1
// frames, and the parser on corrupted, split, truncated, foreign and garbage input.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <type_traits>
#include <vector>

#include "fsmc/mavlink/crc.hpp"
#include "fsmc/mavlink/messages.hpp"
#include "fsmc/mavlink/packet.hpp"

namespace mav = fsmc::mavlink;

namespace {

using Bytes = std::vector<std::uint8_t>;

Bytes hex(const std::string& s) {
    Bytes out;
    for (std::size_t i = 0; i + 1 < s.size();) {
        if (s[i] == ' ') {
            ++i;
            continue;
        }
        out.push_back(static_cast<std::uint8_t>(std::stoul(s.substr(i, 2), nullptr, 16)));
        i += 2;
    }
    return out;
}

template <class M>
Bytes frameOf(const M& m, std::uint8_t seq = 0, std::uint8_t sysid = 1, std::uint8_t compid = 1) {
    std::array<std::uint8_t, mav::kMaxFrameLen> buf{};
    const std::size_t n = mav::encodeFrame(m, seq, sysid, compid, buf.data());
    return Bytes(buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(n));
}

template <class M>
Bytes frameV1Of(const M& m, std::uint8_t seq = 0, std::uint8_t sysid = 1, std::uint8_t compid = 1) {
    std::array<std::uint8_t, mav::kMaxFrameLen> buf{};
    const std::size_t n = mav::encodeFrameV1(m, seq, sysid, compid, buf.data());
    return Bytes(buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(n));
}

std::vector<mav::Frame> parseAll(mav::Parser& p, const Bytes& bytes) {
    std::vector<mav::Frame> frames;
    p.feed(bytes.data(), bytes.size(), [&](const mav::Frame& f) { frames.push_back(f); });
    return frames;
}

void expectAccounted(const mav::Parser& p) {
    const auto& c = p.counters();
    EXPECT_EQ(c.bytes, c.frameBytes + c.skippedBytes + c.garbageBytes + p.pending());
}

Bytes cat(std::initializer_list<Bytes> parts) {
    Bytes out;
    for (const auto& b : parts) out.insert(out.end(), b.begin(), b.end());
    return out;
}

// The HEARTBEAT of the v2 test vector below: a quadrotor (2), ArduPilot (3), base_mode 0x59,
// custom_mode 5, MAV_STATE_STANDBY (3), MAVLink version 3.
mav::Heartbeat exampleHeartbeat() {
    mav::Heartbeat h;
    h.custom_mode = 5;
    h.type = mav::MAV_TYPE_QUADROTOR;
    h.autopilot = 3;  // MAV_AUTOPILOT_ARDUPILOTMEGA
    h.base_mode = 0x59;
    h.system_status = mav::MAV_STATE_STANDBY;
    h.mavlink_version = 3;
    return h;
}

}  // namespace

TEST(MavlinkCrc, CheckValueOfCrc16Mcrf4xx) {
    const std::uint8_t s[] = {'1', '2', '3', '4', '5', '6', '7', '8', '9'};
    EXPECT_EQ(mav::crcCalculate(s, sizeof s), 0x6F91);
    std::uint16_t crc = mav::kCrcInit;
    for (std::uint8_t b : s) crc = mav::crcAccumulate(b, crc);
    EXPECT_EQ(crc, 0x6F91);
    EXPECT_EQ(mav::crcCalculate(s + 4, 5, mav::crcCalculate(s, 4)), 0x6F91);  // continued
}

// CRC_EXTRA, the minimum length (MAVLINK_MSG_ID_<NAME>_MIN_LEN) and the length with the
// extensions (MAVLINK_MSG_ID_<NAME>_LEN) as MAVLink's generated C headers give them.
TEST(MavlinkMessages, CrcExtraAndLengthsAreMavlinks) {
    struct Pinned {
        std::uint32_t id;
        std::uint8_t crcExtra, minLen, maxLen;
    };
    const Pinned pinned[] = {
        {0, 50, 9, 9},       // HEARTBEAT
        {1, 124, 31, 43},    // SYS_STATUS
        {20, 214, 20, 20},   // PARAM_REQUEST_READ
        {21, 159, 2, 2},     // PARAM_REQUEST_LIST
        {22, 220, 25, 25},   // PARAM_VALUE
        {23, 168, 23, 23},   // PARAM_SET
        {30, 39, 28, 28},    // ATTITUDE
        {31, 246, 32, 48},   // ATTITUDE_QUATERNION
        {36, 222, 21, 37},   // SERVO_OUTPUT_RAW
        {76, 152, 33, 33},   // COMMAND_LONG
        {77, 143, 3, 10},    // COMMAND_ACK
        {82, 49, 39, 51},    // SET_ATTITUDE_TARGET
        {83, 22, 37, 37},    // ATTITUDE_TARGET
        {148, 178, 60, 78},  // AUTOPILOT_VERSION
        {244, 95, 6, 6},     // MESSAGE_INTERVAL
        {253, 83, 51, 54},   // STATUSTEXT
    };
    ASSERT_EQ(mav::kMessages.size(), std::size(pinned));
    for (std::size_t i = 0; i < std::size(pinned); ++i) {
        SCOPED_TRACE(mav::kMessages[i].name);
        EXPECT_EQ(mav::kMessages[i].id, pinned[i].id);
        std::uint8_t crc = 0, minLen = 0, maxLen = 0;
        ASSERT_TRUE(mav::crcExtraFor(pinned[i].id, crc, minLen, maxLen));
        EXPECT_EQ(crc, pinned[i].crcExtra);
        EXPECT_EQ(minLen, pinned[i].minLen);
        EXPECT_EQ(maxLen, pinned[i].maxLen);
    }
    std::uint8_t crc = 0, minLen = 0, maxLen = 0;
    EXPECT_FALSE(mav::crcExtraFor(2, crc, minLen, maxLen));  // SYSTEM_TIME: not generated
    EXPECT_FALSE(mav::crcExtraFor(0xFFFFFF, crc, minLen, maxLen));
    EXPECT_EQ(mav::messageInfo(77)->name, std::string("COMMAND_ACK"));
    // the structs carry the same figures
    EXPECT_EQ(mav::Statustext::kCrcExtra, 83);
    EXPECT_EQ(mav::Statustext::kId, 253u);
    EXPECT_EQ(mav::SysStatus::kMaxLen, 43);
    EXPECT_EQ(mav::AutopilotVersion::kMinLen, 60);
}

TEST(MavlinkMessages, EnumValuesAreTheXmls) {
    EXPECT_EQ(mav::MAV_CMD_COMPONENT_ARM_DISARM, 400u);
    EXPECT_EQ(mav::MAV_CMD_REQUEST_MESSAGE, 512u);
    EXPECT_EQ(mav::MAV_CMD_SET_MESSAGE_INTERVAL, 511u);
    EXPECT_EQ(mav::MAV_CMD_PREFLIGHT_STORAGE, 245u);
    EXPECT_EQ(mav::MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 520u);
    EXPECT_EQ(mav::MAV_RESULT_UNSUPPORTED, 3u);
    EXPECT_EQ(mav::MAV_PARAM_TYPE_REAL32, 9u);
    EXPECT_EQ(mav::MAV_PARAM_TYPE_INT32, 6u);
    EXPECT_EQ(mav::MAV_MODE_FLAG_SAFETY_ARMED, 128u);
    EXPECT_EQ(mav::MAV_SYS_STATUS_SENSOR_3D_GYRO, 1u);
    EXPECT_EQ(mav::MAV_SYS_STATUS_EXTENSION_USED, 0x80000000u);
    EXPECT_EQ(mav::MAV_PROTOCOL_CAPABILITY_MAVLINK2, 8192u);
    EXPECT_EQ(mav::MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST, 131072u);
    EXPECT_EQ(mav::ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE, 128u);
    EXPECT_EQ(mav::MAV_SEVERITY_WARNING, 4u);
    EXPECT_EQ(mav::MAV_COMP_ID_AUTOPILOT1, 1u);
    EXPECT_EQ(mav::kMavlinkVersion, 3);
    static_assert(sizeof(mav::MAV_CMD_COMPONENT_ARM_DISARM) == 2, "MAV_CMD's values need 16 bits");
    static_assert(sizeof(mav::MAV_SYS_STATUS_EXTENSION_USED) == 4);
}

// The wire order: fields before the extensions by type size (stable), extensions after.
TEST(MavlinkMessages, WireOrderIsTheGenerators) {
    std::array<std::uint8_t, 255> p{};
    mav::SysStatus s;
    s.onboard_control_sensors_present = 0x01020304;
    s.load = 0x0506;
    s.battery_remaining = -1;
    s.errors_count4 = 0x0708;
    s.onboard_control_sensors_health_extended = 0x0A0B0C0D;
    ASSERT_EQ(s.encode(p.data()), 43u);
    EXPECT_EQ(p[0], 0x04);  // the three uint32 bitmaps first, little-endian
    EXPECT_EQ(p[3], 0x01);
    EXPECT_EQ(p[12], 0x06);  // then the uint16/int16 fields in XML order: load first
    EXPECT_EQ(p[28], 0x08);  // errors_count4 the last of them
    EXPECT_EQ(p[30], 0xFF);  // battery_remaining, the int8, last before the extensions
    EXPECT_EQ(p[39], 0x0D);  // the third extension, at 31 + 8
    EXPECT_EQ(p[42], 0x0A);

    mav::CommandLong c;
    c.param1 = 1.0f;
    c.param7 = -2.0f;
    c.command = mav::MAV_CMD_COMPONENT_ARM_DISARM;
    c.target_system = 7;
    c.target_component = 8;
    c.confirmation = 9;
    p.fill(0);
    ASSERT_EQ(c.encode(p.data()), 33u);
    EXPECT_EQ(p[3], 0x3F);  // 1.0f = 0x3F800000
    EXPECT_EQ(p[27], 0xC0);  // param7 = -2.0f = 0xC0000000 at 24
    EXPECT_EQ(p[28], 0x90);  // command 400 = 0x0190 at 28
    EXPECT_EQ(p[29], 0x01);
    EXPECT_EQ(p[30], 7);
    EXPECT_EQ(p[31], 8);
    EXPECT_EQ(p[32], 9);

    mav::ParamValue v;
    v.param_value = 1.5f;
    v.param_count = 0x1234;
    v.param_index = 0x0002;
    std::memcpy(v.param_id.data(), "LAMBDA_X", 8);
    v.param_type = mav::MAV_PARAM_TYPE_REAL32;
    p.fill(0);
    ASSERT_EQ(v.encode(p.data()), 25u);
    EXPECT_EQ(p[3], 0x3F);  // 1.5f = 0x3FC00000
    EXPECT_EQ(p[4], 0x34);
    EXPECT_EQ(p[6], 0x02);
    EXPECT_EQ(p[8], 'L');  // the char[16] after the uint16s
    EXPECT_EQ(p[15], 'X');
    EXPECT_EQ(p[24], 9);

    mav::AttitudeTarget t;
    t.q = {1.0f, 0.0f, 0.0f, 0.0f};
    t.thrust = 0.5f;
    t.type_mask = mav::ATTITUDE_TARGET_TYPEMASK_THROTTLE_IGNORE;
    p.fill(0);
    ASSERT_EQ(t.encode(p.data()), 37u);
    EXPECT_EQ(p[7], 0x3F);   // q[0] at 4
    EXPECT_EQ(p[35], 0x3F);  // thrust 0.5f = 0x3F000000 at 32
    EXPECT_EQ(p[36], 64);    // type_mask last
}

// MAVLink 2 HEARTBEAT test vector (the Rust mavlink crate's tests, seq 239, sysid 1, compid 1);
// its checksum 0xF010 is the CRC-16/MCRF4XX of bytes 1..18 and CRC_EXTRA 50.
TEST(MavlinkPacket, V2HeartbeatExampleDecodesAndReencodesByteForByte) {
    const Bytes example = hex("FD 09 00 00 EF 01 01 00 00 00 05 00 00 00 02 03 59 03 03 10 F0");
    mav::Parser p;
    const auto frames = parseAll(p, example);
    ASSERT_EQ(frames.size(), 1u);
    const mav::Frame& f = frames[0];
    EXPECT_TRUE(f.h.v2);
    EXPECT_EQ(f.h.seq, 239);
    EXPECT_EQ(f.h.sysid, 1);
    EXPECT_EQ(f.h.compid, 1);
    EXPECT_EQ(f.h.msgid, 0u);
    mav::Heartbeat h;
    ASSERT_TRUE(mav::decodeFrame(f, h));
    EXPECT_EQ(h.custom_mode, 5u);
    EXPECT_EQ(h.type, 2);
    EXPECT_EQ(h.autopilot, 3);
    EXPECT_EQ(h.base_mode, 0x59);
    EXPECT_EQ(h.system_status, 3);
    EXPECT_EQ(h.mavlink_version, 3);
    EXPECT_EQ(frameOf(h, 239, 1, 1), example);
    EXPECT_EQ(frameOf(exampleHeartbeat(), 239, 1, 1), example);
    mav::Attitude wrong;
    EXPECT_FALSE(mav::decodeFrame(f, wrong));  // msgid check
    EXPECT_EQ(p.counters().frames, 1u);
    EXPECT_EQ(p.counters().frameBytes, example.size());
    expectAccounted(p);
}

// A published MAVLink 1 capture of an ArduPilot HEARTBEAT (a quadrotor, base_mode 0x51,
// MAV_STATE_ACTIVE, seq 0x4E); its checksum 0x7F1C is the CRC of bytes 1..14 and CRC_EXTRA 50.
// (MAVLink's serialization guide gives the layout but no example packet.)
TEST(MavlinkPacket, V1HeartbeatExampleDecodesAndReencodesByteForByte) {
    const Bytes example = hex("FE 09 4E 01 01 00 00 00 00 00 02 03 51 04 03 1C 7F");
    mav::Parser p;
    const auto frames = parseAll(p, example);
    ASSERT_EQ(frames.size(), 1u);
    EXPECT_FALSE(frames[0].h.v2);
    EXPECT_EQ(frames[0].h.seq, 0x4E);
    mav::Heartbeat h;
    ASSERT_TRUE(mav::decodeFrame(frames[0], h));
    EXPECT_EQ(h.type, 2);
    EXPECT_EQ(h.base_mode, 0x51);
    EXPECT_EQ(h.system_status, mav::MAV_STATE_ACTIVE);
    EXPECT_EQ(frameV1Of(h, 0x4E, 1, 1), example);
    EXPECT_EQ(p.counters().v1Frames, 1u);
}

TEST(MavlinkPacket, V2TruncatesTrailingZerosNeverBelowOneByte) {
    mav::Heartbeat h;  // custom_mode 0, type 2, the rest 0 but the version 3
    h.type = 2;
    Bytes f = frameOf(h);
    EXPECT_EQ(f[1], 9);  // mavlink_version 3 is last: nothing to cut
    h.mavlink_version = 0;
    f = frameOf(h);
    ASSERT_EQ(f[1], 5);  // 00 00 00 00 02: the four zeros after the type are cut
    EXPECT_EQ(f.size(), 10u + 5u + 2u);
    mav::Parser p;
    auto frames = parseAll(p, f);
    ASSERT_EQ(frames.size(), 1u);
    EXPECT_EQ(frames[0].len, 5);
    mav::Heartbeat back;
    back.system_status = 77;  // decode overwrites every field: zero-extension
    back.mavlink_version = 77;
    ASSERT_TRUE(mav::decodeFrame(frames[0], back));
    EXPECT_EQ(back.type, 2);
    EXPECT_EQ(back.system_status, 0);
    EXPECT_EQ(back.mavlink_version, 0);

    const mav::ParamRequestList zero{};  // all zero: one byte stays
    f = frameOf(zero);
    EXPECT_EQ(f[1], 1);
    EXPECT_EQ(f.size(), 13u);
    frames = parseAll(p, f);
    ASSERT_EQ(frames.size(), 1u);
    mav::ParamRequestList z{};
    z.target_system = 9;
    ASSERT_TRUE(mav::decodeFrame(frames[0], z));
    EXPECT_EQ(z.target_system, 0);

    mav::SysStatus s;  // no extension set: it travels as at most its 31 base bytes
    s.load = 500;
    s.voltage_battery = 0xFFFF;
    s.battery_remaining = -1;
    f = frameOf(s);
    EXPECT_EQ(f[1], 31);
    s.battery_remaining = 0;
    f = frameOf(s);
    EXPECT_EQ(f[1], 16);  // up to voltage_battery (bytes 14, 15)
    EXPECT_EQ(mav::truncatedLength(f.data() + 10, 0), 0u);
}

TEST(MavlinkPacket, ExtensionsRoundTripAndShortPayloadsZeroExtend) {
    mav::CommandAck a;
    a.command = mav::MAV_CMD_REQUEST_MESSAGE;
    a.result = mav::MAV_RESULT_ACCEPTED;
    a.progress = 0;
    a.result_param2 = -5;
    a.target_system = 255;
    a.target_component = 190;
    mav::Parser p;
    auto frames = parseAll(p, frameOf(a));
    ASSERT_EQ(frames.size(), 1u);
    EXPECT_EQ(frames[0].len, 10);
    mav::CommandAck back;
    ASSERT_TRUE(mav::decodeFrame(frames[0], back));
    EXPECT_EQ(back.command, 512);
    EXPECT_EQ(back.result_param2, -5);
    EXPECT_EQ(back.target_component, 190);

    // a sender without the extensions (a v1 peer, an older definition): 3 bytes, extensions 0
    const Bytes v1 = frameV1Of(a);
    EXPECT_EQ(v1[1], 3);
    frames = parseAll(p, v1);
    ASSERT_EQ(frames.size(), 1u);
    mav::CommandAck old;
    old.target_system = 1;
    ASSERT_TRUE(mav::decodeFrame(frames[0], old));
    EXPECT_EQ(old.command, 512);
    EXPECT_EQ(old.target_system, 0);
    EXPECT_EQ(old.result_param2, 0);

    mav::Statustext t;
    t.severity = mav::MAV_SEVERITY_CRITICAL;
    const char msg[] = "fsmc: IMU lost";
    std::memcpy(t.text.data(), msg, sizeof msg - 1);
    const Bytes f = frameOf(t);
    EXPECT_EQ(f[1], 15);  // severity, then the 14 characters without the zero padding
    frames = parseAll(p, f);
    ASSERT_EQ(frames.size(), 1u);
    mav::Statustext tb;
    ASSERT_TRUE(mav::decodeFrame(frames[0], tb));
    EXPECT_EQ(std::string(tb.text.data(), sizeof msg - 1), "fsmc: IMU lost");
    EXPECT_EQ(tb.text[sizeof msg - 1], '\0');
    EXPECT_EQ(tb.id, 0);

    // a longer v2 payload than ours (a newer definition): accepted, our fields kept
    std::array<std::uint8_t, 40> longer{};
    mav::Attitude att;
    att.roll = 0.25f;
    att.encode(longer.data());
    longer[39] = 0xAA;
    std::array<std::uint8_t, mav::kMaxFrameLen> buf{};
    const std::size_t n = mav::encodeFrameBytes(mav::Attitude::kId, mav::Attitude::kCrcExtra, longer.data(),
                                                longer.size(), 3, 1, 1, buf.data());
    frames = parseAll(p, Bytes(buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(n)));
    ASSERT_EQ(frames.size(), 1u);
    EXPECT_EQ(frames[0].len, 40);
    mav::Attitude ab;
    ASSERT_TRUE(mav::decodeFrame(frames[0], ab));
    EXPECT_EQ(ab.roll, 0.25f);
    expectAccounted(p);
}

TEST(MavlinkPacket, EveryMessageRoundTripsThroughAFrame) {
    mav::Parser p;
    std::size_t count = 0;
#define FSMC_ROUND_TRIP(M)                                                         \
    {                                                                              \
        std::array<std::uint8_t, M::kMaxLen> raw{};                                \
        for (std::size_t i = 0; i < raw.size(); ++i) raw[i] = static_cast<std::uint8_t>(i * 37 + 11); \
        M m{};                                                                     \
        ASSERT_TRUE(M::decode(raw.data(), raw.size(), m));                         \
        const auto frames = parseAll(p, frameOf(m, static_cast<std::uint8_t>(count), 42, 7)); \
        ASSERT_EQ(frames.size(), 1u) << M::kName;                                  \
        EXPECT_EQ(frames[0].h.sysid, 42);                                          \
        M back{};                                                                  \
        ASSERT_TRUE(mav::decodeFrame(frames[0], back));                            \
        std::array<std::uint8_t, M::kMaxLen> again{};                              \
        EXPECT_EQ(back.encode(again.data()), std::size_t{M::kMaxLen});             \
        EXPECT_EQ(again, raw) << M::kName;                                         \
        ++count;                                                                   \
    }
    FSMC_MAVLINK_MESSAGES(FSMC_ROUND_TRIP)
#undef FSMC_ROUND_TRIP
    EXPECT_EQ(count, mav::kMessages.size());
    EXPECT_EQ(p.counters().frames, count);
}

TEST(MavlinkPacket, VisitPayloadDecodesIntoTheRightStruct) {
    mav::MessageInterval mi;
    mi.message_id = 30;
    mi.interval_us = -1;
    std::array<std::uint8_t, 6> raw{};
    mi.encode(raw.data());
    int seen = 0;
    EXPECT_TRUE(mav::visitPayload(mav::MessageInterval::kId, raw.data(), raw.size(), [&](const auto& m) {
        if constexpr (std::is_same_v<std::decay_t<decltype(m)>, mav::MessageInterval>) {
            seen = m.interval_us;
        } else {
            seen = 99;
        }
    }));
    EXPECT_EQ(seen, -1);
    EXPECT_FALSE(mav::visitPayload(2, raw.data(), raw.size(), [&](const auto&) { seen = 5; }));
    EXPECT_EQ(seen, -1);
}

TEST(MavlinkParser, V1FramesAndTheirLengthChecks) {
    mav::Attitude a;
    a.time_boot_ms = 1234;
    a.yaw = -1.0f;
    Bytes f = frameV1Of(a, 9, 2, 3);
    ASSERT_EQ(f.size(), 6u + 28u + 2u);
    mav::Parser p;
    auto frames = parseAll(p, f);
    ASSERT_EQ(frames.size(), 1u);
    mav::Attitude back;
    ASSERT_TRUE(mav::decodeFrame(frames[0], back));
    EXPECT_EQ(back.time_boot_ms, 1234u);
    EXPECT_EQ(back.yaw, -1.0f);
    EXPECT_EQ(frames[0].h.compid, 3);

    // a v1 frame longer than its message: refused, and the good frame after it is found
    std::array<std::uint8_t, 40> payload{};
    std::array<std::uint8_t, mav::kMaxFrameLen> buf{};
    const std::size_t n = mav::encodeFrameBytesV1(mav::Attitude::kId, mav::Attitude::kCrcExtra, payload.data(),
                                                  29, 0, 1, 1, buf.data());
    const Bytes tooLong(buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(n));
    const std::size_t m = mav::encodeFrameBytesV1(mav::Attitude::kId, mav::Attitude::kCrcExtra, payload.data(),
                                                  27, 0, 1, 1, buf.data());
    const Bytes tooShort(buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(m));
    mav::Parser q;
    frames = parseAll(q, cat({tooLong, tooShort, f}));
    ASSERT_EQ(frames.size(), 1u);
    EXPECT_EQ(frames[0].h.seq, 9);
    EXPECT_EQ(q.counters().badLength, 2u);
    EXPECT_EQ(q.counters().v1Frames, 1u);
    expectAccounted(q);
}

TEST(MavlinkParser, UnknownIdsAreSkippedWholeAndCounted) {
    // SYSTEM_TIME (2): not generated; a real frame (12 bytes of payload) followed by a HEARTBEAT
    std::array<std::uint8_t, 12> payload{};
    payload[0] = mav::kStxV2;  // start markers inside a skipped frame are not frames
    payload[5] = mav::kStxV1;
    std::array<std::uint8_t, mav::kMaxFrameLen> buf{};
    const std::size_t n = mav::encodeFrameBytes(2, 137, payload.data(), payload.size(), 0, 255, 190, buf.data());
    const Bytes unknown(buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(n));
    const Bytes hb = frameOf(exampleHeartbeat(), 1);
    mav::Parser p;
    auto frames = parseAll(p, unknown);
    EXPECT_TRUE(frames.empty());
    EXPECT_EQ(p.pending(), unknown.size());  // decided by the byte after it
    frames = parseAll(p, cat({hb, unknown, unknown, hb}));
    ASSERT_EQ(frames.size(), 2u);
    EXPECT_EQ(p.counters().unknownId, 3u);
    EXPECT_EQ(p.counters().skippedBytes, 3 * unknown.size());
    EXPECT_EQ(p.counters().badCrc, 0u);
    EXPECT_EQ(p.counters().garbageBytes, 0u);
    expectAccounted(p);

    // an unknown ID with 24 bits (v2 only)
    const std::size_t m = mav::encodeFrameBytes(0xABCDEF, 0, payload.data(), 3, 0, 1, 1, buf.data());
    frames = parseAll(p, cat({Bytes(buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(m)), hb}));
    EXPECT_EQ(frames.size(), 1u);
    EXPECT_EQ(p.counters().unknownId, 4u);
    EXPECT_EQ(mav::encodeFrameBytes(0x1000000, 0, payload.data(), 3, 0, 1, 1, buf.data()), 0u);
}

TEST(MavlinkParser, SignedFramesAreSkippedWholeWithTheirSignature) {
    Bytes hb = frameOf(exampleHeartbeat(), 4);
    Bytes signedHb = hb;
    signedHb[2] = mav::kIncompatFlagSigned;
    signedHb.insert(signedHb.end(), 13, 0xFD);  // a signature full of start markers
    mav::Parser p;
    const auto frames = parseAll(p, cat({signedHb, hb}));
    ASSERT_EQ(frames.size(), 1u);
    EXPECT_EQ(frames[0].h.seq, 4);
    EXPECT_EQ(p.counters().incompatFlags, 1u);
    EXPECT_EQ(p.counters().skippedBytes, signedHb.size());
    expectAccounted(p);
}

// A frame cut short (a lost radio burst) does not take the next frame with it.
TEST(MavlinkParser, ATruncatedFrameDoesNotTakeTheNextOne) {
    const Bytes hb = frameOf(exampleHeartbeat(), 1);
    mav::Attitude a;
    a.roll = 0.1f;
    const Bytes att = frameOf(a, 2);
    for (std::size_t cut = 1; cut < att.size(); ++cut) {
        SCOPED_TRACE(cut);
        mav::Parser p;
        const Bytes partial(att.begin(), att.begin() + static_cast<std::ptrdiff_t>(cut));
        Bytes stream = cat({partial, hb, att});
        stream.insert(stream.end(), 300, 0);  // enough bytes to settle whatever the cut frame claimed
        const auto frames = parseAll(p, stream);
        ASSERT_EQ(frames.size(), 2u);
        EXPECT_EQ(frames[0].h.msgid, mav::Heartbeat::kId);
        EXPECT_EQ(frames[1].h.msgid, mav::Attitude::kId);
        EXPECT_GE(p.counters().errors(), 1u);
        expectAccounted(p);
    }
}

// One flipped bit anywhere in a frame: never delivered, always counted, the next frame found.
TEST(MavlinkParser, OneFlippedBitAnywhereIsCaught) {
    mav::AttitudeQuaternion q;
    q.q1 = 1.0f;
    q.rollspeed = -0.5f;
    q.time_boot_ms = 77;
    const Bytes good = frameOf(q, 5);
    const Bytes next = frameOf(exampleHeartbeat(), 6);
    for (std::size_t bit = 0; bit < good.size() * 8; ++bit) {
        SCOPED_TRACE(bit);
        Bytes bad = good;
        bad[bit / 8] = static_cast<std::uint8_t>(bad[bit / 8] ^ (1u << (bit % 8)));
        Bytes stream = cat({bad, next});
        stream.insert(stream.end(), 300, 0);
        mav::Parser p;
        const auto frames = parseAll(p, stream);
        ASSERT_EQ(frames.size(), 1u);
        EXPECT_EQ(frames[0].h.seq, 6);
        EXPECT_EQ(frames[0].h.msgid, mav::Heartbeat::kId);
        const auto& c = p.counters();
        EXPECT_GE(c.badCrc + c.lostSync + c.unknownId + c.incompatFlags + (bit < 8 ? 1u : 0u), 1u);
        expectAccounted(p);
    }
}

TEST(MavlinkParser, SplitAtEveryByteBoundaryGivesTheSameFrames) {
    mav::Statustext t;
    t.severity = mav::MAV_SEVERITY_INFO;
    t.text[0] = 'x';
    const Bytes stream = cat({frameOf(exampleHeartbeat(), 1), frameOf(t, 2), frameV1Of(exampleHeartbeat(), 3)});
    for (std::size_t cut = 0; cut <= stream.size(); ++cut) {
        mav::Parser p;
        std::vector<mav::Frame> frames;
        auto collect = [&](const mav::Frame& f) { frames.push_back(f); };
        p.feed(stream.data(), cut, collect);
        p.feed(stream.data() + cut, stream.size() - cut, collect);
        ASSERT_EQ(frames.size(), 3u) << cut;
        EXPECT_EQ(frames[0].h.seq, 1);
        EXPECT_EQ(frames[1].h.msgid, mav::Statustext::kId);
        EXPECT_FALSE(frames[2].h.v2);
        EXPECT_EQ(p.pending(), 0u);
    }
    // byte by byte with push: the frame is complete exactly at its last byte
    mav::Parser p;
    mav::Frame f;
    const Bytes hb = frameOf(exampleHeartbeat(), 1);
    for (std::size_t i = 0; i < hb.size(); ++i) EXPECT_EQ(p.push(hb[i], f), i + 1 == hb.size()) << i;
}

TEST(MavlinkParser, GarbageBeforeAFrameIsCounted) {
    Bytes garbage;
    for (int i = 0; i < 200; ++i) garbage.push_back(static_cast<std::uint8_t>((i * 73 + 5) % 0xFD));  // no start marker
    const Bytes hb = frameOf(exampleHeartbeat(), 1);
    mav::Parser p;
    auto frames = parseAll(p, cat({garbage, hb}));
    ASSERT_EQ(frames.size(), 1u);
    EXPECT_EQ(p.counters().garbageBytes, garbage.size());
    EXPECT_EQ(p.counters().frames, 1u);

    // garbage with start markers and lengths in it: the frame after it still comes out
    Bytes noisy = {0xFD, 0xC8, 0x00, 0x00, 0x01, 0xFE, 0x10, 0xFD, 0xFD, 0xFE, 0xFE, 0x09};
    Bytes stream = cat({noisy, hb});
    stream.insert(stream.end(), 300, 0x55);
    frames = parseAll(p, stream);
    ASSERT_EQ(frames.size(), 1u);
    EXPECT_EQ(frames[0].h.seq, 1);
    expectAccounted(p);
    // reset drops what is in flight, counted
    const std::uint64_t before = p.counters().garbageBytes;
    frames = parseAll(p, Bytes(hb.begin(), hb.begin() + 7));
    EXPECT_EQ(p.pending(), 7u);
    p.reset();
    EXPECT_EQ(p.pending(), 0u);
    EXPECT_EQ(p.counters().garbageBytes, before + 7);
    expectAccounted(p);
}

TEST(MavlinkSequence, CountsAndWraps) {
    mav::Sequence s;
    for (int i = 0; i < 256; ++i) EXPECT_EQ(s.next(), static_cast<std::uint8_t>(i));
    EXPECT_EQ(s.next(), 0);
    EXPECT_EQ(s.peek(), 1);

    mav::SequenceTracker t;
    mav::FrameHeader h{};
    h.sysid = 255;
    h.compid = 190;
    for (int seq : {250, 251, 252, 255, 0, 1}) {  // 253, 254 lost; 255 -> 0 wraps without loss
        h.seq = static_cast<std::uint8_t>(seq);
        t.note(h);
    }
    EXPECT_EQ(t.received(), 6u);
    EXPECT_EQ(t.lost(), 2u);
    EXPECT_EQ(t.dropRateCentiPercent(), 2500);  // 2 of 8
    h.sysid = 1;  // another sender: its first frame is no loss
    h.seq = 100;
    t.note(h);
    EXPECT_EQ(t.lost(), 2u);
}
