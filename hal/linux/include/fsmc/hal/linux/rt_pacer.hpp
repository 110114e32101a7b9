// Real-time pacing of a host loop on absolute deadlines (clock_nanosleep, CLOCK_MONOTONIC) and the
// statistics of how late each wake-up was: period jitter p50/p99/max and deadline misses.
#pragma once

#include <cstdint>
#include <vector>

namespace fsmc::hal::linux_can {

struct JitterStats {
    std::uint64_t periods = 0;
    double p50Us = 0.0, p99Us = 0.0, maxUs = 0.0;  ///< wake-up lateness after the deadline [µs]
    std::uint64_t deadlineMisses = 0;              ///< wake-ups later than one whole period
};

/// Sorted-percentile summary of lateness samples [µs]; misses are samples >= periodUs.
[[nodiscard]] JitterStats summariseLateness(std::vector<double> latenessUs, double periodUs);

class RtPacer {
public:
    /// Period [ns]; the first deadline is one period after start().
    explicit RtPacer(std::uint64_t periodNs);
    void start();
    /// Sleep until the next absolute deadline; records how late the wake-up was. A deadline that
    /// has already passed by more than a period is counted as a miss and skipped (no catch-up burst).
    /// Returns true when this wake-up was a whole period or more late (the tick starts late).
    bool waitNext();
    [[nodiscard]] JitterStats stats() const;
    /// True when the next deadline has already passed (the work of this period overran it).
    [[nodiscard]] bool behind() const noexcept { return nowNs() > nextNs_; }
    [[nodiscard]] std::uint64_t periodNs() const noexcept { return periodNs_; }
    /// Monotonic clock now [ns].
    [[nodiscard]] static std::uint64_t nowNs() noexcept;

private:
    std::uint64_t periodNs_;
    std::uint64_t nextNs_ = 0;
    std::uint64_t skipped_ = 0;
    std::vector<double> latenessUs_;
};

}  // namespace fsmc::hal::linux_can
