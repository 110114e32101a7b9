#include "fsmc/sim/metrics.hpp"

#include <Eigen/Geometry>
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

/// The period of the rows [s] (0 for fewer than two).
double periodOf(const std::vector<TrajectoryRow>& rows) { return rows.size() >= 2 ? rows[1].t - rows[0].t : 0.0; }

/// The settling time of rows [begin, end) whose row k is outside its band when outside(k), the
/// span ending at tEnd: the first row's t after the last outside one (the first row's when none
/// is), provided the error then stays inside for at least kSettleHold before tEnd.
template <class Outside>
std::optional<double> settlingOf(const std::vector<TrajectoryRow>& rows, std::size_t begin, std::size_t end,
                                 double tEnd, Outside outside) {
    std::optional<std::size_t> lastOutside;
    for (std::size_t k = begin; k < end; ++k) {
        if (outside(k)) lastOutside = k;
    }
    const std::size_t first = lastOutside ? *lastOutside + 1 : begin;
    if (first >= end) return std::nullopt;
    const double t = rows[first].t;
    if (!(t <= tEnd - kSettleHold + 1e-9)) return std::nullopt;
    return t;
}

Eigen::Quaterniond quatOf(const Eigen::Vector3d& e) {
    return Eigen::AngleAxisd(e(2), Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(e(1), Eigen::Vector3d::UnitY()) *
           Eigen::AngleAxisd(e(0), Eigen::Vector3d::UnitX());
}

/// The tilt and yaw errors of every row.
std::vector<TiltYaw> tiltYawOf(const std::vector<TrajectoryRow>& rows) {
    std::vector<TiltYaw> out;
    out.reserve(rows.size());
    for (const TrajectoryRow& r : rows) out.push_back(tiltYawError(r.euler, r.ref));
    return out;
}

/// One frame-free error series over rows [begin, end) ending at tEnd: band, settling, peak.
template <class Get>
SegmentErrorMetrics errorSegment(const std::vector<TrajectoryRow>& rows, const std::vector<TiltYaw>& ty,
                                 std::size_t begin, std::size_t end, double tEnd, Get get) {
    SegmentErrorMetrics m;
    m.initial = std::abs(get(ty[begin]));
    m.band = std::max(0.02 * m.initial, 1e-3);
    for (std::size_t k = begin; k < end; ++k) m.peak = std::max(m.peak, std::abs(get(ty[k])));
    m.settlingTime = settlingOf(rows, begin, end, tEnd, [&](std::size_t k) { return !(std::abs(get(ty[k])) <= m.band); });
    return m;
}

/// One axis of the segment rows[begin, end), which follows a reference `previous`.
SegmentAxisMetrics segmentAxis(const std::vector<TrajectoryRow>& rows, std::size_t begin, std::size_t end,
                               double tEnd, Eigen::Index a, double previous) {
    SegmentAxisMetrics m;
    m.target = rows[begin].ref(a);
    m.step = angleDifference(a, m.target, previous);
    m.band = std::max(0.02 * std::abs(m.step), 1e-3);
    double beyond = 0.0;
    for (std::size_t k = begin; k < end; ++k) {
        const double err = angleError(a, rows[k]);
        m.peakError = std::max(m.peakError, std::abs(err));
        beyond = std::max(beyond, m.step > 0.0 ? err : -err);  // past the target, seen from where it started
    }
    const auto settled =
        settlingOf(rows, begin, end, tEnd, [&](std::size_t k) { return !(std::abs(angleError(a, rows[k])) <= m.band); });
    if (settled) m.settlingTime = *settled - rows[begin].t;
    if (std::abs(m.step) > 1e-3) m.overshoot = beyond / std::abs(m.step);
    return m;
}

}  // namespace

