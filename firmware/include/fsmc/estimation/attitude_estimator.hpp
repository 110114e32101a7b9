// The flight controller's attitude estimate from a gyro, an accelerometer and a magnetometer: a
// quaternion complementary filter with gyro-bias estimation in the manner of PX4's
// attitude_estimator_q and Mahony et al. (2008), docs/estimator.md. Pure: no I/O, no clock (the
// IMU's sample period is configured; one updateImu per sample), no allocation, no exception;
// templated on the scalar T (float or fixed::Q16) like control/'s laws, one source for both.
//
// Per IMU sample (q: body relative to the level frame, NED; k = R(q)^T (0, 0, 1), the level
// frame's down axis seen in the body):
//   tilt    e_a = k x a/|a|                    (skipped when |a| is outside 1 +- tol g)
//   heading e_m = -wrap(atan2(R m |y, R m |x) - declination) k   (the last magnetometer sample)
//   corr    = w_acc e_a + w_mag e_m            [rad/s]
//   bias   -= w_bias corr dt, each axis limited to +-biasLimit (while |gyro - bias| < biasLearnMaxRate)
//   q      += 1/2 q (x) (gyro - bias + corr) dt, then normalised
//   rates   = lowpass(gyro - bias)             (2nd-order Butterworth; what the law flies)
// The tilt correction is perpendicular to k (no component about the vertical), the heading
// correction along k (no tilt): the accelerometer never moves the heading, the magnetometer
// never the tilt.
//
// Q16: the quaternion, the bias, the per-sample increments and the filter's coefficients are
// Q2.30 (fixed::Fixed<30>, resolution 9.3e-10; a 1 kHz step of 1e-4 rad would lose its last
// digits in Q16's 1.5e-5), the low-pass's outputs Q8.24; products through 64 bits, rounded once.
// Integers only in updateImu/updateMag (no division by a variable but in atan2, no square root
// but in the Euler conversion: the quaternion and |a| are normalised by Newton steps of
// 1/sqrt); the Euler angles through math::eulerFromUnitQuaternionQ30. configure() and the
// constructor convert the configuration from double (the factory's side, as the laws').
#pragma once

#include "fsmc/estimation/estimator_config.hpp"
#include "fsmc/math/fixed.hpp"
#include "fsmc/math/q16.hpp"
#include "fsmc/math/quaternion.hpp"
#include "fsmc/math/scalar.hpp"

#include <array>
#include <bit>
#include <cmath>
#include <concepts>
#include <cstdint>

