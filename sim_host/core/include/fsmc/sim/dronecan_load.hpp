// The worst-case load a DroneCAN run puts on a 1 Mbit/s bus: every transfer the flight controller
// and the vehicle send at the configured rates, each frame at its longest (extended ID, worst-case
// bit stuffing), the payload sizes taken from the codecs themselves. validate() refuses a
// configuration above kDronecanMaxLoad (the DroneCAN profile's rule, dronecan_profile.hpp); docs/dronecan.md
// prints the table (fsmc-sil --protocol dronecan --print-bus-load).
#pragma once

#include "fsmc/sim/bus_load.hpp"
#include "fsmc/sim/sil_config.hpp"

#include <cstddef>
#include <string>
#include <vector>

namespace fsmc::sim {

inline constexpr double kDronecanBitRate = kBusBitRate;  ///< [bit/s]
inline constexpr double kDronecanMaxLoad = 0.60;
/// The FC's debug.LogMessage as the table bounds it: its source "fsmc.fc", its longest text, its
/// long-run rate (one token every 100 ms).
inline constexpr std::size_t kFcLogSourceBytes = 7;
inline constexpr std::size_t kFcLogTextBytes = 48;
inline constexpr double kFcLogHz = 10.0;

/// The data bytes of each frame of a transfer of `payload` bytes (tail bytes and CRC included).
[[nodiscard]] std::vector<std::size_t> transferFrameBytes(std::size_t payload);

/// One row per periodic transfer of the run (and a parameter exchange every 100 ms).
[[nodiscard]] std::vector<BusLoadRow> dronecanBusLoadTable(const SilConfig& c);
/// The sum of the table's shares.
[[nodiscard]] double dronecanBusLoad(const SilConfig& c);
/// The table as Markdown (docs/dronecan.md).
[[nodiscard]] std::string dronecanBusLoadMarkdown(const SilConfig& c);

}  // namespace fsmc::sim
