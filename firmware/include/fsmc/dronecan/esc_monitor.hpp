// The ESCs' telemetry against the flight controller's commands: uavcan.equipment.esc.Status per
// esc_index (up to 8) and the esc.RawCommand values the FC sent (noteCommand).
//
// Faults, per motor (a bit per esc_index):
//   - silent: no esc.Status for `timeoutUs` (default 0.5 s: 10 status periods at 20 Hz), counted
//     from its last Status, or, before its first, from the first command the FC sent it;
//   - rpm: |rpm - expected| above `rpmTolerance` for at least `holdUs` (default 0.3 s: three times
//     the slowest motor time constant the SIL flies, 0.1 s, by which a step is 95 % done), judged
//     at each Status against the command in force then; expected = rpmAtFull * raw / 8191, the
//     linear map raw -> rpm the FC is configured with (RawCommand's full scale is 8191; negative
//     commands give negative rpm, reverse). rpmAtFull 0 turns the check off.
// The latest values per ESC (rpm, voltage, current, temperature, power rating %, error count, the
// Status's age) are kept for telemetry.
//
// Pure: no I/O, no clock (every call takes nowUs), float only (the M3 board has no FPU: a Status
// costs one multiplication, a subtraction and two comparisons; the division is the constructor's),
// no heap, noexcept. Every transfer
// handed to handle() is counted once: statusMessages + notTaken.
#pragma once

#include "fsmc/dronecan/node_io.hpp"
#include "fsmc/dronecan/transport.hpp"
#include "fsmc/dronecan/types.hpp"

#include <array>
#include <cstddef>
#include <cstdint>

namespace fsmc::dronecan {

inline constexpr std::size_t kMaxEscs = 8;
inline constexpr std::int32_t kRawCommandFull = 8191;  ///< esc.RawCommand's full scale (int14)

struct EscMonitorConfig {
    std::uint8_t escCount = 4;          ///< ESCs 0 .. escCount-1 are watched (at most 8)
    float rpmAtFull = 0.0f;             ///< rpm at RawCommand 8191 [rpm]; 0: no rpm check
    float rpmTolerance = 0.0f;          ///< |rpm - expected| allowed [rpm]; 0: 15 % of rpmAtFull
    std::uint64_t holdUs = 300'000;     ///< beyond the tolerance this long: a fault [µs]
    std::uint64_t timeoutUs = 500'000;  ///< no Status this long: silent [µs]
};

/// One ESC's latest telemetry and the command it was last sent.
struct EscRecord {
    bool reported = false;         ///< a Status came
    std::uint8_t sourceNode = 0;   ///< the node that sent the last one
    std::int32_t rpm = 0;
    float voltage = 0.0f;          ///< V
    float current = 0.0f;          ///< A
    float temperature = 0.0f;      ///< K
    std::uint8_t powerRatingPct = 0;
    std::uint32_t errorCount = 0;
    std::uint64_t lastStatusUs = 0;
    std::uint32_t statusCount = 0;
    bool commanded = false;
    std::int16_t raw = 0;          ///< the last command noted
    std::uint64_t firstCommandUs = 0;
    float expectedRpm = 0.0f;      ///< at the last Status
    bool deviating = false;        ///< the last Status was beyond the tolerance
    std::uint64_t deviatingSinceUs = 0;
    /// The last Status's age at `nowUs` (0 before the first).
    [[nodiscard]] constexpr std::uint64_t ageUs(std::uint64_t nowUs) const noexcept {
        return reported ? elapsedUs(nowUs, lastStatusUs) : 0;
    }
};

struct EscFaults {
    std::uint8_t silent = 0;  ///< bit i: ESC i stopped reporting
    std::uint8_t rpm = 0;     ///< bit i: ESC i does not follow its command
    [[nodiscard]] constexpr bool any() const noexcept { return (silent | rpm) != 0; }
};

struct EscMonitorCounters {
    // Transfers handed to handle(), each in one of these:
    std::uint64_t statusMessages = 0;  ///< esc.Status (decoded or not)
    std::uint64_t notTaken = 0;
    // Of the Status messages:
    std::uint64_t malformed = 0;
    std::uint64_t badIndex = 0;        ///< esc_index not watched (>= escCount)
    // Commands:
    std::uint64_t commands = 0;
    std::uint64_t badCommandIndex = 0;
};

class EscMonitor {
public:
    explicit EscMonitor(const EscMonitorConfig& cfg) noexcept : cfg_(cfg) {
        if (cfg_.escCount > kMaxEscs) cfg_.escCount = kMaxEscs;
        if (cfg_.rpmTolerance <= 0.0f) cfg_.rpmTolerance = 0.15f * cfg_.rpmAtFull;
        rpmPerRaw_ = cfg_.rpmAtFull / static_cast<float>(kRawCommandFull);  // the one division
    }

