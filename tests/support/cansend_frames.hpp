// Frames in cansend syntax for the tests ("IIIIIIII#DDDD": 8 hex digits an extended identifier, 3 a
// standard one, then up to 8 data bytes in hex), and hex text as bytes.
#pragma once

#include "fsmc/hal/can.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace fsmc::test {

/// "0AFF.." as bytes; a character that is no hex digit fails the test.
inline std::vector<std::uint8_t> hex(std::string_view s) {
    std::vector<std::uint8_t> out;
    auto nib = [](char c) -> std::uint8_t {
        if (c >= '0' && c <= '9') return static_cast<std::uint8_t>(c - '0');
        if (c >= 'A' && c <= 'F') return static_cast<std::uint8_t>(c - 'A' + 10);
        if (c >= 'a' && c <= 'f') return static_cast<std::uint8_t>(c - 'a' + 10);
        ADD_FAILURE() << "bad hex digit " << c;
        return 0;
    };
    for (std::size_t i = 0; i + 1 < s.size(); i += 2) {
        out.push_back(static_cast<std::uint8_t>((nib(s[i]) << 4) | nib(s[i + 1])));
    }
    return out;
}

/// A frame in cansend syntax.
inline hal::CanFrame cansend(std::string_view line) {
    const auto hash = line.find('#');
    hal::CanFrame f{};
    f.extended = hash == 8;
    f.id = static_cast<std::uint32_t>(std::stoul(std::string(line.substr(0, hash)), nullptr, 16));
    const auto d = hex(line.substr(hash + 1));
    f.dlc = static_cast<std::uint8_t>(d.size());
    for (std::size_t i = 0; i < d.size() && i < hal::CanFrame::kMaxData; ++i) f.data[i] = d[i];
    return f;
}

}  // namespace fsmc::test
