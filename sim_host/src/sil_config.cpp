#include "fsmc/sim/sil_config.hpp"

#include "fsmc/control/sliding_mode.hpp"

#include "fsmc/can/protocol.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <map>
#include <set>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>

namespace fsmc::sim {

namespace {

using nlohmann::json;

[[noreturn]] void fail(const std::string& msg) { throw std::invalid_argument(msg); }

double getNumber(const json& j, const std::string& key) {
    if (!j.is_number()) fail("config: '" + key + "' must be a number");
    const double v = j.get<double>();
    if (!std::isfinite(v)) fail("config: '" + key + "' must be finite");
    return v;
}

template <std::size_t N>
std::array<double, N> getArray(const json& j, const std::string& key) {
    if (!j.is_array() || j.size() != N) {
        fail("config: '" + key + "' must be an array of " + std::to_string(N) + " numbers");
    }
    std::array<double, N> a{};
    for (std::size_t i = 0; i < N; ++i) a[i] = getNumber(j[i], key + "[" + std::to_string(i) + "]");
    return a;
}

std::string getString(const json& j, const std::string& key) {
    if (!j.is_string()) fail("config: '" + key + "' must be a string");
    return j.get<std::string>();
}

void checkKeys(const json& j, const std::string& where, const std::set<std::string>& allowed) {
    if (!j.is_object()) fail("config: " + where + " must be a JSON object");
    for (const auto& [k, v] : j.items()) {
        (void)v;
        if (allowed.count(k) == 0) fail("config: unknown key '" + k + "' in " + where);
    }
}

std::set<std::string> messageNameSet() {
    std::set<std::string> names;
    for (const auto& f : can::kFrames) names.insert(std::string(f.name));
    return names;
}

void requirePositive(const Triple& a, const std::string& key) {
    for (double v : a) {
        if (!(v > 0.0)) fail("config: every element of '" + key + "' must be > 0");
    }
}

}  // namespace

SilConfig defaultConfig() {
    SilConfig c;
    c.fuzzy.centres = {6.0, 4.0, 2.0, 1.0, 0.0, -1.0, -2.0, -4.0, -6.0};
    return c;
}

nlohmann::json toJson(const SilConfig& c) {
    json j;
    j["dt"] = c.dt;
    j["substeps"] = c.substeps;
    j["duration"] = c.duration;
    j["controller"] = c.controller;
    j["numeric"] = c.numeric;
    j["inertia"] = c.inertia;
    j["lambda"] = c.lambda;
    j["epsilon"] = c.epsilon;
    j["delta"] = c.delta;
    j["switching"] = c.switching;
    j["eta_const"] = c.etaConst;
    j["fuzzy"] = {{"s_gain", c.fuzzy.sGain},
                  {"sdot_gain", c.fuzzy.sdotGain},
                  {"centres", c.fuzzy.centres},
                  {"conjunction", c.fuzzy.conjunction}};
    j["sdot_filter_tau"] = c.sdotFilterTau;
    j["pitch_limit"] = c.pitchLimit;
    j["plant_inertia"] = c.plantInertia;
    j["plant_jxz"] = c.plantJxz;
    j["initial_attitude"] = c.initialAttitude;
    j["initial_rates"] = c.initialRates;
    j["target"] = c.target;
    j["noise_dbw"] = c.noiseDbw ? json(*c.noiseDbw) : json(nullptr);
    j["seed"] = c.seed;
    j["transport"] = c.transport;
    j["telemetry_hz"] = c.telemetryHz;
    j["moment_limit"] = c.momentLimit;
    j["sensor_timeout_ticks"] = c.sensorTimeoutTicks;
    auto window = [](const std::optional<TimeWindow>& w) {
        return w ? json::array({w->first, w->second}) : json(nullptr);
    };
    json busOff = json::array();
    for (const TimeWindow& w : c.faults.busOff) busOff.push_back(json::array({w.first, w.second}));
    j["faults"] = {{"loss", c.faults.loss},
                   {"delay_ticks", c.faults.delayTicks},
                   {"duplicate", c.faults.duplicate},
                   {"corrupt", c.faults.corrupt},
                   {"sensor_blackout", window(c.faults.sensorBlackout)},
                   {"bus_off", busOff},
                   {"sensor_stuck", window(c.faults.sensorStuck)},
                   {"sensor_noise", {{"attitude_rad", c.faults.sensorNoise.attitudeRad},
                                     {"rates_rad_s", c.faults.sensorNoise.ratesRadS},
                                     {"window", window(c.faults.sensorNoise.window)}}},
                   {"seed", c.faults.seed}};
    return j;
}

SilConfig fromJson(const nlohmann::json& j, const SilConfig& base) {
    checkKeys(j, "the configuration",
              {"dt", "substeps", "duration", "controller", "numeric", "inertia", "lambda", "epsilon",
               "delta", "switching", "eta_const", "fuzzy", "sdot_filter_tau", "pitch_limit",
               "plant_inertia", "plant_jxz", "initial_attitude", "initial_rates", "target",
               "noise_dbw", "seed", "transport", "telemetry_hz", "moment_limit", "sensor_timeout_ticks",
               "faults"});
    SilConfig c = base;
    auto has = [&](const char* k) { return j.contains(k); };
    if (has("dt")) c.dt = getNumber(j["dt"], "dt");
    if (has("substeps")) {
        if (!j["substeps"].is_number_integer()) fail("config: 'substeps' must be an integer");
        const auto v = j["substeps"].get<std::int64_t>();
        if (v < 1 || v > 1000) fail("config: 'substeps' must be in 1..1000");
        c.substeps = static_cast<int>(v);
    }
    if (has("duration")) c.duration = getNumber(j["duration"], "duration");
    if (has("controller")) c.controller = getString(j["controller"], "controller");
    if (has("numeric")) c.numeric = getString(j["numeric"], "numeric");
    if (has("inertia")) c.inertia = getArray<3>(j["inertia"], "inertia");
    if (has("lambda")) c.lambda = getArray<3>(j["lambda"], "lambda");
    if (has("epsilon")) c.epsilon = getArray<3>(j["epsilon"], "epsilon");
    if (has("delta")) c.delta = getNumber(j["delta"], "delta");
    if (has("switching")) c.switching = getString(j["switching"], "switching");
    if (has("eta_const")) c.etaConst = getArray<3>(j["eta_const"], "eta_const");
    if (has("fuzzy")) {
        const json& f = j["fuzzy"];
        checkKeys(f, "'fuzzy'", {"s_gain", "sdot_gain", "centres", "conjunction"});
        if (f.contains("s_gain")) c.fuzzy.sGain = getArray<3>(f["s_gain"], "fuzzy.s_gain");
        if (f.contains("sdot_gain")) c.fuzzy.sdotGain = getArray<3>(f["sdot_gain"], "fuzzy.sdot_gain");
        if (f.contains("centres")) c.fuzzy.centres = getArray<9>(f["centres"], "fuzzy.centres");
        if (f.contains("conjunction")) {
            c.fuzzy.conjunction = getString(f["conjunction"], "fuzzy.conjunction");
        }
    }
    if (has("sdot_filter_tau")) c.sdotFilterTau = getNumber(j["sdot_filter_tau"], "sdot_filter_tau");
    if (has("pitch_limit")) c.pitchLimit = getNumber(j["pitch_limit"], "pitch_limit");
    if (has("plant_inertia")) c.plantInertia = getArray<3>(j["plant_inertia"], "plant_inertia");
    if (has("plant_jxz")) c.plantJxz = getNumber(j["plant_jxz"], "plant_jxz");
    if (has("initial_attitude")) {
        c.initialAttitude = getArray<3>(j["initial_attitude"], "initial_attitude");
    }
    if (has("initial_rates")) c.initialRates = getArray<3>(j["initial_rates"], "initial_rates");
    if (has("target")) c.target = getArray<3>(j["target"], "target");
    if (has("noise_dbw")) {
        if (j["noise_dbw"].is_null()) {
            c.noiseDbw.reset();
        } else {
            c.noiseDbw = getNumber(j["noise_dbw"], "noise_dbw");
        }
    }
    if (has("seed")) {
        if (!j["seed"].is_number_unsigned()) fail("config: 'seed' must be a non-negative integer");
        c.seed = j["seed"].get<std::uint64_t>();
    }
    if (has("transport")) c.transport = getString(j["transport"], "transport");
    if (has("telemetry_hz")) c.telemetryHz = getNumber(j["telemetry_hz"], "telemetry_hz");
    if (has("moment_limit")) c.momentLimit = getArray<3>(j["moment_limit"], "moment_limit");
    if (has("sensor_timeout_ticks")) {
        if (!j["sensor_timeout_ticks"].is_number_integer()) fail("config: 'sensor_timeout_ticks' must be an integer");
        c.sensorTimeoutTicks = j["sensor_timeout_ticks"].get<int>();
    }
    if (has("faults")) {
        const json& f = j["faults"];
        checkKeys(f, "'faults'", {"loss", "delay_ticks", "duplicate", "corrupt", "sensor_blackout", "bus_off",
                                  "sensor_stuck", "sensor_noise", "seed"});
        auto table = [&](const char* key, auto& out) {
            if (!f.contains(key)) return;
            if (!f[key].is_object()) fail(std::string("config: 'faults.") + key + "' must be a JSON object");
            out.clear();
            for (const auto& [name, v] : f[key].items()) {
                const std::string where = std::string("faults.") + key + "." + name;
                using V = typename std::decay_t<decltype(out)>::mapped_type;
                if constexpr (std::is_integral_v<V>) {
                    if (!v.is_number_integer()) fail("config: '" + where + "' must be an integer");
                    const auto x = v.template get<std::int64_t>();
                    if (x < -1000000 || x > 1000000) fail("config: '" + where + "' must be in 0..1000");
                    out[name] = static_cast<V>(x);
                } else {
                    out[name] = static_cast<V>(getNumber(v, where));
                }
            }
        };
        table("loss", c.faults.loss);
        table("delay_ticks", c.faults.delayTicks);
        table("duplicate", c.faults.duplicate);
        table("corrupt", c.faults.corrupt);
        // A window [t0, t1] or null.
        auto optWindow = [&](const json& w, const std::string& key, std::optional<TimeWindow>& out) {
            if (w.is_null()) {
                out.reset();
            } else {
                const auto a = getArray<2>(w, key);
                out = std::make_pair(a[0], a[1]);
            }
        };
        if (f.contains("sensor_blackout")) optWindow(f["sensor_blackout"], "faults.sensor_blackout", c.faults.sensorBlackout);
        if (f.contains("sensor_stuck")) optWindow(f["sensor_stuck"], "faults.sensor_stuck", c.faults.sensorStuck);
        if (f.contains("bus_off")) {
            const json& b = f["bus_off"];
            if (!b.is_array()) fail("config: 'faults.bus_off' must be a list of [t0, t1] windows");
            c.faults.busOff.clear();
            for (std::size_t i = 0; i < b.size(); ++i) {
                const auto a = getArray<2>(b[i], "faults.bus_off[" + std::to_string(i) + "]");
                c.faults.busOff.emplace_back(a[0], a[1]);
            }
        }
        if (f.contains("sensor_noise")) {
            const json& n = f["sensor_noise"];
            if (n.is_null()) {
                c.faults.sensorNoise = SensorNoiseConfig{};
            } else {
                checkKeys(n, "'faults.sensor_noise'", {"attitude_rad", "rates_rad_s", "window"});
                if (n.contains("attitude_rad")) {
                    c.faults.sensorNoise.attitudeRad = getNumber(n["attitude_rad"], "faults.sensor_noise.attitude_rad");
                }
                if (n.contains("rates_rad_s")) {
                    c.faults.sensorNoise.ratesRadS = getNumber(n["rates_rad_s"], "faults.sensor_noise.rates_rad_s");
                }
                if (n.contains("window")) optWindow(n["window"], "faults.sensor_noise.window", c.faults.sensorNoise.window);
            }
        }
        if (f.contains("seed")) {
            if (!f["seed"].is_number_unsigned()) fail("config: 'faults.seed' must be a non-negative integer");
            c.faults.seed = f["seed"].get<std::uint64_t>();
        }
    }
    validate(c);
    return c;
}

void validate(const SilConfig& c) {
    if (!(c.dt >= 1e-5 && c.dt <= 0.1)) fail("config: 'dt' must be in [1e-5, 0.1] s");
    if (c.substeps < 1 || c.substeps > 1000) fail("config: 'substeps' must be in 1..1000");
    if (!(c.duration > 0.0 && c.duration <= 3600.0)) {
        fail("config: 'duration' must be in (0, 3600] s");
    }
    if (tickCount(c) < 1) fail("config: 'duration' must cover at least one tick of 'dt'");
    if (c.controller != "fsmc" && c.controller != "smc") {
        fail("config: 'controller' must be \"fsmc\" or \"smc\", not \"" + c.controller + "\"");
    }
    if (c.numeric != "float" && c.numeric != "q16") {
        fail("config: 'numeric' must be \"float\" or \"q16\", not \"" + c.numeric + "\"");
    }
    requirePositive(c.inertia, "inertia");
    requirePositive(c.plantInertia, "plant_inertia");
    requirePositive(c.lambda, "lambda");
    requirePositive(c.epsilon, "epsilon");
    if (!(c.delta > 0.0)) fail("config: 'delta' must be > 0");
    if (c.switching != "tanh" && c.switching != "sign") {
        fail("config: 'switching' must be \"tanh\" or \"sign\", not \"" + c.switching + "\"");
    }
    for (double v : c.etaConst) {
        if (!(v >= 0.0)) fail("config: every element of 'eta_const' must be >= 0");
    }
    requirePositive(c.fuzzy.sGain, "fuzzy.s_gain");
    requirePositive(c.fuzzy.sdotGain, "fuzzy.sdot_gain");
    if (c.fuzzy.conjunction != "product" && c.fuzzy.conjunction != "min") {
        fail("config: 'fuzzy.conjunction' must be \"product\" or \"min\", not \"" +
             c.fuzzy.conjunction + "\"");
    }
    if (!(c.sdotFilterTau >= 0.0 && c.sdotFilterTau <= 1.0)) {
        fail("config: 'sdot_filter_tau' must be in [0, 1] s");
    }
    if (!(c.pitchLimit > 0.0 && c.pitchLimit < 1.5707963267948966)) {
        fail("config: 'pitch_limit' must be in (0, pi/2) rad");
    }
    switch (control::checkTarget<double>(Eigen::Vector3d(c.target[0], c.target[1], c.target[2]), c.pitchLimit)) {
        case control::TargetCheck::Accepted: break;
        case control::TargetCheck::NonFinite: fail("config: the target must be finite");
        case control::TargetCheck::PitchAtLimit: fail("config: the pitch target must lie strictly inside +-pitch_limit");
        case control::TargetCheck::OutOfRange: fail("config: the bank and heading targets must lie in [-pi, pi] rad");
    }
    for (const double l : c.momentLimit) {
        if (!(l > 0.0 && l <= can::kMomentFrameHi<double>)) fail("config: 'moment_limit' must be in (0, 3.2767] N m per axis");
    }
    if (c.sensorTimeoutTicks < 0 || c.sensorTimeoutTicks > 1000) {
        fail("config: 'sensor_timeout_ticks' must be in 0..1000");
    }
    if (!(std::abs(c.initialAttitude[1]) < 1.5707963267948966)) {
        fail("config: the initial pitch must lie strictly inside +-pi/2");
    }
    if (!(c.plantJxz * c.plantJxz < c.plantInertia[0] * c.plantInertia[2])) {
        fail("config: 'plant_jxz' must satisfy plant_jxz^2 < Jx * Jz");
    }
    if (c.transport != "hal" && c.transport != "can") {
        fail("config: 'transport' must be \"hal\" or \"can\", not \"" + c.transport + "\"");
    }
    if (!(c.telemetryHz >= 0.0 && c.telemetryHz <= 1.0 / c.dt + 1e-9)) {
        fail("config: 'telemetry_hz' must be in [0, 1/dt] Hz");
    }
    // Faults: every check of the JSON and the command-line paths is here.
    static const std::set<std::string> kNames = messageNameSet();
    auto knownName = [&](const std::string& key, const std::string& name) {
        if (kNames.count(name) == 0) {
            std::string list;
            for (const auto& n : kNames) list += (list.empty() ? "" : ", ") + n;
            fail("config: unknown message '" + name + "' in 'faults." + key + "' (messages: " + list + ")");
        }
    };
    const std::pair<const char*, const std::map<std::string, double>*> probTables[] = {
        {"loss", &c.faults.loss}, {"duplicate", &c.faults.duplicate}, {"corrupt", &c.faults.corrupt}};
    for (const auto& [key, t] : probTables) {
        for (const auto& [name, p] : *t) {
            knownName(key, name);
            if (!(p >= 0.0 && p <= 1.0)) {
                fail(std::string("config: 'faults.") + key + "." + name + "' is a probability: it must be in [0, 1]");
            }
        }
    }
    for (const auto& [name, d] : c.faults.delayTicks) {
        knownName("delay_ticks", name);
        if (d < 0 || d > 1000) fail("config: 'faults.delay_ticks." + name + "' must be in 0..1000 ticks");
    }
    auto checkWindow = [](const TimeWindow& w, const std::string& key) {
        if (!(std::isfinite(w.first) && std::isfinite(w.second) && w.first >= 0.0 && w.second > w.first)) {
            fail("config: '" + key + "' must be a window [t0, t1] s with 0 <= t0 < t1");
        }
    };
    if (c.faults.sensorBlackout) checkWindow(*c.faults.sensorBlackout, "faults.sensor_blackout");
    for (std::size_t i = 0; i < c.faults.busOff.size(); ++i) {
        checkWindow(c.faults.busOff[i], "faults.bus_off[" + std::to_string(i) + "]");
    }
    if (c.faults.sensorStuck) checkWindow(*c.faults.sensorStuck, "faults.sensor_stuck");
    const SensorNoiseConfig& sn = c.faults.sensorNoise;
    if (!(sn.attitudeRad >= 0.0 && sn.attitudeRad <= 1.0)) {
        fail("config: 'faults.sensor_noise.attitude_rad' must be in [0, 1] rad");
    }
    if (!(sn.ratesRadS >= 0.0 && sn.ratesRadS <= 10.0)) {
        fail("config: 'faults.sensor_noise.rates_rad_s' must be in [0, 10] rad/s");
    }
    if (sn.window) checkWindow(*sn.window, "faults.sensor_noise.window");
    if (c.faults.any() && c.transport != "can") {
        fail("config: fault injection needs transport \"can\" (--transport can: the faults act on CAN frames)");
    }
    if (c.noiseDbw && !(*c.noiseDbw >= -200.0 && *c.noiseDbw <= 60.0)) {
        fail("config: 'noise_dbw' must be in [-200, 60] dBW, or null for no noise");
    }
}

std::int64_t tickCount(const SilConfig& c) { return std::llround(c.duration / c.dt); }

}  // namespace fsmc::sim
