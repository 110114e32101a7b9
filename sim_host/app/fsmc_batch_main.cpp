// fsmc-batch: a Monte Carlo campaign of the paper's scenario over seeds, noise power, plant
// inertia mismatch and Jxz, for the fuzzy and the constant-bound SMC, on all cores. Writes one CSV
// row per run (runs.csv), percentile summaries per grid cell (summary.csv, summary.md).
//
//   fsmc-batch --out out/batch                       100 seeds x {0, +-30 %} x {fsmc, smc} at 1 dBW
//   fsmc-batch --seeds 20 --noise-dbw 1 --noise-dbw 6 --mismatch 0.3 --jxz 0 --jxz 0.002 --out DIR
//
// A campaign too large for one machine runs in slices, one per job, and is joined afterwards:
//   fsmc-batch ... --shard 3/8 --out out/part3       slice 3 of 8: runs.csv + shard.json
//   fsmc-batch --merge out/part1 ... out/part8 --out out/batch    the same files as one run
#include "fsmc/sim/batch.hpp"
#include "fsmc/sim/batch_outputs.hpp"
#include "fsmc/sim/cli_common.hpp"
#include "fsmc/sim/config_fields.hpp"
#include "fsmc/sim/config_json.hpp"
#include "fsmc/sim/number_parse.hpp"
#include "fsmc/sim/run_outputs.hpp"

#include <CLI/CLI.hpp>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>

namespace {

namespace fs = std::filesystem;

int fail(const std::string& msg, int code = 1) { return fsmc::sim::reportError("fsmc-batch", msg, code); }

/// "K/N" with 1 <= K <= N.
std::pair<std::size_t, std::size_t> parseShard(const std::string& text) {
    const auto slash = text.find('/');
    const auto k = slash == std::string::npos ? std::nullopt : fsmc::sim::parseInteger(text.substr(0, slash));
    const auto n = slash == std::string::npos ? std::nullopt : fsmc::sim::parseInteger(text.substr(slash + 1));
    if (!k || !n || *n < 1 || *k < 1 || *k > *n || *n > 1000000) {
        throw std::invalid_argument("'" + text + "' is not K/N with 1 <= K <= N (e.g. 3/8)");
    }
    return {static_cast<std::size_t>(*k), static_cast<std::size_t>(*n)};
}

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{"fsmc-batch: Monte Carlo campaign of the paper's scenario (seeds x noise x inertia mismatch x Jxz)"};
    std::string configPath, outDir, shardText;
    std::vector<std::string> controllers{"fsmc", "smc"}, mergeDirs;
    std::vector<double> noise{1.0}, mismatch{0.0, 0.3}, jxz{0.0};
    std::uint64_t seeds = 100, firstSeed = 1;
    unsigned threads = 0;
    double successBy = 8.0;
    bool noNoise = false, quiet = false;
    fsmc::sim::ProgressMode progress = fsmc::sim::ProgressMode::Auto;
    auto* oConfig = app.add_option("--config", configPath, "Base JSON configuration (as fsmc-sil's)")->check(CLI::ExistingFile);
    app.add_option("--out", outDir, "Output folder: runs.csv, summary.csv, summary.md (with --shard: runs.csv, shard.json)")->required();
    auto* oCtl = app.add_option("--controller", controllers, "fsmc, smc and/or pid (repeat)")->check(fsmc::sim::isChoice("controller"));
    auto* oNoise = app.add_option("--noise-dbw", noise, "Disturbance power [dBW] (repeat for a grid)");
    auto* oNoNoise = app.add_flag("--no-noise", noNoise, "Add a noise-free cell to the grid");
    auto* oMis = app.add_option("--mismatch", mismatch, "Plant inertia mismatch, e.g. 0.3 = each axis +-30 % (repeat)")
        ->check(fsmc::sim::numberIn(0.0, 0.9));
    auto* oJxz = app.add_option("--jxz", jxz, "Plant product of inertia [kg m^2] (repeat)")->check(fsmc::sim::numberIn(-0.01, 0.01));
    auto* oSeeds = app.add_option("--seeds", seeds, "Seeds per grid cell")->check(fsmc::sim::integerIn(1, 100000));
    auto* oFirst = app.add_option("--first-seed", firstSeed, "First seed");
    app.add_option("--threads", threads, "Worker threads (0: all cores; results do not depend on it)");
    auto* oBy = app.add_option("--success-by", successBy, "A run succeeds when every angle is inside +-2 % from this time on [s]");
    auto* oShard = app.add_option("--shard", shardText,
                                  "Run only slice K/N of the campaign (the cases whose index mod N is K-1): runs.csv and "
                                  "shard.json for --merge")
                       ->check([](const std::string& t) {
                           try {
                               (void)parseShard(t);
                               return std::string();
                           } catch (const std::invalid_argument& e) {
                               return std::string(e.what());
                           }
                       });
    auto* oMerge = app.add_option("--merge", mergeDirs,
                                  "Join the output folders of all N slices (--shard K/N) into the campaign's runs.csv, "
                                  "summary.csv and summary.md");
    for (auto* o : {oConfig, oCtl, oNoise, oNoNoise, oMis, oJxz, oSeeds, oFirst, oBy, oShard}) oMerge->excludes(o);
    app.add_flag("-q,--quiet", quiet, "No table on stdout");
    fsmc::sim::addProgressOption(app, progress);
    if (const auto rc = fsmc::sim::parseCommandLine(app, argc, argv, "fsmc-batch")) return *rc;

