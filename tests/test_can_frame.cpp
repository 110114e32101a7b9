// The moment command frame: layout, scaling, saturation, counter; and the in-process virtual bus.
#include "fsmc/can/protocol.hpp"
#include "fsmc/hal/host/sim_io.hpp"
#include "fsmc/hal/host/virtual_can_bus.hpp"

#include <gtest/gtest.h>

#include <limits>

namespace {

using namespace fsmc;
using V3f = math::Vec3<float>;

TEST(MomentFrame, LayoutIsLittleEndianInt16AtTenthMilliNewtonMetre) {
    const hal::CanFrame f = can::encodeMomentCommand(V3f(0.1234f, -0.0001f, 1.0f), 5);
    EXPECT_EQ(f.id, 0x100u);
    EXPECT_FALSE(f.extended);
    EXPECT_EQ(f.dlc, 8);
    // 1234 = 0x04D2, -1 = 0xFFFF, 10000 = 0x2710
    // Byte 7: the profile-1 CRC-8 over data ID 0x0100 and bytes 0-6 (docs/can-protocol.md example).
    const std::array<std::uint8_t, 8> expected{0xD2, 0x04, 0xFF, 0xFF, 0x10, 0x27, 0x05, 0x92};
    EXPECT_EQ(f.data, expected);
    EXPECT_TRUE(can::e2eCrcOk(f));
}

TEST(MomentFrame, RoundsToNearestAndRoundTrips) {
    const hal::CanFrame f = can::encodeMomentCommand(V3f(0.00004f, 0.00006f, -0.00016f), 0);
    const auto raw = can::unpackMomentCommand(f);
    ASSERT_TRUE(raw.has_value());
    EXPECT_EQ(raw->moment[0], 0);
    EXPECT_EQ(raw->moment[1], 1);
    EXPECT_EQ(raw->moment[2], -2);
    for (float x = -3.2f; x <= 3.2f; x += 0.0137f) {
        const auto r = can::unpackMomentCommand(can::encodeMomentCommand(V3f(x, -x, 0.5f * x), 3));
        ASSERT_TRUE(r.has_value());
        EXPECT_NEAR(can::momentFromRaw(r->moment[0]), x, 0.5e-4 + 1e-7);
        EXPECT_NEAR(can::momentFromRaw(r->moment[1]), -x, 0.5e-4 + 1e-7);
        EXPECT_EQ(r->saturated, 0);
    }
}

TEST(MomentFrame, SaturatesNeverWraps) {
    const auto r = can::unpackMomentCommand(can::encodeMomentCommand(V3f(5.0f, -5.0f, 3.2767f), 0));
    ASSERT_TRUE(r.has_value());
    EXPECT_EQ(r->moment[0], 32767);
    EXPECT_EQ(r->moment[1], -32768);
    EXPECT_EQ(r->moment[2], 32767);
    EXPECT_EQ(r->saturated, 0b011);
    const auto big = can::unpackMomentCommand(can::encodeMomentCommand(
        V3f(std::numeric_limits<float>::infinity(), -1e30f, std::nanf("")), 0));
    ASSERT_TRUE(big.has_value());
    EXPECT_EQ(big->moment[0], 32767);
    EXPECT_EQ(big->moment[1], -32768);
    EXPECT_EQ(big->moment[2], 0);  // NaN never leaves as a moment
}

TEST(MomentFrame, CounterIsFourBitsAndRejectsForeignFrames) {
    EXPECT_EQ(can::encodeMomentCommand(V3f(V3f::Zero()), 17).data[6], 1);
    hal::CanFrame f = can::encodeMomentCommand(V3f(V3f::Zero()), 0);
    f.id = 0x101;
    EXPECT_FALSE(can::unpackMomentCommand(f).has_value());
    f.id = 0x100;
    f.dlc = 7;
    EXPECT_FALSE(can::unpackMomentCommand(f).has_value());
    f.dlc = 8;
    f.extended = true;
    EXPECT_FALSE(can::unpackMomentCommand(f).has_value());
}

TEST(VirtualBus, BroadcastsToEveryOtherPortInOrder) {
    hal::host::SimClock clock;
    hal::host::VirtualCanNetwork net(&clock);
    auto* a = net.attach();
    auto* b = net.attach();
    auto* c = net.attach();
    clock.set(1234);
    hal::CanFrame f{};
    f.id = 0x42;
    f.dlc = 2;
    f.data[0] = 1;
    EXPECT_EQ(a->send(f), hal::IoResult::Done);
    f.data[0] = 2;
    EXPECT_EQ(a->send(f), hal::IoResult::Done);
    hal::CanFrame got{};
    EXPECT_EQ(a->receive(got), hal::IoResult::WouldBlock);  // no echo to the sender
    for (auto* port : {b, c}) {
        ASSERT_EQ(port->receive(got), hal::IoResult::Done);
        EXPECT_EQ(got.data[0], 1);
        EXPECT_EQ(got.timestampUs, 1234u);
        ASSERT_EQ(port->receive(got), hal::IoResult::Done);
        EXPECT_EQ(got.data[0], 2);
        EXPECT_EQ(port->receive(got), hal::IoResult::WouldBlock);
        EXPECT_EQ(port->counters().rxFrames, 2u);
    }
    EXPECT_EQ(a->counters().txFrames, 2u);
    EXPECT_EQ(net.framesOnWire(), 2u);
}

TEST(VirtualBus, FullQueueDropsAndCountsInvalidFramesAreErrors) {
    hal::host::VirtualCanNetwork net;
    auto* a = net.attach();
    auto* b = net.attach();
    hal::CanFrame f{};
    f.id = 0x10;
    f.dlc = 1;
    const std::size_t depth = hal::host::VirtualCanPort::kQueueDepth;
    for (std::size_t i = 0; i < depth + 5; ++i) {
        f.data[0] = static_cast<std::uint8_t>(i);
        ASSERT_EQ(a->send(f), hal::IoResult::Done);
    }
    EXPECT_EQ(b->pending(), depth);
    EXPECT_EQ(b->counters().rxOverflows, 5u);
    hal::CanFrame got{};
    ASSERT_EQ(b->receive(got), hal::IoResult::Done);
    EXPECT_EQ(got.data[0], 0);  // the oldest is kept, the newest dropped
    f.dlc = 9;
    EXPECT_EQ(a->send(f), hal::IoResult::Error);
    f.dlc = 8;
    f.id = 0x800;
    EXPECT_EQ(a->send(f), hal::IoResult::Error);
    f.extended = true;
    EXPECT_EQ(a->send(f), hal::IoResult::Done);
    EXPECT_EQ(a->counters().txErrors, 2u);
    for (std::size_t i = 2; i < hal::host::VirtualCanNetwork::kMaxPorts; ++i) {
        EXPECT_NE(net.attach(), nullptr);
    }
    EXPECT_EQ(net.attach(), nullptr);
}

}  // namespace

