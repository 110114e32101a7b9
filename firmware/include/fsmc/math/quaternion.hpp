// Attitude quaternion <-> the paper's Euler angles (phi, theta, psi: roll, pitch, yaw, the
// aerospace Z-Y-X sequence, body relative to the local level frame). DroneCAN's ahrs.Solution
// carries the attitude as a quaternion (x, y, z, w), the law flies Euler angles; the conversion
// happens at the sensor boundary, before the sample enters the law's scalar:
//   - eulerFromQuaternion<F>: in floating point (the float law; double in tests);
//   - eulerFromQuaternionFixed<Fx>: with integers only (Q.30 inside, no libm, no float operation),
//     for the Q-format law: the same bits on every processor, so that the Q16 DroneCAN node flies
//     bit-identically on the Cortex-M4 and on the host (a float atan2f differs by an ULP between
//     newlib and glibc, and GCC contracts to FMA on the M4).
//
// For a unit quaternion q = (x, y, z, w) = qz(psi) * qy(theta) * qx(phi):
//   phi   = atan2(2 (w x + y z), 1 - 2 (x^2 + y^2))
//   theta = asin(2 (w y - x z))                      (argument limited to [-1, 1])
//   psi   = atan2(2 (w z + x y), 1 - 2 (y^2 + z^2))
// The quaternion is normalised first (float16 transport leaves |q| off 1 by up to ~1e-3). At the
// pitch limit |theta| = pi/2 (gimbal lock) only psi - phi (theta = +pi/2) or psi + phi
// (theta = -pi/2) is defined: the conversion reports phi = 0 and puts the whole heading into
// psi = -/+ 2 atan2(x, w), wrapped into [-pi, pi]. It switches to that form when
// |2 (w y - x z)| > 1 - 1e-6 (within 0.08 deg of the limit), where the two atan2 formulas lose
// their precision. The law itself never flies there: it limits theta to its pitch_limit (80 deg).
#pragma once

#include "fsmc/math/fixed.hpp"
#include "fsmc/math/fixed_math.hpp"

#include <algorithm>
#include <bit>
#include <climits>
#include <cmath>
#include <cstdint>
#include <optional>

