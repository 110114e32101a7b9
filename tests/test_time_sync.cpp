// The GlobalTimeSync slave (dronecan/time_sync.hpp) against the specification's slave algorithm
// (DroneCAN Specification 6, "Time synchronization"): the offset from two messages of one master
// with consecutive transfer IDs within MAX_BROADCASTING_PERIOD (1.1 s), the lowest node ID wins,
// a master lost after RECOMMENDED_BROADCASTER_TIMEOUT_MS (2.2 s).
#include "fsmc/dronecan/time_sync.hpp"

#include <gtest/gtest.h>

#include <cstdint>

namespace {

using fsmc::dronecan::TimeSyncSlave;

TEST(TimeSync, TheSpecificationsConstants) {
    EXPECT_EQ(TimeSyncSlave::kMaxPeriodUs, 1'100'000u);
    EXPECT_EQ(TimeSyncSlave::kTimeoutUs, 2'200'000u);
}

TEST(TimeSync, TwoConsecutiveMessagesGiveTheOffset) {
    TimeSyncSlave s;
    s.take(5, 0, 0, 1'000'000, 0);  // the master's first: no previous transmission
    EXPECT_FALSE(s.offsetUs().has_value());
    EXPECT_EQ(s.busTimeUs(1'000'000), 1'000'000u);  // no offset: the local time
    EXPECT_FALSE(s.synchronized(1'000'000));
    // The second, 100 ms later: its field is the master's time of the first, 50 s.
    s.take(5, 1, 0, 1'100'000, 50'000'000);
    ASSERT_TRUE(s.offsetUs().has_value());
    EXPECT_EQ(*s.offsetUs(), 49'000'000);
    EXPECT_EQ(s.busTimeUs(1'200'000), 50'200'000u);
    EXPECT_TRUE(s.synchronized(1'200'000));
    EXPECT_EQ(s.masterNodeId(), 5);
    // The master's clock as seen 1 s later, 3 us of drift: the offset follows.
    s.take(5, 2, 0, 2'100'000, 50'100'003);
    EXPECT_EQ(*s.offsetUs(), 49'000'003);
    EXPECT_EQ(s.counters().adjustments, 2u);
    EXPECT_EQ(s.counters().messages, 3u);
}

TEST(TimeSync, TransferIdsWrapAtThirtyTwo) {
    TimeSyncSlave s;
    s.take(5, 31, 0, 0, 0);
    s.take(5, 0, 0, 500'000, 10'000'000);  // 31 -> 0 is consecutive
    ASSERT_TRUE(s.offsetUs().has_value());
    EXPECT_EQ(*s.offsetUs(), 10'000'000);
}

TEST(TimeSync, ABrokenPairGivesNoOffset) {
    TimeSyncSlave s;
    s.take(5, 0, 0, 1'000'000, 0);
    s.take(5, 2, 0, 1'100'000, 7'000'000);  // transfer ID 1 lost: the pair is broken
    EXPECT_FALSE(s.offsetUs().has_value());
    s.take(5, 3, 0, 2'300'000, 8'000'000);  // 1.2 s later: beyond T_max (1.1 s)
    EXPECT_FALSE(s.offsetUs().has_value());
    s.take(5, 4, 0, 2'400'000, 0);  // the master restarted its field
    EXPECT_FALSE(s.offsetUs().has_value());
    s.take(5, 5, 0, 2'500'000, 9'000'000);  // a good pair with the one before
    ASSERT_TRUE(s.offsetUs().has_value());
    EXPECT_EQ(*s.offsetUs(), 9'000'000 - 2'400'000);
    EXPECT_EQ(s.counters().restarted, 3u);
    EXPECT_EQ(s.counters().adjustments, 1u);
}

TEST(TimeSync, TheLowestNodeIdWinsAtOnce) {
    TimeSyncSlave s;
    s.take(9, 0, 0, 0, 0);
    s.take(9, 1, 0, 100'000, 1'000'000);
    EXPECT_EQ(*s.offsetUs(), 1'000'000);
    // Master 3 appears: followed at once; its first message gives no offset yet (the old one stays).
    s.take(3, 10, 0, 150'000, 0);
    EXPECT_EQ(s.masterNodeId(), 3);
    EXPECT_EQ(*s.offsetUs(), 1'000'000);
    // Master 9 goes on: ignored now.
    s.take(9, 2, 0, 200'000, 1'100'000);
    EXPECT_EQ(s.counters().ignored, 1u);
    s.take(3, 11, 0, 250'000, 90'000'000);
    EXPECT_EQ(*s.offsetUs(), 90'000'000 - 150'000);
    EXPECT_EQ(s.counters().masterChanges, 2u);
}

TEST(TimeSync, AMasterSilentForTheTimeoutIsLost) {
    TimeSyncSlave s;
    s.take(3, 0, 0, 0, 0);
    s.take(3, 1, 0, 100'000, 5'000'000);
    // Master 9 is ignored while 3 is alive (2.2 s after its last message: still alive) ...
    s.take(9, 0, 0, 2'300'000, 0);
    EXPECT_EQ(s.masterNodeId(), 3);
    EXPECT_TRUE(s.synchronized(2'300'000));
    EXPECT_FALSE(s.synchronized(2'300'001));  // more than 2.2 s since 3 was heard
    // ... and taken once 3 has been silent for more than 2.2 s.
    s.take(9, 1, 0, 2'300'001, 40'000'000);
    EXPECT_EQ(s.masterNodeId(), 9);
    s.take(9, 2, 0, 2'400'001, 60'000'000);
    EXPECT_EQ(*s.offsetUs(), 60'000'000 - 2'300'001);
    // The other interface of the master followed: ignored.
    s.take(9, 3, 1, 2'500'001, 60'100'000);
    EXPECT_EQ(s.counters().ignored, 2u);
}

}  // namespace
