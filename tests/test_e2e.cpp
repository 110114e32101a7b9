// End-to-end protection: CRC-8 SAE J1850 against the AUTOSAR CRC library's published values, the
// profile-1 sequencing against the AUTOSAR E2E protocol's examples, and the receiver's
// classification over crafted frame sequences with exact counters.
#include "fsmc/can/e2e.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <random>
#include <vector>

namespace {

using namespace fsmc;
using can::E2eStatus;

std::uint8_t crc(const std::vector<std::uint8_t>& v) {
    return can::crc8SaeJ1850(v.data(), v.size(), 0x00, true);
}

TEST(Crc8SaeJ1850, CheckValueOf123456789Is4B) {
    const std::vector<std::uint8_t> s{'1', '2', '3', '4', '5', '6', '7', '8', '9'};
    EXPECT_EQ(crc(s), 0x4B);
}

// AUTOSAR "Specification of CRC Routines", 8-bit SAE J1850 CRC calculation, check values.
TEST(Crc8SaeJ1850, AutosarCrcLibraryTestVectors) {
    EXPECT_EQ(crc({0x00, 0x00, 0x00, 0x00}), 0x59);
    EXPECT_EQ(crc({0xF2, 0x01, 0x83}), 0x37);
    EXPECT_EQ(crc({0x0F, 0xAA, 0x00, 0x55}), 0x79);
    EXPECT_EQ(crc({0x00, 0xFF, 0x55, 0x11}), 0xB8);
    EXPECT_EQ(crc({0x33, 0x22, 0x55, 0xAA, 0xBB, 0xCC, 0xDD, 0xEE, 0xFF}), 0xCB);
    EXPECT_EQ(crc({0x92, 0x6B, 0x55}), 0x8C);
    EXPECT_EQ(crc({0xFF, 0xFF, 0xFF, 0xFF}), 0x74);
}

TEST(Crc8SaeJ1850, IsConstexprAndIgnoresStartOnFirstCall) {
    constexpr std::array<std::uint8_t, 3> d{0xF2, 0x01, 0x83};
    static_assert(can::crc8SaeJ1850(d.data(), d.size(), 0x00, true) == 0x37);
    static_assert(can::crc8SaeJ1850(d.data(), d.size(), 0xA5, true) == 0x37);
    // Zero bytes: nothing processed, first call returns init ^ xor = 0x00; a continued call returns
    // its start value unchanged.
    static_assert(can::crc8SaeJ1850(d.data(), 0, 0x00, true) == 0x00);
    static_assert(can::crc8SaeJ1850(d.data(), 0, 0x5C, false) == 0x5C);
    // Magic check: over data followed by its CRC the register ends at 0xC4 (the CRC library's
    // "magic check"), so the call returns 0xC4 ^ 0xFF = 0x3B, whatever the data.
    constexpr std::uint8_t c = can::crc8SaeJ1850(d.data(), d.size(), 0x00, true);
    static_assert(can::crc8SaeJ1850(&c, 1, can::crc8SaeJ1850(d.data(), d.size(), 0, true), false) == 0x3B);
}

TEST(Crc8SaeJ1850, IncrementalCallsEqualOneCall) {
    std::mt19937 rng(7);
    std::uniform_int_distribution<int> byte(0, 255);
    for (int trial = 0; trial < 500; ++trial) {
        std::vector<std::uint8_t> v(static_cast<std::size_t>(1 + trial % 40));
        for (auto& b : v) b = static_cast<std::uint8_t>(byte(rng));
        const std::uint8_t whole = crc(v);
        for (std::size_t cut = 0; cut <= v.size(); ++cut) {
            const std::uint8_t first = can::crc8SaeJ1850(v.data(), cut, 0, true);
            const std::uint8_t chained = can::crc8SaeJ1850(v.data() + cut, v.size() - cut, first, false);
            ASSERT_EQ(chained, whole) << "trial " << trial << " cut " << cut;
        }
        // Byte by byte.
        std::uint8_t c = can::crc8SaeJ1850(v.data(), 1, 0, true);
        for (std::size_t i = 1; i < v.size(); ++i) c = can::crc8SaeJ1850(&v[i], 1, c, false);
        ASSERT_EQ(c, whole);
    }
}

// AUTOSAR PRS E2E protocol, profile 1 examples (DataIDMode BOTH / LOW): Data ID 0x123, DataLength
// 64, CRC in byte 0, counter in byte 1 low nibble, all other bytes 0. The CRC covers Data ID, then
// bytes 1..7.
TEST(E2eProfile1, AutosarProtocolExamples) {
    std::array<std::uint8_t, 7> after{};  // bytes 1..7
    EXPECT_EQ(can::e2eP01Crc(0x0123, after.data(), after.size()), 0xCC);  // counter 0
    after[0] = 0x01;
    EXPECT_EQ(can::e2eP01Crc(0x0123, after.data(), after.size()), 0x91);  // counter 1
    // DataIDMode LOW (the same sequencing with only the Data ID's low byte 0x23 in front): the PRS
    // gives 0xCE (counter 0) and 0x93 (counter 1).
    const std::array<std::uint8_t, 8> low0{0x23, 0, 0, 0, 0, 0, 0, 0};
    const std::array<std::uint8_t, 8> low1{0x23, 1, 0, 0, 0, 0, 0, 0};
    auto p01Plain = [](const std::array<std::uint8_t, 8>& d) {
        return static_cast<std::uint8_t>(can::crc8SaeJ1850(d.data(), d.size(), 0xFF, false) ^ 0xFF);
    };
    EXPECT_EQ(p01Plain(low0), 0xCE);
    EXPECT_EQ(p01Plain(low1), 0x93);
}

TEST(E2eProfile1, IsJ1850PolynomialWithZeroStartAndZeroXor) {
    // Profile 1 differs from the plain J1850 CRC: over 9 zero bytes the plain CRC is not 0, the
    // profile-1 CRC (zero start, zero final XOR) is 0.
    const std::array<std::uint8_t, 7> zeros{};
    EXPECT_EQ(can::e2eP01Crc(0x0000, zeros.data(), zeros.size()), 0x00);
    const std::vector<std::uint8_t> nine(9, 0);
    EXPECT_NE(crc(nine), 0x00);
}

hal::CanFrame frame(std::uint32_t id, std::array<std::uint8_t, 8> data = {}) {
    hal::CanFrame f{};
    f.id = id;
    f.dlc = 8;
    f.data = data;
    return f;
}

TEST(E2eProtect, WritesCounterKeepsFlagsAndCrcOverIdAndBytes0To6) {
    hal::CanFrame f = frame(0x123);
    can::e2eProtect(f, 0);
    // Same bytes as the PRS example with counter 0: Data ID 0x123 then seven zero bytes.
    EXPECT_EQ(f.data[7], 0xCC);
    EXPECT_EQ(f.data[6], 0x00);

    hal::CanFrame g = frame(0x100, {0xD2, 0x04, 0xFF, 0xFF, 0x10, 0x27, 0xA0, 0x00});
    can::e2eProtect(g, 0x15);  // only the low nibble 5 is used
    EXPECT_EQ(g.data[6], 0xA5);  // flags 0xA kept
    EXPECT_EQ(can::e2eCounterOf(g), 5);
    EXPECT_EQ(can::e2eFlagsOf(g), 0xA);
    // Independent computation: J1850 register from 0, no final XOR, over 00 01 D2 04 FF FF 10 27 A5.
    const std::vector<std::uint8_t> seq{0x00, 0x01, 0xD2, 0x04, 0xFF, 0xFF, 0x10, 0x27, 0xA5};
    std::uint8_t r = 0;
    for (std::uint8_t b : seq) {
        r = static_cast<std::uint8_t>(r ^ b);
        for (int i = 0; i < 8; ++i)
            r = (r & 0x80) ? static_cast<std::uint8_t>((r << 1) ^ 0x1D) : static_cast<std::uint8_t>(r << 1);
    }
    EXPECT_EQ(g.data[7], r);
    EXPECT_EQ(can::e2eCrc(g), g.data[7]);
    EXPECT_TRUE(can::e2eCrcOk(g));
    EXPECT_EQ(g.data[0], 0xD2);  // payload untouched
    EXPECT_EQ(g.data[5], 0x27);
}

TEST(E2eProtect, RoundTripsAndTheIdIsPartOfTheCrc) {
    std::mt19937 rng(11);
    std::uniform_int_distribution<int> byte(0, 255);
    std::uniform_int_distribution<std::uint32_t> id(0, 0x7FF);
    for (int trial = 0; trial < 2000; ++trial) {
        hal::CanFrame f = frame(id(rng));
        for (std::size_t i = 0; i < 7; ++i) f.data[i] = static_cast<std::uint8_t>(byte(rng));
        const auto counter = static_cast<std::uint8_t>(trial);
        can::e2eProtect(f, counter);
        ASSERT_EQ(can::e2eCounterOf(f), counter & 0x0F);
        ASSERT_EQ(can::e2eCrc(f), f.data[7]);
        // The same payload under another ID (a masquerading frame) fails: a single-byte Data ID
        // change is always detected by a CRC-8.
        hal::CanFrame other = f;
        other.id = f.id ^ (1u << (trial % 11));
        ASSERT_NE(can::e2eCrc(other), f.data[7]);
    }
}

TEST(E2eProtect, EverySingleBitFlipIsDetected) {
    std::mt19937 rng(3);
    std::uniform_int_distribution<int> byte(0, 255);
    for (int trial = 0; trial < 200; ++trial) {
        hal::CanFrame f = frame(0x100 + static_cast<std::uint32_t>(trial % 0x200));
        for (std::size_t i = 0; i < 7; ++i) f.data[i] = static_cast<std::uint8_t>(byte(rng));
        can::e2eProtect(f, static_cast<std::uint8_t>(trial));
        for (int bit = 0; bit < 64; ++bit) {
            hal::CanFrame g = f;
            g.data[static_cast<std::size_t>(bit / 8)] ^= static_cast<std::uint8_t>(1u << (bit % 8));
            ASSERT_FALSE(can::e2eCrcOk(g)) << "bit " << bit;
        }
        for (int bit = 0; bit < 11; ++bit) {  // and every flip of the ID bits
            hal::CanFrame g = f;
            g.id ^= 1u << bit;
            ASSERT_FALSE(can::e2eCrcOk(g)) << "id bit " << bit;
        }
    }
}

// ---- receiver ---------------------------------------------------------------------------------------

constexpr std::uint32_t kId = 0x110;

hal::CanFrame protectedFrame(std::uint8_t counter, std::uint8_t payload = 0x42) {
    hal::CanFrame f = frame(kId, {payload, 1, 2, 3, 4, 5, 0, 0});
    can::e2eProtect(f, counter);
    return f;
}

std::vector<E2eStatus> feed(can::E2eReceiver& rx, const std::vector<int>& counters) {
    std::vector<E2eStatus> out;
    for (int c : counters) out.push_back(rx.check(protectedFrame(static_cast<std::uint8_t>(c))));
    return out;
}

TEST(E2eReceiver, InitialThenOkThenRepeated) {
    can::E2eReceiver rx(kId);
    const auto s = feed(rx, {7, 8, 9, 9, 10});
    EXPECT_EQ(s, (std::vector<E2eStatus>{E2eStatus::Initial, E2eStatus::Ok, E2eStatus::Ok,
                                         E2eStatus::Repeated, E2eStatus::Ok}));
    const can::E2eCounters expected{3, 1, 1, 0, 0, 0, 0, 0};
    EXPECT_EQ(rx.counters(), expected);
    EXPECT_EQ(rx.lastCounter(), 10);
}

TEST(E2eReceiver, OneAndTwoLostAreOkSomeLostWithMaxDelta3) {
    can::E2eReceiver rx(kId, 3);
    // 0, (1 lost), 2, (3, 4 lost), 5, 6
    const auto s = feed(rx, {0, 2, 5, 6});
    EXPECT_EQ(s, (std::vector<E2eStatus>{E2eStatus::Initial, E2eStatus::OkSomeLost,
                                         E2eStatus::OkSomeLost, E2eStatus::Ok}));
    EXPECT_EQ(rx.counters().okSomeLost, 2u);
    EXPECT_EQ(rx.counters().framesLost, 3u);
    EXPECT_EQ(rx.counters().ok, 1u);
    EXPECT_EQ(rx.counters().initial, 1u);
}

TEST(E2eReceiver, DefaultMaxDeltaTwoToleratesOneLostFrameOnly) {
    can::E2eReceiver rx(kId);
    EXPECT_EQ(rx.maxDeltaCounter(), 2);
    const auto s = feed(rx, {0, 2, 5, 6, 7});
    // 0 Initial; 2 (one lost) OkSomeLost; 5 (two lost, delta 3 > 2) WrongSequence;
    // 6 resynchronises (Initial), 7 Ok.
    EXPECT_EQ(s, (std::vector<E2eStatus>{E2eStatus::Initial, E2eStatus::OkSomeLost,
                                         E2eStatus::WrongSequence, E2eStatus::Initial, E2eStatus::Ok}));
    const can::E2eCounters expected{1, 2, 0, 1, 1, 1, 0, 0};
    EXPECT_EQ(rx.counters(), expected);
}

TEST(E2eReceiver, WrongSequenceIsNotAcceptedAndTheNextFrameResynchronises) {
    can::E2eReceiver rx(kId);
    EXPECT_EQ(rx.check(protectedFrame(3)), E2eStatus::Initial);
    EXPECT_EQ(rx.check(protectedFrame(4)), E2eStatus::Ok);
    const E2eStatus ws = rx.check(protectedFrame(12));  // delta 8
    EXPECT_EQ(ws, E2eStatus::WrongSequence);
    EXPECT_FALSE(can::E2eReceiver::accept(ws));
    EXPECT_FALSE(rx.synchronised());
    // Whatever the next counter is, it is a new start.
    EXPECT_EQ(rx.check(protectedFrame(1)), E2eStatus::Initial);
    EXPECT_EQ(rx.lastCounter(), 1);
    EXPECT_EQ(rx.check(protectedFrame(2)), E2eStatus::Ok);
    EXPECT_EQ(rx.counters().wrongSequence, 1u);
    EXPECT_EQ(rx.counters().initial, 2u);
    EXPECT_EQ(rx.counters().ok, 2u);
}

TEST(E2eReceiver, WrongCrcIsIgnoredAndLeavesTheSequenceAlone) {
    can::E2eReceiver rx(kId);
    EXPECT_EQ(rx.check(protectedFrame(0)), E2eStatus::Initial);
    hal::CanFrame bad = protectedFrame(1);
    bad.data[2] ^= 0x10;  // corrupted in transit
    EXPECT_EQ(rx.check(bad), E2eStatus::WrongCrc);
    hal::CanFrame badCrc = protectedFrame(1);
    badCrc.data[7] ^= 0x01;
    EXPECT_EQ(rx.check(badCrc), E2eStatus::WrongCrc);
    // The good copy of counter 1 is still Ok: the bad ones did not move the last counter.
    EXPECT_EQ(rx.check(protectedFrame(1)), E2eStatus::Ok);
    const can::E2eCounters expected{1, 1, 0, 0, 0, 0, 2, 0};
    EXPECT_EQ(rx.counters(), expected);
    // A bad CRC before the first good frame does not synchronise.
    can::E2eReceiver fresh(kId);
    EXPECT_EQ(fresh.check(bad), E2eStatus::WrongCrc);
    EXPECT_FALSE(fresh.synchronised());
    EXPECT_EQ(fresh.check(protectedFrame(9)), E2eStatus::Initial);
}

TEST(E2eReceiver, WrongDlcIdOrFormatIsWrongLength) {
    can::E2eReceiver rx(kId);
    hal::CanFrame shortFrame = protectedFrame(0);
    shortFrame.dlc = 7;
    EXPECT_EQ(rx.check(shortFrame), E2eStatus::WrongLength);
    hal::CanFrame longDlc = protectedFrame(0);
    longDlc.dlc = 9;
    EXPECT_EQ(rx.check(longDlc), E2eStatus::WrongLength);
    // Another ID, even correctly protected under its own ID.
    hal::CanFrame other = frame(kId + 1, {1, 2, 3, 4, 5, 6, 0, 0});
    can::e2eProtect(other, 0);
    EXPECT_EQ(rx.check(other), E2eStatus::WrongLength);
    hal::CanFrame ext = protectedFrame(0);
    ext.extended = true;
    EXPECT_EQ(rx.check(ext), E2eStatus::WrongLength);
    EXPECT_FALSE(rx.synchronised());
    EXPECT_EQ(rx.counters().wrongLength, 4u);
    EXPECT_EQ(rx.counters().initial, 0u);
    EXPECT_EQ(rx.check(protectedFrame(0)), E2eStatus::Initial);
}

TEST(E2eReceiver, CounterWrapsFifteenToZero) {
    can::E2eReceiver rx(kId);
    const auto s = feed(rx, {14, 15, 0, 1, 15, 1});
    // 14 Initial, 15 Ok, 0 Ok (wrap), 1 Ok, 15 (delta 14) WrongSequence, 1 Initial
    EXPECT_EQ(s, (std::vector<E2eStatus>{E2eStatus::Initial, E2eStatus::Ok, E2eStatus::Ok, E2eStatus::Ok,
                                         E2eStatus::WrongSequence, E2eStatus::Initial}));
    can::E2eReceiver lost(kId);
    // 15 -> 1 across the wrap is one frame lost.
    EXPECT_EQ(feed(lost, {15, 1}), (std::vector<E2eStatus>{E2eStatus::Initial, E2eStatus::OkSomeLost}));
    EXPECT_EQ(lost.counters().framesLost, 1u);
}

TEST(E2eReceiver, LongRunWithSenderCountsEveryFrameExactly) {
    // 20,000 frames from an AliveCounter, 5 % lost at random (runs of losses included); the expected
    // class of each received frame follows from the number of frames lost before it.
    can::E2eReceiver rx(kId, 3);
    can::AliveCounter tx;
    std::mt19937 rng(5);
    std::uniform_int_distribution<int> event(0, 99);
    can::E2eCounters expected{};
    int lostRun = 0;
    bool synced = false;
    for (int k = 0; k < 20000; ++k) {
        hal::CanFrame f = frame(kId, {static_cast<std::uint8_t>(k), 0, 0, 0, 0, 0, 0, 0});
        ASSERT_EQ(tx.next(), k % 16);
        tx.protect(f);
        if (event(rng) < 5) {
            ++lostRun;
            continue;
        }
        const E2eStatus s = rx.check(f);
        const int delta = (lostRun + 1) % 16;
        if (!synced) {
            ASSERT_EQ(s, E2eStatus::Initial);
            ++expected.initial;
            synced = true;
        } else if (delta == 1) {
            ASSERT_EQ(s, E2eStatus::Ok);
            ++expected.ok;
        } else if (delta == 0) {
            ASSERT_EQ(s, E2eStatus::Repeated);
            ++expected.repeated;
        } else if (delta <= 3) {
            ASSERT_EQ(s, E2eStatus::OkSomeLost);
            ++expected.okSomeLost;
            expected.framesLost += static_cast<std::uint32_t>(delta - 1);
        } else {
            ASSERT_EQ(s, E2eStatus::WrongSequence);
            ++expected.wrongSequence;
            synced = false;
        }
        lostRun = 0;
    }
    EXPECT_EQ(rx.counters(), expected);
    EXPECT_GT(expected.okSomeLost, 500u);  // the pattern really exercises the lost path
    EXPECT_GT(expected.wrongSequence, 0u);
    EXPECT_GT(expected.ok, 15000u);
}

TEST(E2eReceiver, AcceptResetAndMaxDeltaLimits) {
    EXPECT_TRUE(can::E2eReceiver::accept(E2eStatus::Ok));
    EXPECT_TRUE(can::E2eReceiver::accept(E2eStatus::Initial));
    EXPECT_TRUE(can::E2eReceiver::accept(E2eStatus::OkSomeLost));
    EXPECT_FALSE(can::E2eReceiver::accept(E2eStatus::Repeated));
    EXPECT_FALSE(can::E2eReceiver::accept(E2eStatus::WrongSequence));
    EXPECT_FALSE(can::E2eReceiver::accept(E2eStatus::WrongCrc));
    EXPECT_FALSE(can::E2eReceiver::accept(E2eStatus::WrongLength));

    can::E2eReceiver rx(kId);
    feed(rx, {1, 2, 3});
    rx.reset();
    EXPECT_EQ(rx.counters(), can::E2eCounters{});
    EXPECT_EQ(rx.check(protectedFrame(3)), E2eStatus::Initial);  // would be Repeated without reset
    rx.resynchronise();
    EXPECT_EQ(rx.check(protectedFrame(3)), E2eStatus::Initial);
    EXPECT_EQ(rx.counters().initial, 2u);

    EXPECT_EQ(can::E2eReceiver(kId, 0).maxDeltaCounter(), 1);
    EXPECT_EQ(can::E2eReceiver(kId, 200).maxDeltaCounter(), 15);
    can::E2eReceiver strict(kId, 1);
    EXPECT_EQ(feed(strict, {0, 2}), (std::vector<E2eStatus>{E2eStatus::Initial, E2eStatus::WrongSequence}));
}

TEST(E2eCounters, AccumulateSaturates) {
    can::E2eCounters a{1, 2, 3, 4, 5, 6, 7, 0xFFFFFFF0u};
    const can::E2eCounters b{10, 20, 30, 40, 50, 60, 70, 0x100};
    can::accumulate(a, b);
    const can::E2eCounters expected{11, 22, 33, 44, 55, 66, 77, 0xFFFFFFFFu};
    EXPECT_EQ(a, expected);
}

constexpr hal::CanFrame constFrame(std::uint8_t counter) {
    hal::CanFrame f{};
    f.id = kId;
    f.dlc = 8;
    f.data[0] = 0x42;
    can::e2eProtect(f, counter);
    return f;
}

TEST(E2eReceiver, WorksInConstantEvaluation) {
    constexpr auto statuses = [] {
        can::E2eReceiver rx(kId);
        std::array<E2eStatus, 4> s{};
        s[0] = rx.check(constFrame(0));
        s[1] = rx.check(constFrame(1));
        s[2] = rx.check(constFrame(1));
        s[3] = rx.check(constFrame(3));
        return s;
    }();
    static_assert(statuses[0] == E2eStatus::Initial && statuses[1] == E2eStatus::Ok &&
                  statuses[2] == E2eStatus::Repeated && statuses[3] == E2eStatus::OkSomeLost);
    static_assert(constFrame(0).data[7] == can::e2eCrc(constFrame(0)));
}

}  // namespace
