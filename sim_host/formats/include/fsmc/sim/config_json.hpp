// config.json: a SilConfig as JSON and back, key by key through the field table
// (config_fields.hpp). Keys nest at each '.' of a field's key ("fuzzy.s_gain" is
// {"fuzzy": {"s_gain": ...}}); an object given as null resets every key under it to its default.
#pragma once

#include "fsmc/sim/sil_config.hpp"

#include <nlohmann/json_fwd.hpp>

#include <cstdint>
#include <optional>
#include <string>

namespace fsmc::sim {

/// Every parameter, with the key names of docs/sil.md.
[[nodiscard]] nlohmann::json toJson(const SilConfig& c);

/// What a configuration gives that no key sets directly (read-only): the actuator limits the loop
/// enforces after every law, {"actuator_limits": {"source": "moment_limit" | "airframe",
/// "moment_limit": [l, m, n] [N m]}}. --print-config shows it as the key "in_force"; summary.json
/// has "actuator_limits".
[[nodiscard]] nlohmann::json inForceJson(const SilConfig& c);

/// toJson(c) with "in_force" (inForceJson): what --print-config prints. fromJson reads it back:
/// an "in_force" that is not what the rest of the configuration gives is refused.
[[nodiscard]] nlohmann::json toJsonWithInForce(const SilConfig& c);

/// Parameters from JSON, on top of `base`: keys present override, keys absent keep base's value;
/// then validate(). Throws std::invalid_argument with one sentence naming the key on an unknown
/// key, a wrong type or an out-of-range value.
[[nodiscard]] SilConfig fromJson(const nlohmann::json& j, const SilConfig& base = defaultConfig());

/// The scenario values fsmc-sil, fsmc-plant and fsmc-pil take on their command lines.
struct ScenarioOverrides {
    std::optional<double> duration;     ///< simulated time [s]
    std::optional<std::uint64_t> seed;  ///< disturbance seed
    std::optional<double> noiseDbw;     ///< disturbance power [dBW]
    bool noNoise = false;               ///< no disturbance
    std::optional<double> dt;           ///< control period [s]
    std::optional<int> substeps;        ///< RK4 steps per period
    std::string protocol;               ///< "fsmc" or "dronecan" (empty: as configured)
    std::string actuators;              ///< "moments" or "motors" (empty: as configured)
    std::optional<double> motorTau;     ///< motors.tau [s]
    /// What was given, as a config.json patch (for fromJson). Protocol "dronecan" brings dt 2 ms
    /// and 2 RK4 substeps (the 500 Hz its bus carries, docs/dronecan.md) unless dt / substeps are given.
    [[nodiscard]] nlohmann::json patch() const;
};

/// The patch that selects `protocol` ("fsmc" or "dronecan"; empty: nothing): "dronecan" brings
/// transport can, dt 2 ms and 2 RK4 substeps (the 500 Hz its bus carries, docs/dronecan.md).
[[nodiscard]] nlohmann::json protocolPatch(const std::string& protocol);

/// The JSON file at `path` on top of `base`; throws std::invalid_argument with one sentence when
/// it cannot be read, is not JSON, or is not a valid configuration.
[[nodiscard]] SilConfig loadConfigFile(const std::string& path, const SilConfig& base);

}  // namespace fsmc::sim
