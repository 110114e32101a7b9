#include "fsmc/sim/config_json.hpp"

#include "fsmc/sim/config_fields.hpp"
#include "fsmc/sim/protocol_profile.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>
#include <set>
#include <stdexcept>
#include <string>
#include <type_traits>

namespace fsmc::sim {

namespace {

using nlohmann::json;

[[noreturn]] void fail(const std::string& msg) { throw std::invalid_argument("config: " + msg); }

/// "fuzzy.s_gain" -> "/fuzzy/s_gain"
json::json_pointer pointerOf(std::string_view key) {
    std::string p = "/";
    for (const char ch : key) p += ch == '.' ? '/' : ch;
    return json::json_pointer(p);
}

double number(const json& j, const std::string& what) {
    if (!j.is_number()) fail("'" + what + "' must be a number");
    const double v = j.get<double>();
    if (!std::isfinite(v)) fail("'" + what + "' must be finite");
    return v;
}

template <std::size_t N>
std::array<double, N> numbers(const json& j, const std::string& what) {
    if (!j.is_array() || j.size() != N) fail("'" + what + "' must be an array of " + std::to_string(N) + " numbers");
    std::array<double, N> a{};
    for (std::size_t i = 0; i < N; ++i) a[i] = number(j[i], what + "[" + std::to_string(i) + "]");
    return a;
}

std::int64_t integer(const json& j, const std::string& what) {
    if (!j.is_number_integer()) fail("'" + what + "' must be an integer");
    if (j.is_number_unsigned() && j.get<std::uint64_t>() > static_cast<std::uint64_t>(INT64_MAX)) {
        fail("'" + what + "' is too large");
    }
    return j.get<std::int64_t>();
}

std::optional<TimeWindow> window(const json& j, const std::string& what) {
    if (j.is_null()) return std::nullopt;
    const auto a = numbers<2>(j, what);
    return TimeWindow{a[0], a[1]};
}

/// The field's value from JSON into c (type and, for integers, range checked here; the rest by validate()).
void readField(const ConfigField& f, const json& v, SilConfig& c) {
    const std::string key(f.key);
    std::visit(
        [&](const auto& ref) {
            using R = std::decay_t<decltype(ref)>;
            if constexpr (std::is_same_v<R, field::Number>) {
                ref.at(c) = number(v, key);
            } else if constexpr (std::is_same_v<R, field::OptionalNumber>) {
                ref.at(c) = v.is_null() ? std::nullopt : std::optional<double>(number(v, key));
            } else if constexpr (std::is_same_v<R, field::Integer>) {
                const std::int64_t x = integer(v, key);
                if (!f.range.contains(static_cast<double>(x))) fail("'" + key + "' must be " + f.range.requirement());
                ref.set(c, x);
            } else if constexpr (std::is_same_v<R, field::Boolean>) {
                if (!v.is_boolean()) fail("'" + key + "' must be true or false");
                ref.at(c) = v.template get<bool>();
            } else if constexpr (std::is_same_v<R, field::Unsigned64>) {
                if (!v.is_number_unsigned()) fail("'" + key + "' must be a non-negative integer");
                ref.at(c) = v.template get<std::uint64_t>();
            } else if constexpr (std::is_same_v<R, field::Array3>) {
                ref.at(c) = numbers<3>(v, key);
            } else if constexpr (std::is_same_v<R, field::Array9>) {
                ref.at(c) = numbers<9>(v, key);
            } else if constexpr (std::is_same_v<R, field::Choice>) {
                if (!v.is_string()) fail("'" + key + "' must be a string");
                ref.set(c, choiceIndex(f, v.template get<std::string>()));
            } else if constexpr (std::is_same_v<R, field::MessageTable> || std::is_same_v<R, field::MessageTicks>) {
                if (!v.is_object()) fail("'" + key + "' must be a JSON object");
                auto& table = ref.at(c);
                table.clear();
                for (const auto& [name, x] : v.items()) {
                    const std::string what = key + "." + name;
                    if constexpr (std::is_same_v<R, field::MessageTicks>) {
                        const std::int64_t t = integer(x, what);
                        if (!f.range.contains(static_cast<double>(t))) {
                            fail("'" + what + "' must be " + f.range.requirement() + " " + std::string(f.unit));
                        }
                        table[name] = static_cast<int>(t);
                    } else {
                        table[name] = number(x, what);
                    }
                }
            } else if constexpr (std::is_same_v<R, field::Window>) {
                ref.at(c) = window(v, key);
            } else if constexpr (std::is_same_v<R, field::WindowList>) {
                if (!v.is_array()) fail("'" + key + "' must be a list of [t0, t1] windows");
                auto& list = ref.at(c);
                list.clear();
                for (std::size_t i = 0; i < v.size(); ++i) {
                    const auto w = numbers<2>(v[i], key + "[" + std::to_string(i) + "]");
                    list.emplace_back(w[0], w[1]);
                }
            } else if constexpr (std::is_same_v<R, field::NodeIdList>) {
                auto& ids = ref.at(c);
                const std::string what = "'" + key + "' must be a list of 1 to " + std::to_string(ids.size()) +
                                         " node IDs, each " + f.range.requirement();
                if (!v.is_array() || v.empty() || v.size() > ids.size()) fail(what);
                ids.fill(0);
                for (std::size_t i = 0; i < v.size(); ++i) {
                    const std::int64_t x = integer(v[i], key + "[" + std::to_string(i) + "]");
                    if (!f.range.contains(static_cast<double>(x))) fail(what + ", not " + std::to_string(x));
                    for (std::size_t j = 0; j < i; ++j) {
                        if (ids[j] == x) fail("'" + key + "' names node " + std::to_string(x) + " twice");
                    }
                    ids[i] = static_cast<std::uint8_t>(x);
                }
            } else if constexpr (std::is_same_v<R, field::TargetList>) {
                if (!v.is_array()) fail("'" + key + "' must be a list of [t, phi, theta, psi] setpoints");
                auto& list = ref.at(c);
                list.clear();
                for (std::size_t i = 0; i < v.size(); ++i) {
                    const auto w = numbers<4>(v[i], key + "[" + std::to_string(i) + "]");
                    list.push_back(TimedTarget{w[0], {w[1], w[2], w[3]}});
                }
            }
        },
        f.ref);
}

json fieldJson(const ConfigField& f, const SilConfig& c) {
    return std::visit(
        [&](const auto& ref) -> json {
            using R = std::decay_t<decltype(ref)>;
            if constexpr (std::is_same_v<R, field::OptionalNumber>) {
                const auto& v = valueAt(ref.at, c);
                return v ? json(*v) : json(nullptr);
            } else if constexpr (std::is_same_v<R, field::Integer>) {
                return ref.get(c);
            } else if constexpr (std::is_same_v<R, field::Choice>) {
                return std::string(ref.names[static_cast<std::size_t>(ref.get(c))]);
            } else if constexpr (std::is_same_v<R, field::Window>) {
                const auto& w = valueAt(ref.at, c);
                return w ? json::array({w->first, w->second}) : json(nullptr);
            } else if constexpr (std::is_same_v<R, field::WindowList>) {
                json list = json::array();
                for (const TimeWindow& w : valueAt(ref.at, c)) list.push_back(json::array({w.first, w.second}));
                return list;
            } else if constexpr (std::is_same_v<R, field::NodeIdList>) {
                json list = json::array();
                for (const std::uint8_t id : valueAt(ref.at, c)) {
                    if (id != 0) list.push_back(id);
                }
                return list;
            } else if constexpr (std::is_same_v<R, field::TargetList>) {
                json list = json::array();
                for (const TimedTarget& s : valueAt(ref.at, c)) {
                    list.push_back(json::array({s.t, s.target[0], s.target[1], s.target[2]}));
                }
                return list;
            } else if constexpr (std::is_same_v<R, field::MessageTable> || std::is_same_v<R, field::MessageTicks>) {
                json t = json::object();
                for (const auto& [name, v] : valueAt(ref.at, c)) t[name] = v;
                return t;
            } else {
                return valueAt(ref.at, c);  // a number, an integer 0 .. 2^64-1, [3], [9], a boolean
            }
        },
        f.ref);
}

/// The keys allowed directly under `prefix` ("" or "fuzzy." ...): the next segment of every
/// field's key below it.
std::set<std::string, std::less<>> childKeys(std::string_view prefix) {
    std::set<std::string, std::less<>> keys;
    for (const ConfigField& f : configFields()) {
        if (f.key.substr(0, prefix.size()) != prefix) continue;
        const std::string_view rest = f.key.substr(prefix.size());
        keys.emplace(rest.substr(0, rest.find('.')));
    }
    return keys;
}

/// Read `j` (the keys under `prefix`) into c; each field key it sets goes into `set`.
void readObject(const json& j, const std::string& prefix, SilConfig& c, std::set<std::string, std::less<>>& set) {
    std::string where = "the configuration";
    if (!prefix.empty()) where = std::string("'").append(prefix, 0, prefix.size() - 1).append("'");
    if (!j.is_object()) fail(where + " must be a JSON object");
    const auto allowed = childKeys(prefix);
    for (const auto& [k, v] : j.items()) {
        if (allowed.count(k) == 0) fail("unknown key '" + k + "' in " + where);
        const std::string key = prefix + k;
        if (const ConfigField* f = findConfigField(key)) {
            readField(*f, v, c);
            set.insert(key);
        } else if (v.is_null()) {
            // A whole object given as null: every key under it takes its default.
            const SilConfig defaults = defaultConfig();
            for (const ConfigField& g : configFields()) {
                if (g.key.substr(0, key.size() + 1) == key + ".") {
                    readField(g, fieldJson(g, defaults), c);
                    set.emplace(g.key);
                }
            }
        } else {
            readObject(v, key + ".", c, set);
        }
    }
}

/// A profile default's value as JSON.
json valueJson(const ProfileDefault& d) {
    return std::visit([](const auto& v) -> json {
        if constexpr (std::is_same_v<std::decay_t<decltype(v)>, std::string_view>) {
            return std::string(v);
        } else {
            return v;
        }
    }, d.value);
}

/// As config.json writes it, with the key's unit: "0.002 s", "2", "can".
std::string valueText(const ProfileDefault& d) {
    const json v = valueJson(d);
    std::string t = v.is_string() ? v.get<std::string>() : v.dump();
    const ConfigField* f = findConfigField(d.key);
    if (f != nullptr && !f->unit.empty()) t.append(" ").append(f->unit);
    return t;
}

}  // namespace

nlohmann::json toJson(const SilConfig& c) {
    json j = json::object();
    for (const ConfigField& f : configFields()) j[pointerOf(f.key)] = fieldJson(f, c);
    return j;
}

nlohmann::json inForceJson(const SilConfig& c) {
    const bool airframe = c.fc.actuators != node::Actuators::Moments;
    return {{"actuator_limits",
             {{"source", airframe ? "airframe" : "moment_limit"}, {"moment_limit", node::momentLimitsInForce(c.fc)}}}};
}

nlohmann::json toJsonWithInForce(const SilConfig& c) {
    json j = toJson(c);
    j["in_force"] = inForceJson(c);
    return j;
}

SilConfig fromJson(const nlohmann::json& j, const SilConfig& base) { return ConfigLayers(base).add(j).resolve(); }

// ---- ConfigLayers ------------------------------------------------------------------------------
ConfigLayers::ConfigLayers(SilConfig base) : cfg_(std::move(base)) {}

ConfigLayers& ConfigLayers::add(const nlohmann::json& j) {
    if (j.is_object() && j.contains("in_force")) {
        // Read-only (--print-config's): checked against what the configuration gives in resolve().
        json rest = j;
        rest.erase("in_force");
        readObject(rest, "", cfg_, set_);
        inForce_ = j["in_force"].dump();
        return *this;
    }
    readObject(j, "", cfg_, set_);
    return *this;
}

ConfigLayers& ConfigLayers::addFile(const std::string& path) {
    std::ifstream f(path);
    if (!f) throw std::invalid_argument("cannot open config file '" + path + "'");
    json j;
    try {
        j = json::parse(f);
    } catch (const json::parse_error& e) {
        throw std::invalid_argument("config file '" + path + "' is not valid JSON (" + std::string(e.what()) + ")");
    }
    return add(j);
}

bool ConfigLayers::sets(std::string_view key) const { return set_.find(key) != set_.end(); }

std::vector<AppliedDefault> ConfigLayers::profileDefaults() const {
    return withProfile(cfg_.protocol, [&]<class Profile>(Profile) {
        std::vector<AppliedDefault> out;
        for (const ProfileDefault& d : Profile::kDefaults) {
            if (!sets(d.key)) out.push_back({std::string(d.key), valueText(d), std::string(d.reason)});
        }
        return out;
    });
}

SilConfig ConfigLayers::resolve() const {
    SilConfig c = cfg_;
    withProfile(c.protocol, [&]<class Profile>(Profile) {
        json j = json::object();
        for (const ProfileDefault& d : Profile::kDefaults) {
            if (!sets(d.key)) j[pointerOf(d.key)] = valueJson(d);
        }
        std::set<std::string, std::less<>> ignored;
        readObject(j, "", c, ignored);
    });
    validate(c);
    if (inForce_) {
        const json derived = inForceJson(c);
        if (json::parse(*inForce_) != derived) {
            fail("'in_force' is what the rest of the configuration gives (read-only): " + derived.dump() +
                 "; set 'actuators', 'moment_limit' or 'mixer.*' instead");
        }
    }
    return c;
}

std::string profileDefaultsLine(Protocol protocol, const std::vector<AppliedDefault>& applied) {
    if (applied.empty()) return {};
    std::string s = "protocol ";
    s.append(nameOf(protocol)).append(": ");
    for (std::size_t i = 0; i < applied.size(); ++i) {
        if (i > 0) s.append(", ");
        s.append(applied[i].key).append(" ").append(applied[i].value).append(" (").append(applied[i].reason).append(")");
    }
    return s.append(": the profile's defaults for what the configuration does not set");
}

nlohmann::json ScenarioOverrides::patch() const {
    json j = json::object();
    if (duration) j["duration"] = *duration;
    if (seed) j["seed"] = *seed;
    if (noiseDbw) j["noise_dbw"] = *noiseDbw;
    if (noNoise) j["noise_dbw"] = nullptr;
    if (!protocol.empty()) j["protocol"] = protocol;
    if (dt) j["dt"] = *dt;
    if (substeps) j["substeps"] = *substeps;
    if (!actuators.empty()) j["actuators"] = actuators;
    if (motorTau) j["motors"]["tau"] = *motorTau;
    return j;
}

SilConfig loadConfigFile(const std::string& path, const SilConfig& base) {
    return ConfigLayers(base).addFile(path).resolve();
}

}  // namespace fsmc::sim
