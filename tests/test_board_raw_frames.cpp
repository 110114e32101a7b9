// The raw sensor frames of both protocols (IMU_GYRO, IMU_ACCEL, MAG; ahrs.RawIMU,
// MagneticFieldStrength2) on the board's links and in its tests:
//  - the cansend vectors of the VM case tests/vcan/cases/imu.sh are the encoders' frames, written
//    into the script as text (the VM has only the programs, no encoder of its own): this reads the
//    script's `name=ID#DATA` lines and compares each with the frame the project's encoder makes
//    from the values the script states, so a changed layout fails here, not only in the VM;
//  - the PIL's SLCAN line (can/slcan.hpp's compact records, what fsmc-pil sends the images) carries
//    them unchanged, at the byte counts docs/dronecan.md "On the board (PIL)" gives.
#include "fsmc/can/protocol.hpp"
#include "fsmc/can/slcan.hpp"
#include "fsmc/dronecan/codec.hpp"
#include "fsmc/dronecan/transport.hpp"
#include "fsmc/dronecan/types.hpp"
#include "fsmc/hal/can.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <fstream>
#include <map>
#include <span>
#include <string>
#include <vector>

namespace {

using namespace fsmc;

/// The script's vectors: every line `NAME=ID#DATA` (a shell assignment, optionally followed by a
/// comment): NAME of [a-z0-9_], ID 3 or 8 upper-case hex digits, DATA upper-case hex digits.
/// (Parsed by hand: GCC 12's <regex> trips -Wmaybe-uninitialized in the sanitizer tree.)
std::map<std::string, std::string> scriptVectors() {
    std::ifstream f(std::string(FSMC_SOURCE_DIR) + "/tests/vcan/cases/imu.sh");
    std::map<std::string, std::string> out;
    const auto hex = [](char c) { return (c >= '0' && c <= '9') || (c >= 'A' && c <= 'F'); };
    const auto name = [](char c) { return (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_'; };
    for (std::string s; std::getline(f, s);) {
        const std::size_t eq = s.find('=');
        const std::size_t hash = s.find('#', eq == std::string::npos ? 0 : eq);
        if (eq == std::string::npos || eq == 0 || hash == std::string::npos) continue;
        const std::string key = s.substr(0, eq);
        const std::string id = s.substr(eq + 1, hash - eq - 1);
        std::size_t end = hash + 1;
        while (end < s.size() && hex(s[end])) ++end;
        if (end < s.size() && s[end] != ' ') continue;
        if (!std::all_of(key.begin(), key.end(), name) || (id.size() != 3 && id.size() != 8) ||
            !std::all_of(id.begin(), id.end(), hex)) {
            continue;
        }
        out[key] = id + "#" + s.substr(hash + 1, end - hash - 1);
    }
    return out;
}

/// A frame in cansend syntax: 3 hex digits a standard identifier, 8 an extended one.
std::string cansendText(const hal::CanFrame& f) {
    char buf[40];
    int n = std::snprintf(buf, sizeof buf, f.extended ? "%08X#" : "%03X#", static_cast<unsigned>(f.id));
    for (std::size_t i = 0; i < f.dlc; ++i) n += std::snprintf(buf + n, sizeof buf - static_cast<std::size_t>(n), "%02X", f.data[i]);
    return buf;
}

// The values the script states: a level vehicle at rest (specific force (0, 0, -g)), small rates,
// the Earth's field at 60 deg inclination, 0.5 G (0.25 north, 0.433 down).
constexpr std::array<float, 3> kGyro{0.01f, -0.02f, 0.005f};
constexpr std::array<float, 3> kAccel{0.0f, 0.0f, -9.80665f};
constexpr std::array<float, 3> kField{0.25f, 0.0f, 0.433f};

TEST(VcanImuVectors, FsmcProtocolFramesAreTheEncoders) {
    const auto v = scriptVectors();
    for (std::uint8_t k = 0; k < 3; ++k) {
        const std::string n = std::to_string(k);
        ASSERT_TRUE(v.contains("gyro" + n)) << "tests/vcan/cases/imu.sh has no gyro" << n;
        EXPECT_EQ(v.at("gyro" + n), cansendText(can::encodeImuGyro(kGyro, k))) << k;
        EXPECT_EQ(v.at("accel" + n), cansendText(can::encodeImuAccel(kAccel, k))) << k;
    }
    EXPECT_EQ(v.at("mag0"), cansendText(can::encodeMag(kField, 0)));
    // The standard IDs the script greps for.
    EXPECT_EQ(v.at("gyro0").substr(0, 4), "112#");
    EXPECT_EQ(v.at("accel0").substr(0, 4), "113#");
    EXPECT_EQ(v.at("mag0").substr(0, 4), "114#");
}

/// One transfer's frames from node 20 (the vehicle's AHRS, `dronecan.vehicle_node_id`).
template <class Msg, std::size_t N>
std::array<hal::CanFrame, N> framesOf(const Msg& m, std::uint8_t tid) {
    dronecan::Payload<Msg> p;
    EXPECT_EQ(dronecan::encode(m, p).error, dronecan::Error::None);
    dronecan::TxTransfer t{};
    t.dataTypeId = Msg::kDataTypeId;
    t.signature = Msg::kSignature;
    t.priority = 8;  // docs/dronecan.md: commands and the AHRS's messages at priority 8
    t.source = 20;
    t.transferId = tid;
    t.payload = p.view();
    std::array<hal::CanFrame, N> frames{};
    const dronecan::TxResult r = dronecan::encodeTransfer(t, frames);
    EXPECT_EQ(r.error, dronecan::TxError::None);
    EXPECT_EQ(r.frames, N);
    return frames;
}

TEST(VcanImuVectors, DronecanRawImuAndMagneticFieldAreTheEncoders) {
    const auto v = scriptVectors();
    dronecan::AhrsRawIMU imu{};
    imu.integration_interval = -1.0f;  // no integrals ("non-positive if integrated samples are not available")
    imu.rate_gyro_latest = kGyro;
    imu.accelerometer_latest = kAccel;
    for (std::uint8_t tid = 0; tid < 2; ++tid) {
        // 47 bytes + the transfer CRC: seven frames of eight bytes.
        const auto frames = framesOf<dronecan::AhrsRawIMU, 7>(imu, tid);
        for (std::size_t i = 0; i < frames.size(); ++i) {
            const std::string n = "rawimu" + std::to_string(tid) + "_" + std::to_string(i);
            ASSERT_TRUE(v.contains(n)) << "tests/vcan/cases/imu.sh has no " << n;
            EXPECT_EQ(v.at(n), cansendText(frames[i])) << n;
        }
    }
    dronecan::AhrsMagneticFieldStrength2 mag{};
    mag.magnetic_field_ga = kField;
    EXPECT_EQ(v.at("mag2_0"), cansendText(framesOf<dronecan::AhrsMagneticFieldStrength2, 1>(mag, 0)[0]));
    // Priority 8, data type 1003 (0x3EB) and 1002 (0x3EA), node 20 (0x14): the IDs the script greps for.
    EXPECT_EQ(v.at("rawimu0_0").substr(0, 9), "0803EB14#");
    EXPECT_EQ(v.at("mag2_0").substr(0, 9), "0803EA14#");
}

/// The frames through the compact records and back: the bytes of the records, and every frame
/// the parser gives equal to the one sent.
std::size_t throughCompactRecords(std::span<const hal::CanFrame> frames) {
    std::vector<std::uint8_t> line;
    for (const hal::CanFrame& f : frames) {
        std::array<std::uint8_t, can::kSlcanMaxCompactRecord> rec{};
        const std::size_t n = can::formatSlcanCompact(f, rec.data(), rec.size());
        EXPECT_EQ(n, can::slcanCompactLength(f));
        line.insert(line.end(), rec.begin(), rec.begin() + static_cast<std::ptrdiff_t>(n));
    }
    can::SlcanParser p;
    p.setCompact(true);
    std::size_t got = 0;
    for (const std::uint8_t b : line) {
        if (p.feed(static_cast<char>(b)) == can::SlcanParser::Event::Frame) {
            EXPECT_LT(got, frames.size());
            if (got < frames.size()) {
                EXPECT_EQ(p.frame(), frames[got]) << got;
            }
            ++got;
        }
    }
    EXPECT_EQ(got, frames.size());
    return line.size();
}

TEST(RawFramesOnTheSlcanLine, CompactRecordsCarryThemAtTheDocumentedBytes) {
    // fsmc protocol: standard records, 2 + 8 bytes a frame; the IMU pair 20 bytes a tick, MAG 10.
    const std::array<hal::CanFrame, 3> fsmcFrames{can::encodeImuGyro(kGyro, 5), can::encodeImuAccel(kAccel, 5),
                                                  can::encodeMag(kField, 9)};
    EXPECT_EQ(throughCompactRecords(std::span(fsmcFrames).first(2)), 20u);
    EXPECT_EQ(throughCompactRecords(std::span(fsmcFrames).last(1)), 10u);
    // DroneCAN: extended records, 5 + 8 bytes a frame; RawIMU's seven frames 91 bytes a period,
    // MagneticFieldStrength2's one 13 (at 250 and 100 Hz: 24 kB/s).
    dronecan::AhrsRawIMU imu{};
    imu.integration_interval = -1.0f;
    imu.rate_gyro_latest = kGyro;
    imu.accelerometer_latest = kAccel;
    EXPECT_EQ(throughCompactRecords(framesOf<dronecan::AhrsRawIMU, 7>(imu, 17)), 91u);
    dronecan::AhrsMagneticFieldStrength2 mag{};
    mag.magnetic_field_ga = kField;
    EXPECT_EQ(throughCompactRecords(framesOf<dronecan::AhrsMagneticFieldStrength2, 1>(mag, 3)), 13u);
}

}  // namespace
