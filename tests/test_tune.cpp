// fsmc-tune's core: the parameter sets map onto the configuration, the cost is the stated
// formula, and the optimiser (NLopt) improves a controller within its budget, deterministically.
#include "fsmc/sim/tune.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace {

using namespace fsmc::sim;
using fsmc::control::ControllerKind;

TEST(Tune, ParameterSetsWriteAndReadTheirFields) {
    const auto fsmc = tuneParameters(ControllerKind::Fsmc);
    ASSERT_EQ(fsmc.size(), 7u);
    SilConfig c = defaultConfig();
    for (std::size_t i = 0; i < fsmc.size(); ++i) {
        const double v = std::sqrt(fsmc[i].lo * fsmc[i].hi);
        fsmc[i].set(c, v);
        EXPECT_DOUBLE_EQ(fsmc[i].get(c), v) << fsmc[i].name;
        EXPECT_LT(fsmc[i].lo, fsmc[i].hi);
    }
    EXPECT_EQ(c.controller().epsilon[0], std::sqrt(0.01 * 10.0));
    EXPECT_EQ(c.controller().fuzzy.sGain[2], c.controller().fuzzy.sGain[0]);  // one gain for all axes
    // The centres keep the paper's proportions: PH = sqrt(0.5 * 300), PB = 2/3 of it, ZE = 0.
    const auto& k = c.controller().fuzzy.centres;
    EXPECT_DOUBLE_EQ(k[0], std::sqrt(150.0));
    EXPECT_DOUBLE_EQ(k[1], k[0] * 4.0 / 6.0);
    EXPECT_EQ(k[4], 0.0);
    EXPECT_DOUBLE_EQ(k[8], -k[0]);
    EXPECT_EQ(tuneParameters(ControllerKind::Smc).size(), 3u);
}

TEST(Tune, RunCostIsSettlingPlusWeightedRmsPlusWeightedTotalVariation) {
    BatchRun r;
    r.metrics.axes[0].settlingTime = 1.5;
    r.metrics.axes[1].settlingTime = 2.5;
    r.metrics.axes[2].settlingTime = 2.0;
    r.metrics.axes[0].rmsErrorAfterSettling = 1e-3;
    r.metrics.axes[1].rmsErrorAfterSettling = 4e-3;
    r.metrics.axes[2].rmsErrorAfterSettling = 2e-3;
    r.totalVariation = 20.0;
    const CostWeights w{100.0, 0.01};
    EXPECT_DOUBLE_EQ(runCost(r, w, 10.0), 2.5 + 100.0 * 4e-3 + 0.01 * 20.0);
    // psi never settles: the duration plus its final error in band half-widths (target 1.2 rad:
    // 0.024 rad, so 0.12 rad is 5 s more), and its RMS after 6 s.
    r.metrics.axes[2].settlingTime.reset();
    r.metrics.axes[2].rmsErrorAfterSettling.reset();
    r.metrics.axes[2].rmsErrorAfter6s = 0.05;
    r.metrics.axes[2].target = 1.2;
    r.metrics.axes[2].finalError = -0.12;
    EXPECT_DOUBLE_EQ(runCost(r, w, 10.0), 15.0 + 100.0 * 0.05 + 0.01 * 20.0);
}

/// Two 5 s runs at 1 dBW, nominal and +-30 %: the paper's SMC (eta = 0.05) never settles psi.
std::vector<BatchCase> trainingCases() { return batchGrid({ControllerKind::Smc}, {1.0}, {0.0, 0.3}, {0.0}, 1, 1); }

SilConfig shortRun(ControllerKind kind) {
    SilConfig c = defaultConfig();
    c.duration = 5.0;
    c.controller().kind = kind;
    return c;
}

TEST(Tune, TheTunedSmcSettlesWhereThePapersNeverDoes) {
    const SilConfig base = shortRun(ControllerKind::Smc);
    TuneOptions opt;
    opt.budget = 30;
    opt.threads = 2;
    const auto res = tune(base, tuneParameters(ControllerKind::Smc), trainingCases(), opt);
    EXPECT_EQ(res.history.size(), 30u);
    EXPECT_EQ(res.stopReason, "MAXEVAL_REACHED");
    EXPECT_EQ(res.history.front().cost, res.initialCost);
    EXPECT_DOUBLE_EQ(res.initialValues.front(), 0.05);  // eta_const from the configuration
    std::printf("SMC: cost %.3f -> %.3f, eta %.3g -> %.3g, epsilon %.3g, delta %.3g\n", res.initialCost, res.bestCost,
                res.initialValues[0], res.bestValues[0], res.bestValues[1], res.bestValues[2]);
    EXPECT_GT(res.initialCost, 10.0);  // psi never settles: 5 s plus its distance from the band
    EXPECT_LT(res.bestCost, 5.0);      // settles within the run
    double best = std::numeric_limits<double>::infinity();
    for (const auto& e : res.history) best = std::min(best, e.cost);
    EXPECT_EQ(best, res.bestCost);
    // The best configuration is what the cost was measured on.
    EXPECT_DOUBLE_EQ(campaignCost(res.best, trainingCases(), opt.weights, 1), res.bestCost);
    EXPECT_GT(res.best.controller().etaConst[0], 0.05);
}

TEST(Tune, IsDeterministicAndIndependentOfTheThreadCount) {
    const SilConfig base = shortRun(ControllerKind::Fsmc);
    TuneOptions opt;
    opt.budget = 6;
    opt.threads = 1;
    const auto a = tune(base, tuneParameters(ControllerKind::Fsmc), trainingCases(), opt);
    opt.threads = 2;
    const auto b = tune(base, tuneParameters(ControllerKind::Fsmc), trainingCases(), opt);
    ASSERT_EQ(a.history.size(), b.history.size());
    for (std::size_t i = 0; i < a.history.size(); ++i) {
        EXPECT_EQ(a.history[i].cost, b.history[i].cost) << i;
        EXPECT_EQ(a.history[i].values, b.history[i].values) << i;
    }
    // The optimiser moved: not every evaluation is the start.
    EXPECT_NE(a.history.back().values, a.history.front().values);
}

TEST(Tune, RefusesWhatItCannotDo) {
    const SilConfig base = shortRun(ControllerKind::Smc);
    TuneOptions opt;
    opt.budget = 2;
    opt.algorithm = "gradient-descent";
    EXPECT_THROW((void)tune(base, tuneParameters(ControllerKind::Smc), trainingCases(), opt), std::invalid_argument);
    opt.algorithm = "sbplx";
    EXPECT_THROW((void)tune(base, {}, trainingCases(), opt), std::invalid_argument);
    EXPECT_THROW((void)tune(base, tuneParameters(ControllerKind::Smc), {}, opt), std::invalid_argument);
    opt.budget = 0;
    EXPECT_THROW((void)tune(base, tuneParameters(ControllerKind::Smc), trainingCases(), opt), std::invalid_argument);
}

}  // namespace
