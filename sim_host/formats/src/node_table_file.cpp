#include "fsmc/sim/node_table_file.hpp"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <system_error>

namespace fsmc::sim {

NodeTableFile::NodeTableFile(std::string path) : path_(std::move(path)) {
    std::error_code ec;
    if (std::filesystem::is_directory(path_, ec)) throw std::runtime_error("node table " + path_ + " is a directory");
    std::ifstream f(path_);
    if (!f) {
        if (std::filesystem::exists(path_, ec)) throw std::runtime_error("node table " + path_ + ": cannot be read");
        return;  // no table yet: every node is new
    }
    std::string line;
    for (std::size_t n = 1; std::getline(f, line); ++n) {
        if (dronecan::dnaLineIsComment(line)) continue;
        const auto e = dronecan::parseDnaEntry(line);
        if (!e) {
            throw std::runtime_error("node table " + path_ + " line " + std::to_string(n) +
                                     ": expected '<32 hex digits of unique ID> <node ID 1..127>' or a '#' comment");
        }
        entries_.push_back(*e);
    }
}

std::size_t NodeTableFile::load(std::span<dronecan::DnaEntry> out) noexcept {
    std::size_t n = 0;
    for (; n < entries_.size() && n < out.size(); ++n) out[n] = entries_[n];
    return n;
}

bool NodeTableFile::save(std::span<const dronecan::DnaEntry> entries) noexcept {
    try {
        const std::string tmp = path_ + ".tmp";
        {
            std::ofstream f(tmp, std::ios::trunc);
            f << "# fsmc node ID allocation table: <unique ID, 32 hex digits> <node ID>\n";
            std::array<char, dronecan::kDnaLineChars> buf{};
            for (const dronecan::DnaEntry& e : entries) {
                const std::size_t len = dronecan::formatDnaEntry(e, buf);
                f.write(buf.data(), static_cast<std::streamsize>(len));
                f << '\n';
            }
            f.flush();
            if (!f) return false;
        }
        std::error_code ec;
        std::filesystem::rename(tmp, path_, ec);
        if (ec) return false;
        entries_.assign(entries.begin(), entries.end());
        return true;
    } catch (...) {
        return false;
    }
}

}  // namespace fsmc::sim
