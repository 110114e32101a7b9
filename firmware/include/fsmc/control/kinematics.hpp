// Euler-angle kinematics (11)-(13) of the paper: Theta_dot = M(Theta) * omega, its closed-form
// inverse and the term Mdot(Theta) * omega of the control law. One sin/cos evaluation per angle
// per tick (sinCos, sinCosSec: one range reduction each), shared by all three; no division but the
// single secant.
#pragma once

#include "fsmc/math/scalar.hpp"

namespace fsmc::control {

using math::Vec3;

/// Trigonometric terms of one attitude. theta is limited to [-pitchLimit, pitchLimit] first, so
/// tan and sec stay finite near the +-90 deg singularity of M.
template <class T>
struct AttitudeTrig {
    T sinPhi, cosPhi, sinTheta, cosTheta, tanTheta, secTheta;
    bool pitchLimited;  ///< theta was outside +-pitchLimit and was limited
};

template <class T>
[[nodiscard, gnu::always_inline]] inline AttitudeTrig<T> attitudeTrig(const Vec3<T>& euler, T pitchLimit) noexcept {
    using math::sinCos;
    using math::sinCosSec;
    const T theta = math::clamp(euler(1), T(-pitchLimit), pitchLimit);
    // Two range reductions, four polynomials (or libm calls) and one division (sec) per update.
    const auto phiTrig = sinCos(euler(0));
    const auto thetaTrig = sinCosSec(theta);
    AttitudeTrig<T> t{};
    t.sinPhi = phiTrig.sin;
    t.cosPhi = phiTrig.cos;
    t.sinTheta = thetaTrig.sin;
    t.cosTheta = thetaTrig.cos;
    t.secTheta = thetaTrig.sec;
    // |sin| <= 1 and 0 < sec <= max (|theta| <= pitchLimit < pi/2): |tan| <= sec, in range.
    using math::mulUnchecked;
    t.tanTheta = mulUnchecked(t.sinTheta, t.secTheta);
    t.pitchLimited = !(theta == euler(1));
    return t;
}

/// Theta_dot = M(Theta) omega and the term a = Q sin(phi) + R cos(phi) it is built from (the law
/// reuses a, and theta_dot = b = Q cos(phi) - R sin(phi), in Mdot omega).
template <class T>
struct EulerRateTerms {
    Vec3<T> eulerDot;
    T a;
};

template <class T>
[[nodiscard]] EulerRateTerms<T> eulerRateTerms(const AttitudeTrig<T>& k, const Vec3<T>& omega) noexcept {
    const T a = omega(1) * k.sinPhi + omega(2) * k.cosPhi;  // Q sin(phi) + R cos(phi)
    return {Vec3<T>(omega(0) + k.tanTheta * a, omega(1) * k.cosPhi - omega(2) * k.sinPhi, a * k.secTheta), a};
}

/// Theta_dot = M(Theta) * omega, eqs (11)-(13).
template <class T>
[[nodiscard]] Vec3<T> eulerRates(const AttitudeTrig<T>& k, const Vec3<T>& omega) noexcept {
    return eulerRateTerms(k, omega).eulerDot;
}

/// M^-1(Theta) * v in closed form (no inversion):
/// [1 0 -sin(th); 0 cos(ph) sin(ph)cos(th); 0 -sin(ph) cos(ph)cos(th)] * v, with cos(th) v3 formed
/// once and shared by the second and third rows (six multiplications).
template <class T>
[[nodiscard]] Vec3<T> inverseEulerRates(const AttitudeTrig<T>& k, const Vec3<T>& v) noexcept {
    using math::mulUnchecked;
    // 0 < cos(th) <= 1 (|th| <= pitchLimit < pi/2): |cos(th) v3| <= |v3|, in range for any v3
    // (docs/q-format.md, range analysis). The products with sin(ph), cos(ph) stay checked: a
    // factor of exactly -1 times -32768 would not fit.
    const T c3 = mulUnchecked(k.cosTheta, v(2));
    return Vec3<T>(v(0) - k.sinTheta * v(2), k.cosPhi * v(1) + k.sinPhi * c3, k.cosPhi * c3 - k.sinPhi * v(1));
}

/// Mdot(Theta) * omega from the Euler rates of the same omega (eulerDot = eulerRates(k, omega)) and
/// a = Q sin(phi) + R cos(phi): with theta_dot = b = Q cos(phi) - R sin(phi) and psi_dot = a sec(th),
///   ( th_dot (phi_dot tan(th) + psi_dot sec(th)),  -phi_dot a,  th_dot (phi_dot sec(th) + psi_dot tan(th)) ),
/// seven multiplications and two additions (the general form below needs nine and three). The same
/// values as mDotOmega(k, eulerDot, omega) in exact arithmetic; the roundings differ.
template <class T>
[[nodiscard]] Vec3<T> mDotOmegaFromRates(const AttitudeTrig<T>& k, const Vec3<T>& eulerDot, T a) noexcept {
    const T phiDot = eulerDot(0), thetaDot = eulerDot(1), psiDot = eulerDot(2);
    return Vec3<T>(thetaDot * (phiDot * k.tanTheta + psiDot * k.secTheta), -(phiDot * a),
                   thetaDot * (phiDot * k.secTheta + psiDot * k.tanTheta));
}

/// Mdot(Theta) * omega for any eulerDot, with a = Q sin(phi) + R cos(phi), b = Q cos(phi) - R sin(phi):
/// ( phi_dot tan(th) b + th_dot a sec^2(th),  -phi_dot a,  phi_dot b sec(th) + th_dot tan(th) a sec(th) ).
template <class T>
[[nodiscard]] Vec3<T> mDotOmega(const AttitudeTrig<T>& k, const Vec3<T>& eulerDot,
                                const Vec3<T>& omega) noexcept {
    const T a = omega(1) * k.sinPhi + omega(2) * k.cosPhi;
    const T b = omega(1) * k.cosPhi - omega(2) * k.sinPhi;
    const T phiDot = eulerDot(0);
    const T thetaDotA = eulerDot(1) * a;
    return Vec3<T>(phiDot * k.tanTheta * b + thetaDotA * k.secTheta * k.secTheta,
                   -(phiDot * a),
                   (phiDot * b + thetaDotA * k.tanTheta) * k.secTheta);
}

}  // namespace fsmc::control
