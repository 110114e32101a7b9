#include "fsmc/sim/tune.hpp"

#include "fsmc/sim/config_fields.hpp"

#include <boost/random/sobol.hpp>
#include <boost/random/uniform_01.hpp>
#include <nlopt.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>
#include <variant>
#include <vector>

namespace fsmc::sim {
namespace {

/// The key `key` of the field table, which the parameter schema must mark tunable (fc_params.hpp:
/// Tune::Yes); std::logic_error otherwise (a parameter set here that names any other key is a bug).
const ConfigField& tunableKey(std::string_view key) {
    const ConfigField* f = findConfigField(key);
    if (f == nullptr || !f->tunable()) {
        throw std::logic_error("fsmc-tune: '" + std::string(key) + "' is not a key the parameter schema marks tunable");
    }
    return *f;
}

/// Element i of the number, [3] or [9] field `f` of c.
double& elementOf(const ConfigField& f, SilConfig& c, std::size_t i) {
    return std::visit(
        [&](const auto& r) -> double& {
            using R = std::decay_t<decltype(r)>;
            if constexpr (std::is_same_v<R, field::Number>) {
                return r.at(c);
            } else if constexpr (std::is_same_v<R, field::Array3> || std::is_same_v<R, field::Array9>) {
                return r.at(c).at(i);
            } else {
                throw std::logic_error("fsmc-tune: '" + std::string(f.key) + "' is not a number or an array of numbers");
            }
        },
        f.ref);
}

/// A key's unit as the tuner writes it (tune.json, its table): ASCII, "-" for none.
std::string asciiUnit(std::string_view unit) {
    std::string s;
    for (std::size_t i = 0; i < unit.size(); ++i) {
        if (unit.substr(i, 2) == "²") {
            s += "^2";
            ++i;
        } else if (unit.substr(i, 2) == "·") {
            s += ' ';
            ++i;
        } else {
            s += unit[i];
        }
    }
    return s.empty() ? "-" : s;
}

/// A parameter that stands for the elements `which` of the tunable key `key` (one value for all
/// of them; element 0 of a number).
TuneParam keyParam(std::string name, std::string_view key, double lo, double hi, std::vector<std::size_t> which = {0}) {
    const ConfigField* f = &tunableKey(key);
    return {std::move(name), std::string(key), asciiUnit(f->unit), lo, hi, true,
            [f, which](const SilConfig& c) { return elementOf(*f, const_cast<SilConfig&>(c), which.front()); },
            [f, which](SilConfig& c, double v) {
                for (std::size_t i : which) elementOf(*f, c, i) = v;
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
    switch (kind) {
        case control::ControllerKind::Fsmc: {
            TuneParam centres = keyParam("fuzzy.centres (PH; the others in proportion)", "fuzzy.centres", 0.5, 300.0);
            centres.set = [](SilConfig& c, double v) {
                auto& k = c.controller().fuzzy.centres;
                const double ratio = v / k[0];
                for (double& x : k) x *= ratio;
            };
            return {keyParam("epsilon[phi]", "epsilon", 0.01, 10.0, {0}),
                    keyParam("epsilon[theta]", "epsilon", 0.01, 10.0, {1}),
                    keyParam("epsilon[psi]", "epsilon", 0.01, 10.0, {2}),
                    keyParam("delta", "delta", 0.005, 10.0),
                    keyParam("fuzzy.s_gain (all axes)", "fuzzy.s_gain", 0.25, 40.0, {0, 1, 2}),
                    keyParam("fuzzy.sdot_gain (all axes)", "fuzzy.sdot_gain", 0.005, 20.0, {0, 1, 2}),
                    std::move(centres)};
        }
        case control::ControllerKind::Smc:
            return {keyParam("eta_const (all axes)", "eta_const", 0.005, 20.0, {0, 1, 2}),
                    keyParam("epsilon (all axes)", "epsilon", 0.01, 10.0, {0, 1, 2}),
                    keyParam("delta", "delta", 0.005, 10.0)};
        case control::ControllerKind::Pid: {
            // The PID's natural parameter set: each axis on its own (roll and pitch have their own
            // inertia and PX4 its own MC_PITCHRATE_*), yaw D, the feed-forward and the integrator
            // limits. Not tuned: the yaw weight, the rate limits and the D filter (PX4's structure).
            std::vector<TuneParam> v;
            constexpr const char* kAxis[3] = {"roll", "pitch", "yaw"};
            const auto each = [&](const std::string& key, std::array<double, 3> lo, std::array<double, 3> hi) {
                for (std::size_t i = 0; i < 3; ++i) v.push_back(keyParam(key + "[" + kAxis[i] + "]", key, lo[i], hi[i], {i}));
            };
            each("pid.attitude_p", {0.3, 0.3, 0.1}, {60.0, 60.0, 60.0});
            each("pid.rate_p", {0.5, 0.5, 0.05}, {2000.0, 2000.0, 1000.0});
            each("pid.rate_i", {1e-3, 1e-3, 1e-3}, {5000.0, 5000.0, 2000.0});
            // D and the feed-forward default to 0 on some axes: a log axis starts them at its
            // lower bound, small enough to be off (1e-5 of a rad/s^2 per rad/s^2; 1e-4 1/s).
            each("pid.rate_d", {1e-5, 1e-5, 1e-5}, {20.0, 20.0, 20.0});
            each("pid.rate_ff", {1e-4, 1e-4, 1e-4}, {100.0, 100.0, 100.0});
            each("pid.integrator_limit", {0.01, 0.01, 0.01}, {5000.0, 5000.0, 5000.0});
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
