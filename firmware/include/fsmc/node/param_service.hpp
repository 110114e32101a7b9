// The flight controller's parameters as every way in serves them: DroneCAN's param.GetSet and
// param.ExecuteOpcode (dronecan_fc_node.hpp) and a ground station's MAVLink PARAM_* and
// PREFLIGHT_STORAGE (gcs_endpoint.hpp) read and write the node's one configuration through one
// ParamService, with one check.
//
// A write (write(), writeReal(), writeInteger()) is checked in this order: the parameter exists;
// its type (a whole number for an integer parameter); its range (fc_params.hpp: before the set,
// since an integer parameter's setter converts to its field's type, undefined for a value that
// type cannot hold); the value set and read back equal (a value its field cannot hold exactly is
// refused); ParamHooks::accept on the whole configuration (the host: config.json's validation,
// cross rules included; the board: the table's ranges and cross rules, RangeCheckHooks). Then the
// node applies it at once (its apply step: the law retuned keeping its state, the loop's limits,
// the sensor timeout, the estimator reconfigured keeping its estimate, the mixer): a write happens
// between two ticks (a protocol's poll), so the next tick flies it. A refused write leaves the
// configuration, and so the law, as it was.
//
// The service is one type for every node and law (the table is the node's kServedParams<Kind>),
// so the node concept can name it; it calls the node's apply step through a function pointer and
// the node as context (no virtual call; never from the tick). The hooks are the platform's
// (virtual: a write, a save, an erase, never in the tick).
//
// Firmware code: no heap, no exceptions.
#pragma once

#include "fsmc/node/fc_config.hpp"
#include "fsmc/node/fc_params.hpp"

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string_view>

namespace fsmc::dronecan {
class DnaStorage;
}  // namespace fsmc::dronecan

namespace fsmc::node {

/// What the node's parameter services ask of the platform.
class ParamHooks {
public:
    virtual ~ParamHooks() = default;
    /// May `candidate` (the configuration with one parameter written) be flown?
    virtual bool accept(const FcConfig& candidate) noexcept = 0;
    /// Save (param.ExecuteOpcode SAVE, MAVLink PREFLIGHT_STORAGE write): store `c` where the next
    /// start reads it; false: not stored.
    virtual bool save(const FcConfig& c) noexcept = 0;
    /// Erase (param.ExecuteOpcode ERASE, PREFLIGHT_STORAGE reset): forget what save stored (the
    /// next start uses the defaults).
    virtual bool erase() noexcept = 0;
    /// The configuration a start reads when nothing is stored: what an erase then a restart return
    /// to, and a parameter's default value. `built`: the configuration the node was built with (the
    /// board's compiled-in one: its own defaults). The host's start reads config.json and then the
    /// saved parameters: its defaults are config.json's without them.
    [[nodiscard]] virtual FcConfig defaults(const FcConfig& built) const noexcept { return built; }
    /// Where DroneCAN's node ID allocator keeps its table (dronecan::DnaStorage): kept where the
    /// parameters are (the host: a file beside the saved parameters); nullptr: in the node's RAM,
    /// lost at a reset and rebuilt from the nodes' requests (the board). The fsmc node has none.
    [[nodiscard]] virtual dronecan::DnaStorage* nodeTable() noexcept { return nullptr; }

protected:
    ParamHooks() = default;
    ParamHooks(const ParamHooks&) = default;
    ParamHooks& operator=(const ParamHooks&) = default;
};

/// The board's hooks: a write must keep every parameter of the law's table in its range (and the
/// mixer's and the estimator's cross rules); the board has no parameter storage, so save and erase
/// answer "not done" (false) and a reset returns to the compiled-in configuration
/// (firmware/board/board_config.hpp).
template <control::ControllerKind Kind>
class RangeCheckHooks final : public ParamHooks {
public:
    bool accept(const FcConfig& c) noexcept override { return paramsInRange(c, kServedParams<Kind>); }
    bool save(const FcConfig& /*c*/) noexcept override { return false; }
    bool erase() noexcept override { return false; }
};

/// A write's verdict.
enum class ParamWrite : std::uint8_t {
    Ok,            ///< applied: the next tick flies it
    UnknownParam,  ///< no parameter of that index
    WrongType,     ///< a real value for an integer parameter (writeReal), or one with a fraction
    OutOfRange,    ///< outside the parameter's range (NaN and Inf always), or not exactly settable
    Refused,       ///< ParamHooks::accept refused the configuration it would make
};

/// The service's counters: every way in together (a protocol counts its own requests too).
struct ParamCounters {
    std::uint64_t reads = 0;    ///< read() calls: a protocol's read requests
    std::uint64_t writes = 0;   ///< writes applied
    std::uint64_t refused = 0;  ///< writes refused: wrong type, out of range, refused by the hooks
    std::uint64_t unknown = 0;  ///< reads and writes of an index past count()
    std::uint64_t saves = 0;    ///< save() calls that stored
    std::uint64_t erases = 0;   ///< erase() calls that erased
};

class ParamService {
public:
    /// The node's apply step: fly `c` from the next tick (the node keeps `c` as its
    /// configuration, the one `current` refers to).
    using ApplyFn = void (*)(void* node, const FcConfig& c) noexcept;