    /// Every received transfer; returns whether it was an esc.Status.
    bool handle(const RxTransfer& t, std::uint64_t nowUs) noexcept {
        if (!isMessage<EscStatus>(t)) {
            ++counters_.notTaken;
            return false;
        }
        ++counters_.statusMessages;
        EscStatus s{};
        if (decode(t.payload, s) != Error::None) {
            ++counters_.malformed;
            return true;
        }
        if (s.esc_index >= cfg_.escCount) {
            ++counters_.badIndex;
            return true;
        }
        EscRecord& e = escs_[s.esc_index];
        e.reported = true;
        e.sourceNode = t.source;
        e.rpm = s.rpm;
        e.voltage = s.voltage;
        e.current = s.current;
        e.temperature = s.temperature;
        e.powerRatingPct = s.power_rating_pct;
        e.errorCount = s.error_count;
        e.lastStatusUs = nowUs;
        ++e.statusCount;
        if (cfg_.rpmAtFull > 0.0f && e.commanded) {
            e.expectedRpm = rpmPerRaw_ * static_cast<float>(e.raw);
            const float d = static_cast<float>(e.rpm) - e.expectedRpm;
            const bool beyond = d > cfg_.rpmTolerance || d < -cfg_.rpmTolerance;
            if (beyond && !e.deviating) e.deviatingSinceUs = nowUs;
            e.deviating = beyond;
        }
        return true;
    }

    /// The RawCommand value the FC sent ESC `index` (-8192..8191) at `nowUs`.
    void noteCommand(std::uint8_t index, std::int16_t raw, std::uint64_t nowUs) noexcept {
        if (index >= cfg_.escCount) {
            ++counters_.badCommandIndex;
            return;
        }
        ++counters_.commands;
        EscRecord& e = escs_[index];
        if (!e.commanded) {
            e.commanded = true;
            e.firstCommandUs = nowUs;
        }
        e.raw = raw;
    }

    [[nodiscard]] EscFaults faults(std::uint64_t nowUs) const noexcept {
        EscFaults f{};
        for (std::uint8_t i = 0; i < cfg_.escCount; ++i) {
            const EscRecord& e = escs_[i];
            const auto bit = static_cast<std::uint8_t>(1u << i);
            const bool silent = e.reported ? elapsedUs(nowUs, e.lastStatusUs) > cfg_.timeoutUs
                                           : e.commanded && elapsedUs(nowUs, e.firstCommandUs) > cfg_.timeoutUs;
            if (silent) {
                f.silent |= bit;
            } else if (e.deviating && elapsedUs(nowUs, e.deviatingSinceUs) >= cfg_.holdUs) {
                f.rpm |= bit;
            }
        }
        return f;
    }

    /// ESC `index`'s record; an index not watched (>= escCount) gives an empty one (never reported).
    [[nodiscard]] const EscRecord& esc(std::size_t index) const noexcept {
        if (index >= cfg_.escCount) return kNoEsc;
        return escs_[index];
    }
    [[nodiscard]] std::uint8_t escCount() const noexcept { return cfg_.escCount; }
    [[nodiscard]] const EscMonitorConfig& config() const noexcept { return cfg_; }
    [[nodiscard]] const EscMonitorCounters& counters() const noexcept { return counters_; }

private:
    static constexpr EscRecord kNoEsc{};
    EscMonitorConfig cfg_;
    float rpmPerRaw_ = 0.0f;  ///< rpmAtFull / 8191
    std::array<EscRecord, kMaxEscs> escs_{};
    EscMonitorCounters counters_{};
};

}  // namespace fsmc::dronecan
