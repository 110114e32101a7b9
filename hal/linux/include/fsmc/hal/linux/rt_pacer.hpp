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
    /// Period [ns]; the first deadline is one period after start(). `spinNs`: sleep only until
    /// this long before each deadline, then busy-wait on the clock to it (a wake-up from a busy
    /// CPU is faster than from an idle one, most of all in a virtual machine); 0: sleep to it.
    explicit RtPacer(std::uint64_t periodNs, std::uint64_t spinNs = 0);
    void start();
    /// Sleep until the next absolute deadline; records how late the wake-up was. A deadline that
    /// has already passed by more than a period is counted as a miss and skipped (no catch-up burst).
    /// Returns true when this wake-up was a whole period or more late (the tick starts late).
    bool waitNext();
    [[nodiscard]] JitterStats stats() const;
    /// True when the next deadline has already passed (the work of this period overran it).
    [[nodiscard]] bool behind() const noexcept { return nowNs() > nextNs_; }
    [[nodiscard]] std::uint64_t periodNs() const noexcept { return periodNs_; }
    /// The deadline waitNext() sleeps until next [ns, monotonic].
    [[nodiscard]] std::uint64_t nextDeadlineNs() const noexcept { return nextNs_; }
    /// Monotonic clock now [ns].
    [[nodiscard]] static std::uint64_t nowNs() noexcept;

    /// Sleep until `ns` (monotonic) less `spinNs`, then spin to `ns`.
    static void sleepUntil(std::uint64_t ns, std::uint64_t spinNs) noexcept;

private:
    std::uint64_t periodNs_;
    std::uint64_t spinNs_;
    std::uint64_t nextNs_ = 0;
    std::uint64_t skipped_ = 0;
    std::vector<double> latenessUs_;
};

/// Phase-locked ticking: a tick follows the sensor sample's arrival, bounded by a deadline of one
/// period plus a margin after the previous tick. A tick the deadline forces (no sample in time) is
/// a deadline miss; it still runs, so the loop's sensor-timeout fail-safe acts. Before the first
/// sample the ticks are forced at the period and not counted (the sensor has not started). Pure:
/// the caller passes the time; the statistics are of |tick interval - period| [µs].
class ArrivalPacer {
public:
    ArrivalPacer(std::uint64_t periodNs, std::uint64_t marginNs);
    /// Restart the accounting at `nowNs` (the first deadline is a period plus the margin later).
    void start(std::uint64_t nowNs);
    /// Wait for a sample at most until here [ns].
    [[nodiscard]] std::uint64_t deadlineNs() const noexcept;
    /// A tick at `nowNs`: on a sample's arrival (true) or forced by the deadline (false).
    void noteTick(std::uint64_t nowNs, bool onArrival);
    /// periods: intervals measured; p50/p99/max of |interval - period|; deadlineMisses: ticks the
    /// deadline forced after the first sample.
    [[nodiscard]] JitterStats stats() const;
    [[nodiscard]] std::uint64_t forcedTicks() const noexcept { return misses_; }
    [[nodiscard]] bool sawSample() const noexcept { return sawSample_; }

private:
    std::uint64_t periodNs_, marginNs_;
    std::uint64_t lastTickNs_ = 0;
    bool sawSample_ = false;
    std::uint64_t misses_ = 0;
    std::vector<double> deviationUs_;
};

}  // namespace fsmc::hal::linux_can
