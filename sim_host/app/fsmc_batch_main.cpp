// fsmc-batch: a Monte Carlo campaign of the paper's scenario over seeds, noise power, plant
// inertia mismatch and Jxz, for the fuzzy and the constant-bound SMC, on all cores. Writes one CSV
// row per run (runs.csv), percentile summaries per grid cell (summary.csv, summary.md).
//
//   fsmc-batch --out out/batch                       100 seeds x {0, +-30 %} x {fsmc, smc} at 1 dBW
//   fsmc-batch --seeds 20 --noise-dbw 1 --noise-dbw 6 --mismatch 0.3 --jxz 0 --jxz 0.002 --out DIR
#include "fsmc/sim/batch.hpp"
#include "fsmc/sim/cli_common.hpp"
#include "fsmc/sim/config_fields.hpp"
#include "fsmc/sim/config_json.hpp"

#include <CLI/CLI.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <tuple>

namespace {

int fail(const std::string& msg, int code = 1) { return fsmc::sim::reportError("fsmc-batch", msg, code); }

double percentile(std::vector<double> v, double p) {
    if (v.empty()) return NAN;
    std::sort(v.begin(), v.end());
    const auto i = static_cast<std::size_t>(std::ceil(p * static_cast<double>(v.size()))) - 1;
    return v[std::min(i, v.size() - 1)];
}

std::string num(double v) {
    if (std::isinf(v)) return "never";
    char b[32];
    std::snprintf(b, sizeof b, "%.4g", v);
    return b;
}

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{"fsmc-batch: Monte Carlo campaign of the paper's scenario (seeds x noise x inertia mismatch x Jxz)"};
    std::string configPath, outDir;
    std::vector<std::string> controllers{"fsmc", "smc"};
    std::vector<double> noise{1.0}, mismatch{0.0, 0.3}, jxz{0.0};
    std::uint64_t seeds = 100, firstSeed = 1;
    unsigned threads = 0;
    double successBy = 8.0;
    bool noNoise = false, quiet = false;
    app.add_option("--config", configPath, "Base JSON configuration (as fsmc-sil's)")->check(CLI::ExistingFile);
    app.add_option("--out", outDir, "Output folder: runs.csv, summary.csv, summary.md")->required();
    app.add_option("--controller", controllers, "fsmc, smc and/or pid (repeat)")->check(fsmc::sim::isChoice("controller"));
    app.add_option("--noise-dbw", noise, "Disturbance power [dBW] (repeat for a grid)");
    app.add_flag("--no-noise", noNoise, "Add a noise-free cell to the grid");
    app.add_option("--mismatch", mismatch, "Plant inertia mismatch, e.g. 0.3 = each axis +-30 % (repeat)")
        ->check(fsmc::sim::numberIn(0.0, 0.9));
    app.add_option("--jxz", jxz, "Plant product of inertia [kg m^2] (repeat)")->check(fsmc::sim::numberIn(-0.01, 0.01));
    app.add_option("--seeds", seeds, "Seeds per grid cell")->check(fsmc::sim::integerIn(1, 100000));
    app.add_option("--first-seed", firstSeed, "First seed");
    app.add_option("--threads", threads, "Worker threads (0: all cores; results do not depend on it)");
    app.add_option("--success-by", successBy, "A run succeeds when every angle is inside +-2 % from this time on [s]");
    app.add_flag("-q,--quiet", quiet, "No table on stdout");
    if (const auto rc = fsmc::sim::parseCommandLine(app, argc, argv, "fsmc-batch")) return *rc;

