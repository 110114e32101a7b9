// The host's allocation table file: where the flight controller's node ID allocator
// (dronecan/dna_server.hpp) keeps which unique ID has which node ID, beside the saved parameters
// (fsmc-fc --node-table FILE; by default FILE is --params's file with ".nodes" appended). The
// format is dna_server.hpp's (formatDnaEntry / parseDnaEntry): one entry a line, the unique ID as
// 32 hex digits, a space, the node ID; '#' lines are comments. docs/dronecan.md shows an example.
#pragma once

#include "fsmc/dronecan/dna_server.hpp"

#include <span>
#include <string>
#include <vector>

namespace fsmc::sim {

class NodeTableFile final : public dronecan::DnaStorage {
public:
    /// Reads `path` when it exists (a missing file is an empty table). Throws std::runtime_error
    /// with one sentence naming the file and line for a line that is neither an entry nor a comment.
    explicit NodeTableFile(std::string path);
    std::size_t load(std::span<dronecan::DnaEntry> out) noexcept override;
    /// Writes the whole table (a temporary file renamed over the old one: a crash leaves either).
    bool save(std::span<const dronecan::DnaEntry> entries) noexcept override;
    [[nodiscard]] const std::vector<dronecan::DnaEntry>& entries() const noexcept { return entries_; }
    [[nodiscard]] const std::string& path() const noexcept { return path_; }

private:
    std::string path_;
    std::vector<dronecan::DnaEntry> entries_;
};

}  // namespace fsmc::sim
