// fsmc-tune's core: one derivative-free optimiser (NLopt) for every controller, over a stated
// parameter set per controller, minimising one stated cost over a training set of Monte Carlo
// cases (seeds x noise x inertia mismatch), with the same budget of evaluations and the same kind
// of start for each: the configuration's values (a law's published defaults) and the same number
// of Sobol points of the unit box (Boost.Random's sobol), all evaluated first; then the local
// optimiser from the best of them, and from the next best while budget remains (a search that
// stops early, e.g. on xtol, leaves its budget to the next start).
//
// Cost of one run (seconds; lower is better), on the frame-free errors of metrics.hpp (the tilt
// of the thrust axis and the heading about it), which favour no law's frame of reference:
//   the later of the tilt's and the yaw's settling time into their bands [s]; an error that never
//   settles counts the duration plus its final error in band half-widths (1 s per half-width: the
//   nearer the band, the cheaper)
//   + weights.rms  * the larger of the tilt's and the yaw's RMS error after settling [rad]
//                    (after 6 s when never settled)
//   + weights.tv   * moment total variation, summed over the axes [N m]
// The cost of a parameter vector is the mean over the set's runs.
#pragma once

#include "fsmc/sim/batch.hpp"
#include "fsmc/sim/sil_config.hpp"

#include <cstddef>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace fsmc::sim {

/// One tunable parameter: its name (the config.json key it sets, with the axes it covers), the key
/// (one the parameter schema marks tunable: ConfigField::tunable(), fc_params.hpp), its unit (the
/// key's, in ASCII: "rad/s^2", "-" for none), the search bounds (the tuner's, inside the key's
/// range), whether the optimiser moves it on a log scale, and where it lives in a configuration
/// (set() writes the value into every element of the key it stands for; get() reads the first).
struct TuneParam {
    std::string name;
    std::string key;
    std::string unit;
    double lo = 0.0, hi = 1.0;
    bool logScale = true;
    std::function<double(const SilConfig&)> get;
    std::function<void(SilConfig&, double)> set;
};

/// The parameter set of a controller (docs: README "Tuning"). Throws std::invalid_argument for a
/// controller with no tuning set.
[[nodiscard]] std::vector<TuneParam> tuneParameters(control::ControllerKind kind);

struct CostWeights {
    double rms = 100.0;  ///< [s/rad] on the worst-axis RMS error after settling
    double tv = 0.01;    ///< [s/(N m)] on the moment total variation (sum over the axes)
};

/// The cost of one finished run (see the file comment); `duration` is the run's length [s].
[[nodiscard]] double runCost(const BatchRun& r, const CostWeights& w, double duration);

/// The mean cost of `base` over `cases` (their controller replaced by base's).
[[nodiscard]] double campaignCost(const SilConfig& base, const std::vector<BatchCase>& cases,
                                  const CostWeights& w, unsigned threads);

struct TuneOptions {
    std::string algorithm = "sbplx";  ///< NLopt local derivative-free: sbplx, neldermead, bobyqa, cobyla
    std::size_t budget = 200;         ///< evaluations of the training set, starts and local searches together
    std::size_t starts = 8;           ///< Sobol points of the unit box beside the configuration's values
    double initialStep = 0.1;         ///< first simplex size in the unit box of every parameter
    unsigned threads = 0;             ///< 0: all cores (results do not depend on it)
    CostWeights weights{};
};

/// One evaluation: its number (1-based), the cost and the parameter values.
struct TuneEvaluation {
    std::size_t index = 0;
    double cost = 0.0;
    std::vector<double> values;
};

/// One start of the search: where (the configuration's values first, then the Sobol points), its
/// cost, and what the local optimiser made of it (no search: 0 evaluations, no stop reason).
struct TuneStart {
    std::vector<double> values;
    double cost = 0.0;
    std::size_t localEvaluations = 0;  ///< new evaluations of the local search from this start
    double localBest = 0.0;            ///< the best cost that search found (its start's when none)
    std::string stopReason;            ///< NLopt's result of that search, e.g. "XTOL_REACHED"
};

struct TuneResult {
    SilConfig best;                       ///< base with the best parameters
    std::vector<double> initialValues, bestValues;
    double initialCost = 0.0, bestCost = 0.0;
    std::vector<TuneEvaluation> history;  ///< every evaluation, in order (the first is the initial point)
    std::vector<TuneStart> starts;        ///< the configuration's values, then the Sobol points
    std::string stopReason;               ///< the last local search's NLopt result, e.g. "MAXEVAL_REACHED"
};

/// Where a tuned value sits in its bounds: "lower" or "upper" within 0.5 % of the unit box of the
/// bound (a bound that binds: the optimum may lie beyond it), otherwise "".
[[nodiscard]] std::string boundHit(const TuneParam& p, double value);

/// The algorithm names TuneOptions::algorithm accepts.
[[nodiscard]] const std::vector<std::string>& tuneAlgorithms();

/// Minimises campaignCost over the parameters from base's values (clamped into the bounds) and
/// opt.starts Sobol points (see the file comment), the optimiser working in the unit box
/// (log-scaled parameters on a log axis); no point is evaluated twice and the budget counts every
/// evaluation. `onEvaluation` runs after each evaluation. Deterministic for given inputs. Throws
/// std::invalid_argument for an unknown algorithm, an empty parameter set or no cases.
[[nodiscard]] TuneResult tune(const SilConfig& base, const std::vector<TuneParam>& params,
                              const std::vector<BatchCase>& train, const TuneOptions& opt,
                              const std::function<void(const TuneEvaluation&)>& onEvaluation = {});

}  // namespace fsmc::sim