namespace {

TEST(VirtualBus, APortTakesOnlyWhatItsFiltersAccept) {
    hal::host::VirtualCanNetwork net;
    auto* tx = net.attach();
    auto* fc = net.attach();
    auto* all = net.attach();
    ASSERT_TRUE(fc->setFilters(can::kFcNodeFilters));
    for (std::uint32_t id = 0; id <= 0x7FF; ++id) {
        hal::CanFrame f{};
        f.id = id;
        f.dlc = 8;
        ASSERT_EQ(tx->send(f), hal::IoResult::Done);
        hal::CanFrame got{};
        const bool taken = fc->receive(got) == hal::IoResult::Done;
        EXPECT_EQ(taken, id == 0x080 || (id >= 0x110 && id <= 0x114) || id == 0x120) << std::hex << id;
        while (all->receive(got) == hal::IoResult::Done) {
        }
    }
    hal::CanFrame ext{};
    ext.id = 0x110;
    ext.extended = true;
    ASSERT_EQ(tx->send(ext), hal::IoResult::Done);
    hal::CanFrame got{};
    EXPECT_EQ(fc->receive(got), hal::IoResult::WouldBlock);  // an extended 0x110 is another frame
    EXPECT_EQ(fc->counters().rxFrames, 7u);
    EXPECT_EQ(fc->counters().rxOverflows, 0u);  // a filtered frame is not a lost one
    EXPECT_EQ(all->counters().rxFrames, 2048u);  // no filters: every standard ID (the extended one waits)
    EXPECT_EQ(all->pending(), 1u);
    // Too many filters: refused, the old ones kept.
    std::array<hal::IdFilter, hal::host::VirtualCanPort::kMaxFilters + 1> many{};
    EXPECT_FALSE(fc->setFilters(many));
    hal::CanFrame arm{};
    arm.id = 0x080;
    arm.dlc = 8;
    ASSERT_EQ(tx->send(arm), hal::IoResult::Done);
    EXPECT_EQ(fc->receive(got), hal::IoResult::Done);
    ASSERT_TRUE(fc->setFilters({}));  // back to everything
    ASSERT_EQ(tx->send(ext), hal::IoResult::Done);
    EXPECT_EQ(fc->receive(got), hal::IoResult::Done);
}

TEST(MomentFrame, TheEncoderReturnsTheSaturationFlagsItSets) {
    const auto limits = can::momentLimits(V3f(0.05f, 1.0f, 0.0f));
    const can::MomentCommandRaw raw = can::scaleMomentCommand(V3f(0.06f, -0.5f, 0.001f), limits);
    EXPECT_EQ(raw.moment, (std::array<std::int16_t, 3>{500, -5000, 0}));
    EXPECT_EQ(raw.saturated, 0b101);  // l at its 0.05 limit, n held at zero
    const hal::CanFrame f = can::packMomentCommand(raw, 9);
    EXPECT_EQ(can::e2eFlagsOf(f), 0b101);
    EXPECT_EQ(can::e2eCounterOf(f), 9);
    EXPECT_EQ(can::unpackMomentCommand(f), raw);
    can::AliveCounter c(14);
    EXPECT_EQ(c.take(), 14);
    EXPECT_EQ(c.take(), 15);
    EXPECT_EQ(c.take(), 0);
    EXPECT_EQ(c.next(), 1);
}

}  // namespace
