// The protocol codec: exact byte layouts (hand-computed payloads; CRC bytes from an independent
// bit-by-bit CRC in Python, J1850 polynomial, register 0, no final XOR, over ID low, ID high,
// bytes 0-6), round trips of every frame, saturation (never wrapping) in float and Q16, NaN -> 0.
#include "fsmc/can/protocol.hpp"
#include "fsmc/math/q16.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <limits>
#include <random>
#include <set>

namespace {

using namespace fsmc;
using fixed::Q16;
using Bytes = std::array<std::uint8_t, 8>;
using V3f = math::Vec3<float>;
using V3q = math::Vec3<Q16>;

void expectFrame(const hal::CanFrame& f, std::uint32_t id, const Bytes& bytes) {
    EXPECT_EQ(f.id, id);
    EXPECT_FALSE(f.extended);
    EXPECT_EQ(f.dlc, 8);
    EXPECT_EQ(f.data, bytes);
}

// ---- exact layouts ---------------------------------------------------------------------------------

TEST(ProtocolLayout, ArmCommand) {
    expectFrame(can::packArmCommand(can::ArmRequest::Arm, 3), 0x080,
                Bytes{0x01, 0x00, 0x00, 0x00, 0x00, 0x00, 0x03, 0x8A});
}

TEST(ProtocolLayout, Attitude) {
    // phi 0.1234 rad = 1234 = 0x04D2, theta -0.0001 rad = -1 = 0xFFFF, psi 1.0 rad = 10000 = 0x2710
    const Bytes expected{0xD2, 0x04, 0xFF, 0xFF, 0x10, 0x27, 0x05, 0x8C};
    expectFrame(can::packAttitude(can::AttitudeRaw{{1234, -1, 10000}}, 5), 0x110, expected);
    expectFrame(can::encodeAttitude(V3f(0.1234f, -0.0001f, 1.0f), 5), 0x110, expected);
    expectFrame(can::encodeAttitude(math::Vec3<double>(0.1234, -0.0001, 1.0), 5), 0x110, expected);
}

TEST(ProtocolLayout, Rates) {
    // P 1.5 rad/s = 1500 = 0x05DC, Q -2 rad/s = -2000 = 0xF830, R 32.767 rad/s = 32767 = 0x7FFF
    const Bytes expected{0xDC, 0x05, 0x30, 0xF8, 0xFF, 0x7F, 0x0F, 0x5A};
    expectFrame(can::packRates(can::RatesRaw{{1500, -2000, 32767}}, 15), 0x111, expected);
    expectFrame(can::encodeRates(V3f(1.5f, -2.0f, 32.767f), 15), 0x111, expected);
}

TEST(ProtocolLayout, ImuGyro) {
    // p 1.5 rad/s = 1500 = 0x05DC, q -2 rad/s = -2000 = 0xF830, r 32.767 rad/s = 32767 = 0x7FFF;
    // the sender reports z clipped (flag bit 6), counter 3: byte 6 = 0x43
    const Bytes expected{0xDC, 0x05, 0x30, 0xF8, 0xFF, 0x7F, 0x43, 0x7A};
    expectFrame(can::packImuGyro(can::ImuGyroRaw{{1500, -2000, 32767}, 0b100}, 3), 0x112, expected);
    expectFrame(can::encodeImuGyro(std::array<float, 3>{1.5f, -2.0f, 32.767f}, 3, 0b100), 0x112, expected);
    expectFrame(can::encodeImuGyro(math::Vec3<double>(1.5, -2.0, 32.767), 3, 0b100), 0x112, expected);
    // -40 rad/s is beyond the frame: -32768 = 0x8000 and x's clip flag set by the encoder itself
    expectFrame(can::encodeImuGyro(std::array<float, 3>{-40.0f, 0.0f, 0.123f}, 0), 0x112,
                Bytes{0x00, 0x80, 0x00, 0x00, 0x7B, 0x00, 0x10, 0x2E});
}

TEST(ProtocolLayout, ImuAccel) {
    // specific force (0, 1, -9.805) m/s^2 at 5e-3 m/s^2: 0, 200 = 0x00C8, -1961 = 0xF857
    const Bytes expected{0x00, 0x00, 0xC8, 0x00, 0x57, 0xF8, 0x03, 0x48};
    expectFrame(can::packImuAccel(can::ImuAccelRaw{{0, 200, -1961}, 0}, 3), 0x113, expected);
    expectFrame(can::encodeImuAccel(std::array<float, 3>{0.0f, 1.0f, -9.805f}, 3), 0x113, expected);
}

TEST(ProtocolLayout, Mag) {
    // (0.215, -0.0412, 0.433) gauss at 1e-4 G: 2150 = 0x0866, -412 = 0xFE64, 4330 = 0x10EA
    const Bytes expected{0x66, 0x08, 0x64, 0xFE, 0xEA, 0x10, 0x09, 0xAE};
    expectFrame(can::packMag(can::MagRaw{{2150, -412, 4330}, 0}, 9), 0x114, expected);
    expectFrame(can::encodeMag(std::array<float, 3>{0.215f, -0.0412f, 0.433f}, 9), 0x114, expected);
}

TEST(ProtocolSensors, UnpackGivesTheSignalsClipFlagsAndTheSamples) {
    const hal::CanFrame g = can::encodeImuGyro(std::array<float, 3>{0.25f, -100.0f, 0.0f}, 7, 0b001);
    const hal::CanFrame a = can::encodeImuAccel(std::array<float, 3>{0.1f, -0.2f, -9.81f}, 7);
    const hal::CanFrame m = can::encodeMag(std::array<float, 3>{0.2f, 0.0f, 9.0f}, 2);
    const auto gr = can::unpackImuGyro(g);
    const auto ar = can::unpackImuAccel(a);
    const auto mr = can::unpackMag(m);
    ASSERT_TRUE(gr && ar && mr);
    EXPECT_EQ(gr->value, (std::array<std::int16_t, 3>{250, -32768, 0}));
    EXPECT_EQ(gr->clipped, 0b011);  // x from the sender, y from the frame's range
    EXPECT_EQ(ar->value, (std::array<std::int16_t, 3>{20, -40, -1962}));
    EXPECT_EQ(ar->clipped, 0);
    EXPECT_EQ(mr->value, (std::array<std::int16_t, 3>{2000, 0, 32767}));
    EXPECT_EQ(mr->clipped, 0b100);
    const hal::ImuSample s = can::imuSampleOf(*gr, *ar, 1234);
    EXPECT_FLOAT_EQ(s.gyro[0], 0.25f);
    EXPECT_FLOAT_EQ(s.gyro[1], -32.768f);
    EXPECT_FLOAT_EQ(s.accel[2], -9.81f);
    EXPECT_EQ(s.stampUs, 1234u);
    const hal::MagSample ms = can::magSampleOf(*mr, 99);
    EXPECT_FLOAT_EQ(ms.field[0], 0.2f);
    EXPECT_FLOAT_EQ(ms.field[2], 3.2767f);
    EXPECT_EQ(ms.stampUs, 99u);
    // each unpacks only its own ID, standard, DLC 8
    EXPECT_FALSE(can::unpackImuGyro(a).has_value());
    EXPECT_FALSE(can::unpackMag(g).has_value());
    hal::CanFrame shortMag = m;
    shortMag.dlc = 7;
    EXPECT_FALSE(can::unpackMag(shortMag).has_value());
    // NaN is sent as 0, not clipped
    const auto nanRaw = can::unpackImuAccel(can::encodeImuAccel(std::array<float, 3>{NAN, 1.0f, 0.0f}, 0));
    ASSERT_TRUE(nanRaw);
    EXPECT_EQ(nanRaw->value[0], 0);
    EXPECT_EQ(nanRaw->clipped, 0);
}

TEST(ProtocolSensors, TheFcsFiltersTakeExactlyItsSevenIds) {
    int taken = 0;
    for (std::uint32_t id = 0; id <= 0x7FF; ++id) {
        hal::CanFrame f{};
        f.id = id;
        f.dlc = 8;
        const bool ok = hal::accepted(can::kFcNodeFilters, f);
        taken += ok ? 1 : 0;
        EXPECT_EQ(ok, id == 0x080 || id == 0x110 || id == 0x111 || id == 0x112 || id == 0x113 || id == 0x114 ||
                          id == 0x120)
            << std::hex << id;
    }
    EXPECT_EQ(taken, 7);
}

TEST(ProtocolLayout, Setpoint) {
    // the paper's target 0.3, 0.7, 1.2 rad = 3000, 7000, 12000 = 0x0BB8, 0x1B58, 0x2EE0
    const Bytes expected{0xB8, 0x0B, 0x58, 0x1B, 0xE0, 0x2E, 0x00, 0x09};
    expectFrame(can::packSetpoint(can::SetpointRaw{{3000, 7000, 12000}}, 0), 0x120, expected);
    expectFrame(can::encodeSetpoint(V3f(0.3f, 0.7f, 1.2f), 16), 0x120, expected);  // 16 -> counter 0
    using namespace fixed::literals;
    expectFrame(can::encodeSetpoint(V3q(0.3_q16, 0.7_q16, 1.2_q16), 0), 0x120, expected);
}

TEST(ProtocolLayout, FcStatus) {
    // armed, faults sensor timeout | actuator saturated, 300 overruns = 0x012C, 65535 rejected
    can::FcStatusRaw s{};
    s.mode = static_cast<std::uint8_t>(can::FcMode::Armed);
    s.faults = can::fault::kSensorTimeout | can::fault::kActuatorSaturated;
    s.loopOverruns = 300;
    s.sensorFramesRejected = 65535;
    expectFrame(can::packFcStatus(s, 9), 0x200, Bytes{0x02, 0x09, 0x2C, 0x01, 0xFF, 0xFF, 0x09, 0x6C});
}

TEST(ProtocolLayout, FcE2e) {
    const can::FcE2eRaw r{255, 1, 2, 3, 4, 5};
    expectFrame(can::packFcE2e(r, 1), 0x201, Bytes{0xFF, 0x01, 0x02, 0x03, 0x04, 0x05, 0x01, 0x7C});
}

TEST(ProtocolLayout, FcHealth) {
    // 3 non-finite, 2 pitch-at-limit, 1 out-of-range setpoints, 255 non-finite ticks, 300 saturated
    const can::FcHealthRaw h{3, 2, 1, 255, 300};
    const hal::CanFrame f = can::packFcHealth(h, 4);
    expectFrame(f, 0x202, Bytes{0x03, 0x02, 0x01, 0xFF, 0x2C, 0x01, 0x04, 0xD1});
    EXPECT_EQ(can::unpackFcHealth(f), h);
    EXPECT_FALSE(can::unpackFcHealth(can::packFcE2e(can::FcE2eRaw{}, 4)).has_value());
}

TEST(ProtocolLayout, FcCan) {
    // error-passive, TEC 130 (0x82), REC 5, 1 bus-off entry, 7 frames timed out, 255 lost
    const can::FcCanRaw c{2, 130, 5, 1, 7, 255};
    const hal::CanFrame f = can::packFcCan(c, 3);
    expectFrame(f, 0x204, Bytes{0x02, 0x82, 0x05, 0x01, 0x07, 0xFF, 0x03, 0x0F});
    EXPECT_EQ(can::unpackFcCan(f), c);
    EXPECT_FALSE(can::unpackFcCan(can::packFcHealth(can::FcHealthRaw{}, 3)).has_value());
}

TEST(ProtocolLayout, FcCanFromABussCountersSaturatesTheCounts) {
    hal::BusCounters b{};
    b.errorState = hal::BusErrorState::BusOff;
    b.txErrorCount = 248;
    b.rxErrorCount = 127;
    b.busOffEntries = 300;  // beyond a byte: 255
    b.txTimedOut = 255;
    b.rxOverflows = 70000;
    b.txErrors = 9;  // not in the frame
    EXPECT_EQ(can::fcCanFromCounters(b), (can::FcCanRaw{3, 248, 127, 255, 255, 255}));
    b.errorState = hal::BusErrorState::Warning;
    b.busOffEntries = 2;
    b.txTimedOut = 17;
    b.rxOverflows = 0;
    EXPECT_EQ(can::fcCanFromCounters(b), (can::FcCanRaw{1, 248, 127, 2, 17, 0}));
}

TEST(ProtocolLayout, TelemetrySAndEta) {
    // S = 0.001, -0.5, 10 rad/s = 1, -500 (0xFE0C), 10000
    expectFrame(can::encodeTelemS(V3f(0.001f, -0.5f, 10.0f), 7), 0x300,
                Bytes{0x01, 0x00, 0x0C, 0xFE, 0x10, 0x27, 0x07, 0x82});
    // eta = 4.25, 0, -32.768 rad/s^2 = 4250 (0x109A), 0, -32768 (0x8000)
    expectFrame(can::encodeTelemEta(V3f(4.25f, 0.0f, -32.768f), 12), 0x301,
                Bytes{0x9A, 0x10, 0x00, 0x00, 0x00, 0x80, 0x0C, 0xB5});
}

TEST(ProtocolLayout, MomentCommandProtectedByE2e) {
    // The MOMENT_CMD example of docs/can-protocol.md (l 0.1234, m -0.0001, n 1.0 N m, counter 5) once protected.
    hal::CanFrame f = can::encodeMomentCommand(V3f(0.1234f, -0.0001f, 1.0f), 5);
    can::e2eProtect(f, 5);
    expectFrame(f, 0x100, Bytes{0xD2, 0x04, 0xFF, 0xFF, 0x10, 0x27, 0x05, 0x92});
}

TEST(ProtocolLayout, FrameTableIsSortedUniqueAndStandard) {
    std::set<std::uint32_t> ids;
    std::uint32_t previous = 0;
    for (const auto& fi : can::kFrames) {
        EXPECT_TRUE(ids.insert(fi.id).second) << fi.name;
        EXPECT_GT(fi.id, previous) << fi.name;
        EXPECT_LE(fi.id, 0x7FFu);
        previous = fi.id;
    }
    EXPECT_EQ(can::kFrames[1].id, can::kMomentCommandId);  // the command outranks all but ARM_CMD
    EXPECT_EQ(can::kFrames[1].name, "MOMENT_CMD");
}

// ---- round trips -----------------------------------------------------------------------------------

template <std::uint32_t Id, class Pack, class Unpack>
void roundTripTriples(Pack pack, Unpack unpack) {
    std::mt19937 rng(Id);
    std::uniform_int_distribution<int> v(-32768, 32767);
    for (int k = 0; k < 3000; ++k) {
        can::Int16x3Raw<Id> raw{};
        for (auto& x : raw.value) x = static_cast<std::int16_t>(v(rng));
        if (k == 0) raw.value = {-32768, 32767, 0};
        const auto counter = static_cast<std::uint8_t>(k);
        const hal::CanFrame f = pack(raw, counter);
        const auto back = unpack(f);
        ASSERT_TRUE(back.has_value());
        ASSERT_EQ(*back, raw);
        ASSERT_EQ(can::e2eCounterOf(f), counter & 0xF);
        ASSERT_EQ(can::e2eFlagsOf(f), 0);
        ASSERT_TRUE(can::e2eCrcOk(f));
    }
}

TEST(ProtocolRoundTrip, ThreeSignalFrames) {
    roundTripTriples<can::kAttitudeId>(can::packAttitude, can::unpackAttitude);
    roundTripTriples<can::kRatesId>(can::packRates, can::unpackRates);
    roundTripTriples<can::kSetpointId>(can::packSetpoint, can::unpackSetpoint);
    roundTripTriples<can::kTelemSId>(can::packTelemS, can::unpackTelemS);
    roundTripTriples<can::kTelemEtaId>(can::packTelemEta, can::unpackTelemEta);
}

TEST(ProtocolRoundTrip, ArmStatusAndE2eFrames) {
    for (int r = 0; r < 256; ++r) {
        const can::ArmCommandRaw raw{static_cast<std::uint8_t>(r)};
        const auto back = can::unpackArmCommand(can::packArmCommand(raw, 0));
        ASSERT_TRUE(back.has_value());
        ASSERT_EQ(*back, raw);
    }
    std::mt19937 rng(99);
    std::uniform_int_distribution<int> b(0, 255);
    std::uniform_int_distribution<int> w(0, 65535);
    for (int k = 0; k < 3000; ++k) {
        const can::FcStatusRaw s{static_cast<std::uint8_t>(b(rng)), static_cast<std::uint8_t>(b(rng)),
                                 static_cast<std::uint16_t>(w(rng)), static_cast<std::uint16_t>(w(rng))};
        const hal::CanFrame fs = can::packFcStatus(s, static_cast<std::uint8_t>(k));
        ASSERT_EQ(can::unpackFcStatus(fs), s);
        ASSERT_TRUE(can::e2eCrcOk(fs));
        const can::FcE2eRaw e{static_cast<std::uint8_t>(b(rng)), static_cast<std::uint8_t>(b(rng)),
                              static_cast<std::uint8_t>(b(rng)), static_cast<std::uint8_t>(b(rng)),
                              static_cast<std::uint8_t>(b(rng)), static_cast<std::uint8_t>(b(rng))};
        const hal::CanFrame fe = can::packFcE2e(e, static_cast<std::uint8_t>(k));
        ASSERT_EQ(can::unpackFcE2e(fe), e);
        ASSERT_EQ(can::e2eCounterOf(fe), k % 16);
    }
}

TEST(ProtocolRoundTrip, PhysicalValuesWithinHalfAnLsb) {
    std::mt19937 rng(4);
    std::uniform_real_distribution<double> angle(-3.2, 3.2);
    std::uniform_real_distribution<double> rate(-32.0, 32.0);
    for (int k = 0; k < 2000; ++k) {
        const math::Vec3<double> e(angle(rng), angle(rng), std::fmod(angle(rng), 3.14));
        const auto a = can::unpackAttitude(can::encodeAttitude(e, 0));
        ASSERT_TRUE(a.has_value());
        for (int i = 0; i < 3; ++i)
            ASSERT_NEAR(a->value[static_cast<std::size_t>(i)] * can::kAttitudeLsb, e(i), 0.5e-4 + 1e-12);
        const math::Vec3<double> w(rate(rng), rate(rng), rate(rng));
        const auto r = can::unpackRates(can::encodeRates(w, 0));
        ASSERT_TRUE(r.has_value());
        for (int i = 0; i < 3; ++i)
            ASSERT_NEAR(can::fromScaledInt16(r->value[static_cast<std::size_t>(i)], 1000.0), w(i), 0.5e-3 + 1e-12);
    }
}

TEST(ProtocolRoundTrip, UnpackChecksShapeButNotTheCrc) {
    hal::CanFrame f = can::packAttitude(can::AttitudeRaw{{1, 2, 3}}, 0);
    f.data[7] ^= 0xFF;  // bad CRC: still unpacks (the E2eReceiver rejects it, not the codec)
    EXPECT_TRUE(can::unpackAttitude(f).has_value());
    EXPECT_FALSE(can::e2eCrcOk(f));
    hal::CanFrame g = f;
    g.dlc = 7;
    EXPECT_FALSE(can::unpackAttitude(g).has_value());
    g = f;
    g.extended = true;
    EXPECT_FALSE(can::unpackAttitude(g).has_value());
    g = f;
    g.id = can::kRatesId;  // a RATES frame is not an ATTITUDE frame, and vice versa
    EXPECT_FALSE(can::unpackAttitude(g).has_value());
    EXPECT_TRUE(can::unpackRates(g).has_value());
    EXPECT_FALSE(can::unpackSetpoint(g).has_value());
    EXPECT_FALSE(can::unpackTelemS(g).has_value());
    EXPECT_FALSE(can::unpackTelemEta(g).has_value());
    EXPECT_FALSE(can::unpackFcStatus(g).has_value());
    EXPECT_FALSE(can::unpackFcE2e(g).has_value());
    EXPECT_FALSE(can::unpackArmCommand(g).has_value());
}

TEST(ProtocolArm, OnlyZeroOrOneWithClearReservedBytesIsACommand) {
    EXPECT_EQ(can::armRequestOf(can::packArmCommand(can::ArmRequest::Arm, 0)), can::ArmRequest::Arm);
    EXPECT_EQ(can::armRequestOf(can::packArmCommand(can::ArmRequest::Disarm, 7)), can::ArmRequest::Disarm);
    EXPECT_FALSE(can::armRequestOf(can::packArmCommand(can::ArmCommandRaw{2}, 0)).has_value());
    EXPECT_FALSE(can::armRequestOf(can::packArmCommand(can::ArmCommandRaw{0xFF}, 0)).has_value());
    for (std::size_t i = 1; i <= 5; ++i) {
        hal::CanFrame f = can::packArmCommand(can::ArmRequest::Arm, 0);
        f.data[i] = 0x01;
        can::e2eProtect(f, 0);
        EXPECT_FALSE(can::armRequestOf(f).has_value()) << "byte " << i;
    }
    hal::CanFrame flagged = can::packArmCommand(can::ArmRequest::Arm, 0);
    flagged.data[6] |= 0x10;
    EXPECT_FALSE(can::armRequestOf(flagged).has_value());
    hal::CanFrame shortFrame = can::packArmCommand(can::ArmRequest::Arm, 0);
    shortFrame.dlc = 1;
    EXPECT_FALSE(can::armRequestOf(shortFrame).has_value());
}

TEST(ProtocolE2e, CountersSaturateAt255InTheFcE2eFrame) {
    // ok, initial, repeated, okSomeLost, framesLost, wrongSequence, wrongCrc, wrongLength
    const can::E2eCounters c{254, 9, 255, 256, 100000, 7, 3, 0xFFFFFFFFu};
    const can::FcE2eRaw r = can::fcE2eFromCounters(c);
    // ok, repeated, okSomeLost, wrongSequence, wrongCrc, wrongLength (initial, framesLost not sent)
    EXPECT_EQ(r, (can::FcE2eRaw{254, 255, 255, 7, 3, 255}));
    EXPECT_EQ(can::saturateToUint16(70000), 65535);
    EXPECT_EQ(can::saturateToUint16(65535), 65535);
    EXPECT_EQ(can::saturateToUint16(1234), 1234);
}

// ---- saturation ------------------------------------------------------------------------------------

TEST(ToScaledInt16, FloatSaturatesNeverWraps) {
    bool c = true;
    EXPECT_EQ(can::toScaledInt16(3.2767f, 10000.0f, c), 32767);
    EXPECT_FALSE(c);
    EXPECT_EQ(can::toScaledInt16(-3.2768f, 10000.0f, c), -32768);
    EXPECT_FALSE(c);
    EXPECT_EQ(can::toScaledInt16(3.27675f, 10000.0f, c), 32767);  // rounds to 32768: saturates
    EXPECT_TRUE(c);
    EXPECT_EQ(can::toScaledInt16(3.2769f, 10000.0f, c), 32767);
    EXPECT_TRUE(c);
    EXPECT_EQ(can::toScaledInt16(-3.2769f, 10000.0f, c), -32768);
    EXPECT_TRUE(c);
    EXPECT_EQ(can::toScaledInt16(1e30f, 10000.0f, c), 32767);
    EXPECT_TRUE(c);
    EXPECT_EQ(can::toScaledInt16(-std::numeric_limits<float>::infinity(), 10000.0f, c), -32768);
    EXPECT_TRUE(c);
    EXPECT_EQ(can::toScaledInt16(std::numeric_limits<float>::infinity(), 1000.0f, c), 32767);
    EXPECT_TRUE(c);
    EXPECT_EQ(can::toScaledInt16(std::nanf(""), 10000.0f, c), 0);
    EXPECT_FALSE(c);
    // Rounding half away from zero (0.25 * 10 = 2.5 exactly in binary).
    EXPECT_EQ(can::toScaledInt16(0.25, 10.0, c), 3);
    EXPECT_EQ(can::toScaledInt16(-0.25, 10.0, c), -3);
    EXPECT_EQ(can::toScaledInt16(0.15, 10.0, c), 2);  // the product rounds to 1.5 in double
    EXPECT_EQ(can::toScaledInt16(0.00004f, 10000.0f, c), 0);
    // A value that would wrap a plain int16 cast (40000 -> -25536) saturates instead.
    EXPECT_EQ(can::toScaledInt16(40.0, 1000.0, c), 32767);
    EXPECT_TRUE(c);
    EXPECT_EQ(can::toScaledInt16(-40.0, 1000.0, c), -32768);
    EXPECT_TRUE(c);
}

TEST(ToScaledInt16, Q16SaturatesWithoutRaisingTheOverflowFlag) {
    using namespace fixed::literals;
    fixed::clearOverflow();
    bool c = true;
    const Q16 scale(10000);
    EXPECT_EQ(can::toScaledInt16(3.2767_q16, scale, c), 32767);
    EXPECT_FALSE(c);
    EXPECT_EQ(can::toScaledInt16(-3.2768_q16, scale, c), -32768);
    EXPECT_FALSE(c);
    EXPECT_EQ(can::toScaledInt16(0.1234_q16, scale, c), 1234);
    EXPECT_FALSE(c);
    EXPECT_EQ(can::toScaledInt16(-0.1234_q16, scale, c), -1234);
    EXPECT_EQ(can::toScaledInt16(3.5_q16, scale, c), 32767);
    EXPECT_TRUE(c);
    EXPECT_EQ(can::toScaledInt16(-3.5_q16, scale, c), -32768);
    EXPECT_TRUE(c);
    // The largest Q16 values: value * 10000 would overflow Q16 by far; limited first, it does not.
    EXPECT_EQ(can::toScaledInt16(Q16::max(), scale, c), 32767);
    EXPECT_TRUE(c);
    EXPECT_EQ(can::toScaledInt16(Q16::lowest(), scale, c), -32768);
    EXPECT_TRUE(c);
    EXPECT_EQ(can::toScaledInt16(Q16(40), Q16(1000), c), 32767);
    EXPECT_TRUE(c);
    EXPECT_FALSE(fixed::overflowed());
    // The frames: a Q16 attitude far beyond range.
    const auto a = can::unpackAttitude(can::encodeAttitude(V3q(Q16(100), Q16(-100), Q16(0)), 0));
    ASSERT_TRUE(a.has_value());
    EXPECT_EQ(a->value[0], 32767);
    EXPECT_EQ(a->value[1], -32768);
    EXPECT_EQ(a->value[2], 0);
}

TEST(ToScaledInt16, ClampedMaskPerAxis) {
    std::uint8_t mask = 0xFF;
    const auto raw = can::scaleInt16x3<can::kRatesId, can::kRateRawPerRadPerS>(V3f(40.0f, 1.0f, -1e9f), &mask);
    EXPECT_EQ(raw.value, (std::array<std::int16_t, 3>{32767, 1000, -32768}));
    EXPECT_EQ(mask, 0b101);
    const auto nan = can::scaleInt16x3<can::kRatesId, can::kRateRawPerRadPerS>(V3f(std::nanf(""), 0.0f, 0.0f), &mask);
    EXPECT_EQ(nan.value[0], 0);
    EXPECT_EQ(mask, 0);
}

TEST(WrapPi, PsiIsWrappedIntoMinusPiToPi) {
    constexpr double pi = 3.14159265358979323846;
    EXPECT_DOUBLE_EQ(can::wrapPi(3.5), 3.5 - 2 * pi);
    EXPECT_DOUBLE_EQ(can::wrapPi(-3.5), -3.5 + 2 * pi);
    EXPECT_DOUBLE_EQ(can::wrapPi(-pi), -pi);
    EXPECT_DOUBLE_EQ(can::wrapPi(pi), -pi);
    EXPECT_DOUBLE_EQ(can::wrapPi(1.2), 1.2);
    EXPECT_NEAR(can::wrapPi(1.2 + 20 * pi), 1.2, 1e-12);
    EXPECT_NEAR(static_cast<double>(can::wrapPi(Q16(7))), 7 - 2 * pi, 2e-4);
    // In the frame: psi = 3.5 rad leaves as 3.5 - 2 pi = -2.78319 rad = -27832.
    const auto a = can::unpackAttitude(can::encodeAttitude(math::Vec3<double>(0, 0, 3.5), 0));
    ASSERT_TRUE(a.has_value());
    EXPECT_EQ(a->value[2], -27832);
    // psi just below pi rounds to 31416 (3.1416 rad): still inside the int16 range.
    const auto b = can::unpackAttitude(can::encodeAttitude(math::Vec3<double>(0, 0, pi - 1e-9), 0));
    ASSERT_TRUE(b.has_value());
    EXPECT_EQ(b->value[2], 31416);
}

}  // namespace