namespace fsmc::estimation {

namespace detail {

/// The arithmetic the filter needs beyond T's own, per scalar: the state type (quaternion, bias,
/// increments, coefficients), the low-pass's output type, the mixed products, the Euler angles.
template <class T>
struct EstimatorMath;

template <std::floating_point T>
struct EstimatorMath<T> {
    using State = T;
    using Filt = T;
    static constexpr State toState(T v) noexcept { return v; }
    static constexpr T fromState(State s) noexcept { return s; }
    static constexpr State mulState(T a, State b) noexcept { return a * b; }
    static constexpr Filt toFilt(T v) noexcept { return v; }
    static constexpr T fromFilt(Filt v) noexcept { return v; }
    /// b0 xsum + na1 y1 + na2 y2.
    static constexpr Filt biquad(State b0, T xsum, State na1, Filt y1, State na2, Filt y2) noexcept {
        return b0 * xsum + na1 * y1 + na2 * y2;
    }
    static State stateFromDouble(double v) noexcept { return static_cast<State>(v); }
    static T fromDouble(double v) noexcept { return static_cast<T>(v); }
    static bool finite(T v) noexcept { return std::isfinite(v); }
    /// atan2(r0 . m, r1 . m): the heading of the field m seen through the rotation's first two rows.
    static T heading(const std::array<State, 3>& r0, const std::array<State, 3>& r1, const math::Vec3<T>& m) noexcept {
        const T mx = r0[0] * m.x() + r0[1] * m.y() + r0[2] * m.z();
        const T my = r1[0] * m.x() + r1[1] * m.y() + r1[2] * m.z();
        return std::atan2(my, mx);
    }
    static math::Vec3<T> euler(const math::Quaternion<State>& q) noexcept {
        const auto e = math::eulerFromQuaternion<T>(q);
        return e ? math::Vec3<T>{e->phi, e->theta, e->psi} : math::Vec3<T>::Zero();
    }
};

template <int F, class R, class W>
struct EstimatorMath<fixed::Fixed<F, R, W>> {
    static_assert(F <= 24, "the estimator's Q path keeps T's values in Q8.24 and Q2.30");
    using T = fixed::Fixed<F, R, W>;
    using State = fixed::Fixed<30>;  // Q2.30 in int32: [-2, 2), 9.3e-10
    using Filt = fixed::Fixed<24>;   // Q8.24: [-128, 128) rad/s, 6e-8
    using I64 = std::int64_t;
    static constexpr State toState(T v) noexcept { return State::saturate(I64{v.raw()} * (I64{1} << (30 - F))); }
    static constexpr T fromState(State s) noexcept { return T::saturate(State::roundShift(I64{s.raw()}, 30 - F)); }
    static constexpr State mulState(T a, State b) noexcept {
        return State::saturate(State::roundShift(I64{a.raw()} * I64{b.raw()}, F));
    }
    static constexpr Filt toFilt(T v) noexcept { return Filt::saturate(I64{v.raw()} * (I64{1} << (24 - F))); }
    static constexpr T fromFilt(Filt v) noexcept {
        if constexpr (F == 24) return T::fromRaw(v.raw());
        else return T::saturate(Filt::roundShift(I64{v.raw()}, 24 - F));
    }
    /// One rounding: the three products in Q.54 (|each| < 2^61 for |xsum| <= 4 x 32.8, |y| < 41,
    /// |b0| < 0.7, |na1| < 2, |na2| < 1), summed, rounded to Q8.24.
    static constexpr Filt biquad(State b0, T xsum, State na1, Filt y1, State na2, Filt y2) noexcept {
        const I64 acc = I64{b0.raw()} * I64{xsum.raw()} * (I64{1} << (24 - F)) + I64{na1.raw()} * I64{y1.raw()} +
                        I64{na2.raw()} * I64{y2.raw()};
        return Filt::saturate(Filt::roundShift(acc, 30));
    }
    static State stateFromDouble(double v) noexcept { return State(v); }
    static T fromDouble(double v) noexcept { return T(v); }
    static constexpr bool finite(T) noexcept { return true; }
    /// The two dot products in Q.(30 + F) (|each| < 2^62 for |m| < 2^(31 - F) ... : the field in
    /// gauss is far below), scaled together below 2^31, atan2 in Q.31.
    static constexpr T heading(const std::array<State, 3>& r0, const std::array<State, 3>& r1,
                               const math::Vec3<T>& m) noexcept {
        I64 mx = 0, my = 0;
        for (int i = 0; i < 3; ++i) {
            mx += I64{r0[static_cast<std::size_t>(i)].raw()} * I64{m(i).raw()};
            my += I64{r1[static_cast<std::size_t>(i)].raw()} * I64{m(i).raw()};
        }
        const std::uint64_t big = fixed::detail::magnitude(mx) | fixed::detail::magnitude(my);
        const int s = static_cast<int>(std::bit_width(big)) - 31;
        if (s > 0) {
            mx >>= s;  // arithmetic shift of both by one amount: the ratio kept to 2^-31
            my >>= s;
        }
        return fixed::detail::fromQ31<T>(fixed::detail::atan2Q31(my, mx));
    }
    static constexpr math::Vec3<T> euler(const math::Quaternion<State>& q) noexcept {
        const auto e = math::eulerFromUnitQuaternionQ30<T>(q.x.raw(), q.y.raw(), q.z.raw(), q.w.raw());
        return math::Vec3<T>{e.phi, e.theta, e.psi};
    }
};

/// A float's bits say it is finite (no floating-point operation).
[[nodiscard]] constexpr bool finiteBits(float v) noexcept {
    return (std::bit_cast<std::uint32_t>(v) & 0x7F80'0000u) != 0x7F80'0000u;
}

}  // namespace detail

template <class T>  // float or fixed::Q16 (math/fixed.hpp)
class AttitudeEstimator {
    using M = detail::EstimatorMath<T>;
    using S = typename M::State;
    using Filt = typename M::Filt;

public:
    using Scalar = T;
    using Vec3 = math::Vec3<T>;

