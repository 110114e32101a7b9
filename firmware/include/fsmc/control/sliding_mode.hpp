// The fuzzy sliding-mode attitude law of Yeh (2012), eqs. (14)-(17) and (26)-(27), in the cancelled
// form of docs/design-choices.md:
//
//   S        = Theta_dot + Lambda (Theta - Theta0)                               (14)
//   w_dot_c  = M^-1(Theta) ( -Mdot(Theta) w - Lambda Theta_dot - (eta + eps) o switch(S) )
//   (l,m,n)  = J w_dot_c - gyroscopic terms of (8)-(10)                          (16)-(17)
//
// switch(S) is sign(S) or tanh(5 S / delta). eta comes from a bound source: FuzzyBound (15) for the
// fuzzy SMC, ConstantBound for the paper's comparison SMC. Pure: no I/O, no clock, no allocation.
#pragma once

#include "fsmc/control/fuzzy_bound.hpp"
#include "fsmc/control/kinematics.hpp"
#include "fsmc/math/scalar.hpp"

#include <cstdint>
#include <limits>

namespace fsmc::control {

enum class Switching : std::uint8_t { Tanh, Sign };

template <class T>
struct SmcParams {
    Vec3<T> inertia;      ///< nominal Jx, Jy, Jz the law cancels [kg m^2]
    Vec3<T> lambda;       ///< sliding-surface slopes lambda_i [1/s]
    Vec3<T> epsilon;      ///< reaching margins eps_i [rad/s^2]
    T delta;              ///< boundary-layer width of tanh switching [rad/s]
    Switching switching;  ///< sign or tanh(5 S / delta)
    T dt;                 ///< control period [s] (for the Sdot estimate)
    T sdotFilterTau;      ///< time constant of the first-order low-pass on Sdot [s]; 0 = none
    T pitchLimit;         ///< |theta| is limited to this in the trig terms [rad], < pi/2
};

/// Everything one update computed: the command and the internals the loop logs.
/// Zero before the first update (a controller is copied by value from its factory).
template <class T>
struct SmcOutput {
    Vec3<T> moment = Vec3<T>::Zero();  ///< commanded (l, m, n) [N m]
    Vec3<T> s = Vec3<T>::Zero();       ///< sliding surface S [rad/s]
    Vec3<T> sdot = Vec3<T>::Zero();    ///< Sdot estimate fed to the bound [rad/s^2]
    Vec3<T> eta = Vec3<T>::Zero();     ///< bound of the lumped uncertainty [rad/s^2]
    bool pitchLimited = false;         ///< theta was beyond the pitch limit this update
};

/// Constants an update uses, derived once from SmcParams. A narrow scalar should get them
/// computed in a wide one and converted (deriveConstants<double> then cast), so that the filter's
/// gain 1/(tau + dt) is not computed from an already rounded dt.
template <class T>
struct SmcDerived {
    T sdotKeep;   ///< tau / (tau + dt) = 1 - alpha: the low-pass's weight of the previous Sdot
    T sdotGain;   ///< 1 / (tau + dt) = alpha / dt: its weight of the new difference dS [1/s]
    T tanhGain;   ///< 5 / delta [s/rad]
};

template <class T>
[[nodiscard]] SmcDerived<T> deriveConstants(const SmcParams<T>& p) noexcept {
    const T sum = p.sdotFilterTau + p.dt;
    return {p.sdotFilterTau / sum, T(1) / sum, T(5) / p.delta};
}

/// Gain of the tanh switching function, 5 / delta.
template <class T>
[[nodiscard]] T tanhGain(const SmcParams<T>& p) noexcept {
    return deriveConstants(p).tanhGain;
}

/// The inertia differences of the gyroscopic terms, (Jy - Jz, Jz - Jx, Jx - Jy): constants of the
/// parameters, computed once (exact in Q16: a difference of two in-range inertias).
template <class T>
[[nodiscard]] Vec3<T> gyroscopicCoefficients(const SmcParams<T>& p) noexcept {
    return Vec3<T>(p.inertia(1) - p.inertia(2), p.inertia(2) - p.inertia(0), p.inertia(0) - p.inertia(1));
}

/// The constants of the moment equation: -J (the law's sign folded into the inertia, exact) and
/// the gyroscopic coefficients.
template <class T>
struct MomentCoefficients {
    Vec3<T> negInertia;  ///< -Jx, -Jy, -Jz
    Vec3<T> gyro;        ///< Jy - Jz, Jz - Jx, Jx - Jy
};

template <class T>
[[nodiscard]] MomentCoefficients<T> momentCoefficients(const SmcParams<T>& p) noexcept {
    return {Vec3<T>(-p.inertia(0), -p.inertia(1), -p.inertia(2)), gyroscopicCoefficients(p)};
}

/// The law from Mdot omega: w_dot_c = -M^-1 u with u = Mdot w + Lambda Theta_dot + (eta + eps) o
/// switch(S), and the moments (-J) o (M^-1 u) - gyroscopic terms: the minus sign rides on the
/// constant -J, so no negation is computed.
template <class T>
[[nodiscard]] Vec3<T> slidingModeMomentFromMdot(const SmcParams<T>& p, T tanhGainValue,
                                                const AttitudeTrig<T>& k, const Vec3<T>& omega,
                                                const Vec3<T>& eulerDot, const Vec3<T>& md,
                                                const Vec3<T>& s, const Vec3<T>& eta,
                                                const MomentCoefficients<T>& c) noexcept {
    using std::tanh;
    using math::mulUnchecked;
    Vec3<T> u;
    for (Eigen::Index i = 0; i < 3; ++i) {
        const T sw = (p.switching == Switching::Sign) ? math::sign(s(i)) : tanh(T(tanhGainValue * s(i)));
        // eta >= 0, eps > 0: eta + eps in [0, max] (checked), |sw| <= 1, so the product is in range.
        u(i) = md(i) + p.lambda(i) * eulerDot(i) + mulUnchecked(T(eta(i) + p.epsilon(i)), sw);
    }
    const Vec3<T> w = inverseEulerRates(k, u);  // = -w_dot_c
    const Vec3<T>& nj = c.negInertia;
    const Vec3<T>& g = c.gyro;
    return Vec3<T>(nj(0) * w(0) - g(0) * omega(1) * omega(2), nj(1) * w(1) - g(1) * omega(2) * omega(0),
                   nj(2) * w(2) - g(2) * omega(0) * omega(1));
}

/// The law from the terms an update has already computed: eulerDot = eulerRates(k, omega) and
/// a = Q sin(phi) + R cos(phi) (eulerRateTerms), with Mdot omega in its shortest form
/// (mDotOmegaFromRates). The same moments as slidingModeMoment below in exact arithmetic.
template <class T>
[[nodiscard]] Vec3<T> slidingModeMomentFromTerms(const SmcParams<T>& p, T tanhGainValue,
                                                 const AttitudeTrig<T>& k, const Vec3<T>& omega,
                                                 const Vec3<T>& eulerDot, T a, const Vec3<T>& s,
                                                 const Vec3<T>& eta, const MomentCoefficients<T>& c) noexcept {
    return slidingModeMomentFromMdot(p, tanhGainValue, k, omega, eulerDot, mDotOmegaFromRates(k, eulerDot, a), s,
                                     eta, c);
}

/// The law itself: moments from the attitude terms, S and the bound, for any eulerDot (Mdot omega
/// in its general form). `tanhGainValue` is tanhGain(p). Exposed separately so tests can compare
/// it with the paper's C^-1(-A - B) form.
template <class T>
[[nodiscard]] Vec3<T> slidingModeMoment(const SmcParams<T>& p, T tanhGainValue,
                                        const AttitudeTrig<T>& k, const Vec3<T>& omega,
                                        const Vec3<T>& eulerDot, const Vec3<T>& s,
                                        const Vec3<T>& eta) noexcept {
    return slidingModeMomentFromMdot(p, tanhGainValue, k, omega, eulerDot, mDotOmega(k, eulerDot, omega), s, eta,
                                     momentCoefficients(p));
}

/// An angle wrapped into [-pi, pi) (inputs of a few turns at most: a bounded loop, no division).
template <class T>
[[nodiscard]] T wrapAngle(T x) noexcept {
    constexpr T pi = static_cast<T>(3.141592653589793), twoPi = static_cast<T>(6.283185307179586);
    for (int n = 0; n < 8 && !(x < pi); ++n) x -= twoPi;
    for (int n = 0; n < 8 && x < T(-pi); ++n) x += twoPi;
    return x;
}

/// An angle difference with the bank and heading components wrapped into [-pi, pi); the pitch
/// component needs no wrap (|theta| < pi/2).
template <class T>
[[nodiscard]] Vec3<T> wrapBankAndHeading(Vec3<T> e) noexcept {
    e(0) = wrapAngle(e(0));
    e(2) = wrapAngle(e(2));
    return e;
}

/// Attitude error Theta - Theta0, bank and heading wrapped, so the vehicle turns the short way
/// after any number of turns.
template <class T>
[[nodiscard]] Vec3<T> attitudeError(const Vec3<T>& euler, const Vec3<T>& target) noexcept {
    return wrapBankAndHeading<T>(euler - target);
}

/// The verdict on a target attitude (phi0, theta0, psi0).
enum class TargetCheck : std::uint8_t {
    Accepted = 0,
    NonFinite,     ///< a NaN or an infinity (float only: a Q-format value is always finite)
    PitchAtLimit,  ///< |theta0| >= the pitch limit: the law's tan/sec terms are not valid there
    OutOfRange,    ///< |phi0| or |psi0| beyond pi (3.1416 rad)
};

/// Checks a target: finite, |theta0| < pitchLimit, |phi0| and |psi0| <= pi (3.1416 rad).
template <class T>
[[nodiscard]] TargetCheck checkTarget(const Vec3<T>& target, T pitchLimit) noexcept {
    using std::abs;
    using std::isfinite;
    for (Eigen::Index i = 0; i < 3; ++i) {
        if (!isfinite(target(i))) return TargetCheck::NonFinite;
    }
    if (!(abs(target(1)) < pitchLimit)) return TargetCheck::PitchAtLimit;
    // pi rounded up to 1e-4 rad, the SETPOINT frame's step, so that pi sent as a frame passes.
    constexpr T piUp = static_cast<T>(3.1416);
    if (!(abs(target(0)) <= piUp) || !(abs(target(2)) <= piUp)) return TargetCheck::OutOfRange;
    return TargetCheck::Accepted;
}

/// The sliding-mode attitude controller, generic in the scalar T and the bound source.
template <class T, class Bound>
class SlidingModeController {
public:
    using Scalar = T;
    using BoundType = Bound;
    using Output = SmcOutput<T>;

