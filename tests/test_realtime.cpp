// The real-time set-up's pure parts: the percentile summary, the phase-locked (arrival) pacer's
// deadline and miss accounting, and the refusal sentences. No timing is asserted here: speed is
// what tools/bench-rt measures.
#include "fsmc/hal/linux/rt_pacer.hpp"
#include "fsmc/hal/linux/rt_setup.hpp"
#include "fsmc/hal/linux/slcan_bus.hpp"

#include <gtest/gtest.h>

#include <cerrno>
#include <cstdio>
#include <filesystem>
#include <string>
#include <unistd.h>
#include <vector>

using namespace fsmc::hal::linux_can;

TEST(Lateness, PercentilesAreNearestRankOfTheSortedSamples) {
    std::vector<double> v;
    for (int i = 100; i >= 1; --i) v.push_back(static_cast<double>(i));  // 1..100, unsorted
    const JitterStats s = summariseLateness(v, 99.5);
    EXPECT_EQ(s.periods, 100u);
    EXPECT_DOUBLE_EQ(s.p50Us, 50.0);
    EXPECT_DOUBLE_EQ(s.p99Us, 99.0);
    EXPECT_DOUBLE_EQ(s.maxUs, 100.0);
    EXPECT_EQ(s.deadlineMisses, 1u);  // only 100 >= 99.5
}

TEST(Lateness, EmptyAndSingle) {
    EXPECT_EQ(summariseLateness({}, 1000.0).periods, 0u);
    const JitterStats one = summariseLateness({7.0}, 1000.0);
    EXPECT_DOUBLE_EQ(one.p50Us, 7.0);
    EXPECT_DOUBLE_EQ(one.p99Us, 7.0);
    EXPECT_EQ(one.deadlineMisses, 0u);
}

