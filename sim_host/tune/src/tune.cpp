#include "fsmc/sim/tune.hpp"

#include <nlopt.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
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
            using Arr = std::array<double, 3>;
            // Roll with pitch in proportion: the carried-over gains differ by the axes' inertia.
            auto rollPitch = [](std::string name, std::string unit, double lo, double hi, Arr control::PidConfig::*f) {
                return TuneParam{std::move(name), std::move(unit), lo, hi, true,
                                 [f](const SilConfig& c) { return (c.controller().pid.*f)[0]; },
                                 [f](SilConfig& c, double v) {
                                     Arr& a = c.controller().pid.*f;
                                     a[1] *= v / a[0];
                                     a[0] = v;
                                 }};
            };
            auto attP = [](auto& c) -> auto& { return c.controller().pid.attitudeP; };
            auto rateP = [](auto& c) -> auto& { return c.controller().pid.rateP; };
            auto rateI = [](auto& c) -> auto& { return c.controller().pid.rateI; };
            return {axes("pid.attitude_p[roll, pitch]", "1/s", 0.5, 40.0, attP, {0, 1}),
                    axes("pid.attitude_p[yaw]", "1/s", 0.3, 40.0, attP, {2}),
                    rollPitch("pid.rate_p[roll] (pitch in proportion)", "1/s", 0.5, 500.0, &control::PidConfig::rateP),
                    rollPitch("pid.rate_i[roll] (pitch in proportion)", "1/s^2", 0.05, 1000.0, &control::PidConfig::rateI),
                    rollPitch("pid.rate_d[roll] (pitch in proportion)", "-", 0.003, 20.0, &control::PidConfig::rateD),
                    axes("pid.rate_p[yaw]", "1/s", 0.05, 200.0, rateP, {2}),
                    axes("pid.rate_i[yaw]", "1/s^2", 0.01, 500.0, rateI, {2})};
        }
    }
    throw std::invalid_argument("no tuning parameter set for this controller");
}

double runCost(const BatchRun& r, const CostWeights& w, double duration) {
    double settle = 0.0, rms = 0.0;
    for (const AxisMetrics& a : r.metrics.axes) {
        const double never = duration + std::abs(a.finalError) / bandHalfWidth(a.target);
        settle = std::max(settle, a.settlingTime ? *a.settlingTime : never);
        rms = std::max(rms, a.rmsErrorAfterSettling ? *a.rmsErrorAfterSettling : a.rmsErrorAfter6s);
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
    std::vector<double> u(n);
    for (std::size_t i = 0; i < n; ++i) {
        u[i] = toUnit(params[i], params[i].get(base));
        res.initialValues.push_back(fromUnit(params[i], u[i]));
    }
    auto configAt = [&](const std::vector<double>& x) {
        SilConfig c = base;
        for (std::size_t i = 0; i < n; ++i) params[i].set(c, fromUnit(params[i], x[i]));
        return c;
    };
    res.bestCost = std::numeric_limits<double>::infinity();
    auto objective = [&](const std::vector<double>& x) {
        TuneEvaluation e;
        e.index = res.history.size() + 1;
        const SilConfig c = configAt(x);
        for (std::size_t i = 0; i < n; ++i) e.values.push_back(fromUnit(params[i], x[i]));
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
        if (onEvaluation) onEvaluation(res.history.back());
        return std::isfinite(e.cost) ? e.cost : std::numeric_limits<double>::max();
    };

    nlopt::opt o(alg->second, static_cast<unsigned>(n));
    o.set_lower_bounds(std::vector<double>(n, 0.0));
    o.set_upper_bounds(std::vector<double>(n, 1.0));
    o.set_maxeval(static_cast<int>(opt.budget));
    o.set_initial_step(std::vector<double>(n, opt.initialStep));
    o.set_xtol_abs(1e-4);
    std::function<double(const std::vector<double>&)> fn = objective;
    o.set_min_objective(
        [](const std::vector<double>& x, std::vector<double>&, void* data) {
            return (*static_cast<std::function<double(const std::vector<double>&)>*>(data))(x);
        },
        &fn);
    double fmin = 0.0;
    try {
        res.stopReason = resultName(o.optimize(u, fmin));
    } catch (const nlopt::roundoff_limited&) {
        res.stopReason = "ROUNDOFF_LIMITED";
    } catch (const nlopt::forced_stop&) {
        res.stopReason = "FORCED_STOP";
    }
    return res;
}

}  // namespace fsmc::sim