    /// `table`: the parameters served (kServedParams<Kind>, static storage). `current`: the
    /// node's configuration (read here, changed by `apply` only). `defaults`: the configuration a
    /// start reads without saved parameters (ParamHooks::defaults of the built one). `start`: what
    /// the node's restart returns to (updated by save and erase), nullptr when the node has no
    /// restart. `apply` with `node`: the node's apply step.
    template <std::size_t N>
    ParamService(const std::array<ParamInfo, N>& table, FcConfig& current, const FcConfig& defaults,
                 FcConfig* start, ParamHooks& hooks, ApplyFn apply, void* node) noexcept
        : table_(table.data()), count_(N), cfg_(&current), defaults_(&defaults), start_(start),
          hooks_(&hooks), apply_(apply), node_(node) {}

    ParamService(const ParamService&) = delete;
    ParamService& operator=(const ParamService&) = delete;

    /// The number of parameters served; their indices are 0 .. count() - 1, the table's order.
    [[nodiscard]] std::size_t count() const noexcept { return count_; }
    /// Parameter `i` (< count()): its name, type, range.
    [[nodiscard]] const ParamInfo& info(std::size_t i) const noexcept { return table_[i]; }
    /// The index of the parameter of bus name `busName` ("fsmc.lambda_x"), or nullopt.
    [[nodiscard]] std::optional<std::size_t> find(std::string_view busName) const noexcept {
        for (std::size_t i = 0; i < count_; ++i) {
            if (table_[i].name == busName) return i;
        }
        return std::nullopt;
    }
    /// Parameter `i`'s value now (< count()), in its unit; not counted (a view's read).
    [[nodiscard]] double value(std::size_t i) const noexcept { return table_[i].get(*cfg_); }
    /// A protocol's read request of parameter `i`: its value, counted in reads (nullopt and
    /// counted unknown past count()).
    std::optional<double> read(std::size_t i) noexcept {
        if (i >= count_) {
            ++counters_.unknown;
            return std::nullopt;
        }
        ++counters_.reads;
        return value(i);
    }
    /// Parameter `i`'s default: its value in the configuration a start reads without saved
    /// parameters (ParamHooks::defaults).
    [[nodiscard]] double defaultValue(std::size_t i) const noexcept { return table_[i].get(*defaults_); }

    /// Write `v` to parameter `i`, checked (the order above); applied at once when Ok.
    ParamWrite write(std::size_t i, double v) noexcept {
        if (i >= count_) {
            ++counters_.unknown;
            return ParamWrite::UnknownParam;
        }
        const ParamInfo& p = table_[i];
        ParamWrite verdict = ParamWrite::Ok;
        FcConfig candidate = *cfg_;
        if (p.type == ParamType::Integer && std::isfinite(v) && std::trunc(v) != v) {
            verdict = ParamWrite::WrongType;
        } else if (!p.range.contains(v)) {
            verdict = ParamWrite::OutOfRange;
        } else {
            p.set(candidate, v);
            if (p.get(candidate) != v) {
                verdict = ParamWrite::OutOfRange;
            } else if (!hooks_->accept(candidate)) {
                verdict = ParamWrite::Refused;
            }
        }
        if (verdict != ParamWrite::Ok) {
            ++counters_.refused;
            return verdict;
        }
        apply_(node_, candidate);
        ++counters_.writes;
        return ParamWrite::Ok;
    }

    /// A float32 written (DroneCAN's real_value, MAVLink's param_value of a REAL32): WrongType for
    /// an integer parameter; a value equal to the parameter's double read as float32 is the
    /// double itself (a tool that reads a value and writes it back unchanged changes nothing),
    /// any other is the float's exact double.
    ParamWrite writeReal(std::size_t i, float v) noexcept {
        if (i >= count_) {
            ++counters_.unknown;
            return ParamWrite::UnknownParam;
        }
        if (table_[i].type == ParamType::Integer) {
            ++counters_.refused;
            return ParamWrite::WrongType;
        }
        const double current = value(i);
        return write(i, static_cast<float>(current) == v ? current : static_cast<double>(v));
    }

    /// An integer written (DroneCAN's integer_value, MAVLink's INT32): to any parameter, as its
    /// double (a real parameter takes a whole number too).
    ParamWrite writeInteger(std::size_t i, std::int64_t v) noexcept { return write(i, static_cast<double>(v)); }

    /// Store the configuration now where the next start reads it (ParamHooks::save; the board:
    /// false, it has no storage). Stored: a restart of the node returns to it.
    bool save() noexcept {
        const bool ok = hooks_->save(*cfg_);
        if (ok) {
            ++counters_.saves;
            if (start_ != nullptr) *start_ = *cfg_;
        }
        return ok;
    }
    /// Forget what save stored (ParamHooks::erase; the board: false). Erased: a restart of the
    /// node returns to the defaults. The configuration flown now is not changed.
    bool erase() noexcept {
        const bool ok = hooks_->erase();
        if (ok) {
            ++counters_.erases;
            if (start_ != nullptr) *start_ = *defaults_;
        }
        return ok;
    }

    /// The configuration flown now, and the defaults (defaultValue's).
    [[nodiscard]] const FcConfig& config() const noexcept { return *cfg_; }
    [[nodiscard]] const FcConfig& defaults() const noexcept { return *defaults_; }
    [[nodiscard]] const ParamCounters& counters() const noexcept { return counters_; }
    /// Writes applied so far (every way in).
    [[nodiscard]] std::uint64_t writes() const noexcept { return counters_.writes; }

private:
    const ParamInfo* table_;
    std::size_t count_;
    FcConfig* cfg_;
    const FcConfig* defaults_;
    FcConfig* start_;
    ParamHooks* hooks_;
    ApplyFn apply_;
    void* node_;
    ParamCounters counters_{};
};

}  // namespace fsmc::node
