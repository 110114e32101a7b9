// A file a test wrote, read back whole and removed (fsmc-log's CSV in test_dbc and test_dronecan_decoder).
#pragma once

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace fsmc::test {

/// The whole content of `path`; the file is removed.
inline std::string readBackAndRemove(const std::filesystem::path& path) {
    std::string all;
    {
        std::ifstream in(path);
        std::stringstream ss;
        ss << in.rdbuf();
        all = ss.str();
    }
    std::filesystem::remove(path);
    return all;
}

}  // namespace fsmc::test