    try {
        const auto t0 = std::chrono::steady_clock::now();
        std::vector<fsmc::sim::BatchRun> runs;
        if (!mergeDirs.empty()) {
            runs = fsmc::sim::mergeShards(mergeDirs, successBy);
            fsmc::sim::createOutputDir(outDir);
        } else {
            std::optional<std::pair<std::size_t, std::size_t>> shard;
            if (!shardText.empty()) shard = parseShard(shardText);
            fsmc::sim::ConfigLayers layers;
            if (!configPath.empty()) layers.addFile(configPath);
            // The keys the file does not set take the protocol profile's defaults, said first.
            const fsmc::sim::SilConfig base = layers.resolve();
            const std::string profileNote = fsmc::sim::profileDefaultsLine(base.protocol, layers.profileDefaults());
            if (!quiet && !profileNote.empty()) std::printf("fsmc-batch: %s\n", profileNote.c_str());
            if (base.numeric == fsmc::sim::Numeric::Q16) threads = 1;  // Q16's overflow flag is one global: one thread
            std::vector<std::optional<double>> noiseGrid(noise.begin(), noise.end());
            if (noNoise) noiseGrid.emplace_back(std::nullopt);
            const nlohmann::json campaign = fsmc::sim::campaignJson(base, controllers, noiseGrid, mismatch, jxz, firstSeed, seeds, successBy);
            const auto all = fsmc::sim::campaignCases(campaign);
            const auto cases = shard ? fsmc::sim::shardOf(all, shard->first, shard->second) : all;
            fsmc::sim::createOutputDir(outDir);  // before the campaign, not after it
            fsmc::sim::ProgressLine line("fsmc-batch", "runs", cases.size(), progress);
            runs = fsmc::sim::runBatch(base, cases, threads, successBy,
                                       [&line](std::size_t done, std::size_t) { line.update(done); });
            line.finish();
            if (shard) {
                std::ostringstream rc;
                fsmc::sim::writeRunsCsv(rc, runs);
                fsmc::sim::writeTextFile(fs::path(outDir) / "runs.csv", rc.str());
                fsmc::sim::writeShardManifest((fs::path(outDir) / "shard.json").string(),
                                              {campaign, shard->first, shard->second, all.size()});
                if (!quiet) {
                    std::printf("fsmc-batch: shard %zu/%zu: %zu of the campaign's %zu runs -> %s (join with --merge)\n",
                                shard->first, shard->second, runs.size(), all.size(), outDir.c_str());
                }
                return 0;
            }
        }
        const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        fsmc::sim::writeBatchOutputs(outDir, runs, successBy);
        if (!quiet) {
            std::printf("fsmc-batch: %zu runs %s %.2f s wall -> %s\n%s", runs.size(),
                        mergeDirs.empty() ? "in" : "merged in", wall, outDir.c_str(),
                        fsmc::sim::summaryMarkdown(runs, successBy).c_str());
        }
        return 0;
    } catch (const std::exception& e) {
        return fail(e.what());
    }
}
