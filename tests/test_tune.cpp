// fsmc-tune's core: the parameter sets map onto the configuration, the cost is the stated
// formula, and the optimiser (NLopt) improves a controller within its budget, deterministically.
#include "fsmc/sim/tune.hpp"

#include "fsmc/sim/config_fields.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <set>
#include <string>
#include <type_traits>
#include <utility>
#include <variant>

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
    // The frame-free errors: the later of tilt and yaw, the larger of their RMS errors.
    BatchRun r;
    r.metrics.tilt.settlingTime = 1.5;
    r.metrics.yaw.settlingTime = 2.5;
    r.metrics.tilt.rmsAfterSettling = 4e-3;
    r.metrics.yaw.rmsAfterSettling = 2e-3;
    r.metrics.axes[0].settlingTime = 9.0;  // the Euler view does not count
    r.totalVariation = 20.0;
    const CostWeights w{100.0, 0.01};
    EXPECT_DOUBLE_EQ(runCost(r, w, 10.0), 2.5 + 100.0 * 4e-3 + 0.01 * 20.0);
    // The yaw never settles: the duration plus its final error in band half-widths (0.024 rad:
    // 0.12 rad is 5 s more), and its RMS after 6 s.
    r.metrics.yaw.settlingTime.reset();
    r.metrics.yaw.rmsAfterSettling.reset();
    r.metrics.yaw.rmsAfter6s = 0.05;
    r.metrics.yaw.band = 0.024;
    r.metrics.yaw.finalError = -0.12;
    EXPECT_DOUBLE_EQ(runCost(r, w, 10.0), 15.0 + 100.0 * 0.05 + 0.01 * 20.0);
}

// The PID's natural parameter set: every axis of every gain and limit on its own, yaw D and the
// feed-forward included; each entry writes its own axis and nothing else.
TEST(Tune, ThePidsParameterSetIsEveryAxisOfEveryGain) {
    const auto pid = tuneParameters(ControllerKind::Pid);
    ASSERT_EQ(pid.size(), 18u);
    const SilConfig d = defaultConfig();
    for (std::size_t i = 0; i < pid.size(); ++i) {
        SilConfig c = d;
        const double v = std::sqrt(pid[i].lo * pid[i].hi);
        pid[i].set(c, v);
        EXPECT_DOUBLE_EQ(pid[i].get(c), v) << pid[i].name;
        // Exactly one number of the PID's configuration changed.
        const auto& a = c.controller().pid;
        const auto& b = d.controller().pid;
        int changed = 0;
        using Field = std::array<double, 3> fsmc::control::PidConfig::*;
        for (const Field f : {&fsmc::control::PidConfig::attitudeP, &fsmc::control::PidConfig::rateP,
                              &fsmc::control::PidConfig::rateI, &fsmc::control::PidConfig::rateD,
                              &fsmc::control::PidConfig::rateFf, &fsmc::control::PidConfig::integratorLimit}) {
            for (std::size_t k = 0; k < 3; ++k) changed += (a.*f)[k] != (b.*f)[k] ? 1 : 0;
        }
        EXPECT_EQ(changed, 1) << pid[i].name;
    }
    EXPECT_EQ(pid[16].name, "pid.integrator_limit[pitch]");
    EXPECT_EQ(pid[11].name, "pid.rate_d[yaw]");
}

// fsmc-tune tunes exactly the keys the parameter schema marks tunable (fc_params.hpp, Tune::Yes):
// each parameter of each set writes its key, a tunable one, and nothing else, with the key's unit;
// and every tunable key is in some controller's set.
TEST(Tune, TheSetsTuneTheSchemasTunableKeys) {
    std::set<std::string> inSomeSet;
    const SilConfig d = defaultConfig();
    for (const ControllerKind kind : {ControllerKind::Fsmc, ControllerKind::Smc, ControllerKind::Pid}) {
        for (const TuneParam& p : tuneParameters(kind)) {
            const ConfigField* f = findConfigField(p.key);
            ASSERT_NE(f, nullptr) << p.name << ": no key '" << p.key << "'";
            EXPECT_TRUE(f->tunable()) << p.name << ": '" << p.key << "' is not marked tunable";
            EXPECT_EQ(p.name.substr(0, p.key.size()), p.key) << p.name;
            // The search bounds are the tuner's, inside the key's range.
            EXPECT_TRUE(f->range.contains(p.lo) && f->range.contains(p.hi)) << p.name;
            inSomeSet.insert(p.key);
            // The key's unit in ASCII ("-" for none).
            std::string unit(f->unit);
            for (const auto& [from, to] : {std::pair<std::string, std::string>{"²", "^2"}, {"·", " "}}) {
                for (auto at = unit.find(from); at != std::string::npos; at = unit.find(from)) unit.replace(at, from.size(), to);
            }
            EXPECT_EQ(p.unit, unit.empty() ? "-" : unit) << p.name;
            // It writes its key and nothing else: with the key put back, the configuration is the default.
            SilConfig c = d;
            p.set(c, std::sqrt(p.lo * p.hi));
            EXPECT_FALSE(c.fc == d.fc) << p.name;
            std::visit(
                [&](const auto& r) {
                    using R = std::decay_t<decltype(r)>;
                    if constexpr (std::is_same_v<R, field::Number> || std::is_same_v<R, field::Array3> ||
                                  std::is_same_v<R, field::Array9>) {
                        r.at(c) = valueAt(r.at, d);
                    } else {
                        ADD_FAILURE() << p.key << " is not a number or an array of numbers";
                    }
                },
                f->ref);
            EXPECT_TRUE(c.fc == d.fc) << p.name << " wrote more than '" << p.key << "'";
        }
    }
    std::size_t tunable = 0;
    for (const ConfigField& f : configFields()) {
        if (!f.tunable()) continue;
        ++tunable;
        EXPECT_EQ(inSomeSet.count(std::string(f.key)), 1u) << f.key << " is marked tunable but in no controller's set";
    }
    EXPECT_EQ(tunable, inSomeSet.size());
    EXPECT_EQ(tuneParameters(ControllerKind::Pid)[9].unit, "-");  // pid.rate_d[roll]: the key has no unit
    EXPECT_EQ(tuneParameters(ControllerKind::Fsmc)[0].unit, "rad/s^2");
}

