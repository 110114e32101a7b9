// The board's node clocks (firmware/board/board_support.hpp) on the host: the DroneCAN SLCAN
// images' SilenceClock is the lock-step clock (one period per tick, whatever the cycle counter
// says) while samples come, and follows the cycle counter after 0.5 s without a tick, so the node's
// uptime and timers run while the AHRS is silent; the superloop's schedule still ticks on samples.
#include "../firmware/board/board_support.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cstdint>

namespace {

using fsmc::board::SilenceClock;
using fsmc::board::TickSchedule;

struct FakeCycles {
    std::uint64_t c = 0;
    [[nodiscard]] std::uint64_t cycles64() const noexcept { return c; }
    void advanceUs(std::uint64_t us) { c += us * 168u; }  // 168 MHz
};

TEST(BoardClock, SilenceClockIsLockstepWhileSamplesCome) {
    FakeCycles cyc;
    SilenceClock<FakeCycles> clock(cyc, 168'000'000u);
    EXPECT_EQ(clock.nowMicros(), 0u);
    // Ticks 2 ms apart in lock-step time, however long the host takes between them (up to 0.5 s).
    const std::array<std::uint64_t, 5> gaps{2000, 300'000, 500'000, 10, 2000};
    std::uint64_t k = 0;
    for (std::uint64_t g : gaps) {
        cyc.advanceUs(g);
        EXPECT_EQ(clock.nowMicros(), k * 2000u);
        clock.ticked(2000);
        ++k;
        EXPECT_EQ(clock.nowMicros(), k * 2000u);
        EXPECT_EQ(clock.scheduleMicros(), k * 2000u);
    }
}

TEST(BoardClock, SilenceClockFollowsTheCyclesInASilence) {
    FakeCycles cyc;
    SilenceClock<FakeCycles> clock(cyc, 168'000'000u);
    clock.ticked(2000);  // a tick at 0: lock-step 2 ms
    cyc.advanceUs(500'000);
    EXPECT_EQ(clock.nowMicros(), 2000u);  // 0.5 s of silence: not counted yet
    cyc.advanceUs(1'500'000);
    EXPECT_EQ(clock.nowMicros(), 2000u + 1'500'000u);  // then the cycle counter's time
    EXPECT_EQ(clock.scheduleMicros(), 2000u);            // the schedule's is the lock-step one
    // The superloop's schedule does not tick on it: only a sample ticks.
    TickSchedule schedule;
    schedule.ticked(clock.scheduleMicros());
    EXPECT_FALSE(schedule.due(0, clock.scheduleMicros(), 2000));
    EXPECT_TRUE(schedule.due(1, clock.scheduleMicros(), 2000));
    // The next tick carries on from the time reached.
    clock.ticked(2000);
    EXPECT_EQ(clock.nowMicros(), 2000u + 1'500'000u + 2000u);
    cyc.advanceUs(100);
    EXPECT_EQ(clock.nowMicros(), 1'504'000u);
}

}  // namespace
