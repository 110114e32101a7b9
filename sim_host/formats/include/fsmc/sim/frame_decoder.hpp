// Host-side decoder of every fsmc CAN frame into named physical signals (SI units), for logs, CSV
// files and tools. Signal names, units and scaling are those of tools/fsmc.dbc (tests/test_dbc.cpp
// proves the two agree bit for bit); the decoding goes through the firmware's codec
// (fsmc/can/protocol.hpp), so a codec change shows up here.
#pragma once

#include "fsmc/hal/can.hpp"

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace fsmc::sim {

struct DecodedSignal {
    std::string_view name;  ///< DBC signal name
    double value = 0.0;     ///< physical value (raw * factor + offset), SI units
    std::string_view unit;  ///< DBC unit ("" for counts, flags and enumerations)
};

struct DecodedFrame {
    std::string_view message;  ///< DBC message name, e.g. "MOMENT_CMD"
    std::array<DecodedSignal, 8> signals{};
    std::size_t count = 0;     ///< signals[0, count) are valid, in DBC order
    std::uint8_t counter = 0;  ///< alive counter, byte 6 bits 0-3
    std::uint8_t flags = 0;    ///< byte 6 bits 4-7, shifted down
    bool crcOk = false;        ///< byte 7 is the E2E profile-1 CRC of the rest
};

/// Decodes a frame of the protocol; nullopt for an unknown ID, an extended ID or DLC != 8.
/// Every payload decodes (no semantic check): validity is for the receiver and its E2E check.
[[nodiscard]] std::optional<DecodedFrame> decodeFrame(const hal::CanFrame& f);

/// A signal of a message: name and unit (as in DecodedSignal).
struct SignalInfo {
    std::string_view name;
    std::string_view unit;
};
/// A message the decoder knows.
struct MessageInfo {
    std::uint32_t id = 0;
    std::string_view name;
    std::uint8_t dlc = 0;
    std::vector<SignalInfo> signals;  ///< in decodeFrame's order
};

/// Every message decodeFrame knows, in ID order.
[[nodiscard]] const std::vector<MessageInfo>& messageCatalogue();
/// Their names, in ID order.
[[nodiscard]] std::vector<std::string_view> messageNames();
/// The message with that ID, or nullptr.
[[nodiscard]] const MessageInfo* findMessage(std::uint32_t id);
/// "MESSAGE.signal" for each signal of the message with that ID (empty for an unknown ID), e.g. for
/// a CSV header: ATTITUDE.phi,ATTITUDE.theta,...
[[nodiscard]] std::vector<std::string> qualifiedSignalNames(std::uint32_t id);

}  // namespace fsmc::sim
