// config.json: a SilConfig as JSON and back, key by key through the field table
// (config_fields.hpp). Keys nest at each '.' of a field's key ("fuzzy.s_gain" is
// {"fuzzy": {"s_gain": ...}}); an object given as null resets every key under it to its default.
// A program reads its configuration in layers (ConfigLayers: the defaults, a file, the command
// line); the keys no layer set take the protocol profile's defaults (protocol_profile.hpp).
#pragma once

#include "fsmc/sim/sil_config.hpp"

#include <nlohmann/json_fwd.hpp>

#include <cstdint>
#include <functional>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <vector>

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

/// Parameters from JSON, on top of `base`: keys present override, keys absent keep base's value,
/// then validate() — with `base` taken as the defaults layer: a key `j` does not set takes the
/// protocol profile's default where it has one (ConfigLayers(base).add(j).resolve(); `{"protocol":
/// "dronecan"}` flies at 2 ms). Throws std::invalid_argument with one sentence naming the key on an
/// unknown key, a wrong type or an out-of-range value.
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
    /// What was given, as a config.json patch (a layer of ConfigLayers). Only what was given: the
    /// protocol's profile supplies its defaults (DroneCAN's dt 2 ms, 2 substeps) at resolve().
    [[nodiscard]] nlohmann::json patch() const;
};

/// The JSON file at `path` on top of `base` (ConfigLayers(base).addFile(path).resolve()); throws
/// std::invalid_argument with one sentence when it cannot be read, is not JSON, or is not a valid
/// configuration.
[[nodiscard]] SilConfig loadConfigFile(const std::string& path, const SilConfig& base);


/// A default a protocol profile applied to a key no layer of the configuration set.
struct AppliedDefault {
    std::string key;     ///< "dt"
    std::string value;   ///< with the key's unit: "0.002 s", "2", "can"
    std::string reason;  ///< the profile's reason
};

/// A configuration read in layers, each over the ones before: the defaults, then (say) a
/// config.json, then the command line as a patch. resolve() gives every key no layer set the
/// default of the configured protocol's profile (protocol_profile.hpp: DroneCAN's transport can,
/// dt 2 ms and 2 RK4 substeps), then validates. A value a layer set is never changed: one that
/// breaks the profile's rule is refused by validate() with one sentence that says why.
class ConfigLayers {
public:
    explicit ConfigLayers(SilConfig base = defaultConfig());
    /// Read `j` over the layers so far (keys nest at each '.'; an object given as null resets
    /// every key under it to its default). Its keys and types are checked now, its values by
    /// resolve(); throws std::invalid_argument with one sentence naming the key.
    ConfigLayers& add(const nlohmann::json& j);
    /// The JSON file at `path` as the next layer; throws std::invalid_argument with one sentence
    /// when it cannot be read, is not JSON, or has a key add() refuses.
    ConfigLayers& addFile(const std::string& path);
    /// The configuration as the layers say so far: not validated, no profile defaults (e.g. to
    /// extend a table a file gave).
    [[nodiscard]] const SilConfig& current() const noexcept { return cfg_; }
    /// True when a layer set `key` (a field's key: "dt", "fuzzy.s_gain").
    [[nodiscard]] bool sets(std::string_view key) const;
    /// The defaults of the configured protocol's profile for the keys no layer set.
    [[nodiscard]] std::vector<AppliedDefault> profileDefaults() const;
    /// The configuration to run: profileDefaults() applied, then validate(); throws
    /// std::invalid_argument with one sentence.
    [[nodiscard]] SilConfig resolve() const;

private:
    SilConfig cfg_;
    std::set<std::string, std::less<>> set_;  ///< the keys the layers set
    std::optional<std::string> inForce_;  ///< a layer's "in_force" (read-only, as JSON text), checked by resolve()
};

/// What a program prints of the profile's defaults it runs with, one line without the program's
/// name: "protocol dronecan: transport can (...), dt 0.002 s (...), substeps 2 (...), its profile's
/// defaults"; empty when none applied.
[[nodiscard]] std::string profileDefaultsLine(Protocol protocol, const std::vector<AppliedDefault>& applied);

}  // namespace fsmc::sim
