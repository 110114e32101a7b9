// The host's allocation table file (sim_host/formats node_table_file.hpp): what the allocator
// writes, what a restart reads back, and the one error line of a broken file.
#include "fsmc/sim/node_table_file.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace {

namespace dc = fsmc::dronecan;
using fsmc::sim::NodeTableFile;

std::string tempPath(const std::string& name) {
    const auto p = std::filesystem::temp_directory_path() / ("fsmc_test_" + name + std::to_string(::getpid()));
    std::filesystem::remove(p);
    return p.string();
}

std::string slurp(const std::string& path) {
    std::ifstream f(path);
    std::stringstream s;
    s << f.rdbuf();
    return s.str();
}

dc::DnaEntry entry(std::uint8_t firstByte, std::uint8_t id) {
    dc::DnaEntry e{};
    for (std::size_t i = 0; i < e.uniqueId.size(); ++i) e.uniqueId[i] = static_cast<std::uint8_t>(firstByte + i);
    e.nodeId = id;
    return e;
}

TEST(NodeTableFile, AMissingFileIsAnEmptyTableAndSaveWritesOneLineAnEntry) {
    const std::string path = tempPath("nodes");
    NodeTableFile f(path);
    std::array<dc::DnaEntry, 4> out{};
    EXPECT_EQ(f.load(out), 0u);
    const std::array<dc::DnaEntry, 2> t{entry(0x10, 125), dc::DnaEntry{{}, 20}};
    ASSERT_TRUE(f.save(t));
    EXPECT_EQ(slurp(path),
              "# fsmc node ID allocation table: <unique ID, 32 hex digits> <node ID>\n"
              "101112131415161718191a1b1c1d1e1f 125\n"
              "00000000000000000000000000000000 20\n");
    EXPECT_FALSE(std::filesystem::exists(path + ".tmp"));
    // A restart reads it back.
    NodeTableFile again(path);
    ASSERT_EQ(again.load(out), 2u);
    EXPECT_EQ(out[0], t[0]);
    EXPECT_EQ(out[1], t[1]);
    std::filesystem::remove(path);
}

TEST(NodeTableFile, TheAllocatorKeepsItsTableThroughTheFile) {
    const std::string path = tempPath("alloc");
    {
        std::ofstream f(path);
        f << "# kept from the last run\n\n" << "a0a1a2a3a4a5a6a7a8a9aaabacadaeaf 42\n";
    }
    NodeTableFile file(path);
    dc::DnaServer<32> server(10, file);
    ASSERT_EQ(server.entries().size(), 1u);
    EXPECT_EQ(server.entries()[0].nodeId, 42);
    EXPECT_EQ(server.entries()[0].uniqueId[15], 0xAF);
    // That unique ID asks again: it gets 42 back (the table's), not its preference.
    dc::UniqueId uid{};
    for (std::size_t i = 0; i < uid.size(); ++i) uid[i] = static_cast<std::uint8_t>(0xA0 + i);
    EXPECT_EQ(server.nodeIdOf(uid), std::optional<std::uint8_t>(42));
    std::filesystem::remove(path);
}

TEST(NodeTableFile, ABrokenLineIsOneErrorNamingFileAndLine) {
    const std::string path = tempPath("broken");
    {
        std::ofstream f(path);
        f << "# ok\n" << "a0a1a2a3a4a5a6a7a8a9aaabacadaeaf 42\n" << "a0a1 300\n";
    }
    try {
        NodeTableFile f(path);
        FAIL() << "no error";
    } catch (const std::runtime_error& e) {
        EXPECT_EQ(std::string(e.what()), "node table " + path +
                                             " line 3: expected '<32 hex digits of unique ID> <node ID 1..127>' or a "
                                             "'#' comment");
    }
    std::filesystem::remove(path);
}

}  // namespace
