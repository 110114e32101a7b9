#include "fsmc/hal/linux/rt_pacer.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <ctime>

namespace fsmc::hal::linux_can {

JitterStats summariseLateness(std::vector<double> v, double periodUs) {
    JitterStats s;
    s.periods = v.size();
    if (v.empty()) return s;
    std::sort(v.begin(), v.end());
    auto pct = [&](double p) {
        const auto i = static_cast<std::size_t>(std::ceil(p * static_cast<double>(v.size()))) - 1;
        return v[std::min(i, v.size() - 1)];
    };
    s.p50Us = pct(0.50);
    s.p99Us = pct(0.99);
    s.maxUs = v.back();
    s.deadlineMisses = static_cast<std::uint64_t>(v.end() - std::lower_bound(v.begin(), v.end(), periodUs));
    return s;
}

RtPacer::RtPacer(std::uint64_t periodNs, std::uint64_t spinNs) : periodNs_(periodNs), spinNs_(spinNs) {}

void RtPacer::sleepUntil(std::uint64_t ns, std::uint64_t spinNs) noexcept {
    const std::uint64_t wake = ns > spinNs ? ns - spinNs : 0;
    timespec ts{};
    ts.tv_sec = static_cast<time_t>(wake / 1'000'000'000ull);
    ts.tv_nsec = static_cast<long>(wake % 1'000'000'000ull);
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
    }
    while (spinNs > 0 && nowNs() < ns) {
    }
}

std::uint64_t RtPacer::nowNs() noexcept {
    timespec ts{};
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return static_cast<std::uint64_t>(ts.tv_sec) * 1'000'000'000ull + static_cast<std::uint64_t>(ts.tv_nsec);
}

void RtPacer::start() {
    nextNs_ = nowNs() + periodNs_;
    latenessUs_.clear();
    latenessUs_.reserve(1 << 16);
}

bool RtPacer::waitNext() {
    sleepUntil(nextNs_, spinNs_);
    const std::uint64_t now = nowNs();
    const std::uint64_t lateNs = now - nextNs_;
    latenessUs_.push_back(static_cast<double>(lateNs) / 1000.0);
    nextNs_ += periodNs_;
    // Far behind (the process was descheduled): resume from now instead of bursting to catch up.
    if (now > nextNs_ + periodNs_) {
        const std::uint64_t behind = (now - nextNs_) / periodNs_;
        skipped_ += behind;
        nextNs_ += behind * periodNs_;
    }
    return lateNs >= periodNs_;
}

JitterStats RtPacer::stats() const {
    JitterStats s = summariseLateness(latenessUs_, static_cast<double>(periodNs_) / 1000.0);
    s.deadlineMisses += skipped_;
    return s;
}

ArrivalPacer::ArrivalPacer(std::uint64_t periodNs, std::uint64_t marginNs) : periodNs_(periodNs), marginNs_(marginNs) {}

void ArrivalPacer::start(std::uint64_t nowNs) {
    lastTickNs_ = nowNs;
    sawSample_ = false;
    misses_ = 0;
    deviationUs_.clear();
    deviationUs_.reserve(1 << 16);
}

std::uint64_t ArrivalPacer::deadlineNs() const noexcept {
    // Before the first sample there is no phase to keep: tick at the period.
    return lastTickNs_ + periodNs_ + (sawSample_ ? marginNs_ : 0);
}

void ArrivalPacer::noteTick(std::uint64_t nowNs, bool onArrival) {
    if (sawSample_) {
        const double interval = static_cast<double>(nowNs - lastTickNs_);
        deviationUs_.push_back(std::fabs(interval - static_cast<double>(periodNs_)) / 1000.0);
        if (!onArrival) ++misses_;
    }
    if (onArrival) sawSample_ = true;
    lastTickNs_ = nowNs;
}

JitterStats ArrivalPacer::stats() const {
    JitterStats s = summariseLateness(deviationUs_, static_cast<double>(periodNs_) / 1000.0);
    s.deadlineMisses = misses_;
    return s;
}

}  // namespace fsmc::hal::linux_can