    struct Output {
        math::Quaternion<T> q{T(0), T(0), T(0), T(1)};  ///< body relative to the level frame (x, y, z, w)
        Vec3 euler = Vec3::Zero();  ///< phi, theta, psi (Z-Y-X) [rad], psi in [-pi, pi]
        Vec3 rates = Vec3::Zero();  ///< gyro minus bias, low-passed: what the law flies [rad/s]
        Vec3 bias = Vec3::Zero();   ///< the gyro-bias estimate (gyro = rate + bias) [rad/s]
        std::uint16_t faults = kEstAligning;  ///< kEst* bits after the last update
        bool aligned = false;
    };

    /// Events since construction (reset() keeps them).
    struct Counters {
        std::uint64_t imuSamples = 0;      ///< updateImu calls
        std::uint64_t magSamples = 0;      ///< updateMag calls
        std::uint64_t accelRejected = 0;   ///< IMU samples with |a| outside 1 +- accelNormTolerance g
        std::uint64_t nonFinite = 0;       ///< IMU samples with a NaN/Inf (not used)
        std::uint64_t magRejected = 0;     ///< magnetometer samples not used (NaN/Inf, zero field)
        std::uint64_t gyroSaturated = 0;   ///< IMU samples with a gyro axis at its range
        std::uint64_t accelSaturated = 0;  ///< IMU samples with an accelerometer axis at its range
        std::uint64_t gyroStuck = 0;       ///< IMU samples flagged kEstGyroStuck
        std::uint64_t accelStuck = 0;      ///< IMU samples flagged kEstAccelStuck
        std::uint64_t magStuck = 0;        ///< magnetometer samples flagged kEstMagStuck
        std::uint64_t magTimeouts = 0;     ///< times the magnetometer went missing (kEstMagMissing raised)
        std::uint64_t alignments = 0;      ///< alignments completed (or starts at initialAttitude)
    };

    /// dt: the IMU's sample period [s] (one updateImu per sample). checkEstimatorConfig says what
    /// is in range; out of range values are clamped here (never a fault).
    AttitudeEstimator(const EstimatorConfig& cfg, double dt) noexcept {
        configure(cfg, dt);
        reset();
    }

