// fsmc-batch's files: runs.csv (one row per run), summary.csv and summary.md (percentiles per grid
// cell), and, for a sharded campaign, each slice's shard.json. Every number in runs.csv is written
// in the shortest text that reads back to the same double, so a summary computed from runs.csv
// files read back (the merge of a sharded campaign) is byte for byte the summary of the runs
// themselves.
#pragma once

#include "fsmc/sim/batch.hpp"

#include <nlohmann/json.hpp>

#include <cstddef>
#include <iosfwd>
#include <string>
#include <vector>

namespace fsmc::sim {

/// runs.csv's header line (without the newline).
[[nodiscard]] const std::string& runsCsvHeader();

/// runs.csv: the header, then one row per run in the order given.
void writeRunsCsv(std::ostream& os, const std::vector<BatchRun>& runs);

/// Reads runs.csv as writeRunsCsv writes it (the columns it fills: the case, the plant's inertia,
/// per axis settling, final error, moment total variation and peak, success and the worst
/// settling; totalVariation is summed again as runBatch sums it). `name` is the file's name in
/// messages. Throws std::invalid_argument("NAME line N: ...") for any other text.
[[nodiscard]] std::vector<BatchRun> readRunsCsv(std::istream& is, const std::string& name);

/// Writes runs.csv, summary.csv and summary.md into `dir` (which exists); throws
/// std::runtime_error naming the file on a failed write.
void writeBatchOutputs(const std::string& dir, const std::vector<BatchRun>& runs, double successBy);

/// The summary table (the same text as summary.md), for the terminal.
[[nodiscard]] std::string summaryMarkdown(const std::vector<BatchRun>& runs, double successBy);

/// What a slice of a sharded campaign records beside its runs.csv (shard.json): the campaign (its
/// base configuration, grid and success time, as JSON), which slice it is and how many cases the
/// whole campaign has. Slice k of n (1-based) holds the cases whose index i has i mod n = k - 1.
struct ShardManifest {
    nlohmann::json campaign;
    std::size_t shard = 1;  ///< k, 1 <= k <= n
    std::size_t of = 1;     ///< n
    std::size_t cases = 0;  ///< cases in the whole campaign
};

void writeShardManifest(const std::string& path, const ShardManifest& m);
/// Throws std::invalid_argument naming the file for a missing or malformed manifest.
[[nodiscard]] ShardManifest readShardManifest(const std::string& path);

/// The campaign as JSON (what shard.json records): the base configuration, the grid (controller
/// names, noise powers with null for "off", mismatches, Jxz values, first seed, seeds per cell) and
/// the success time.
[[nodiscard]] nlohmann::json campaignJson(const SilConfig& base, const std::vector<std::string>& controllers,
                                          const std::vector<std::optional<double>>& noise,
                                          const std::vector<double>& mismatch, const std::vector<double>& jxz,
                                          std::uint64_t firstSeed, std::uint64_t seeds, double successBy);

/// Every case of a campaign, in the order of an unsharded run (batchGrid's).
[[nodiscard]] std::vector<BatchCase> campaignCases(const nlohmann::json& campaign);

/// Joins the output folders of a sharded campaign (each with shard.json and runs.csv, in any
/// order) into the runs of the whole campaign in unsharded order, and sets `successBy` from it.
/// Throws std::invalid_argument naming the folder or file when they are not slices 1..N of one
/// campaign, each once, each with exactly its cases.
[[nodiscard]] std::vector<BatchRun> mergeShards(const std::vector<std::string>& dirs, double& successBy);

}  // namespace fsmc::sim
