// The configuration: the firmware's defaults, the field table (JSON in and out, the allowed keys,
// the ranges, the document), the enumerations, the node settings it implies, and the one number
// parser of the host.
#include "fsmc/control/controller_config.hpp"
#include "fsmc/math/q16.hpp"
#include "fsmc/node/fc_config.hpp"
#include "fsmc/sim/config_fields.hpp"
#include "fsmc/sim/config_json.hpp"
#include "fsmc/sim/number_parse.hpp"
#include "fsmc/sim/protocol_profile.hpp"
#include "fsmc/sim/sil_config.hpp"

#include "../firmware/board/board_config.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>
#include <string>
#include <tuple>
#include <variant>

namespace {

using namespace fsmc;
using namespace fsmc::sim;
using nlohmann::json;

std::string errorOf(const json& j) {
    try {
        (void)fromJson(j);
    } catch (const std::invalid_argument& e) {
        return e.what();
    }
    return "";
}

json atKey(const json& j, std::string_view key) {
    std::string p = "/";
    for (const char c : key) p += c == '.' ? '/' : c;
    return j.at(json::json_pointer(p));
}

/// {"a": {"b": v}} for key "a.b".
json patchOf(std::string_view key, const json& v) {
    json j = json::object();
    std::string p = "/";
    for (const char c : key) p += c == '.' ? '/' : c;
    j[json::json_pointer(p)] = v;
    return j;
}

TEST(ControllerConfig, DefaultsAreThePapersScenarioAndTheDocumentedChoices) {
    const control::ControllerConfig c{};
    EXPECT_EQ(c.kind, control::ControllerKind::Fsmc);
    EXPECT_EQ(c.dt, 0.001);
    EXPECT_EQ(c.inertia, (std::array<double, 3>{0.0144, 0.0254, 0.0312}));
    EXPECT_EQ(c.lambda, (std::array<double, 3>{5.0, 5.0, 5.0}));
    EXPECT_EQ(c.epsilon, (std::array<double, 3>{0.5, 0.5, 0.5}));
    EXPECT_EQ(c.delta, 0.1);
    EXPECT_EQ(c.switching, control::Switching::Tanh);
    EXPECT_EQ(c.etaConst, (std::array<double, 3>{0.05, 0.05, 0.05}));
    EXPECT_EQ(c.fuzzy.centres, (std::array<double, 9>{6, 4, 2, 1, 0, -1, -2, -4, -6}));
    EXPECT_EQ(c.fuzzy.conjunction, control::Conjunction::Product);
    EXPECT_EQ(c.sdotFilterTau, 0.02);
    EXPECT_EQ(c.pitchLimit, 80.0 * M_PI / 180.0);
    EXPECT_EQ(c.target, (std::array<double, 3>{0.3, 0.7, 1.2}));
}

TEST(ControllerConfig, TheBoardFliesTheHostDefaultsArmed) {
    // The board's compiled-in configuration is the firmware struct's defaults (no twin to keep
    // equal): only the arming differs from a plain FcConfig.
    node::FcConfig plain{};
    EXPECT_FALSE(plain.armAtStart);
    plain.armAtStart = true;
    EXPECT_EQ(board::kFcConfig, plain);
    EXPECT_EQ(board::kFcConfig, SilConfig{}.fc);  // and a SIL run flies the same
    EXPECT_EQ(board::kWatchdogMs, 50u);
}

TEST(ControllerConfig, MakeControllerConvertsOnceAndSetsTheTarget) {
    using fixed::Q16;
    const control::ControllerConfig c{};
    const auto q = control::makeController<control::FuzzySmc<Q16>>(c);
    // Derived constants are rounded once from double: the Sdot filter's 1/(tau + dt) = 1/0.021 =
    // 47.619 (raw 3120762), not 1/(Q16(0.02) + Q16(0.001)) = 47.59 (raw 3119076).
    const auto d = control::smcDerived<Q16>(c);
    EXPECT_EQ(d.sdotGain.raw(), 3120762);
    EXPECT_EQ(d.sdotKeep.raw(), 62415);  // 0.02 / 0.021 = 0.952381
    EXPECT_EQ(q.target()(2).raw(), Q16(1.2).raw());
    EXPECT_EQ(q.params().inertia(0).raw(), Q16(0.0144).raw());
    const auto s = control::makeController<control::Smc<float>>(c);
    EXPECT_EQ(s.bound()(math::Vec3<float>::Zero(), math::Vec3<float>::Zero())(1), 0.05f);
    // visitController picks the kind at run time.
    control::ControllerConfig smc = c;
    smc.kind = control::ControllerKind::Smc;
    const bool isSmc = control::visitController<float>(smc, [](auto& ctl) {
        return std::is_same_v<std::decay_t<decltype(ctl)>, control::Smc<float>>;
    });
    EXPECT_TRUE(isSmc);
}

TEST(FcConfig, NodeSettingsComeFromOnePlace) {
    node::FcConfig c{};
    node::FcNodeConfig n = node::fcNodeConfig(c);
    EXPECT_EQ(n.periodNs, 1'000'000u);
    EXPECT_EQ(n.telemetryDivider, 10u);  // 100 Hz at 1 kHz
    EXPECT_EQ(n.statusDivider, 100u);    // 10 Hz
    EXPECT_EQ(n.sensorTimeoutTicks, 3u);
    EXPECT_FALSE(n.armAtStart);
    EXPECT_EQ(n.loop.momentLimit[0], can::kMomentFrameHi<float>);
    c.controller.dt = 0.002;
    c.telemetryHz = 0.0;
    c.statusHz = 1e6;  // faster than the loop: every tick
    c.momentLimit = {0.05, 0.1, 0.2};
    c.sensorTimeoutTicks = 7;
    n = node::fcNodeConfig(c);
    EXPECT_EQ(n.periodNs, 2'000'000u);
    EXPECT_EQ(n.telemetryDivider, 0u);  // off
    EXPECT_EQ(n.statusDivider, 1u);
    EXPECT_EQ(n.loop.momentLimit[1], 0.1f);
    EXPECT_EQ(n.sensorTimeoutTicks, 7u);
    c.telemetryHz = 30.0;  // 500 Hz / 30 Hz = 16.7 -> 17 ticks
    EXPECT_EQ(node::fcNodeConfig(c).telemetryDivider, 17u);
}

TEST(ConfigTable, TheDocumentsKeyTableIsTheTable) {
    std::ifstream f(std::string(FSMC_SOURCE_DIR) + "/docs/sil.md");
    ASSERT_TRUE(f) << "docs/sil.md";
    std::stringstream ss;
    ss << f.rdbuf();
    const std::string doc = ss.str();
    const auto a = doc.find("| key | type | unit | range | meaning |");
    const auto b = doc.find("<!-- /config-keys -->");
    ASSERT_NE(a, std::string::npos);
    ASSERT_NE(b, std::string::npos);
    EXPECT_EQ(doc.substr(a, b - a), configKeyTableMarkdown())
        << "docs/sil.md's key table differs from the code's: paste `fsmc-sil --print-keys` into it";
}

TEST(ConfigTable, EveryKeyOfTheJsonIsAFieldAndEveryFieldIsInTheJson) {
    const json j = toJson(defaultConfig());
    std::set<std::string> fromJsonKeys;
    auto walk = [&](auto&& self, const json& o, const std::string& prefix) -> void {
        for (const auto& [k, v] : o.items()) {
            const std::string key = prefix + k;
            if (findConfigField(key) != nullptr) {
                fromJsonKeys.insert(key);
            } else {
                ASSERT_TRUE(v.is_object()) << key << " is neither a field nor an object of fields";
                self(self, v, key + ".");
            }
        }
    };
    walk(walk, j, "");
    std::set<std::string> fields;
    for (const ConfigField& f : configFields()) {
        EXPECT_TRUE(fields.insert(std::string(f.key)).second) << f.key << " twice";
        EXPECT_FALSE(f.meaning.empty()) << f.key;
    }
    EXPECT_EQ(fromJsonKeys, fields);
    // The flight controller's live parameters are keys, each once (node::kParamSchema).
    std::size_t live = 0;
    for (const ConfigField& f : configFields()) {
        if (f.live == nullptr) continue;
        ++live;
        EXPECT_EQ(f.key, f.live->key);
        EXPECT_EQ(f.unit, f.live->unit) << f.key;
        EXPECT_EQ(findConfigField(f.key), &f);
    }
    EXPECT_EQ(live, node::kParamSchema.size());
}

// Bus parameter i is element E of its key: a value written through the bus table is that
// element of config.json, and read back from config.json, the bus reads it (every parameter, by
// its index).
TEST(ConfigTable, EachBusParameterIsItsKeysElement) {
    const SilConfig d = defaultConfig();
    const json defaults = toJson(d);
    for (std::size_t i = 0; i < node::kParams.size(); ++i) {
        const node::ParamInfo& p = node::kParams[i];
        const node::ParamSlot at = node::paramSlot(i);
        const node::ParamSpec& spec = node::kParamSchema[at.spec];
        ASSERT_LT(at.element, spec.count()) << p.name;
        EXPECT_EQ(p.name, spec.names[at.element]);
        EXPECT_EQ(node::findParam(p.name), i) << p.name;
        // A value the whole configuration accepts, other than the default.
        SilConfig c = d;
        double v = 0.0;
        for (const double x : {p.get(d.fc) + 1.0, p.get(d.fc) * 0.5, p.get(d.fc) - 1.0}) {
            c = d;
            p.set(c.fc, x);
            v = x;
            if (x != p.get(d.fc) && p.get(c.fc) == x && errorOf(toJson(c)).empty()) break;
        }
        ASSERT_EQ(errorOf(toJson(c)), "") << p.name << " = " << v;
        const json out = toJson(c);
        const json value = spec.count() > 1 ? atKey(out, spec.key)[at.element] : atKey(out, spec.key);
        const json before = spec.count() > 1 ? atKey(defaults, spec.key)[at.element] : atKey(defaults, spec.key);
        if (value.is_string()) {  // a choice: the bus carries the enumeration's value
            EXPECT_EQ(value, choiceNames(spec.key)[static_cast<std::size_t>(v)]) << p.name;
        } else {
            EXPECT_EQ(value.get<double>(), v) << p.name;
        }
        EXPECT_NE(value, before) << p.name;
        for (const ConfigField& g : configFields()) {
            if (g.key == spec.key) continue;
            EXPECT_EQ(atKey(out, g.key), atKey(defaults, g.key)) << p.name << " moved " << g.key;
        }
        EXPECT_EQ(p.get(fromJson(out, d).fc), v) << p.name;  // and back
    }
}

/// A valid value for each field that differs from the default (so a field that is not read or
/// not written would show).
json otherValue(const ConfigField& f) {
    return std::visit(
        [&](const auto& r) -> json {
            using R = std::decay_t<decltype(r)>;
            if constexpr (std::is_same_v<R, field::Choice>) return std::string(r.names[1]);
            if constexpr (std::is_same_v<R, field::Integer>) {
                if (f.key == "dronecan.interfaces") return 2;
                if (f.key == "faults.bus_kill.interface") return 1;
                if (f.key == "dronecan.type_id.attitude_target") return 20123;  // a vendor ID
                return 7;
            }
            if constexpr (std::is_same_v<R, field::Unsigned64>) return 18446744073709551615ull;
            if constexpr (std::is_same_v<R, field::Boolean>) return !valueAt(r.at, defaultConfig());
            if constexpr (std::is_same_v<R, field::MessageTable>) return json{{"MOMENT_CMD", 0.25}};
            if constexpr (std::is_same_v<R, field::MessageTicks>) return json{{"RATES", 2}};
            if constexpr (std::is_same_v<R, field::Window>) return json::array({0.5, 1.5});
            if constexpr (std::is_same_v<R, field::WindowList>) return json::parse("[[0.5, 1.5], [2, 2.25]]");
            if constexpr (std::is_same_v<R, field::TargetList>) return json::parse("[[1, 0.1, -0.2, 0.3], [2.5, 0, 0, -3]]");
            if constexpr (std::is_same_v<R, field::NodeIdList>) return json::array({30, 127});
            if constexpr (std::is_same_v<R, field::Array9>) return json::parse("[7, 5, 3, 1.5, 0, -1.5, -3, -5, -7]");
            if constexpr (std::is_same_v<R, field::OptionalNumber>) return -3.5;
            if constexpr (std::is_same_v<R, field::Array3>) {
                if (f.key == "target") return json::array({0.1, -0.2, 0.3});
                if (f.key == "initial_attitude") return json::array({0.1, 0.2, 0.3});
                if (f.key == "moment_limit") return json::array({0.5, 1.0, 1.5});
                return json::array({0.01, 0.02, 0.03});
            }
            if constexpr (std::is_same_v<R, field::Number>) {
                if (f.key == "plant_jxz") return 0.001;
                if (f.key == "dt") return 0.002;
                if (f.key == "duration") return 3.0;
                if (f.key == "telemetry_hz") return 50.0;
                if (f.key == "pitch_limit") return 1.3;
                if (f.key == "sdot_filter_tau") return 0.05;
                if (f.key == "mixer.c_q") return 1.0e-7;       // k_yaw = c_Q / c_T within (0, 1] m
                if (f.key == "mixer.max_thrust") return 6.0;  // hover m g within 4 f_max
                return 0.125;
            }
        },
        f.ref);
}

/// The redundant transport's keys act with DroneCAN only (and the bus kill on two buses): the
/// patch of such a key gets that context, the keys it changes.
bool needsRedundantDronecan(std::string_view key) {
    return key == "dronecan.interfaces" || key.rfind("faults.bus_kill.", 0) == 0;
}
/// The node silence acts on DroneCAN's simulated nodes only.
bool needsDronecan(std::string_view key) {
    return needsRedundantDronecan(key) || key.rfind("faults.node_silence.", 0) == 0;
}
void addRedundantContext(std::string_view key, json& patch) {
    if (needsDronecan(key)) patch["protocol"] = "dronecan";
    if (!needsRedundantDronecan(key)) return;
    patch["protocol"] = "dronecan";
    if (key != "dronecan.interfaces") patch["dronecan"]["interfaces"] = 2;
}

TEST(ConfigTable, EveryFieldIsReadWrittenAndKeptWhereItBelongs) {
    const json defaults = toJson(defaultConfig());
    for (const ConfigField& f : configFields()) {
        json patch = patchOf(f.key, otherValue(f));
        if (f.key.rfind("faults.", 0) == 0) patch["transport"] = "can";
        addRedundantContext(f.key, patch);
        SilConfig c;
        ASSERT_NO_THROW(c = fromJson(patch)) << f.key << ": " << patch.dump();
        const json out = toJson(c);
        EXPECT_EQ(atKey(out, f.key), otherValue(f)) << f.key;
        EXPECT_NE(atKey(out, f.key), atKey(defaults, f.key)) << f.key << ": the test value must differ";
        // Only that key changed (and the transport the faults need, and the keys the protocol's
        // profile gives a default: DroneCAN's transport, dt and substeps).
        std::set<std::string_view> alsoChanged{"transport"};
        if (f.key == "protocol" || needsDronecan(f.key)) {
            for (const ProfileDefault& d : DronecanProfile::kDefaults) alsoChanged.insert(d.key);
        }
        if (needsDronecan(f.key)) alsoChanged.insert("protocol");
        if (needsRedundantDronecan(f.key)) alsoChanged.insert({"protocol", "dronecan.interfaces"});
        for (const ConfigField& g : configFields()) {
            if (g.key == f.key || alsoChanged.count(g.key) != 0) continue;
            EXPECT_EQ(atKey(out, g.key), atKey(defaults, g.key)) << f.key << " changed " << g.key;
        }
        EXPECT_EQ(toJson(fromJson(out)), out) << f.key;
    }
}

TEST(ConfigTable, EachIntervalIsCheckedAtItsEndsWithTheKeyNamed) {
    int checked = 0;
    for (const ConfigField& f : configFields()) {
        const Interval& r = f.range;
        const bool scalar = std::holds_alternative<field::Number>(f.ref) ||
                            std::holds_alternative<field::OptionalNumber>(f.ref) ||
                            std::holds_alternative<field::Integer>(f.ref);
        const bool array = std::holds_alternative<field::Array3>(f.ref);
        if (!scalar && !array) continue;
        auto value = [&](double v) -> json {
            const json x = r.integer ? json(static_cast<std::int64_t>(v)) : json(v);
            return array ? json::array({x, x, x}) : x;
        };
        auto check = [&](double v, bool ok) {
            json patch = patchOf(f.key, value(v));
            if (f.key.rfind("faults.", 0) == 0) patch["transport"] = "can";
            if (f.key == "dt") patch["telemetry_hz"] = 0;  // at 10 Hz (dt 0.1) the 100 Hz default is too fast
            addRedundantContext(f.key, patch);
            const std::string e = errorOf(patch);
            if (ok) {
                EXPECT_EQ(e, "") << f.key << " = " << v;
            } else {
                EXPECT_NE(e.find("'" + std::string(f.key) + "'"), std::string::npos) << f.key << " = " << v << ": " << e;
            }
            ++checked;
        };
        const double step = r.integer ? 1.0 : 1e-9 * std::max(1.0, std::abs(r.hi));
        if (std::isfinite(r.lo)) {
            check(r.lo - (r.integer ? 1.0 : 1e-9 * std::max(1.0, std::abs(r.lo))), false);
            if (!r.loOpen) check(r.lo, true);
            if (r.loOpen) check(r.lo, false);
        }
        if (std::isfinite(r.hi)) {
            check(r.hi + step, false);
            if (!r.hiOpen) check(r.hi, true);
            if (r.hiOpen) check(r.hi, false);
        }
    }
    EXPECT_GE(checked, 50);
}

TEST(ConfigTable, ChoicesAreParsedOnceWithTheirNames) {
    EXPECT_EQ(parseControllerKind("smc"), control::ControllerKind::Smc);
    EXPECT_EQ(parseControllerKind("pid"), control::ControllerKind::Pid);
    EXPECT_EQ(parseNumeric("q16"), Numeric::Q16);
    EXPECT_EQ(nameOf(Transport::Can), "can");
    EXPECT_EQ(nameOf(control::Conjunction::Min), "min");
    EXPECT_EQ(nameOf(control::Switching::Sign), "sign");
    try {
        (void)parseControllerKind("lqr");
        ADD_FAILURE();
    } catch (const std::invalid_argument& e) {
        EXPECT_STREQ(e.what(), "config: 'controller' must be \"fsmc\", \"smc\" or \"pid\", not \"lqr\"");
    }
    EXPECT_EQ(errorOf(json::parse(R"({"fuzzy": {"conjunction": 1}})")), "config: 'fuzzy.conjunction' must be a string");
    const auto names = choiceNames("transport");
    EXPECT_EQ(std::vector<std::string_view>(names.begin(), names.end()), (std::vector<std::string_view>{"hal", "can"}));
    EXPECT_THROW((void)choiceNames("dt"), std::logic_error);
}

TEST(ConfigTable, MessagesSayWhatIsWrong) {
    EXPECT_EQ(errorOf(json::parse(R"({"substeps": 0})")), "config: 'substeps' must be in 1 … 1000");
    EXPECT_EQ(errorOf(json::parse(R"({"dt": 1})")), "config: 'dt' must be in [1e-5, 0.1] s");
    EXPECT_EQ(errorOf(json::parse(R"({"inertia": [1, 0, 1]})")), "config: every element of 'inertia' must be > 0 kg·m²");
    EXPECT_EQ(errorOf(json::parse(R"({"noise_dbw": 61})")), "config: 'noise_dbw' must be in [-200, 60] dBW, or null for none");
    EXPECT_EQ(errorOf(json::parse(R"({"transport": "can", "faults": {"delay_ticks": {"RATES": 1001}}})")),
              "config: 'faults.delay_ticks.RATES' must be in 0 … 1000 ticks");
    EXPECT_EQ(errorOf(json::parse(R"({"transport": "can", "faults": {"loss": {"RATES": 2}}})")),
              "config: 'faults.loss.RATES' must be in [0, 1]");
    EXPECT_EQ(errorOf(json::parse(R"({"sensor_timeout_ticks": -1})")), "config: 'sensor_timeout_ticks' must be in 0 … 1000");
    EXPECT_EQ(errorOf(json::parse(R"({"faults": {"sensor_noise": {"rates_rad_s": 0.1}}})")),
              "config: fault injection needs transport \"can\" (--transport can: the faults act on CAN frames)");
    EXPECT_EQ(errorOf(json::parse(R"({"faults": {"bogus": 1}})")), "config: unknown key 'bogus' in 'faults'");
    EXPECT_EQ(errorOf(json::parse(R"({"telemetry_hz": 1001})")), "config: 'telemetry_hz' must be in [0, 1/dt] Hz");
}

TEST(ConfigTable, AnObjectGivenAsNullTakesItsDefaults) {
    SilConfig base = defaultConfig();
    base.transport = Transport::Can;
    base.faults.sensorNoise.attitudeRad = 0.01;
    base.faults.sensorNoise.window = TimeWindow{1.0, 2.0};
    const SilConfig c = fromJson(json::parse(R"({"faults": {"sensor_noise": null}})"), base);
    EXPECT_EQ(c.faults.sensorNoise.attitudeRad, 0.0);
    EXPECT_FALSE(c.faults.sensorNoise.window.has_value());
    const SilConfig f = fromJson(json::parse(R"({"fuzzy": null})"),
                                 fromJson(json::parse(R"({"fuzzy": {"s_gain": [1, 2, 3], "conjunction": "min"}})")));
    EXPECT_EQ(f.controller().fuzzy, control::FuzzyConfig{});
}

TEST(NumberParse, OneParserWithAgreedEdges) {
    double v = 0;
    EXPECT_EQ(parseNumber("+1.5e2", v), NumberStatus::Ok);
    EXPECT_EQ(v, 150.0);
    EXPECT_EQ(parseNumber("-.5", v), NumberStatus::Ok);
    EXPECT_EQ(v, -0.5);
    for (const char* bad : {"", " 1", "1 ", "0x10", "++1", "+-1", "1rad", "1,", "e5", "+"}) {
        EXPECT_EQ(parseNumber(bad, v), NumberStatus::NotANumber) << bad;
    }
    EXPECT_EQ(parseNumber("1e400", v), NumberStatus::OutOfRange);
    EXPECT_EQ(parseNumber("-1e400", v), NumberStatus::OutOfRange);
    EXPECT_EQ(parseNumber("1e-400", v), NumberStatus::Ok);
    EXPECT_EQ(v, 0.0);
    EXPECT_EQ(parseNumber("4e-320", v), NumberStatus::Ok);  // a subnormal, as strtod reads it
    EXPECT_EQ(v, 4e-320);
    EXPECT_EQ(parseNumber("nan", v), NumberStatus::Ok);
    EXPECT_TRUE(std::isnan(v));
    EXPECT_EQ(parseNumber("-Infinity", v), NumberStatus::Ok);
    EXPECT_EQ(v, -std::numeric_limits<double>::infinity());
    EXPECT_FALSE(parseFiniteNumber("inf").has_value());
    EXPECT_EQ(parseFiniteNumber("0.05"), 0.05);
    EXPECT_EQ(parseInteger("+42"), 42);
    EXPECT_EQ(parseInteger("-9223372036854775808"), std::numeric_limits<std::int64_t>::min());
    EXPECT_FALSE(parseInteger("9223372036854775808").has_value());
    EXPECT_FALSE(parseInteger("1.0").has_value());
    EXPECT_FALSE(parseInteger("").has_value());
}

// The integer options' reader (parseCommandLine): sign and magnitude, decimal only, all of uint64.
TEST(NumberParse, WholeNumbers) {
    const auto whole = [](const char* text) {
        WholeNumber w{true, 12345};
        const NumberStatus st = parseWhole(text, w);
        return std::make_tuple(st, w.negative, w.magnitude);
    };
    EXPECT_EQ(whole("18446744073709551615"), std::make_tuple(NumberStatus::Ok, false, 18446744073709551615ull));
    EXPECT_EQ(whole("-18446744073709551615"), std::make_tuple(NumberStatus::Ok, true, 18446744073709551615ull));
    EXPECT_EQ(whole("-1"), std::make_tuple(NumberStatus::Ok, true, 1ull));
    EXPECT_EQ(whole("010"), std::make_tuple(NumberStatus::Ok, false, 10ull));  // not octal
    EXPECT_EQ(whole("+7"), std::make_tuple(NumberStatus::Ok, false, 7ull));
    EXPECT_EQ(whole("-0"), std::make_tuple(NumberStatus::Ok, false, 0ull));    // zero is not negative
    EXPECT_EQ(std::get<0>(whole("18446744073709551616")), NumberStatus::OutOfRange);
    EXPECT_EQ(std::get<0>(whole("-99999999999999999999")), NumberStatus::OutOfRange);
    for (const char* bad : {"", "-", "+", " 1", "1 ", "0x10", "1.0", "1e3", "--1", "+-1", "-+1", "++1", "1_000"}) {
        EXPECT_EQ(std::get<0>(whole(bad)), NumberStatus::NotANumber) << bad;
    }
    WholeNumber untouched{true, 99};
    EXPECT_EQ(parseWhole("x", untouched), NumberStatus::NotANumber);
    EXPECT_TRUE(untouched.negative);
    EXPECT_EQ(untouched.magnitude, 99u);
}

}  // namespace