    /// Live retune: new gains, limits, thresholds and filter; the attitude, the bias and the
    /// filter's state kept (a retune takes effect at the next sample).
    void configure(const EstimatorConfig& cfg, double dtIn) noexcept {
        cfg_ = cfg;
        const auto lim = [](double v, double lo, double hi) { return v < lo ? lo : (v > hi ? hi : v); };
        const double dt = lim(dtIn, 1e-6, 0.05);
        const double wAcc = lim(cfg.accelWeight, 0.0, 1.0), wMag = lim(cfg.magWeight, 0.0, 1.0);
        const double wBias = lim(cfg.gyroBiasWeight, 0.0, 1.0);
        halfDt_ = M::stateFromDouble(dt / 2.0);
        accHalfDt_ = M::stateFromDouble(wAcc * dt / 2.0);
        magHalfDt_ = M::stateFromDouble(wMag * dt / 2.0);
        biasGain_ = M::stateFromDouble(wBias);
        biasLimit_ = M::stateFromDouble(lim(cfg.biasLimit, 0.0, 1.0));
        const double learn = lim(cfg.biasLearnMaxRate, 0.0, 100.0);
        learnRate2_ = M::fromDouble(learn * learn > 30000.0 ? 30000.0 : learn * learn);
        const double tol = lim(cfg.accelNormTolerance, 1e-3, 0.4);
        normLo2_ = M::fromDouble((1.0 - tol) * (1.0 - tol));
        normHi2_ = M::fromDouble((1.0 + tol) * (1.0 + tol));
        invG_ = M::fromDouble(1.0 / kGravity);
        invGState_ = M::stateFromDouble(1.0 / kGravity);
        gyroRange_ = M::fromDouble(lim(cfg.gyroRange, 1e-3, 100.0));
        accelRange_ = M::fromDouble(lim(cfg.accelRange, 1e-3, 400.0));
        constexpr double pi = 3.14159265358979323846;
        declination_ = M::fromDouble(lim(cfg.magDeclination, -pi, pi));
        const auto samples = [dt](double seconds) {
            const double n = std::ceil(seconds / dt - 1e-9);
            return static_cast<std::uint32_t>(n < 0.0 ? 0.0 : (n > 1e9 ? 1e9 : n));
        };
        alignSamples_ = samples(lim(cfg.alignTime, 0.0, 10.0));
        if (alignSamples_ < 1) alignSamples_ = 1;
        if (alignSamples_ > 20000) alignSamples_ = 20000;
        alignInv_ = M::stateFromDouble(1.0 / static_cast<double>(alignSamples_));
        stuckSamples_ = samples(lim(cfg.stuckTime, 0.0, 10.0));
        magTimeoutSamples_ = samples(lim(cfg.magTimeout, 1e-6, 60.0));
        // PX4's LowPassFilter2p (the bilinear transform with the cut-off prewarped).
        const double fc = cfg.gyroCutoffHz;
        filterOn_ = fc > 0.0 && fc * dt < 0.4;
        if (filterOn_) {
            const double ohm = std::tan(pi * fc * dt);
            const double c = 1.0 + 2.0 * std::cos(pi / 4.0) * ohm + ohm * ohm;
            b0_ = M::stateFromDouble(ohm * ohm / c);
            na1_ = M::stateFromDouble(-2.0 * (ohm * ohm - 1.0) / c);
            na2_ = M::stateFromDouble(-(1.0 - 2.0 * std::cos(pi / 4.0) * ohm + ohm * ohm) / c);
        }
        constexpr double d2 = 0.5;
        const double phi = lim(cfg.initialAttitude[0], -pi, pi) * d2;
        const double theta = lim(cfg.initialAttitude[1], -pi / 2, pi / 2) * d2;
        const double psi = lim(cfg.initialAttitude[2], -pi, pi) * d2;
        const double cr = std::cos(phi), sr = std::sin(phi), cp = std::cos(theta), sp = std::sin(theta);
        const double cy = std::cos(psi), sy = std::sin(psi);
        qInit_ = {M::stateFromDouble(sr * cp * cy - cr * sp * sy), M::stateFromDouble(cr * sp * cy + sr * cp * sy),
                  M::stateFromDouble(cr * cp * sy - sr * sp * cy), M::stateFromDouble(cr * cp * cy + sr * sp * sy)};
    }

    /// Back to aligning (or to initialAttitude with align false): the attitude, the bias, the
    /// filter and the fault detectors forgotten; the counters kept.
    void reset() noexcept {
        out_ = Output{};
        q_ = {S(0), S(0), S(0), S(1)};
        bias_ = {S(0), S(0), S(0)};
        filterPrimed_ = false;
        alignCount_ = 0;
        alignAccel_ = Vec3::Zero();
        alignMag_ = Vec3::Zero();
        alignMagCount_ = 0;
        gyroSame_ = accelSame_ = 0;
        haveLast_ = false;
        magHave_ = false;
        magErrValid_ = false;
        magErr_ = T(0);
        magStuck_ = magInvalid_ = false;
        magMissing_ = false;
        magAge_ = 0;
        magRunStart_ = 0;
        imuIndex_ = 0;
        if (!cfg_.align) {
            q_ = qInit_;
            normalise();
            out_.aligned = true;
            ++counters_.alignments;
            publishAttitude();
        }
        out_.faults = out_.aligned ? std::uint16_t{0} : std::uint16_t{kEstAligning};
    }

    /// One IMU sample: gyro [rad/s], accel [m/s^2] (specific force, level at rest (0, 0, -g)).
    void updateImu(const Vec3& gyro, const Vec3& accel) noexcept {
        for (int i = 0; i < 3; ++i) {
            if (!M::finite(gyro(i)) || !M::finite(accel(i))) {
                refuseImu();
                return;
            }
        }
        step(gyro, accel);
    }
    /// The same from the HAL's float arrays (hal::ImuSample's fields): a NaN/Inf is refused on its
    /// bits, the values enter T through ScalarConvert (integers only in Q16).
    void updateImu(const std::array<float, 3>& gyro, const std::array<float, 3>& accel) noexcept {
        for (std::size_t i = 0; i < 3; ++i) {
            if (!detail::finiteBits(gyro[i]) || !detail::finiteBits(accel[i])) {
                refuseImu();
                return;
            }
        }
        step(Vec3{conv(gyro[0]), conv(gyro[1]), conv(gyro[2])}, Vec3{conv(accel[0]), conv(accel[1]), conv(accel[2])});
    }