TEST(Tune, BoundHitNamesABoundThatBinds) {
    const TuneParam p = tuneParameters(ControllerKind::Smc)[0];  // eta_const, 0.005 .. 20, log
    EXPECT_EQ(boundHit(p, 0.005), "lower");
    EXPECT_EQ(boundHit(p, 20.0), "upper");
    EXPECT_EQ(boundHit(p, 19.0), "");  // log(19/0.005)/log(4000) = 0.9938: inside
    EXPECT_EQ(boundHit(p, 19.9), "upper");
    EXPECT_EQ(boundHit(p, 1.0), "");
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

// The same kind of start for every law: the configuration's values, then opt.starts Sobol points,
// all evaluated before the local search, which starts from the best of them; no point is
// evaluated twice and the budget counts every evaluation.
TEST(Tune, StartsFromTheDefaultsAndSobolPointsThenSearchesFromTheBest) {
    const SilConfig base = shortRun(ControllerKind::Smc);
    const auto params = tuneParameters(ControllerKind::Smc);
    TuneOptions opt;
    opt.budget = 20;
    opt.starts = 4;
    opt.threads = 2;
    const auto res = tune(base, params, trainingCases(), opt);
    ASSERT_EQ(res.starts.size(), 5u);
    EXPECT_EQ(res.history.size(), 20u);
    EXPECT_EQ(res.starts[0].values, res.initialValues);
    for (std::size_t i = 0; i < res.starts.size(); ++i) {
        EXPECT_EQ(res.history[i].values, res.starts[i].values) << i;  // the starts come first
        EXPECT_EQ(res.history[i].cost, res.starts[i].cost) << i;
        for (std::size_t k = 0; k < params.size(); ++k) {
            EXPECT_GE(res.starts[i].values[k], params[k].lo);
            EXPECT_LE(res.starts[i].values[k], params[k].hi);
        }
    }
    // Sobol's first points in 3 dimensions (after the corner): (1/2, 1/2, 1/2), then the quarters.
    EXPECT_NEAR(res.starts[1].values[0], std::sqrt(params[0].lo * params[0].hi), 1e-12);
    EXPECT_NE(res.starts[1].values, res.starts[2].values);
    // The local searches used the rest of the budget, the best start first.
    std::size_t local = 0, best = 0;
    for (std::size_t i = 0; i < res.starts.size(); ++i) {
        local += res.starts[i].localEvaluations;
        if (res.starts[i].cost < res.starts[best].cost) best = i;
    }
    EXPECT_EQ(local, 20u - 5u);
    EXPECT_GT(res.starts[best].localEvaluations, 0u);
    EXPECT_FALSE(res.starts[best].stopReason.empty());
    EXPECT_LE(res.bestCost, res.starts[best].cost);
    for (std::size_t i = 0; i < res.history.size(); ++i) {
        for (std::size_t j = 0; j < i; ++j) EXPECT_NE(res.history[i].values, res.history[j].values) << i << " " << j;
    }
    // A budget smaller than the starts: only the first starts, no search.
    opt.budget = 3;
    const auto few = tune(base, params, trainingCases(), opt);
    EXPECT_EQ(few.history.size(), 3u);
    EXPECT_EQ(few.starts.size(), 3u);
    for (const auto& st : few.starts) EXPECT_EQ(st.localEvaluations, 0u);
}

TEST(Tune, IsDeterministicAndIndependentOfTheThreadCount) {
    const SilConfig base = shortRun(ControllerKind::Fsmc);
    TuneOptions opt;
    opt.budget = 6;
    opt.starts = 2;  // 3 starts, then 3 evaluations of the local search
    opt.threads = 1;
    const auto a = tune(base, tuneParameters(ControllerKind::Fsmc), trainingCases(), opt);
    opt.threads = 2;
    const auto b = tune(base, tuneParameters(ControllerKind::Fsmc), trainingCases(), opt);
    ASSERT_EQ(a.history.size(), b.history.size());
    for (std::size_t i = 0; i < a.history.size(); ++i) {
        EXPECT_EQ(a.history[i].cost, b.history[i].cost) << i;
        EXPECT_EQ(a.history[i].values, b.history[i].values) << i;
    }
    // The local search moved: its evaluations are none of the starts.
    for (std::size_t i = 0; i < 3; ++i) EXPECT_NE(a.history.back().values, a.history[i].values);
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
