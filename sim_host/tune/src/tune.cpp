#include "fsmc/sim/tune.hpp"

#include <boost/random/sobol.hpp>
#include <boost/random/uniform_01.hpp>
#include <nlopt.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>
#include <stdexcept>

namespace fsmc::sim {
namespace {

using control::ControllerConfig;

/// A parameter that stands for one field of the controller's configuration.
TuneParam scalar(std::string name, std::string unit, double lo, double hi, double ControllerConfig::*field) {
    return {std::move(name), std::move(unit), lo, hi, true,
            [field](const SilConfig& c) { return c.controller().*field; },
            [field](SilConfig& c, double v) { c.controller().*field = v; }};
}

/// A parameter that stands for the axes `axes` of a per-axis field (one value for all of them);
/// arrayOf(c) is the field of a const or mutable configuration.
template <class Get>
TuneParam axes(std::string name, std::string unit, double lo, double hi, Get arrayOf, std::vector<std::size_t> which) {
    return {std::move(name), std::move(unit), lo, hi, true,
            [arrayOf, which](const SilConfig& c) { return arrayOf(c)[which.front()]; },
            [arrayOf, which](SilConfig& c, double v) {
                for (std::size_t i : which) arrayOf(c)[i] = v;
            }};
}

const std::map<std::string, nlopt::algorithm>& algorithmTable() {
    static const std::map<std::string, nlopt::algorithm> t{{"sbplx", nlopt::LN_SBPLX},
                                                           {"neldermead", nlopt::LN_NELDERMEAD},
                                                           {"bobyqa", nlopt::LN_BOBYQA},
                                                           {"cobyla", nlopt::LN_COBYLA}};
    return t;
}

double toUnit(const TuneParam& p, double v) {
    v = std::clamp(v, p.lo, p.hi);
    return p.logScale ? std::log(v / p.lo) / std::log(p.hi / p.lo) : (v - p.lo) / (p.hi - p.lo);
}

double fromUnit(const TuneParam& p, double u) {
    u = std::clamp(u, 0.0, 1.0);
    return p.logScale ? p.lo * std::pow(p.hi / p.lo, u) : p.lo + u * (p.hi - p.lo);
}

std::string resultName(nlopt::result r) {
    switch (r) {
        case nlopt::SUCCESS: return "SUCCESS";
        case nlopt::STOPVAL_REACHED: return "STOPVAL_REACHED";
        case nlopt::FTOL_REACHED: return "FTOL_REACHED";
        case nlopt::XTOL_REACHED: return "XTOL_REACHED";
        case nlopt::MAXEVAL_REACHED: return "MAXEVAL_REACHED";
        case nlopt::MAXTIME_REACHED: return "MAXTIME_REACHED";
        default: return "FAILURE";
    }
}

}  // namespace

std::vector<TuneParam> tuneParameters(control::ControllerKind kind) {
    auto eps = [](auto& c) -> auto& { return c.controller().epsilon; };
    switch (kind) {
        case control::ControllerKind::Fsmc: {
            auto sGain = [](auto& c) -> auto& { return c.controller().fuzzy.sGain; };
            auto sdotGain = [](auto& c) -> auto& { return c.controller().fuzzy.sdotGain; };
            TuneParam centres{"fuzzy.centres (PH; the others in proportion)", "rad/s^2", 0.5, 300.0, true,
                              [](const SilConfig& c) { return c.controller().fuzzy.centres[0]; },
                              [](SilConfig& c, double v) {
                                  auto& k = c.controller().fuzzy.centres;
                                  const double ratio = v / k[0];
                                  for (double& x : k) x *= ratio;
                              }};
            return {axes("epsilon[phi]", "rad/s^2", 0.01, 10.0, eps, {0}),
                    axes("epsilon[theta]", "rad/s^2", 0.01, 10.0, eps, {1}),
                    axes("epsilon[psi]", "rad/s^2", 0.01, 10.0, eps, {2}),
                    scalar("delta", "rad/s", 0.005, 10.0, &ControllerConfig::delta),
                    axes("fuzzy.s_gain (all axes)", "1/(rad/s)", 0.25, 40.0, sGain, {0, 1, 2}),
                    axes("fuzzy.sdot_gain (all axes)", "1/(rad/s^2)", 0.005, 20.0, sdotGain, {0, 1, 2}),
                    std::move(centres)};
        }
        case control::ControllerKind::Smc: {
            auto eta = [](auto& c) -> auto& { return c.controller().etaConst; };
            return {axes("eta_const (all axes)", "rad/s^2", 0.005, 20.0, eta, {0, 1, 2}),
                    axes("epsilon (all axes)", "rad/s^2", 0.01, 10.0, eps, {0, 1, 2}),
                    scalar("delta", "rad/s", 0.005, 10.0, &ControllerConfig::delta)};
        }
        case control::ControllerKind::Pid: {
            // The PID's natural parameter set: each axis on its own (roll and pitch have their own
            // inertia and PX4 its own MC_PITCHRATE_*), yaw D, the feed-forward and the integrator
            // limits. Not tuned: the yaw weight, the rate limits and the D filter (PX4's structure).
            auto attP = [](auto& c) -> auto& { return c.controller().pid.attitudeP; };
            auto rateP = [](auto& c) -> auto& { return c.controller().pid.rateP; };
            auto rateI = [](auto& c) -> auto& { return c.controller().pid.rateI; };
            auto rateD = [](auto& c) -> auto& { return c.controller().pid.rateD; };
            auto rateFf = [](auto& c) -> auto& { return c.controller().pid.rateFf; };
            auto intLim = [](auto& c) -> auto& { return c.controller().pid.integratorLimit; };
            std::vector<TuneParam> v;
            constexpr const char* kAxis[3] = {"roll", "pitch", "yaw"};
            const auto each = [&](const std::string& key, const std::string& unit, std::array<double, 3> lo,
                                  std::array<double, 3> hi, auto arrayOf) {
                for (std::size_t i = 0; i < 3; ++i) {
                    v.push_back(axes(key + "[" + kAxis[i] + "]", unit, lo[i], hi[i], arrayOf, {i}));
                }
            };
            each("pid.attitude_p", "1/s", {0.3, 0.3, 0.1}, {60.0, 60.0, 60.0}, attP);
            each("pid.rate_p", "1/s", {0.5, 0.5, 0.05}, {2000.0, 2000.0, 1000.0}, rateP);
            each("pid.rate_i", "1/s^2", {1e-3, 1e-3, 1e-3}, {5000.0, 5000.0, 2000.0}, rateI);
            // D and the feed-forward default to 0 on some axes: a log axis starts them at its
            // lower bound, small enough to be off (1e-5 of a rad/s^2 per rad/s^2; 1e-4 1/s).
            each("pid.rate_d", "-", {1e-5, 1e-5, 1e-5}, {20.0, 20.0, 20.0}, rateD);
            each("pid.rate_ff", "1/s", {1e-4, 1e-4, 1e-4}, {100.0, 100.0, 100.0}, rateFf);
            each("pid.integrator_limit", "rad/s^2", {0.01, 0.01, 0.01}, {5000.0, 5000.0, 5000.0}, intLim);
            return v;
        }
    }
    throw std::invalid_argument("no tuning parameter set for this controller");
}

double runCost(const BatchRun& r, const CostWeights& w, double duration) {
    double settle = 0.0, rms = 0.0;
    for (const ErrorMetrics* e : {&r.metrics.tilt, &r.metrics.yaw}) {
        const double never = duration + std::abs(e->finalError) / e->band;
        settle = std::max(settle, e->settlingTime.value_or(never));
        rms = std::max(rms, e->rmsAfterSettling.value_or(e->rmsAfter6s));
    }
    return settle + w.rms * rms + w.tv * r.totalVariation;
}

double campaignCost(const SilConfig& base, const std::vector<BatchCase>& cases, const CostWeights& w,
                    unsigned threads) {
    std::vector<BatchCase> own = cases;
    for (BatchCase& c : own) c.controller = base.controller().kind;
    const auto runs = runBatch(base, own, threads);
    double sum = 0.0;
    for (const BatchRun& r : runs) sum += runCost(r, w, base.duration);
    return sum / static_cast<double>(runs.size());
}

const std::vector<std::string>& tuneAlgorithms() {
    static const std::vector<std::string> names = [] {
        std::vector<std::string> v;
        for (const auto& [k, a] : algorithmTable()) v.push_back(k);
        return v;
    }();
    return names;
}

std::string boundHit(const TuneParam& p, double value) {
    const double u = toUnit(p, value);
    if (u <= 0.005) return "lower";
    if (u >= 0.995) return "upper";
    return "";
}

TuneResult tune(const SilConfig& base, const std::vector<TuneParam>& params, const std::vector<BatchCase>& train,
                const TuneOptions& opt, const std::function<void(const TuneEvaluation&)>& onEvaluation) {
    const auto alg = algorithmTable().find(opt.algorithm);
    if (alg == algorithmTable().end()) throw std::invalid_argument("unknown algorithm '" + opt.algorithm + "'");
    if (params.empty()) throw std::invalid_argument("no parameters to tune");
    if (train.empty()) throw std::invalid_argument("no training cases");
    if (opt.budget < 1) throw std::invalid_argument("the budget is 0 evaluations");

    TuneResult res;
    res.best = base;
    const std::size_t n = params.size();
    auto valuesAt = [&](const std::vector<double>& x) {
        std::vector<double> v;
        for (std::size_t i = 0; i < n; ++i) v.push_back(fromUnit(params[i], x[i]));
        return v;
    };
    auto configAt = [&](const std::vector<double>& x) {
        SilConfig c = base;
        for (std::size_t i = 0; i < n; ++i) params[i].set(c, fromUnit(params[i], x[i]));
        return c;
    };
    std::vector<double> u0(n);
    for (std::size_t i = 0; i < n; ++i) u0[i] = toUnit(params[i], params[i].get(base));
    res.initialValues = valuesAt(u0);
    res.bestCost = std::numeric_limits<double>::infinity();

    // Every point evaluated once: a local search that starts where a start was evaluated (NLopt's
    // first call) or comes back to a point costs nothing more.
    std::map<std::vector<double>, double> seen;
    auto evaluate = [&](const std::vector<double>& x) {
        if (const auto it = seen.find(x); it != seen.end()) return it->second;
        TuneEvaluation e;
        e.index = res.history.size() + 1;
        const SilConfig c = configAt(x);
        e.values = valuesAt(x);
        try {
            validate(c);
            e.cost = campaignCost(c, train, opt.weights, opt.threads);
        } catch (const std::invalid_argument&) {
            e.cost = std::numeric_limits<double>::infinity();  // a combination the configuration refuses
        }
        if (e.index == 1) res.initialCost = e.cost;
        if (e.cost < res.bestCost) {
            res.bestCost = e.cost;
            res.bestValues = e.values;
            res.best = c;
        }
        res.history.push_back(e);
        seen.emplace(x, e.cost);
        if (onEvaluation) onEvaluation(res.history.back());
        return e.cost;
    };
    auto spent = [&] { return res.history.size() >= opt.budget; };

    // The starts: the configuration's values, then Sobol points (the all-zero corner skipped).
    std::vector<std::vector<double>> starts{u0};
    boost::random::sobol sobol(n);
    boost::random::uniform_01<double> unit;
    while (starts.size() < opt.starts + 1) {
        std::vector<double> x(n);
        for (double& xi : x) xi = unit(sobol);
        if (std::all_of(x.begin(), x.end(), [](double v) { return v == 0.0; })) continue;
        starts.push_back(std::move(x));
    }
    for (const auto& x : starts) {
        if (spent()) break;
        TuneStart st;
        st.values = valuesAt(x);
        st.cost = evaluate(x);
        st.localBest = st.cost;
        res.starts.push_back(std::move(st));
    }

    // The local searches, best start first, while budget remains.
    std::vector<std::size_t> order(res.starts.size());
    std::iota(order.begin(), order.end(), std::size_t{0});
    std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
        return res.starts[a].cost < res.starts[b].cost;
    });
    for (const std::size_t s : order) {
        if (spent()) break;
        nlopt::opt o(alg->second, static_cast<unsigned>(n));
        o.set_lower_bounds(std::vector<double>(n, 0.0));
        o.set_upper_bounds(std::vector<double>(n, 1.0));
        o.set_initial_step(std::vector<double>(n, opt.initialStep));
        o.set_xtol_abs(1e-4);
        const std::size_t before = res.history.size();
        double localBest = res.starts[s].cost;
        std::function<double(const std::vector<double>&)> fn = [&](const std::vector<double>& x) {
            if (spent() && seen.find(x) == seen.end()) {
                o.force_stop();  // the budget is the campaign's, not the search's
                return std::numeric_limits<double>::max();
            }
            const double c = evaluate(x);
            localBest = std::min(localBest, c);
            return std::isfinite(c) ? c : std::numeric_limits<double>::max();
        };
        o.set_min_objective(
            [](const std::vector<double>& x, std::vector<double>&, void* data) {
                return (*static_cast<std::function<double(const std::vector<double>&)>*>(data))(x);
            },
            &fn);
        std::vector<double> x = starts[s];
        double fmin = 0.0;
        try {
            res.stopReason = resultName(o.optimize(x, fmin));
        } catch (const nlopt::roundoff_limited&) {
            res.stopReason = "ROUNDOFF_LIMITED";
        } catch (const nlopt::forced_stop&) {
            res.stopReason = "MAXEVAL_REACHED";  // stopped by the campaign's budget
        }
        res.starts[s].localEvaluations = res.history.size() - before;
        res.starts[s].localBest = localBest;
        res.starts[s].stopReason = res.stopReason;
    }
    return res;
}

}  // namespace fsmc::sim