    /// One magnetometer sample [gauss], body frame: its heading error is held for the IMU
    /// samples until the next one (or until magTimeout without one).
    void updateMag(const Vec3& field) noexcept {
        ++counters_.magSamples;
        bool ok = true;
        for (int i = 0; i < 3; ++i) ok = ok && M::finite(field(i));
        if (ok) magSample(field);
        else rejectMag();
    }
    void updateMag(const std::array<float, 3>& field) noexcept {
        ++counters_.magSamples;
        if (!detail::finiteBits(field[0]) || !detail::finiteBits(field[1]) || !detail::finiteBits(field[2])) {
            rejectMag();
            return;
        }
        magSample(Vec3{conv(field[0]), conv(field[1]), conv(field[2])});
    }

    [[nodiscard]] const Output& output() const noexcept { return out_; }
    [[nodiscard]] const Counters& counters() const noexcept { return counters_; }
    [[nodiscard]] const EstimatorConfig& config() const noexcept { return cfg_; }
    /// The gyro low-pass is on (gyroCutoffHz > 0 and below 0.4 x the IMU rate).
    [[nodiscard]] bool filterOn() const noexcept { return filterOn_; }

    /// Standard gravity [m/s^2]: the accelerometer's 1 g.
    static constexpr double kGravity = 9.80665;

private:
    static constexpr unsigned bitIf(bool c, unsigned bit) noexcept { return c ? bit : 0u; }
    static T conv(float v) noexcept { return math::ScalarConvert<T>::fromFloat(v); }
    static T absT(T v) noexcept { return v < T(0) ? -v : v; }

    void refuseImu() noexcept {
        ++counters_.imuSamples;
        ++counters_.nonFinite;
        out_.faults = static_cast<std::uint16_t>(kEstNonFinite | magFaults() | bitIf(!out_.aligned, kEstAligning));
    }

    void rejectMag() noexcept {
        ++counters_.magRejected;
        magInvalid_ = true;
        magErrValid_ = false;
        out_.faults = static_cast<std::uint16_t>((out_.faults & ~kMagBits) | magFaults());
    }

    [[nodiscard]] std::uint16_t magFaults() const noexcept {
        return static_cast<std::uint16_t>(bitIf(magStuck_, kEstMagStuck) | bitIf(magMissing_, kEstMagMissing) |
                                          bitIf(magInvalid_, kEstMagInvalid));
    }

    void magSample(const Vec3& m) noexcept {
        if (m.x() == T(0) && m.y() == T(0) && m.z() == T(0)) {
            rejectMag();
            return;
        }
        // Stuck: this sample equal to the last one bit for bit, the run lasting stuckTime (in IMU samples).
        if (magHave_ && m == lastMag_) {
            if (stuckSamples_ != 0 && imuIndex_ - magRunStart_ >= stuckSamples_) magStuck_ = true;
        } else {
            magRunStart_ = imuIndex_;
            magStuck_ = false;
        }
        lastMag_ = m;
        magHave_ = true;
        magInvalid_ = false;
        if (magStuck_) {
            ++counters_.magStuck;
            magErrValid_ = false;
        } else {
            magAge_ = 0;
            magMissing_ = false;
            if (!out_.aligned) {
                alignMag_ += m;  // only the direction matters: the sum, not the mean
                ++alignMagCount_;
            } else {
                const auto rows = rotationRows(q_);
                magErr_ = wrapPi(M::heading(rows[0], rows[1], m) - declination_);
                magErrValid_ = true;
            }
        }
        out_.faults = static_cast<std::uint16_t>((out_.faults & ~kMagBits) | magFaults());
    }