    SlidingModeController(const SmcParams<T>& p, const Bound& bound) noexcept
        : SlidingModeController(p, bound, deriveConstants(p)) {}

    SlidingModeController(const SmcParams<T>& p, const Bound& bound, const SmcDerived<T>& d) noexcept
        : p_(p),
          bound_(bound),
          sdotKeep_(d.sdotKeep),
          sdotGain_(d.sdotGain),
          tanhGain_(d.tanhGain),
          coeffs_(momentCoefficients(p)) {
        reset();
    }

    /// Why a target is refused (the first failing check, in this order).
    [[nodiscard]] TargetCheck checkTarget(const Vec3<T>& target) const noexcept {
        return control::checkTarget(target, p_.pitchLimit);
    }
    /// Constant target attitude Theta0; refused (false, the previous target kept) unless
    /// checkTarget() accepts it.
    bool setTarget(const Vec3<T>& target) noexcept {
        if (checkTarget(target) != TargetCheck::Accepted) return false;
        target_ = target;
        return true;
    }
    [[nodiscard]] const Vec3<T>& target() const noexcept { return target_; }

    /// New parameters between two updates (live tuning), keeping the state: the target, the
    /// previous S terms and the filtered Sdot, so the next update continues from this one's.
    void retune(const SmcParams<T>& p, const Bound& bound, const SmcDerived<T>& d) noexcept {
        p_ = p;
        bound_ = bound;
        sdotKeep_ = d.sdotKeep;
        sdotGain_ = d.sdotGain;
        tanhGain_ = d.tanhGain;
        coeffs_ = momentCoefficients(p);
    }

