// fsmc-batch's files and sharded campaigns: slices are a round-robin partition of the cases,
// runs.csv reads back to the same doubles, and the merge of the slices writes runs.csv,
// summary.csv and summary.md byte for byte as one unsharded run does; the merge refuses folders
// that are not one campaign's complete slices.
#include "fsmc/sim/batch.hpp"
#include "fsmc/sim/batch_outputs.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <unistd.h>

namespace {

using namespace fsmc::sim;
namespace fs = std::filesystem;
using fsmc::control::ControllerKind;

std::string slurp(const fs::path& p) {
    std::ifstream f(p);
    std::ostringstream s;
    s << f.rdbuf();
    return s.str();
}

class TempDir {
public:
    TempDir() {
        char tmpl[] = "/tmp/fsmc_batch_outputs_XXXXXX";
        path_ = ::mkdtemp(tmpl);
    }
    ~TempDir() { fs::remove_all(path_); }
    [[nodiscard]] fs::path operator/(const std::string& s) const { return path_ / s; }

private:
    fs::path path_;
};

/// A small campaign: both controllers, noise 1 dBW and off, two mismatches, 3 seeds, 4 s runs
/// (the SMC never settles psi in 4 s: its rows carry "never").
struct Campaign {
    SilConfig base = [] {
        SilConfig c = defaultConfig();
        c.duration = 4.0;
        return c;
    }();
    std::vector<std::string> names{"fsmc", "smc"};
    std::vector<std::optional<double>> noise{1.0, std::nullopt};
    std::vector<double> mismatch{0.0, 0.3}, jxz{0.001};
    nlohmann::json json = campaignJson(base, names, noise, mismatch, jxz, 5, 3, 3.5);
    std::vector<BatchCase> cases = campaignCases(json);
};

TEST(BatchShards, SlicesAreARoundRobinPartitionOfTheCases) {
    const Campaign c;
    ASSERT_EQ(c.cases.size(), 24u);
    EXPECT_EQ(c.cases.front().seed, 5u);
    EXPECT_EQ(c.cases[5].noiseDbw, 1.0);  // fsmc, 1 dBW: 2 mismatches x 3 seeds; then fsmc, off
    EXPECT_EQ(c.cases[6].noiseDbw, std::nullopt);
    EXPECT_EQ(c.cases[12].controller, ControllerKind::Smc);
    std::vector<int> seen(c.cases.size(), 0);
    for (std::size_t k = 1; k <= 5; ++k) {
        const auto part = shardOf(c.cases, k, 5);
        EXPECT_EQ(part.size(), k <= 4 ? 5u : 4u) << "slice " << k;  // 24 = 4 x 5 + 4
        for (std::size_t j = 0; j < part.size(); ++j) {
            const std::size_t i = (k - 1) + 5 * j;
            EXPECT_EQ(part[j].seed, c.cases[i].seed);
            EXPECT_EQ(part[j].mismatch, c.cases[i].mismatch);
            EXPECT_EQ(part[j].controller, c.cases[i].controller);
            ++seen[i];
        }
    }
    for (int s : seen) EXPECT_EQ(s, 1);
    EXPECT_EQ(shardOf(c.cases, 1, 1).size(), 24u);
    EXPECT_EQ(shardOf(c.cases, 30, 30).size(), 0u);  // more slices than cases: some are empty
    EXPECT_THROW((void)shardOf(c.cases, 0, 3), std::invalid_argument);
    EXPECT_THROW((void)shardOf(c.cases, 4, 3), std::invalid_argument);
    EXPECT_THROW((void)shardOf(c.cases, 1, 0), std::invalid_argument);
}

TEST(BatchShards, RunsCsvReadsBackToTheSameDoubles) {
    const Campaign c;
    const auto runs = runBatch(c.base, c.cases, 2, 3.5);
    std::stringstream s;
    writeRunsCsv(s, runs);
    const auto back = readRunsCsv(s, "runs.csv");
    ASSERT_EQ(back.size(), runs.size());
    int never = 0;
    for (std::size_t i = 0; i < runs.size(); ++i) {
        const auto &a = runs[i], &b = back[i];
        EXPECT_EQ(a.c.controller, b.c.controller);
        EXPECT_EQ(a.c.noiseDbw, b.c.noiseDbw);
        EXPECT_EQ(a.c.mismatch, b.c.mismatch);
        EXPECT_EQ(a.c.jxz, b.c.jxz);
        EXPECT_EQ(a.c.seed, b.c.seed);
        EXPECT_EQ(a.plantInertia, b.plantInertia);
        EXPECT_EQ(a.success, b.success);
        EXPECT_EQ(a.worstSettling, b.worstSettling);
        EXPECT_EQ(a.totalVariation, b.totalVariation);  // bit for bit: summed again in runBatch's order
        for (std::size_t k = 0; k < 3; ++k) {
            EXPECT_EQ(a.metrics.axes[k].settlingTime, b.metrics.axes[k].settlingTime);
            EXPECT_EQ(a.metrics.axes[k].finalError, b.metrics.axes[k].finalError);
            EXPECT_EQ(a.metrics.axes[k].momentTotalVariation, b.metrics.axes[k].momentTotalVariation);
            EXPECT_EQ(a.metrics.axes[k].peakMoment, b.metrics.axes[k].peakMoment);
            EXPECT_EQ(a.metrics.axes[k].rmsErrorAfterSettling, b.metrics.axes[k].rmsErrorAfterSettling);
            EXPECT_EQ(a.metrics.axes[k].momentHfShare, b.metrics.axes[k].momentHfShare);
        }
        EXPECT_EQ(a.metrics.axes[2].rmsErrorAfterSettling.has_value(), !std::isinf(a.worstSettling));
        never += std::isinf(a.worstSettling) ? 1 : 0;
    }
    EXPECT_EQ(never, 12);  // every SMC run: psi does not settle in 4 s
}

TEST(BatchShards, MergedSlicesWriteTheSameFilesAsOneRun) {
    const Campaign c;
    TempDir tmp;
    fs::create_directories(tmp / "all");
    writeBatchOutputs((tmp / "all").string(), runBatch(c.base, c.cases, 1, 3.5), 3.5);
    std::vector<std::string> dirs;
    for (std::size_t k : {3u, 1u, 4u, 2u}) {  // any order
        const fs::path d = tmp / ("part" + std::to_string(k));
        fs::create_directories(d);
        std::ofstream f(d / "runs.csv");
        writeRunsCsv(f, runBatch(c.base, shardOf(c.cases, k, 4), 2, 3.5));
        writeShardManifest((d / "shard.json").string(), {c.json, k, 4, c.cases.size()});
        dirs.push_back(d.string());
    }
    double successBy = 0.0;
    const auto merged = mergeShards(dirs, successBy);
    EXPECT_EQ(successBy, 3.5);
    fs::create_directories(tmp / "merged");
    writeBatchOutputs((tmp / "merged").string(), merged, successBy);
    for (const char* f : {"runs.csv", "summary.csv", "summary.md"}) {
        const std::string a = slurp(tmp / "all" / f), b = slurp(tmp / "merged" / f);
        EXPECT_GT(a.size(), 200u) << f;
        EXPECT_EQ(a, b) << f;
    }
}

TEST(BatchShards, MergeRefusesWhatIsNotOneCampaignsCompleteSlices) {
    Campaign c;
    TempDir tmp;
    auto write = [&](const std::string& name, std::size_t k, std::size_t n, const nlohmann::json& campaign) {
        const fs::path d = tmp / name;
        fs::create_directories(d);
        std::ofstream f(d / "runs.csv");
        writeRunsCsv(f, runBatch(c.base, shardOf(c.cases, k, n), 1, 3.5));
        writeShardManifest((d / "shard.json").string(), {campaign, k, n, c.cases.size()});
        return d.string();
    };
    const std::string s1 = write("s1", 1, 2, c.json), s2 = write("s2", 2, 2, c.json);
    nlohmann::json other = c.json;
    other["success_by"] = 8.0;
    const std::string o2 = write("o2", 2, 2, other);
    double by = 0.0;
    auto refuses = [&](const std::vector<std::string>& dirs, const std::string& needle) {
        try {
            (void)mergeShards(dirs, by);
            ADD_FAILURE() << "merged, expected: " << needle;
        } catch (const std::invalid_argument& e) {
            EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
        }
    };
    EXPECT_EQ(mergeShards({s2, s1}, by).size(), 24u);
    refuses({s1}, "has 2 shards; 1 folders given");
    refuses({s1, s1}, "are both shard 1/2");
    refuses({s1, o2}, "another campaign");
    refuses({s1, (tmp / "nowhere").string()}, "cannot read");

    // A row that is not its slice's case, a lost row, a foreign header.
    const std::string runs = slurp(fs::path(s2) / "runs.csv");
    auto rewrite = [&](const std::string& text) { std::ofstream(fs::path(s2) / "runs.csv") << text; };
    std::string t = runs;
    t.replace(t.find("\nfsmc,1,0,0.001,6,"), 18, "\nfsmc,1,0,0.001,9,");
    rewrite(t);
    refuses({s1, s2}, "line 2 is not the case shard 2/2 runs there");
    rewrite(runs.substr(0, runs.rfind('\n', runs.size() - 2) + 1));
    refuses({s1, s2}, "has 11 runs; shard 2/2 has 12");
    rewrite("seed,settle\n1,2\n");
    refuses({s1, s2}, "line 1: not fsmc-batch's runs.csv header");
    rewrite(runs);
    std::ofstream(fs::path(s2) / "shard.json") << "{\"format\": \"fsmc-batch shard 1\", \"shard\": 3, \"of\": 2, \"cases\": 24, \"campaign\": {}}";
    refuses({s1, s2}, "shard 3 of 2 is not a slice");
}

TEST(BatchShards, ReadRunsCsvNamesTheLineOfBadText) {
    std::stringstream ok;
    ok << runsCsvHeader() << "\n";
    const std::string row = "fsmc,off,0.3,0,1,0.0144,0.0254,0.0312,1.4,1.8,2.4,2.4,1,0,0,0,1,2,3,0.1,0.1,0.1,1e-4,2e-4,never,0.01,0.02,never,"
                            "0.9,never,0,3e-4,never,-0.25,17";
    auto read = [](const std::string& text) {
        std::stringstream s(text);
        return readRunsCsv(s, "r.csv");
    };
    EXPECT_EQ(read(ok.str() + row + "\n").size(), 1u);
    const BatchRun one = read(ok.str() + row + "\n").front();
    EXPECT_EQ(one.totalVariation, 6.0);
    EXPECT_EQ(one.metrics.axes[1].rmsErrorAfterSettling, 2e-4);
    EXPECT_FALSE(one.metrics.axes[2].rmsErrorAfterSettling.has_value());
    EXPECT_EQ(one.metrics.axes[0].momentHfShare, 0.01);
    EXPECT_FALSE(one.metrics.axes[2].momentHfShare.has_value());
    EXPECT_EQ(one.metrics.tilt.settlingTime, 0.9);
    EXPECT_FALSE(one.metrics.yaw.settlingTime.has_value());
    EXPECT_TRUE(std::isinf(one.tiltYawSettling));
    EXPECT_FALSE(one.tiltYawSuccess);
    EXPECT_EQ(one.metrics.tilt.rmsAfterSettling, 3e-4);
    EXPECT_EQ(one.metrics.yaw.finalError, -0.25);
    EXPECT_EQ(one.saturatedTicks, 17u);
    auto message = [&](const std::string& text) {
        try {
            (void)read(text);
        } catch (const std::invalid_argument& e) {
            return std::string(e.what());
        }
        return std::string("no error");
    };
    EXPECT_EQ(message(""), "r.csv line 1: empty file (expected the runs.csv header)");
    EXPECT_EQ(message(ok.str() + row + ",7\n"), "r.csv line 2: 36 columns, expected 35");
    std::string bad = row;
    bad.replace(bad.find("0.0254"), 6, "heavy");
    EXPECT_EQ(message(ok.str() + row + "\n" + bad + "\n"), "r.csv line 3: column 7 'heavy' is not a number");
    bad = row;
    bad.replace(0, 4, "lqr");
    EXPECT_EQ(message(ok.str() + bad + "\n"), "r.csv line 2: unknown controller 'lqr'");
    bad = row;
    bad.replace(bad.find(",1,0,0,0,"), 3, ",2,");
    EXPECT_EQ(message(ok.str() + bad + "\n"), "r.csv line 2: success '2' is not 0 or 1");
    bad = row;
    bad.replace(bad.find(",never,0,3e-4,"), 9, ",never,5,");
    EXPECT_EQ(message(ok.str() + bad + "\n"), "r.csv line 2: success_tilt_yaw '5' is not 0 or 1");
    bad = row;
    bad.replace(bad.rfind(",17"), 3, ",-1");
    EXPECT_EQ(message(ok.str() + bad + "\n"), "r.csv line 2: saturated_ticks '-1' is not a whole number");
}

}  // namespace
