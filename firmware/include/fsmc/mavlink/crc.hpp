// The MAVLink checksum: CRC-16/MCRF4XX (the "X.25" CRC of the MAVLink specification: polynomial
// 0x1021 reflected, initial value 0xFFFF, no final XOR), accumulated one byte at a time. A frame's
// checksum covers every byte after the start marker up to the payload's end, then the message's
// CRC_EXTRA byte (fsmc/mavlink/messages.hpp, generated from mavlink/*.xml). Check value: the
// CRC of the nine ASCII bytes "123456789" is 0x6F91.
#pragma once

#include <cstddef>
#include <cstdint>

namespace fsmc::mavlink {

inline constexpr std::uint16_t kCrcInit = 0xFFFF;

/// The CRC after one more byte.
[[nodiscard]] constexpr std::uint16_t crcAccumulate(std::uint8_t byte, std::uint16_t crc) noexcept {
    auto t = static_cast<std::uint8_t>(byte ^ static_cast<std::uint8_t>(crc & 0xFFu));
    t = static_cast<std::uint8_t>(t ^ static_cast<std::uint8_t>(t << 4));
    return static_cast<std::uint16_t>((crc >> 8) ^ (static_cast<unsigned>(t) << 8) ^
                                      (static_cast<unsigned>(t) << 3) ^ (static_cast<unsigned>(t) >> 4));
}

/// The CRC of `len` bytes, continued from `crc` (kCrcInit for a new one).
[[nodiscard]] constexpr std::uint16_t crcCalculate(const std::uint8_t* data, std::size_t len,
                                                   std::uint16_t crc = kCrcInit) noexcept {
    for (std::size_t i = 0; i < len; ++i) crc = crcAccumulate(data[i], crc);
    return crc;
}

}  // namespace fsmc::mavlink