TiltYaw tiltYawError(const Eigen::Vector3d& euler, const Eigen::Vector3d& target) {
    const Eigen::Quaterniond q = quatOf(euler), qd = quatOf(target);
    const Eigen::Vector3d ez = q * Eigen::Vector3d::UnitZ(), ezd = qd * Eigen::Vector3d::UnitZ();
    TiltYaw r;
    r.tilt = std::atan2(ez.cross(ezd).norm(), ez.dot(ezd));
    // The measured attitude tilted onto the target's thrust axis by the shortest rotation; what
    // remains to the target is a rotation about that axis (the body z of both).
    const Eigen::Quaterniond tilted = Eigen::Quaterniond().setFromTwoVectors(ez, ezd) * q;
    Eigen::Quaterniond rest = tilted.conjugate() * qd;
    if (rest.w() < 0.0) rest.coeffs() = -rest.coeffs();
    r.yaw = angleDifference(0, -2.0 * std::atan2(rest.z(), rest.w()), 0.0);  // measured - target, as angleError
    return r;
}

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
    const double dt = periodOf(rows);
    const std::vector<TiltYaw> ty = tiltYawOf(rows);
    std::size_t begin = 0;
    Eigen::Vector3d previous = rows.front().euler;  // the first step starts from the initial attitude
    for (std::size_t k = 1; k <= rows.size(); ++k) {
        if (k < rows.size() && rows[k].ref == rows[begin].ref) continue;
        SegmentMetrics s;
        s.t0 = rows[begin].t;
        s.t1 = k < rows.size() ? rows[k].t : rows.back().t + dt;
        for (Eigen::Index a = 0; a < 3; ++a) {
            s.axes[static_cast<std::size_t>(a)] = segmentAxis(rows, begin, k, s.t1, a, previous(a));
        }
        s.tilt = errorSegment(rows, ty, begin, k, s.t1, [](const TiltYaw& e) { return e.tilt; });
        s.yaw = errorSegment(rows, ty, begin, k, s.t1, [](const TiltYaw& e) { return e.yaw; });
        for (SegmentErrorMetrics* e : {&s.tilt, &s.yaw}) {
            if (e->settlingTime) *e->settlingTime -= s.t0;  // from the step, as the axes'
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
    const double dt = periodOf(rows);
    const double tEnd = rows.back().t + dt;
    bool allBy6 = true;
    for (Eigen::Index a = 0; a < 3; ++a) {
        AxisMetrics& ax = m.axes[static_cast<std::size_t>(a)];
        ax.target = rows.back().ref(a);
        const double band = bandHalfWidth(ax.target);
        double sumSq = 0.0;
        std::size_t nAfter6 = 0;
        for (std::size_t k = 0; k < rows.size(); ++k) {
            const double err = angleError(a, rows[k]);
            if (rows[k].t >= 6.0 - 1e-9) {
                sumSq += err * err;
                ++nAfter6;
            }
            ax.peakMoment = std::max(ax.peakMoment, std::abs(rows[k].cmd(a)));
            if (k > 0) ax.momentTotalVariation += std::abs(rows[k].cmd(a) - rows[k - 1].cmd(a));
        }
        ax.finalError = angleError(a, rows.back());
        ax.rmsErrorAfter6s = nAfter6 > 0 ? std::sqrt(sumSq / static_cast<double>(nAfter6)) : 0.0;
        ax.settlingTime = settlingOf(rows, 0, rows.size(), tEnd,
                                     [&](std::size_t k) { return !(std::abs(angleError(a, rows[k])) <= band); });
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
            if (rows.size() >= 2) ax.momentHfShare = powerShareAbove(u, dt, kChatterHz);
        }
    }
    m.allSettledBy6s = allBy6;
    // The frame-free errors, against the reference of each row (a schedule's band is the first
    // step's; segmentMetrics has one per step).
    const std::vector<TiltYaw> ty = tiltYawOf(rows);
    const auto frameFree = [&](auto get) {
        const SegmentErrorMetrics seg = errorSegment(rows, ty, 0, rows.size(), tEnd, get);
        ErrorMetrics e;
        e.initial = seg.initial;
        e.band = seg.band;
        e.peak = seg.peak;
        e.finalError = get(ty.back());
        e.settlingTime = seg.settlingTime;
        double sq6 = 0.0;
        std::size_t n6 = 0;
        for (std::size_t k = 0; k < rows.size(); ++k) {
            if (rows[k].t < 6.0 - 1e-9) continue;
            sq6 += get(ty[k]) * get(ty[k]);
            ++n6;
        }
        e.rmsAfter6s = n6 > 0 ? std::sqrt(sq6 / static_cast<double>(n6)) : 0.0;
        if (e.settlingTime) {
            double sq = 0.0;
            std::size_t n = 0;
            for (std::size_t k = 0; k < rows.size(); ++k) {
                if (rows[k].t < *e.settlingTime) continue;
                sq += get(ty[k]) * get(ty[k]);
                ++n;
            }
            e.rmsAfterSettling = std::sqrt(sq / static_cast<double>(n));
        }
        return e;
    };
    m.tilt = frameFree([](const TiltYaw& e) { return e.tilt; });
    m.yaw = frameFree([](const TiltYaw& e) { return e.yaw; });
    return m;
}

EstimatorMetrics estimatorMetrics(const std::vector<TrajectoryRow>& rows) {
    EstimatorMetrics m;
    std::vector<TiltYaw> err(rows.size());
    std::optional<double> belowSince;
    for (std::size_t k = 0; k < rows.size(); ++k) {
        const TrajectoryRow& r = rows[k];
        if (!r.hasEstimate) {
            belowSince.reset();
            continue;
        }
        ++m.rows;
        if (!m.firstEstimateS) m.firstEstimateS = r.t;
        err[k] = tiltYawError(r.estEuler, r.euler);
        m.tiltMax = std::max(m.tiltMax, std::abs(err[k].tilt));
        m.headingMax = std::max(m.headingMax, std::abs(err[k].yaw));
        if (err[k].tilt < kEstimateConvergedTilt) {
            if (!belowSince) belowSince = r.t;
            if (!m.convergeS && r.t - *belowSince >= kEstimateConvergedHold - 1e-9) m.convergeS = *belowSince;
        } else {
            belowSince.reset();
            // A later excursion does not undo the convergence: it shows in the errors after it.
        }
        m.finalBiasEstimate = r.estBias;
        m.finalTrueBias = r.gyroBias;
    }
    if (m.convergeS) {
        double tilt2 = 0.0, head2 = 0.0, tiltMax = 0.0, headMax = 0.0;
        std::size_t n = 0;
        for (std::size_t k = 0; k < rows.size(); ++k) {
            if (!rows[k].hasEstimate || rows[k].t < *m.convergeS) continue;
            tilt2 += err[k].tilt * err[k].tilt;
            head2 += err[k].yaw * err[k].yaw;
            tiltMax = std::max(tiltMax, std::abs(err[k].tilt));
            headMax = std::max(headMax, std::abs(err[k].yaw));
            ++n;
        }
        m.tiltRmsAfterConvergence = std::sqrt(tilt2 / static_cast<double>(n));
        m.headingRmsAfterConvergence = std::sqrt(head2 / static_cast<double>(n));
        m.tiltMaxAfterConvergence = tiltMax;
        m.headingMaxAfterConvergence = headMax;
    }
    return m;
}

}  // namespace fsmc::sim