    void step(const Vec3& g, const Vec3& a) noexcept {
        ++counters_.imuSamples;
        ++imuIndex_;
        std::uint16_t f = 0;
        // Saturation: an axis at its range.
        bool gSat = false, aSat = false;
        for (int i = 0; i < 3; ++i) {
            gSat = gSat || !(absT(g(i)) < gyroRange_);
            aSat = aSat || !(absT(a(i)) < accelRange_);
        }
        if (gSat) {
            f |= kEstGyroSaturated;
            ++counters_.gyroSaturated;
        }
        if (aSat) {
            f |= kEstAccelSaturated;
            ++counters_.accelSaturated;
        }
        // Stuck: three axes equal to the last sample's bit for bit for stuckSamples samples.
        if (haveLast_) {
            gyroSame_ = g == lastGyro_ ? gyroSame_ + 1 : 0;
            accelSame_ = a == lastAccel_ ? accelSame_ + 1 : 0;
        }
        lastGyro_ = g;
        lastAccel_ = a;
        haveLast_ = true;
        const bool gStuck = stuckSamples_ != 0 && gyroSame_ >= stuckSamples_;
        const bool aStuck = stuckSamples_ != 0 && accelSame_ >= stuckSamples_;
        if (gStuck) {
            f |= kEstGyroStuck;
            ++counters_.gyroStuck;
        }
        if (aStuck) {
            f |= kEstAccelStuck;
            ++counters_.accelStuck;
        }
        // The magnetometer's age, in IMU samples.
        if (magAge_ < 0xFFFF'FFFFu) ++magAge_;
        if (!magMissing_ && magAge_ > magTimeoutSamples_) {
            magMissing_ = true;
            magErrValid_ = false;
            ++counters_.magTimeouts;
        }
        // The accelerometer's norm, in g.
        const Vec3 an{a.x() * invG_, a.y() * invG_, a.z() * invG_};
        const T n2 = an.x() * an.x() + an.y() * an.y() + an.z() * an.z();
        const bool inNorm = !(n2 < normLo2_) && !(normHi2_ < n2);
        if (!inNorm) {
            f |= kEstAccelNorm;
            ++counters_.accelRejected;
        }
        const bool accelUsable = inNorm && !aSat && !aStuck;

        const std::array<S, 3> biasNow = bias_;
        if (!out_.aligned) {
            if (accelUsable && !gSat && !gStuck) {
                alignAccel_ += an;
                ++alignCount_;
            }
            if (alignCount_ >= alignSamples_) finishAlignment();
        } else {
            correctAndIntegrate(g, a, accelUsable, gSat || gStuck);
        }
        // The law's rates: gyro minus the bias it had, low-passed.
        Vec3 r;
        for (int i = 0; i < 3; ++i) r(i) = g(i) - M::fromState(biasNow[static_cast<std::size_t>(i)]);
        out_.rates = lowPass(r);
        out_.faults = static_cast<std::uint16_t>(f | magFaults() | bitIf(!out_.aligned, kEstAligning));
    }

    void correctAndIntegrate(const Vec3& g, const Vec3& a, bool accelUsable, bool gyroBad) noexcept {
        const std::array<S, 3> k = downInBody(q_);
        std::array<S, 3> c{S(0), S(0), S(0)};  // the correction's half-angle increment [rad]
        if (accelUsable) {
            // a/g in Q2.30 (|a| within tolerance: < 1.4 g), 1/|a| by Newton from 1.5 - n2/2.
            const std::array<S, 3> an{M::mulState(a.x(), invGState_), M::mulState(a.y(), invGState_),
                                      M::mulState(a.z(), invGState_)};
            const S n2 = an[0] * an[0] + an[1] * an[1] + an[2] * an[2];
            const S half = n2 * S(0.5);
            S y = S(1.5) - half;
            y = y * (S(1.5) - half * y * y);
            y = y * (S(1.5) - half * y * y);
            const std::array<S, 3> u{an[0] * y, an[1] * y, an[2] * y};
            // e = k x u: perpendicular to k.
            const std::array<S, 3> e{k[1] * u[2] - k[2] * u[1], k[2] * u[0] - k[0] * u[2], k[0] * u[1] - k[1] * u[0]};
            for (std::size_t i = 0; i < 3; ++i) c[i] = e[i] * accHalfDt_;
        }
        if (magErrValid_) {
            const S h = M::mulState(magErr_, magHalfDt_);  // w_mag err dt/2, about the vertical
            for (std::size_t i = 0; i < 3; ++i) c[i] = c[i] - k[i] * h;
        }
        // The bias integrates the correction (bias = -PX4's rate offset): -w_bias corr dt.
        if (!gyroBad) {
            T rate2 = T(0);
            for (int i = 0; i < 3; ++i) {
                const T ri = g(i) - M::fromState(bias_[static_cast<std::size_t>(i)]);
                rate2 = rate2 + ri * ri;
            }
            if (rate2 < learnRate2_) {
                for (std::size_t i = 0; i < 3; ++i) {
                    const S d = c[i] * biasGain_;  // w_bias corr dt/2
                    S b = bias_[i] - d - d;
                    b = b < -biasLimit_ ? -biasLimit_ : (biasLimit_ < b ? biasLimit_ : b);
                    bias_[i] = b;
                }
            }
        }
        // Half-angle increment of the sample: (gyro - bias) dt/2 + correction.
        std::array<S, 3> h;
        for (std::size_t i = 0; i < 3; ++i) {
            h[i] = M::mulState(g(static_cast<int>(i)), halfDt_) - bias_[i] * halfDt_ + c[i];
        }
        const auto& q = q_;
        const math::Quaternion<S> d{q.w * h[0] + q.y * h[2] - q.z * h[1], q.w * h[1] + q.z * h[0] - q.x * h[2],
                                    q.w * h[2] + q.x * h[1] - q.y * h[0], -(q.x * h[0] + q.y * h[1] + q.z * h[2])};
        q_ = {q.x + d.x, q.y + d.y, q.z + d.z, q.w + d.w};
        normalise();
        publishAttitude();
    }

    /// q scaled by one Newton step of 1/sqrt(|q|^2) (|q|^2 within 1e-3 of 1 after a sample: the
    /// error left is below 1e-6 and shrinks each sample).
    void normalise() noexcept {
        const S n2 = q_.x * q_.x + q_.y * q_.y + q_.z * q_.z + q_.w * q_.w;
        const S s = S(1.5) - n2 * S(0.5);
        q_ = {q_.x * s, q_.y * s, q_.z * s, q_.w * s};
    }

    void publishAttitude() noexcept {
        out_.q = {M::fromState(q_.x), M::fromState(q_.y), M::fromState(q_.z), M::fromState(q_.w)};
        out_.euler = M::euler(q_);
        out_.bias = Vec3{M::fromState(bias_[0]), M::fromState(bias_[1]), M::fromState(bias_[2])};
    }

    /// Tilt from the mean accelerometer, heading from the magnetometer's sum seen through the
    /// tilt (if one came), else 0.
    void finishAlignment() noexcept {
        using std::atan2;
        using std::sqrt;
        const Vec3 mean{mulT(alignAccel_.x(), alignInv_), mulT(alignAccel_.y(), alignInv_),
                        mulT(alignAccel_.z(), alignInv_)};
        // Specific force at rest: -g R^T e3 = g (sin theta, -sin phi cos theta, -cos phi cos theta).
        const T phi = atan2(-mean.y(), -mean.z());
        const T theta = atan2(mean.x(), sqrt(mean.y() * mean.y() + mean.z() * mean.z()));
        T psi = T(0);
        if (alignMagCount_ > 0) {
            q_ = fromEuler(phi, theta, T(0));
            const auto rows = rotationRows(q_);
            psi = wrapPi(declination_ - M::heading(rows[0], rows[1], alignMag_));
        }
        q_ = fromEuler(phi, theta, psi);
        normalise();
        normalise();
        bias_ = {S(0), S(0), S(0)};
        out_.aligned = true;
        ++counters_.alignments;
        publishAttitude();
    }

    static T mulT(T a, S b) noexcept { return M::fromState(M::mulState(a, b)); }

    /// qz(psi) qy(theta) qx(phi), from T's sin and cos of the half angles, in the state type.
    static math::Quaternion<S> fromEuler(T phi, T theta, T psi) noexcept {
        using std::cos;
        using std::sin;
        const T hp = phi * T(0.5), ht = theta * T(0.5), hy = psi * T(0.5);
        const S cr = M::toState(cos(hp)), sr = M::toState(sin(hp)), cp = M::toState(cos(ht)), sp = M::toState(sin(ht));
        const S cy = M::toState(cos(hy)), sy = M::toState(sin(hy));
        return {sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy,
                cr * cp * cy + sr * sp * sy};
    }

    /// k = R(q)^T (0, 0, 1): the level frame's down axis in the body.
    static std::array<S, 3> downInBody(const math::Quaternion<S>& q) noexcept {
        const S xz = q.x * q.z - q.w * q.y, yz = q.y * q.z + q.w * q.x;
        return {xz + xz, yz + yz, q.w * q.w - q.x * q.x - q.y * q.y + q.z * q.z};
    }

    /// The first two rows of R(q) (body to level).
    static std::array<std::array<S, 3>, 2> rotationRows(const math::Quaternion<S>& q) noexcept {
        const S yy = q.y * q.y, zz = q.z * q.z, xx = q.x * q.x;
        const S xy = q.x * q.y, wz = q.w * q.z, xz = q.x * q.z, wy = q.w * q.y, yz = q.y * q.z, wx = q.w * q.x;
        const S a = yy + zz, b = xy - wz, c = xz + wy, d = xy + wz, e = xx + zz, f = yz - wx;
        return {{{S(1) - a - a, b + b, c + c}, {d + d, S(1) - e - e, f + f}}};
    }

    static T wrapPi(T v) noexcept {
        const T pi = T(3.14159265358979323846), twoPi = T(6.28318530717958647692);
        if (pi < v) v = v - twoPi;
        if (v < -pi) v = v + twoPi;
        return v;
    }

    /// The 2nd-order Butterworth (direct form I), primed with the first sample (no start-up step).
    Vec3 lowPass(const Vec3& x) noexcept {
        if (!filterOn_) return x;
        if (!filterPrimed_) {
            for (std::size_t i = 0; i < 3; ++i) {
                x1_[i] = x2_[i] = x(static_cast<int>(i));
                y1_[i] = y2_[i] = M::toFilt(x(static_cast<int>(i)));
            }
            filterPrimed_ = true;
        }
        Vec3 out;
        for (std::size_t i = 0; i < 3; ++i) {
            const T xi = x(static_cast<int>(i));
            const T xsum = xi + x1_[i] + x1_[i] + x2_[i];
            const Filt y = M::biquad(b0_, xsum, na1_, y1_[i], na2_, y2_[i]);
            x2_[i] = x1_[i];
            x1_[i] = xi;
            y2_[i] = y1_[i];
            y1_[i] = y;
            out(static_cast<int>(i)) = M::fromFilt(y);
        }
        return out;
    }

    static constexpr std::uint16_t kMagBits = kEstMagStuck | kEstMagMissing | kEstMagInvalid;

    EstimatorConfig cfg_{};
    // Configured (T or the state type).
    S halfDt_{}, accHalfDt_{}, magHalfDt_{}, biasGain_{}, biasLimit_{}, invGState_{}, alignInv_{};
    S b0_{}, na1_{}, na2_{};
    T learnRate2_{}, normLo2_{}, normHi2_{}, invG_{}, gyroRange_{}, accelRange_{}, declination_{};
    std::uint32_t alignSamples_ = 1, stuckSamples_ = 0, magTimeoutSamples_ = 1;
    bool filterOn_ = false;
    math::Quaternion<S> qInit_{S(0), S(0), S(0), S(1)};
    // State.
    math::Quaternion<S> q_{S(0), S(0), S(0), S(1)};
    std::array<S, 3> bias_{};
    std::array<T, 3> x1_{}, x2_{};
    std::array<Filt, 3> y1_{}, y2_{};
    bool filterPrimed_ = false;
    std::uint32_t alignCount_ = 0, alignMagCount_ = 0;
    Vec3 alignAccel_ = Vec3::Zero(), alignMag_ = Vec3::Zero();
    Vec3 lastGyro_ = Vec3::Zero(), lastAccel_ = Vec3::Zero(), lastMag_ = Vec3::Zero();
    std::uint32_t gyroSame_ = 0, accelSame_ = 0;
    bool haveLast_ = false, magHave_ = false, magErrValid_ = false, magStuck_ = false, magInvalid_ = false,
         magMissing_ = false;
    T magErr_{};
    std::uint32_t magAge_ = 0, imuIndex_ = 0, magRunStart_ = 0;
    Output out_{};
    Counters counters_{};
};

}  // namespace fsmc::estimation
