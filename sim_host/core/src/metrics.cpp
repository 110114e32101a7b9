#include "fsmc/sim/metrics.hpp"

#include <unsupported/Eigen/FFT>

#include <algorithm>
#include <cmath>
#include <complex>

namespace fsmc::sim {

namespace {

/// a - b for axis `axis`, wrapped into [-pi, pi) for bank and heading (as the law does).
double angleDifference(Eigen::Index axis, double a, double b) {
    const double e = a - b;
    if (axis == 1) return e;
    return e - 2.0 * M_PI * std::floor((e + M_PI) / (2.0 * M_PI));
}

/// angle - target for axis a.
double angleError(Eigen::Index a, const TrajectoryRow& r) { return angleDifference(a, r.euler(a), r.ref(a)); }

/// One axis of the segment rows[begin, end), which follows a reference `previous`.
SegmentAxisMetrics segmentAxis(const std::vector<TrajectoryRow>& rows, std::size_t begin, std::size_t end,
                               Eigen::Index a, double previous) {
    SegmentAxisMetrics m;
    m.target = rows[begin].ref(a);
    m.step = angleDifference(a, m.target, previous);
    m.band = std::max(0.02 * std::abs(m.step), 1e-3);
    std::optional<std::size_t> lastOutside;
    double beyond = 0.0;
    for (std::size_t k = begin; k < end; ++k) {
        const double err = angleError(a, rows[k]);
        if (!(std::abs(err) <= m.band)) lastOutside = k;
        m.peakError = std::max(m.peakError, std::abs(err));
        beyond = std::max(beyond, m.step > 0.0 ? err : -err);  // past the target, seen from where it started
    }
    if (!lastOutside) {
        m.settlingTime = 0.0;
    } else if (*lastOutside + 1 < end) {
        m.settlingTime = rows[*lastOutside + 1].t - rows[begin].t;
    }
    if (std::abs(m.step) > 1e-3) m.overshoot = beyond / std::abs(m.step);
    return m;
}

}  // namespace

double bandHalfWidth(double target) noexcept { return std::max(0.02 * std::abs(target), 1e-3); }

double powerShareAbove(const std::vector<double>& x, double dt, double hz) {
    const std::size_t n = x.size();
    if (n < 2) return 0.0;
    double mean = 0.0;
    for (double v : x) mean += v;
    mean /= static_cast<double>(n);
    // Zero-padded to a power of two: the FFT of any other length can fall back to O(n^2) for
    // large prime factors; the padding adds no power and samples the same spectrum more finely.
    std::size_t m = 1;
    while (m < n) m *= 2;
    std::vector<double> centred(m, 0.0);
    for (std::size_t k = 0; k < n; ++k) centred[k] = x[k] - mean;
    Eigen::FFT<double> fft;
    std::vector<std::complex<double>> spec;
    fft.fwd(spec, centred);
    const double df = 1.0 / (static_cast<double>(m) * dt);
    double all = 0.0, high = 0.0;
    for (std::size_t k = 1; k < m; ++k) {
        const double f = static_cast<double>(std::min(k, m - k)) * df;  // bins above m/2 are the negative frequencies
        const double p = std::norm(spec[k]);
        all += p;
        if (f > hz) high += p;
    }
    return all > 0.0 ? high / all : 0.0;
}

std::vector<SegmentMetrics> segmentMetrics(const std::vector<TrajectoryRow>& rows) {
    std::vector<SegmentMetrics> out;
    if (rows.empty()) return out;
    const double dt = rows.size() >= 2 ? rows[1].t - rows[0].t : 0.0;
    std::size_t begin = 0;
    Eigen::Vector3d previous = rows.front().euler;  // the first step starts from the initial attitude
    for (std::size_t k = 1; k <= rows.size(); ++k) {
        if (k < rows.size() && rows[k].ref == rows[begin].ref) continue;
        SegmentMetrics s;
        s.t0 = rows[begin].t;
        s.t1 = k < rows.size() ? rows[k].t : rows.back().t + dt;
        for (Eigen::Index a = 0; a < 3; ++a) {
            s.axes[static_cast<std::size_t>(a)] = segmentAxis(rows, begin, k, a, previous(a));
        }
        out.push_back(s);
        previous = rows[begin].ref;
        begin = k;
    }
    return out;
}

RunMetrics computeMetrics(const std::vector<TrajectoryRow>& rows) {
    RunMetrics m;
    if (rows.empty()) return m;
    bool allBy6 = true;
    for (Eigen::Index a = 0; a < 3; ++a) {
        AxisMetrics& ax = m.axes[static_cast<std::size_t>(a)];
        ax.target = rows.back().ref(a);
        const double band = bandHalfWidth(ax.target);
        std::optional<std::size_t> lastOutside;
        double sumSq = 0.0;
        std::size_t nAfter6 = 0;
        for (std::size_t k = 0; k < rows.size(); ++k) {
            const double err = angleError(a, rows[k]);
            if (!(std::abs(err) <= band)) lastOutside = k;
            if (rows[k].t >= 6.0 - 1e-9) {
                sumSq += err * err;
                ++nAfter6;
            }
            ax.peakMoment = std::max(ax.peakMoment, std::abs(rows[k].cmd(a)));
            if (k > 0) ax.momentTotalVariation += std::abs(rows[k].cmd(a) - rows[k - 1].cmd(a));
        }
        ax.finalError = angleError(a, rows.back());
        ax.rmsErrorAfter6s = nAfter6 > 0 ? std::sqrt(sumSq / static_cast<double>(nAfter6)) : 0.0;
        if (!lastOutside) {
            ax.settlingTime = rows.front().t;
        } else if (*lastOutside + 1 < rows.size()) {
            ax.settlingTime = rows[*lastOutside + 1].t;
        }
        allBy6 = allBy6 && ax.settlingTime && *ax.settlingTime <= 6.0 + 1e-9;
        if (ax.settlingTime) {
            // The rows from the settling time on: their RMS error and their moments' HF share.
            double sq = 0.0;
            std::vector<double> u;
            for (const TrajectoryRow& r : rows) {
                if (r.t < *ax.settlingTime) continue;
                const double err = angleError(a, r);
                sq += err * err;
                u.push_back(r.cmd(a));
            }
            ax.rmsErrorAfterSettling = std::sqrt(sq / static_cast<double>(u.size()));  // >= 1: the settling row
            if (rows.size() >= 2) ax.momentHfShare = powerShareAbove(u, rows[1].t - rows[0].t, kChatterHz);
        }
    }
    m.allSettledBy6s = allBy6;
    return m;
}

}  // namespace fsmc::sim
