// The field table of SilConfig: one entry per config.json key, saying where the value lives, its
// JSON type, its unit, its range and what it means. Everything that handles parameters by name
// goes through it: reading and writing config.json (config_json.hpp), the allowed keys, the range
// checks of validate(), the command-line choices, fsmc-tune's keys, and the key table of
// docs/sil.md (a test holds the document to configKeyTableMarkdown()). The keys the flight
// controller serves live are built from its parameter schema (node::kParamSchema, fc_params.hpp),
// which gives them their key, range, unit and member; the table adds their meaning (and
// docs/dronecan.md's parameter table, liveParamTableMarkdown()). Adding a key is one entry in
// kFields (sim_host/core/src/sil_config.cpp) and its member in the struct that owns it; a live one
// is its entry in the schema and one FSMC_LIVE line in kFields.
#pragma once

#include "fsmc/node/fc_params.hpp"
#include "fsmc/sim/sil_config.hpp"

#include <array>
#include <cstdint>
#include <limits>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

namespace fsmc::sim {

/// The interval a number must lie in; an infinite end is unbounded. Every value must also be
/// finite (NaN and infinities are never in range).
struct Interval {
    double lo = -std::numeric_limits<double>::infinity();
    double hi = std::numeric_limits<double>::infinity();
    bool loOpen = false;
    bool hiOpen = false;
    bool integer = false;  ///< whole numbers: written "lo … hi"

    [[nodiscard]] bool contains(double v) const noexcept;
    /// As docs/sil.md writes it: "[1e-5, 0.1]", "(0, 3600]", "> 0", "≥ 0", "1 … 1000", "any".
    [[nodiscard]] std::string text() const;
    /// As an error message continues "must be ...": "in [1e-5, 0.1]", "> 0", "in 1 … 1000".
    [[nodiscard]] std::string requirement() const;
};

/// Where a field's value lives in a SilConfig.
template <class V>
using Member = V& (*)(SilConfig&);

/// The member `m` of `c`, to read (the accessors only locate a member, they never change it).
template <class V>
[[nodiscard]] const V& valueAt(Member<V> m, const SilConfig& c) {
    return m(const_cast<SilConfig&>(c));
}

/// What a field holds (its C++ and JSON type).
namespace field {
struct Number { Member<double> at; };                        ///< number
struct OptionalNumber { Member<std::optional<double>> at; };  ///< number or null (off)
struct Integer {                                              ///< integer
    std::int64_t (*get)(const SilConfig&);
    void (*set)(SilConfig&, std::int64_t);
};
struct Unsigned64 { Member<std::uint64_t> at; };              ///< integer 0 ... 2^64-1
struct Boolean { Member<bool> at; };                          ///< true or false
struct Array3 { Member<Triple> at; };                         ///< [3] numbers
struct Array9 { Member<std::array<double, 9>> at; };          ///< [9] numbers
struct Choice {                                               ///< one of a few names (an enum)
    int (*get)(const SilConfig&);
    void (*set)(SilConfig&, int);
    std::span<const std::string_view> names;                  ///< indexed by the enum's value
};
struct MessageTable { Member<std::map<std::string, double>> at; };  ///< {message: number}
struct MessageTicks { Member<std::map<std::string, int>> at; };     ///< {message: integer}
struct Window { Member<std::optional<TimeWindow>> at; };            ///< [t0, t1] or null
struct WindowList { Member<std::vector<TimeWindow>> at; };          ///< [[t0, t1], ...]
struct TargetList { Member<std::vector<TimedTarget>> at; };         ///< [[t, phi, theta, psi], ...]
/// [node IDs]: 1 to N of them, each in the field's range, none twice; 0 marks an unused slot.
struct NodeIdList { Member<std::array<std::uint8_t, node::kMaxCommandSources>> at; };
}  // namespace field

using FieldRef = std::variant<field::Number, field::OptionalNumber, field::Integer, field::Unsigned64, field::Boolean,
                              field::Array3, field::Array9, field::Choice, field::MessageTable,
                              field::MessageTicks, field::Window, field::WindowList, field::TargetList,
                              field::NodeIdList>;

struct ConfigField {
    std::string_view key;   ///< config.json path, '.' between levels: "fuzzy.s_gain"
    FieldRef ref;
    Interval range{};       ///< of the value, of each element, or of each table entry
    std::string_view unit;  ///< "s", "kg·m²", ... ("" for none)
    std::string_view meaning;
    /// The range column of docs/sil.md when other keys limit the value too ("[0, 1/dt]"); empty:
    /// range.text() (choices: their names; windows: "0 ≤ t0 < t1").
    std::string_view rangeNote = {};
    /// The flight controller's parameter this key is, served live over the bus (its key, range,
    /// unit and member come from there); null: a key of config.json only.
    const node::ParamSpec* live = nullptr;
    /// Its place in node::kParamSchema (kNotLive: none), for the compile-time check that each
    /// parameter is one key (GCC's UBSan makes a comparison of these pointers non-constant).
    static constexpr std::size_t kNotLive = static_cast<std::size_t>(-1);
    std::size_t liveIndex = kNotLive;

    /// fsmc-tune may tune it (the schema says so; only live parameters are tunable).
    [[nodiscard]] constexpr bool tunable() const noexcept { return live != nullptr && live->tune == node::Tune::Yes; }
};

/// Every field, in the order of docs/sil.md.
[[nodiscard]] std::span<const ConfigField> configFields() noexcept;
/// The field with that key, or nullptr.
[[nodiscard]] const ConfigField* findConfigField(std::string_view key) noexcept;

/// Names of the choice field `key` ("controller" -> fsmc, smc); throws std::logic_error for a key
/// that is not a choice.
[[nodiscard]] std::span<const std::string_view> choiceNames(std::string_view key);

/// The index (the enumeration's value) of `text` among the names of the choice field `f`; throws
/// std::invalid_argument ("config: 'controller' must be "fsmc" or "smc", not "pid"").
[[nodiscard]] int choiceIndex(const ConfigField& f, std::string_view text);

// The enumerations' names (the same spans the table's choices use).
[[nodiscard]] std::string_view nameOf(control::ControllerKind v) noexcept;
[[nodiscard]] std::string_view nameOf(Numeric v) noexcept;
[[nodiscard]] std::string_view nameOf(Transport v) noexcept;
[[nodiscard]] std::string_view nameOf(Protocol v) noexcept;
[[nodiscard]] std::string_view nameOf(control::Switching v) noexcept;
[[nodiscard]] std::string_view nameOf(control::Conjunction v) noexcept;
/// The enumeration value named `text` (choiceIndex of its field).
[[nodiscard]] control::ControllerKind parseControllerKind(std::string_view text);
[[nodiscard]] Numeric parseNumeric(std::string_view text);

/// The key table of docs/sil.md ("| key | type | unit | range | meaning |"), one row per field.
[[nodiscard]] std::string configKeyTableMarkdown();

/// The parameter table of docs/dronecan.md ("| index | name | config.json key | unit | range |
/// default |"), one row per bus parameter (node::kParams), in index order.
[[nodiscard]] std::string liveParamTableMarkdown();

}  // namespace fsmc::sim