    try {
        fsmc::sim::SilConfig base = fsmc::sim::defaultConfig();
        if (!configPath.empty()) base = fsmc::sim::loadConfigFile(configPath, base);
        fsmc::sim::validate(base);
        if (base.numeric == fsmc::sim::Numeric::Q16) threads = 1;  // Q16's overflow flag is one global: one thread
        std::vector<std::optional<double>> noiseGrid(noise.begin(), noise.end());
        if (noNoise) noiseGrid.emplace_back(std::nullopt);
        std::vector<fsmc::control::ControllerKind> kinds;
        for (const auto& c : controllers) kinds.push_back(fsmc::sim::parseControllerKind(c));
        const auto cases = fsmc::sim::batchGrid(kinds, noiseGrid, mismatch, jxz, firstSeed, seeds);
        fsmc::sim::createOutputDir(outDir);  // before the campaign, not after it
        const auto t0 = std::chrono::steady_clock::now();
        const auto runs = fsmc::sim::runBatch(base, cases, threads, successBy);
        const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

        std::ofstream rc(std::filesystem::path(outDir) / "runs.csv");
        rc << "controller,noise_dbw,mismatch,jxz,seed,jx,jy,jz,settle_phi,settle_theta,settle_psi,worst_settle,"
              "success,final_err_phi,final_err_theta,final_err_psi,tv_l,tv_m,tv_n,peak_l,peak_m,peak_n\n";
        for (const auto& r : runs) {
            rc << fsmc::sim::nameOf(r.c.controller) << ',' << (r.c.noiseDbw ? num(*r.c.noiseDbw) : "off") << ',' << r.c.mismatch << ','
               << r.c.jxz << ',' << r.c.seed;
            for (double j : r.plantInertia) rc << ',' << j;
            for (const auto& a : r.metrics.axes) rc << ',' << (a.settlingTime ? num(*a.settlingTime) : "never");
            rc << ',' << num(r.worstSettling) << ',' << (r.success ? 1 : 0);
            for (const auto& a : r.metrics.axes) rc << ',' << a.finalError;
            for (const auto& a : r.metrics.axes) rc << ',' << a.momentTotalVariation;
            for (const auto& a : r.metrics.axes) rc << ',' << a.peakMoment;
            rc << '\n';
        }
        rc.close();
        if (!rc) return fail("cannot write runs.csv in " + outDir);

        using Key = std::tuple<std::string_view, std::string, double, double>;
        std::map<Key, std::vector<const fsmc::sim::BatchRun*>> cells;
        for (const auto& r : runs) {
            cells[{fsmc::sim::nameOf(r.c.controller), r.c.noiseDbw ? num(*r.c.noiseDbw) : "off", r.c.mismatch, r.c.jxz}].push_back(&r);
        }
        std::ofstream sc(std::filesystem::path(outDir) / "summary.csv");
        std::ostringstream md;
        sc << "controller,noise_dbw,mismatch,jxz,runs,success_rate,settle_p50,settle_p90,settle_max,tv_p50,tv_p90\n";
        md << "| controller | noise [dBW] | inertia mismatch | Jxz [kg m²] | runs | success (±2 % by " << num(successBy)
           << " s) | worst-axis settling p50 / p90 / max [s] | moment TV p50 / p90 [N m] |\n|---|---|---|---|---|---|---|---|\n";
        for (const auto& [k, v] : cells) {
            std::vector<double> settle, tv;
            std::size_t ok = 0;
            for (const auto* r : v) {
                settle.push_back(r->worstSettling);
                tv.push_back(r->totalVariation);
                ok += r->success ? 1 : 0;
            }
            const double rate = static_cast<double>(ok) / static_cast<double>(v.size());
            sc << std::get<0>(k) << ',' << std::get<1>(k) << ',' << std::get<2>(k) << ',' << std::get<3>(k) << ','
               << v.size() << ',' << rate << ',' << num(percentile(settle, 0.5)) << ',' << num(percentile(settle, 0.9))
               << ',' << num(percentile(settle, 1.0)) << ',' << percentile(tv, 0.5) << ',' << percentile(tv, 0.9) << '\n';
            md << "| " << std::get<0>(k) << " | " << std::get<1>(k) << " | ±" << num(100 * std::get<2>(k)) << " % | "
               << num(std::get<3>(k)) << " | " << v.size() << " | " << num(100 * rate) << " % | "
               << num(percentile(settle, 0.5)) << " / " << num(percentile(settle, 0.9)) << " / "
               << num(percentile(settle, 1.0)) << " | " << num(percentile(tv, 0.5)) << " / " << num(percentile(tv, 0.9))
               << " |\n";
        }
        sc.close();
        if (!sc) return fail("cannot write summary.csv in " + outDir);
        std::ofstream mf(std::filesystem::path(outDir) / "summary.md");
        mf << md.str();
        mf.close();
        if (!mf) return fail("cannot write summary.md in " + outDir);
        if (!quiet) {
            std::printf("fsmc-batch: %zu runs in %.2f s wall -> %s\n%s", runs.size(), wall, outDir.c_str(), md.str().c_str());
        }
        return 0;
    } catch (const std::exception& e) {
        return fail(e.what());
    }
}