namespace fsmc::math {

template <class F>
struct EulerAngles {
    F phi, theta, psi;  ///< roll, pitch, yaw [rad]
};

template <class F>
struct Quaternion {
    F x, y, z, w;  ///< DroneCAN's order: vector part first
};

/// phi, theta, psi of the attitude `q` (any non-zero norm); nullopt for a zero or non-finite q.
template <class F>
[[nodiscard]] std::optional<EulerAngles<F>> eulerFromQuaternion(Quaternion<F> q) noexcept {
    const F n2 = q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w;
    if (!(n2 > F(0)) || !std::isfinite(n2)) return std::nullopt;
    const F inv = F(1) / std::sqrt(n2);
    q = {q.x * inv, q.y * inv, q.z * inv, q.w * inv};
    constexpr F pi = F(3.14159265358979323846);
    const F sinTheta = F(2) * (q.w * q.y - q.x * q.z);
    constexpr F kLockThreshold = F(1) - F(1e-6);
    if (sinTheta > kLockThreshold || sinTheta < -kLockThreshold) {
        const F theta = sinTheta > F(0) ? pi / F(2) : -pi / F(2);
        F psi = (sinTheta > F(0) ? F(-2) : F(2)) * std::atan2(q.x, q.w);
        if (psi > pi) psi -= F(2) * pi;
        if (psi < -pi) psi += F(2) * pi;
        return EulerAngles<F>{F(0), theta, psi};
    }
    return EulerAngles<F>{std::atan2(F(2) * (q.w * q.x + q.y * q.z), F(1) - F(2) * (q.x * q.x + q.y * q.y)),
                          std::asin(sinTheta),
                          std::atan2(F(2) * (q.w * q.z + q.x * q.y), F(1) - F(2) * (q.y * q.y + q.z * q.z))};
}

namespace detail {
/// A finite float as m * 2^e (|m| < 2^24), read from its bits; false for inf and NaN.
struct FloatParts {
    std::int64_t m;
    int e;
};
[[nodiscard]] constexpr bool floatParts(float v, FloatParts& out) noexcept {
    const auto bits = std::bit_cast<std::uint32_t>(v);
    const int exponent = static_cast<int>((bits >> 23) & 0xFFu);
    const std::uint32_t fraction = bits & 0x7FFFFFu;
    if (exponent == 0xFF) return false;
    const std::int64_t m = exponent == 0 ? std::int64_t{fraction} : std::int64_t{fraction | 0x800000u};
    out = {(bits >> 31) != 0 ? -m : m, exponent == 0 ? -149 : exponent - 150};
    return true;
}
}  // namespace detail

/// phi, theta, psi in the fixed-point type Fx of a unit quaternion given in Q.30 (|q| = 2^30
/// within a few LSB; eulerFromQuaternionFixed normalises into this form, the attitude estimator
/// keeps its quaternion in it), with integers only: the formulas, the gimbal-lock rule and the
/// wrap of eulerFromQuaternion; atan2 in Q.31 (fixed_math.hpp). |error| <= 0.5 LSB + 1e-8 rad
/// away from the lock, for |q| within 2^-20 of 1.
template <class Fx>
requires fixed::isFixed<Fx>
[[nodiscard]] constexpr EulerAngles<Fx> eulerFromUnitQuaternionQ30(std::int64_t x, std::int64_t y, std::int64_t z,
                                                                  std::int64_t w) noexcept {
    using I64 = std::int64_t;
    using U64 = std::uint64_t;
    namespace fd = fixed::detail;
    constexpr I64 one = I64{1} << 30;
    // 2 * (a Q.60 product sum), rounded to Q.30.
    const auto twice = [](I64 v) noexcept { return (v + (I64{1} << 28)) >> 29; };
    I64 s = twice(w * y - x * z);
    s = s > one ? one : (s < -one ? -one : s);
    constexpr I64 kLock = one - 1074;  // (1 - 1e-6) * 2^30
    if (s > kLock || s < -kLock) {
        I64 psi = (s > 0 ? -2 : 2) * fd::atan2Q31(x, w);
        if (psi > fd::kPiQ31) psi -= 2 * fd::kPiQ31;
        if (psi < -fd::kPiQ31) psi += 2 * fd::kPiQ31;
        return EulerAngles<Fx>{Fx{}, fd::fromQ31<Fx>(s > 0 ? fd::kHalfPiQ31 : -fd::kHalfPiQ31), fd::fromQ31<Fx>(psi)};
    }
    const I64 cosTheta = static_cast<I64>(fd::sqrtRounded(static_cast<U64>((I64{1} << 60) - s * s)));
    return EulerAngles<Fx>{fd::fromQ31<Fx>(fd::atan2Q31(twice(w * x + y * z), one - twice(x * x + y * y))),
                           fd::fromQ31<Fx>(fd::atan2Q31(s, cosTheta)),
                           fd::fromQ31<Fx>(fd::atan2Q31(twice(w * z + x * y), one - twice(y * y + z * z)))};
}

/// phi, theta, psi of the attitude `q` (any non-zero norm) in the fixed-point type Fx, computed
/// with integers only: the components are read from their bits and scaled by one power of two so
/// that the largest lies in [2^28, 2^29), normalised by the integer square root into Q.30, and
/// the three angles come from atan2 in Q.31 (fixed_math.hpp), theta as
/// atan2(s, sqrt(1 - s^2)) with s = 2 (w y - x z) (better conditioned than asin near the limit).
/// The same formulas, the same gimbal-lock rule (|s| > 1 - 1e-6, in Q.30) and the same wrap as
/// eulerFromQuaternion. |error| <= 0.5 LSB + 1e-8 rad against the exact angles of the float
/// quaternion away from the lock; nullopt for a zero or non-finite q.
template <class Fx>
requires fixed::isFixed<Fx>
[[nodiscard]] constexpr std::optional<EulerAngles<Fx>> eulerFromQuaternionFixed(const Quaternion<float>& qf) noexcept {
    using I64 = std::int64_t;
    using U64 = std::uint64_t;
    namespace fd = fixed::detail;
    const float in[4] = {qf.x, qf.y, qf.z, qf.w};
    detail::FloatParts parts[4]{};
    int top = INT_MIN;  // the weight of the bit above the largest component's highest bit
    for (int i = 0; i < 4; ++i) {
        if (!detail::floatParts(in[i], parts[i])) return std::nullopt;
        const U64 mag = fd::magnitude(parts[i].m);
        if (mag != 0) top = std::max(top, parts[i].e + static_cast<int>(std::bit_width(mag)));
    }
    if (top == INT_MIN) return std::nullopt;  // all four zero
    I64 c[4];
    for (int i = 0; i < 4; ++i) {
        const int s = parts[i].e - top + 29;  // c = m 2^s: |c| < 2^29, the largest >= 2^28
        const U64 mag = fd::magnitude(parts[i].m);
        const U64 v = s >= 0 ? mag << s : (s > -64 ? mag >> -s : 0);
        c[i] = parts[i].m < 0 ? -static_cast<I64>(v) : static_cast<I64>(v);
    }
    const U64 n2 = static_cast<U64>(c[0] * c[0] + c[1] * c[1] + c[2] * c[2] + c[3] * c[3]);  // < 2^60
    const I64 norm = static_cast<I64>(fd::sqrtRounded(n2));                                   // >= 2^28
    constexpr I64 one = I64{1} << 30;
    const I64 x = fd::divRound(c[0] * one, norm), y = fd::divRound(c[1] * one, norm);
    const I64 z = fd::divRound(c[2] * one, norm), w = fd::divRound(c[3] * one, norm);
    return eulerFromUnitQuaternionQ30<Fx>(x, y, z, w);
}

/// The unit quaternion qz(psi) * qy(theta) * qx(phi) of the Euler angles `e`.
template <class F>
[[nodiscard]] Quaternion<F> quaternionFromEuler(const EulerAngles<F>& e) noexcept {
    const F cr = std::cos(e.phi / F(2)), sr = std::sin(e.phi / F(2));
    const F cp = std::cos(e.theta / F(2)), sp = std::sin(e.theta / F(2));
    const F cy = std::cos(e.psi / F(2)), sy = std::sin(e.psi / F(2));
    return Quaternion<F>{sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy,
                         cr * cp * cy + sr * sp * sy};
}

}  // namespace fsmc::math
