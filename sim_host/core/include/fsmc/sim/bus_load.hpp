// The worst-case load a run puts on a 1 Mbit/s CAN bus, as rows (one per periodic message or
// transfer, each frame at its longest: worst-case bit stuffing). Each protocol profile gives its
// own rows (protocol_profile.hpp: the fsmc protocol's frames, fsmc_profile.hpp; DroneCAN's
// transfers, dronecan_load.hpp); fsmc-sil --print-bus-load prints the configured protocol's.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

namespace fsmc::sim {

inline constexpr double kBusBitRate = 1e6;  ///< [bit/s]

/// Bits on the wire of a standard (11-bit ID) data frame of `dataBytes` bytes, worst-case
/// stuffing, 3 bits of interframe space included: 47 + 8 n + floor((34 + 8 n - 1) / 4) (135 for
/// 8 bytes; docs/can-protocol.md, "Bus load").
[[nodiscard]] std::size_t standardFrameBitsWorst(std::size_t dataBytes) noexcept;
/// Bits on the wire of an extended (29-bit ID) data frame of `dataBytes` bytes, worst-case
/// stuffing: 67 + 8 n + floor((54 + 8 n - 1) / 4) (160 for 8 bytes).
[[nodiscard]] std::size_t extendedFrameBitsWorst(std::size_t dataBytes) noexcept;

struct BusLoadRow {
    std::string what;      ///< "ahrs.Solution (vehicle)"
    double hz = 0;         ///< transfers (or frames) per second
    std::size_t payload = 0;
    std::size_t frames = 0;
    std::size_t bits = 0;  ///< per transfer, worst case
    double share = 0;      ///< of the bus
};

/// The sum of the rows' shares.
[[nodiscard]] double totalLoad(const std::vector<BusLoadRow>& rows) noexcept;
/// The rows as a Markdown table with its total (docs/dronecan.md); `what` heads the first column
/// ("transfer", "frame").
[[nodiscard]] std::string busLoadMarkdown(const std::vector<BusLoadRow>& rows, std::string_view what = "transfer");

}  // namespace fsmc::sim
