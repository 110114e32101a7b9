// A run's files: config.json (every parameter, config_json.hpp), trajectory.csv (one row per
// control tick) and summary.json (metrics and counters); their formats are docs/sil.md's.
#pragma once

#include "fsmc/sim/sil_config.hpp"
#include "fsmc/sim/sil_runner.hpp"

#include <nlohmann/json.hpp>

#include <filesystem>
#include <string>

namespace fsmc::sim {

/// summary.json's content for a run.
/// Writes `text` to the file `p` (created or truncated); throws std::runtime_error naming the
/// file when it cannot be opened or written.
void writeTextFile(const std::filesystem::path& p, const std::string& text);

[[nodiscard]] nlohmann::json summaryJson(const SilConfig& cfg, const SilResult& r);
/// The DroneCAN FC's view of the bus (fc_bus_report.hpp) as JSON: summary.json's `fc_nodes`,
/// fsmc-fc's stats `nodes`.
[[nodiscard]] nlohmann::json fcBusJson(const FcBusReport& b);

/// Write config.json, trajectory.csv and summary.json of a run into `dir` (created if needed);
/// `extra` (an object) is merged into summary.json's top level (e.g. fsmc-pil's "pil"). Throws
/// std::runtime_error naming the file when one cannot be written.
void writeRunOutputs(const std::filesystem::path& dir, const SilConfig& cfg, const SilResult& r,
                     const nlohmann::json& extra = nlohmann::json::object());

/// The CSV header of trajectory.csv.
[[nodiscard]] const char* trajectoryCsvHeader() noexcept;
/// trajectory.csv has the ESC node's columns (esc<i>_rpm, _voltage, _current, _temperature, i 0..3
/// after d3 and the estimate's columns): DroneCAN with actuators motors and dronecan.esc_status_hz > 0.
[[nodiscard]] bool hasEscColumns(const SilConfig& cfg) noexcept;
/// trajectory.csv has the estimate's columns phi_est, theta_est, psi_est, bp_est, bq_est, br_est
/// after d3 (sensors imu); a cell is empty where the row has no estimate (fsmc-plant, which has no
/// FC in its process; before the FC's first sample).
[[nodiscard]] bool hasEstimateColumns(const SilConfig& cfg) noexcept;

}  // namespace fsmc::sim