TEST(ArrivalPacer, DeadlineIsAPeriodAndTheMarginAfterTheLastTick) {
    ArrivalPacer p(1'000'000, 250'000);
    p.start(10'000'000);
    // Before the first sample: a plain period, no margin, and forced ticks are not misses.
    EXPECT_EQ(p.deadlineNs(), 11'000'000u);
    p.noteTick(11'000'000, false);
    EXPECT_EQ(p.stats().deadlineMisses, 0u);
    EXPECT_EQ(p.stats().periods, 0u);
    EXPECT_FALSE(p.sawSample());
    p.noteTick(11'400'000, true);  // the first sample: the phase from here on
    EXPECT_TRUE(p.sawSample());
    EXPECT_EQ(p.deadlineNs(), 11'400'000u + 1'250'000u);
    EXPECT_EQ(p.stats().periods, 0u);  // no interval measured yet
}

TEST(ArrivalPacer, CountsForcedTicksAndIntervalDeviations) {
    ArrivalPacer p(1'000'000, 200'000);
    p.start(0);
    p.noteTick(500'000, true);
    p.noteTick(1'500'000, true);    // exactly a period: 0 us
    p.noteTick(2'510'000, true);    // 10 us long
    p.noteTick(3'490'000, true);    // 20 us short
    p.noteTick(4'690'000, false);   // the deadline forced it: a miss, 200 us long
    p.noteTick(4'700'000, true);    // the late sample right after: 990 us short
    const JitterStats s = p.stats();
    EXPECT_EQ(s.periods, 5u);
    EXPECT_EQ(s.deadlineMisses, 1u);
    EXPECT_EQ(p.forcedTicks(), 1u);
    EXPECT_DOUBLE_EQ(s.p50Us, 20.0);
    EXPECT_DOUBLE_EQ(s.maxUs, 990.0);
    EXPECT_EQ(p.deadlineNs(), 4'700'000u + 1'200'000u);
    p.start(0);  // start() clears the accounting
    EXPECT_EQ(p.stats().periods, 0u);
    EXPECT_EQ(p.stats().deadlineMisses, 0u);
}

TEST(RtSetup, RefusalSentencesNameTheRequestAndWhatItNeeds) {
    const std::string fifo = fifoRefusal(50, EPERM, 0, false);
    EXPECT_NE(fifo.find("--rt-priority 50"), std::string::npos) << fifo;
    EXPECT_NE(fifo.find("SCHED_FIFO refused (EPERM)"), std::string::npos) << fifo;
    EXPECT_NE(fifo.find("needs CAP_SYS_NICE or root"), std::string::npos) << fifo;
    EXPECT_NE(fifo.find("RLIMIT_RTPRIO >= 50 (it is 0)"), std::string::npos) << fifo;
    EXPECT_NE(fifoRefusal(50, EPERM, 0, true).find("cpu.rt_runtime_us"), std::string::npos);
    EXPECT_NE(fifoRefusal(0, EINVAL, 0, true).find("1..99"), std::string::npos);

    const std::string lock = lockRefusal(EPERM, 0, false);
    EXPECT_NE(lock.find("--lock-memory: mlockall refused (EPERM)"), std::string::npos) << lock;
    EXPECT_NE(lock.find("CAP_IPC_LOCK"), std::string::npos) << lock;
    const std::string big = lockRefusal(ENOMEM, 8 << 20, false);
    EXPECT_NE(big.find("RLIMIT_MEMLOCK (8192 KiB)"), std::string::npos) << big;

    const std::string cpu = cpuRefusal(7, EINVAL, "0-1");
    EXPECT_NE(cpu.find("--cpu 7: sched_setaffinity refused (EINVAL)"), std::string::npos) << cpu;
    EXPECT_NE(cpu.find("it may run on 0-1"), std::string::npos) << cpu;
    for (const std::string& s : {fifo, lock, big, cpu}) EXPECT_EQ(s.find('\n'), std::string::npos);
}

TEST(RtSetup, NothingAskedIsNothingDone) {
    std::string err;
    EXPECT_FALSE(RtSettings{}.any());
    EXPECT_TRUE(applyRealtime(RtSettings{}, err));
    EXPECT_TRUE(err.empty());
    EXPECT_FALSE(allowedCpuList().empty());
}

TEST(RtSetup, ACpuOutsideTheSetIsRefusedWithTheAllowedList) {
    RtSettings s;
    s.cpu = 4000;  // beyond CPU_SETSIZE
    std::string err;
    EXPECT_FALSE(applyRealtime(s, err));
    EXPECT_NE(err.find("--cpu 4000"), std::string::npos) << err;
    EXPECT_NE(err.find(allowedCpuList()), std::string::npos) << err;
}

TEST(SlcanPty, ThePairCarriesFramesBothWaysAndTheLinkGoesWithTheBus) {
    const std::string link = testing::TempDir() + "fsmc-test-pty-" + std::to_string(::getpid());
    std::string err;
    {
        auto master = SlcanBus::createPty(link, err);
        ASSERT_TRUE(master) << err;
        ASSERT_TRUE(std::filesystem::is_symlink(link));
        auto other = SlcanBus::open(link, err);
        ASSERT_TRUE(other) << err;
        fsmc::hal::CanFrame f{};
        f.id = 0x123;
        f.dlc = 2;
        f.data[0] = 0xAB;
        f.data[1] = 0xCD;
        ASSERT_EQ(master->send(f), fsmc::hal::IoResult::Done);
        ASSERT_TRUE(other->waitReadable(1000));
        fsmc::hal::CanFrame g{};
        for (int i = 0; i < 100 && other->receive(g) != fsmc::hal::IoResult::Done; ++i) (void)other->waitReadable(10);
        EXPECT_EQ(g.id, 0x123u);
        EXPECT_EQ(g.data[1], 0xCD);
        f.id = 0x321;
        ASSERT_EQ(other->send(f), fsmc::hal::IoResult::Done);
        fsmc::hal::CanFrame h{};
        for (int i = 0; i < 100 && master->receive(h) != fsmc::hal::IoResult::Done; ++i) (void)master->waitReadable(10);
        EXPECT_EQ(h.id, 0x321u);
        EXPECT_EQ(master->counters().rxFrames, 1u);  // no echo of its own frame
    }
    EXPECT_FALSE(std::filesystem::exists(link));
    EXPECT_FALSE(std::filesystem::is_symlink(link));
}

TEST(SlcanPty, RefusesToReplaceAFile) {
    const std::string path = testing::TempDir() + "fsmc-test-pty-file-" + std::to_string(::getpid());
    { std::FILE* f = std::fopen(path.c_str(), "w"); ASSERT_NE(f, nullptr); std::fclose(f); }
    std::string err;
    EXPECT_FALSE(SlcanBus::createPty(path, err));
    EXPECT_NE(err.find("not a symbolic link"), std::string::npos) << err;
    std::filesystem::remove(path);
}