    /// Forget the Sdot history (the next update starts the estimate afresh).
    void reset() noexcept {
        havePrev_ = false;
        prevBase_.setZero();
        prevError_.setZero();
        sdotFiltered_.setZero();
    }

    /// One control update from the measured attitude (phi, theta, psi) [rad] and body rates (P, Q, R)
    /// [rad/s]. Call exactly once per period dt.
    const Output& update(const Vec3<T>& euler, const Vec3<T>& omega) noexcept {
        const AttitudeTrig<T> k = attitudeTrig(euler, p_.pitchLimit);
        const EulerRateTerms<T> rates = eulerRateTerms(k, omega);
        const Vec3<T>& eulerDot = rates.eulerDot;
        const Vec3<T> e = attitudeError(euler, target_);
        const Vec3<T> s = eulerDot + p_.lambda.cwiseProduct(e);

        // Sdot: backward difference of S over one period, through a first-order low-pass,
        // Sdot <- (1 - alpha) Sdot + (alpha / dt) dS. Where a wrapped error crosses +-pi, S jumps
        // by 2 pi lambda: the error's part of dS is its wrapped difference, so the jump is not
        // mistaken for a huge Sdot.
        if (havePrev_) {
            Vec3<T> ds;
            if constexpr (std::numeric_limits<T>::is_exact) {
                // Q-format: S - S_prev is exact (fixed resolution; it differs from the two
                // differences below only by the roundings of lambda e, <= 1 LSB), 3 subtractions;
                // an axis whose error difference is outside [-pi, pi) gets lambda times its wrap.
                ds = s - prevBase_;
                constexpr T pi = static_cast<T>(3.141592653589793);
                for (Eigen::Index i : {Eigen::Index{0}, Eigen::Index{2}}) {
                    const T de = e(i) - prevError_(i);
                    if (!(de < pi) || de < T(-pi)) ds(i) += p_.lambda(i) * T(wrapAngle(de) - de);
                }
            } else {
                // Floating point: S - S_prev of two close values would cancel (S rounded at
                // |S|'s ulp), so the small differences of Theta_dot and of the error are taken
                // first, as precise as their operands.
                ds = (eulerDot - prevBase_) + p_.lambda.cwiseProduct(wrapBankAndHeading<T>(e - prevError_));
            }
            // 0 <= 1 - alpha <= 1: |(1 - alpha) Sdot| <= |Sdot|, in range (range analysis).
            using math::mulUnchecked;
            for (Eigen::Index i = 0; i < 3; ++i) {
                sdotFiltered_(i) = mulUnchecked(sdotKeep_, sdotFiltered_(i)) + sdotGain_ * ds(i);
            }
        }
        if constexpr (std::numeric_limits<T>::is_exact) {
            prevBase_ = s;
        } else {
            prevBase_ = eulerDot;
        }
        prevError_ = e;
        havePrev_ = true;

        out_.s = s;
        out_.sdot = sdotFiltered_;
        out_.eta = bound_(s, sdotFiltered_);
        out_.moment = slidingModeMomentFromTerms(p_, tanhGain_, k, omega, eulerDot, rates.a, s, out_.eta, coeffs_);
        out_.pitchLimited = k.pitchLimited;
        return out_;
    }

    [[nodiscard]] const Output& lastOutput() const noexcept { return out_; }
    [[nodiscard]] const SmcParams<T>& params() const noexcept { return p_; }
    [[nodiscard]] const Bound& bound() const noexcept { return bound_; }

private:
    SmcParams<T> p_;
    Bound bound_;
    T sdotKeep_;
    T sdotGain_;
    T tanhGain_;
    MomentCoefficients<T> coeffs_;  ///< -J and Jy - Jz, Jz - Jx, Jx - Jy
    Vec3<T> target_ = Vec3<T>::Zero();
    Vec3<T> prevBase_ = Vec3<T>::Zero();  ///< the previous S (exact scalars) or Theta_dot (floating point)
    Vec3<T> prevError_ = Vec3<T>::Zero();
    Vec3<T> sdotFiltered_ = Vec3<T>::Zero();
    bool havePrev_ = false;
    Output out_{};
};

/// The paper's fuzzy sliding-mode controller.
template <class T>
using FuzzySmc = SlidingModeController<T, FuzzyBound<T>>;
/// The paper's comparison: the same law with a constant bound.
template <class T>
using Smc = SlidingModeController<T, ConstantBound<T>>;

}  // namespace fsmc::control
