// The attitude loop over the host HAL: frames on the bus, fail-safe on a missing sample, and no
// heap allocation in a tick (counted by replacing the global allocation functions).
#include "fsmc/control/sliding_mode.hpp"
#include "fsmc/hal/host/sim_io.hpp"
#include "fsmc/hal/host/virtual_can_bus.hpp"
#include "fsmc/loop/attitude_loop.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

// Under AddressSanitizer the allocator belongs to the sanitizer: the hooks are left out
// (FSMC_NO_ALLOC_HOOKS, set by tests/CMakeLists.txt) and the counting test is skipped.
#ifndef FSMC_NO_ALLOC_HOOKS
extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
}

namespace {
std::atomic<long> gAllocations{0};
std::atomic<bool> gCounting{false};
void* countedAlloc(std::size_t n) {
    if (gCounting.load(std::memory_order_relaxed)) gAllocations.fetch_add(1);
    void* p = __libc_malloc(n == 0 ? 1 : n);
    if (p == nullptr) throw std::bad_alloc();
    return p;
}
}  // namespace

void* operator new(std::size_t n) { return countedAlloc(n); }
void* operator new[](std::size_t n) { return countedAlloc(n); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
    try {
        return countedAlloc(n);
    } catch (...) {
        return nullptr;
    }
}
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept {
    try {
        return countedAlloc(n);
    } catch (...) {
        return nullptr;
    }
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

// C allocations too: glibc's malloc family through their internal names.
extern "C" {
void* malloc(std::size_t n) {
    if (gCounting.load(std::memory_order_relaxed)) gAllocations.fetch_add(1);
    return __libc_malloc(n);
}
void* calloc(std::size_t a, std::size_t b) {
    if (gCounting.load(std::memory_order_relaxed)) gAllocations.fetch_add(1);
    return __libc_calloc(a, b);
}
void* realloc(void* p, std::size_t n) {
    if (gCounting.load(std::memory_order_relaxed)) gAllocations.fetch_add(1);
    return __libc_realloc(p, n);
}
}
#endif  // FSMC_NO_ALLOC_HOOKS

namespace {

using namespace fsmc;
using V3f = math::Vec3<float>;

control::SmcParams<float> params() {
    control::SmcParams<float> p{};
    p.inertia = V3f(0.0144f, 0.0254f, 0.0312f);
    p.lambda = V3f(5, 5, 5);
    p.epsilon = V3f(0.5f, 0.5f, 0.5f);
    p.delta = 0.1f;
    p.switching = control::Switching::Tanh;
    p.dt = 1e-3f;
    p.sdotFilterTau = 0.01f;
    p.pitchLimit = 1.396f;
    return p;
}

control::FuzzyParams<float> fuzzy() {
    control::FuzzyParams<float> f{};
    f.sGain = V3f(4, 4, 4);
    f.sdotGain = V3f(2, 2, 2);
    f.centres = {6, 4, 2, 1, 0, -1, -2, -4, -6};
    return f;
}

struct Rig {
    hal::host::SimClock clock;
    hal::host::VirtualCanNetwork net{&clock};
    hal::host::VirtualCanPort* fc = net.attach();
    hal::host::VirtualCanPort* act = net.attach();
    hal::host::SimAttitudeSensor sensor;
    control::FuzzySmc<float> ctl{params(), control::FuzzyBound<float>(fuzzy())};
    loop::AttitudeLoop<control::FuzzySmc<float>> loop{loop::LoopConfig{}, sensor, *fc, clock, ctl};
};

TEST(AttitudeLoop, SendsTheControllersCommandAsAFrameEveryTick) {
    Rig r;
    ASSERT_TRUE(r.ctl.setTarget(V3f(0.3f, 0.7f, 1.2f)));
    hal::AttitudeSample s{};
    s.q = 0.5f;
    for (int k = 0; k < 20; ++k) {
        r.sensor.publish(s);
        r.loop.tick();
        hal::CanFrame f{};
        ASSERT_EQ(r.act->receive(f), hal::IoResult::Done);
        const auto raw = can::unpackMomentCommand(f);
        ASSERT_TRUE(raw.has_value());
        EXPECT_EQ(can::e2eCounterOf(f), k % 16);
        const V3f& cmd = r.loop.lastCommand();
        for (std::size_t i = 0; i < 3; ++i) {
            EXPECT_NEAR(can::momentFromRaw(raw->moment[i]), cmd(static_cast<Eigen::Index>(i)), 0.5e-4 + 1e-7);
        }
        EXPECT_NE(raw->moment[1], 0);  // a real command, not zeros
    }
    EXPECT_EQ(r.loop.status().ticks, 20u);
    EXPECT_EQ(r.loop.status().sensorMisses, 0u);
}

TEST(AttitudeLoop, UpdateWithoutFrameIsUpdateLessTheFrame) {
    // DroneCAN's node runs the loop without the MOMENT_CMD frame: the same commands and counts as
    // update(), nothing on the bus.
    Rig a, b;
    ASSERT_TRUE(a.ctl.setTarget(V3f(0.3f, 0.7f, 1.2f)));
    ASSERT_TRUE(b.ctl.setTarget(V3f(0.3f, 0.7f, 1.2f)));
    hal::AttitudeSample s{};
    for (int k = 0; k < 30; ++k) {
        s.q = 0.5f - 0.05f * static_cast<float>(k);
        s.phi = 0.01f * static_cast<float>(k);
        if (k % 7 == 3) {  // a miss now and then
            a.sensor.invalidate();
            b.sensor.invalidate();
        } else {
            a.sensor.publish(s);
            b.sensor.publish(s);
        }
        a.loop.update();
        b.loop.updateWithoutFrame();
        for (Eigen::Index i = 0; i < 3; ++i) EXPECT_EQ(a.loop.lastCommand()(i), b.loop.lastCommand()(i)) << k;
        EXPECT_EQ(a.loop.status().counter, b.loop.status().counter) << k;
        EXPECT_EQ(a.loop.status().saturatedFrames, b.loop.status().saturatedFrames) << k;
        EXPECT_EQ(a.loop.status().sensorMisses, b.loop.status().sensorMisses) << k;
    }
    EXPECT_NE(a.loop.lastCommand()(1), 0.0f);
    EXPECT_EQ(b.loop.status().ticks, 30u);
    hal::CanFrame f{};
    EXPECT_NE(b.act->receive(f), hal::IoResult::Done);  // update*() sends nothing itself
    // Packed and sent after update(), the counter running on from the same place.
    a.loop.transmit();
    ASSERT_EQ(a.act->receive(f), hal::IoResult::Done);
    EXPECT_EQ(can::e2eCounterOf(f), 29 % 16);
}

TEST(AttitudeLoop, NoSampleMeansZeroMomentsAndACount) {
    Rig r;
    ASSERT_TRUE(r.ctl.setTarget(V3f(0.3f, 0.7f, 1.2f)));
    r.loop.tick();  // nothing published yet
    hal::CanFrame f{};
    ASSERT_EQ(r.act->receive(f), hal::IoResult::Done);
    const auto raw = can::unpackMomentCommand(f);
    ASSERT_TRUE(raw.has_value());
    EXPECT_EQ(raw->moment, (std::array<std::int16_t, 3>{0, 0, 0}));
    EXPECT_EQ(r.loop.status().sensorMisses, 1u);
    EXPECT_FALSE(r.loop.lastTickHadSample());
}

TEST(AttitudeLoop, TickAllocatesNothing) {
#ifdef FSMC_NO_ALLOC_HOOKS
    GTEST_SKIP() << "allocation hooks disabled (FSMC_NO_ALLOC_HOOKS: sanitizer build)";
#else
    Rig r;
    ASSERT_TRUE(r.ctl.setTarget(V3f(0.3f, 0.7f, 1.2f)));
    hal::AttitudeSample s{};
    hal::CanFrame f{};
    // The check is live: an allocation inside the counted region is seen.
    gAllocations = 0;
    gCounting = true;
    // (Through a volatile pointer: a bare `delete new int(1)` may be elided, which GCC does at -O1.)
    int* volatile probe = new int(1);
    delete probe;
    gCounting = false;
    ASSERT_EQ(gAllocations.load(), 1);

    gAllocations = 0;
    gCounting = true;
    for (int k = 0; k < 5000; ++k) {
        s.phi = 0.3f * static_cast<float>(k % 100) / 100.0f;
        s.theta = 1.5f * static_cast<float>(k % 37) / 37.0f;  // through the pitch limit too
        s.p = static_cast<float>(k % 13) - 6.0f;
        r.sensor.publish(s);
        if (k % 50 == 0) r.sensor.invalidate();
        r.loop.tick();
        while (r.act->receive(f) == hal::IoResult::Done) {
        }
    }
    gCounting = false;
    EXPECT_EQ(gAllocations.load(), 0);
    EXPECT_GT(r.loop.status().pitchLimitedTicks, 0u);
    EXPECT_EQ(r.loop.status().sensorMisses, 100u);
#endif
}

}  // namespace
