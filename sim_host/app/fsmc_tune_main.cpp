// fsmc-tune: tune a controller's parameters with one derivative-free optimiser (NLopt) and a
// fixed budget of evaluations, on a training set of Monte Carlo cases, then score the result on
// seeds the optimiser never saw. Writes the tuned configuration (config.json, which fsmc-sil and
// fsmc-batch run unchanged), what was done (tune.json) and every evaluation (history.csv).
//
//   fsmc-tune --controller fsmc --budget 200 --out out/tune/fsmc
//   fsmc-tune --controller smc --config base.json --train-seeds 8 --mismatch 0 --mismatch 0.3 --out DIR
#include "fsmc/sim/batch.hpp"
#include "fsmc/sim/cli_common.hpp"
#include "fsmc/sim/config_fields.hpp"
#include "fsmc/sim/config_json.hpp"
#include "fsmc/sim/run_outputs.hpp"
#include "fsmc/sim/tune.hpp"

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

int fail(const std::string& msg, int code = 1) { return fsmc::sim::reportError("fsmc-tune", msg, code); }

json casesJson(const std::vector<std::optional<double>>& noise, const std::vector<double>& mismatch, std::uint64_t first,
               std::uint64_t seeds, std::size_t count) {
    json n = json::array();
    for (const auto& v : noise) n.push_back(v ? json(*v) : json(nullptr));
    return {{"first_seed", first}, {"seeds", seeds}, {"noise_dbw", n}, {"mismatch", mismatch}, {"cases", count}};
}

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{"fsmc-tune: tune a controller on Monte Carlo training cases with NLopt, score it on held-out seeds"};
    std::string configPath, outDir, controller = "fsmc", algorithm = "sbplx";
    std::vector<double> noise{1.0}, mismatch{0.0, 0.3};
    bool noNoise = false, quiet = false;
    std::uint64_t trainSeeds = 8, trainFirst = 1, evalSeeds = 50, evalFirst = 100001;
    std::size_t budget = 200;
    unsigned threads = 0;
    fsmc::sim::TuneOptions opt;
    fsmc::sim::ProgressMode progress = fsmc::sim::ProgressMode::Auto;
    app.add_option("--controller", controller, "The controller to tune: fsmc or smc")
        ->check(fsmc::sim::isChoice("controller"));
    app.add_option("--config", configPath, "Base JSON configuration (as fsmc-sil's); its values are the start")
        ->check(CLI::ExistingFile);
    app.add_option("--out", outDir, "Output folder: config.json, tune.json, history.csv")->required();
    app.add_option("--budget", budget, "Evaluations of the training set (the same for every controller)")
        ->check(fsmc::sim::integerIn(1, 100000));
    app.add_option("--starts", opt.starts,
                   "Sobol points of the unit box evaluated beside the configuration's values before the local search "
                   "(the same for every controller)")
        ->check(fsmc::sim::integerIn(0, 10000));
    app.add_option("--algorithm", algorithm, "NLopt algorithm: sbplx, neldermead, bobyqa or cobyla")
        ->check(CLI::IsMember(fsmc::sim::tuneAlgorithms()));
    app.add_option("--train-seeds", trainSeeds, "Seeds per training cell")->check(fsmc::sim::integerIn(1, 10000));
    app.add_option("--train-first-seed", trainFirst, "First training seed");
    app.add_option("--eval-seeds", evalSeeds, "Held-out seeds per evaluation cell (0: no evaluation)")
        ->check(fsmc::sim::integerIn(0, 100000));
    app.add_option("--eval-first-seed", evalFirst, "First held-out seed");
    app.add_option("--noise-dbw", noise, "Disturbance power [dBW] of the cells (repeat)");
    app.add_flag("--no-noise", noNoise, "Add noise-free cells");
    app.add_option("--mismatch", mismatch, "Plant inertia mismatch of the cells, e.g. 0.3 = +-30 % (repeat)")
        ->check(fsmc::sim::numberIn(0.0, 0.9));
    app.add_option("--weight-rms", opt.weights.rms, "Cost weight on the worst-axis RMS error after settling [s/rad]")
        ->check(fsmc::sim::numberIn(0.0, 1e6));
    app.add_option("--weight-tv", opt.weights.tv, "Cost weight on the moments' total variation [s/(N m)]")
        ->check(fsmc::sim::numberIn(0.0, 1e6));
    app.add_option("--threads", threads, "Worker threads (0: all cores; results do not depend on it)");
    app.add_flag("-q,--quiet", quiet, "No table on stdout");
    fsmc::sim::addProgressOption(app, progress);
    if (const auto rc = fsmc::sim::parseCommandLine(app, argc, argv, "fsmc-tune")) return *rc;

    try {
        fsmc::sim::SilConfig base = fsmc::sim::defaultConfig();
        if (!configPath.empty()) base = fsmc::sim::loadConfigFile(configPath, base);
        base.controller().kind = fsmc::sim::parseControllerKind(controller);
        fsmc::sim::validate(base);
        if (base.numeric == fsmc::sim::Numeric::Q16) threads = 1;  // Q16's overflow flag is one global: one thread
        if (evalSeeds > 0 && trainFirst < evalFirst + evalSeeds && evalFirst < trainFirst + trainSeeds) {
            return fail("the held-out seeds [" + std::to_string(evalFirst) + ", " + std::to_string(evalFirst + evalSeeds) +
                        ") overlap the training seeds [" + std::to_string(trainFirst) + ", " +
                        std::to_string(trainFirst + trainSeeds) + ")");
        }
        const auto params = fsmc::sim::tuneParameters(base.controller().kind);
        std::vector<std::optional<double>> noiseGrid(noise.begin(), noise.end());
        if (noNoise) noiseGrid.emplace_back(std::nullopt);
        const auto kind = base.controller().kind;
        const auto train = fsmc::sim::batchGrid({kind}, noiseGrid, mismatch, {base.plant.jxz}, trainFirst, trainSeeds);
        const auto held = fsmc::sim::batchGrid({kind}, noiseGrid, mismatch, {base.plant.jxz}, evalFirst, evalSeeds);
        fsmc::sim::createOutputDir(outDir);  // before the campaign, not after it
        opt.algorithm = algorithm;
        opt.budget = budget;
        opt.threads = threads;

        const auto t0 = std::chrono::steady_clock::now();
        std::ostringstream hist;
        hist << "evaluation,cost";
        for (const auto& p : params) hist << ",\"" << p.name << '"';
        hist << '\n';
        fsmc::sim::ProgressLine line("fsmc-tune", "evaluations", budget, progress);
        const auto res = fsmc::sim::tune(base, params, train, opt, [&](const fsmc::sim::TuneEvaluation& e) {
            char b[64];
            std::snprintf(b, sizeof b, "%zu,%.17g", e.index, e.cost);
            hist << b;
            for (double v : e.values) {
                std::snprintf(b, sizeof b, ",%.17g", v);
                hist << b;
            }
            hist << '\n';
            line.update(e.index);
        });
        line.finish();
        const double evalInitial = held.empty() ? NAN : fsmc::sim::campaignCost(base, held, opt.weights, threads);
        const double evalTuned = held.empty() ? NAN : fsmc::sim::campaignCost(res.best, held, opt.weights, threads);
        const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

        const fs::path out(outDir);
        fsmc::sim::writeTextFile(out / "config.json", fsmc::sim::toJson(res.best).dump(2) + "\n");
        fsmc::sim::writeTextFile(out / "history.csv", hist.str());
        json ps = json::array();
        json binding = json::array();
        for (std::size_t i = 0; i < params.size(); ++i) {
            const std::string hit = fsmc::sim::boundHit(params[i], res.bestValues[i]);
            ps.push_back({{"name", params[i].name}, {"unit", params[i].unit}, {"lo", params[i].lo}, {"hi", params[i].hi},
                          {"log_scale", params[i].logScale}, {"initial", res.initialValues[i]},
                          {"tuned", res.bestValues[i]}, {"at_bound", hit.empty() ? json(nullptr) : json(hit)}});
            if (!hit.empty()) binding.push_back(params[i].name + " (" + hit + ")");
        }
        auto costOrNull = [](double v) { return std::isfinite(v) ? json(v) : json(nullptr); };
        json starts = json::array();
        for (const auto& st : res.starts) {
            starts.push_back({{"values", st.values}, {"cost", costOrNull(st.cost)},
                              {"local_evaluations", st.localEvaluations}, {"local_best", costOrNull(st.localBest)},
                              {"local_stop", st.stopReason.empty() ? json(nullptr) : json(st.stopReason)}});
        }
        const json report{
            {"controller", controller},
            {"optimiser", {{"library", "NLopt"}, {"algorithm", algorithm}, {"budget", budget},
                           {"sobol_starts", opt.starts}, {"initial_step_unit_box", opt.initialStep},
                           {"xtol_abs_unit_box", 1e-4}}},
            {"evaluations", res.history.size()},
            {"stop", res.stopReason},
            {"cost", {{"formula", "mean over the runs of: the later of the tilt's and the yaw's settling time [s] (each into "
                                  "max(2 % of its initial error, 1e-3 rad), held 1 s; if never: duration + final error in band "
                                  "half-widths, 1 s each) + weight_rms * the larger of their RMS errors after settling [rad] "
                                  "(after 6 s if never) + weight_tv * moment total variation summed over the axes [N m]"},
                      {"weight_rms", opt.weights.rms}, {"weight_tv", opt.weights.tv}}},
            {"training", casesJson(noiseGrid, mismatch, trainFirst, trainSeeds, train.size())},
            {"held_out", casesJson(noiseGrid, mismatch, evalFirst, evalSeeds, held.size())},
            {"parameters", ps},
            {"binding_bounds", binding},
            {"starts", starts},
            {"training_cost", {{"initial", costOrNull(res.initialCost)}, {"tuned", costOrNull(res.bestCost)}}},
            {"held_out_cost", {{"initial", costOrNull(evalInitial)}, {"tuned", costOrNull(evalTuned)}}},
            {"wall_s", wall}};
        fsmc::sim::writeTextFile(out / "tune.json", report.dump(2) + "\n");
        if (!quiet) {
            std::printf("fsmc-tune: %s, %zu evaluations (%s, NLopt %s) in %.1f s -> %s\n", controller.c_str(),
                        res.history.size(), res.stopReason.c_str(), algorithm.c_str(), wall, outDir.c_str());
            std::printf("| parameter | unit | start | tuned |\n|---|---|---|---|\n");
            for (std::size_t i = 0; i < params.size(); ++i) {
                std::printf("| %s | %s | %.4g | %.4g |\n", params[i].name.c_str(), params[i].unit.c_str(),
                            res.initialValues[i], res.bestValues[i]);
            }
            if (!binding.empty()) std::printf("at a bound: %s\n", binding.dump().c_str());
            std::printf("cost on the %zu training runs: %.4g -> %.4g; on the %zu held-out runs: %.4g -> %.4g\n",
                        train.size(), res.initialCost, res.bestCost, held.size(), evalInitial, evalTuned);
        }
        return 0;
    } catch (const std::exception& e) {
        return fail(e.what());
    }
}
