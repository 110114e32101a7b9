// The Monte Carlo campaign: FSMC holds +-2 % by 8 s for +-30 % plant-inertia mismatch at 1 dBW on
// 100 seeds; the results do not depend on the thread count.
#include "fsmc/sim/batch.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace {

using namespace fsmc::sim;

TEST(Batch, FuzzySmcHoldsTwoPercentByEightSecondsWithThirtyPercentInertiaMismatch) {
    const auto cases = batchGrid({fsmc::control::ControllerKind::Fsmc, fsmc::control::ControllerKind::Smc}, {1.0}, {0.3}, {0.0, 0.002}, 1, 100);
    const auto runs = runBatch(defaultConfig(), cases, 0);
    ASSERT_EQ(runs.size(), 400u);
    int fsmcOk = 0, smcOk = 0;
    double fsmcWorst = 0;
    for (const auto& r : runs) {
        // The mismatch really is +-30 % on every axis.
        for (std::size_t i = 0; i < 3; ++i) {
            EXPECT_NEAR(std::abs(r.plantInertia[i] / defaultConfig().controller().inertia[i] - 1.0), 0.3, 1e-12);
        }
        if (r.c.controller == fsmc::control::ControllerKind::Fsmc) {
            fsmcOk += r.success ? 1 : 0;
            fsmcWorst = std::max(fsmcWorst, r.worstSettling);
        } else {
            smcOk += r.success ? 1 : 0;
        }
    }
    std::printf("FSMC: %d/200 succeed, worst settling %.3f s; SMC: %d/200\n", fsmcOk, fsmcWorst, smcOk);
    EXPECT_EQ(fsmcOk, 200);
    EXPECT_LT(fsmcWorst, 3.0);
    // The constant bound's reaching time on the heading axis, |S0| / (eta + eps) = 10.9 s, is
    // beyond the 10 s run whatever the plant: it never succeeds (reported in the README).
    EXPECT_EQ(smcOk, 0);
}

TEST(Batch, ResultsDoNotDependOnTheThreadCount) {
    const auto cases = batchGrid({fsmc::control::ControllerKind::Fsmc}, {1.0, std::nullopt}, {0.3}, {0.001}, 7, 6);
    const auto a = runBatch(defaultConfig(), cases, 1);
    const auto b = runBatch(defaultConfig(), cases, 3);
    ASSERT_EQ(a.size(), b.size());
    for (std::size_t i = 0; i < a.size(); ++i) {
        EXPECT_EQ(a[i].c.seed, b[i].c.seed);
        EXPECT_EQ(a[i].plantInertia, b[i].plantInertia);
        EXPECT_EQ(a[i].worstSettling, b[i].worstSettling);
        EXPECT_EQ(a[i].totalVariation, b[i].totalVariation);
        for (std::size_t k = 0; k < 3; ++k) EXPECT_EQ(a[i].metrics.axes[k].finalError, b[i].metrics.axes[k].finalError);
    }
}

// The batch flies the cascaded PID too (`fsmc-batch --controller pid`): the nominal seed-1 run with
// the airframe's limits is the paper-scenario run of tests/test_cascaded_pid.cpp: its Euler phi
// never holds its band (no success by 8 s per Euler axis), while the tilt settles at 0.6 s and the
// heading at 3.36 s (success by the frame-free view), with 98 ticks of yaw at its limit.
TEST(Batch, FliesTheCascadedPid) {
    const auto cases = batchGrid({fsmc::control::ControllerKind::Pid}, {1.0}, {0.0}, {0.0}, 1, 1);
    SilConfig base = defaultConfig();
    base.fc.actuators = fsmc::node::Actuators::Airframe;
    const auto runs = runBatch(base, cases, 1);
    ASSERT_EQ(runs.size(), 1u);
    EXPECT_EQ(runs[0].c.controller, fsmc::control::ControllerKind::Pid);
    EXPECT_TRUE(std::isinf(runs[0].worstSettling));
    EXPECT_FALSE(runs[0].success);
    EXPECT_NEAR(runs[0].tiltYawSettling, 3.361, 0.15);
    EXPECT_TRUE(runs[0].tiltYawSuccess);
    EXPECT_NEAR(static_cast<double>(runs[0].saturatedTicks), 98.0, 10.0);
}

TEST(Batch, MismatchSignsComeFromTheSeed) {
    EXPECT_EQ(mismatchSigns(1), mismatchSigns(1));
    int plus = 0;
    for (std::uint64_t s = 1; s <= 1000; ++s)
        for (int v : mismatchSigns(s)) plus += v > 0;
    EXPECT_NEAR(plus, 1500, 120);  // about half of 3000 axes heavier, half lighter
}

}  // namespace
