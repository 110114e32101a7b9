// Scalar-generic helpers for the control law. The law is written once, as templates on the scalar
// type T; float (and double in tests) use these overloads, a Q-format type brings its own
// overloads in its namespace and generic code finds them by argument-dependent lookup.
#pragma once

#include <Eigen/Core>

#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>

namespace fsmc::math {

template <class T>
using Vec3 = Eigen::Matrix<T, 3, 1>;
template <class T>
using Mat3 = Eigen::Matrix<T, 3, 3>;

/// Secant 1/cos(x). Generic code calls `sec(x)` unqualified after `using fsmc::math::sec;`.
inline float sec(float x) noexcept { return 1.0f / std::cos(x); }
inline double sec(double x) noexcept { return 1.0 / std::cos(x); }

/// sin and cos of one angle; sin, cos and sec = 1/cos (one division). Q-format types bring their
/// own (one range reduction for all three, fixed_math.hpp); generic code calls them unqualified
/// after `using fsmc::math::sinCos; using fsmc::math::sinCosSec;`. double: std::sin, std::cos.
/// float with newlib (the boards): for |x| <= pi/4 (the law's attitudes near level) fdlibm's
/// float kernels evaluated side by side on one x^2 -- what newlib's sinf and cosf compute there,
/// with the same coefficients and branches, without their two calls, the range test of each and
/// the kernels' tiny-argument branch (whose result the polynomials give anyway) -- and sinf/cosf
/// beyond; newlib's own sincosf just calls the two. Elsewhere (glibc, whose sinf/cosf are more
/// accurate than these kernels: 0.56 against 1.3 ulp without FMA) std::sin and std::cos.
template <class T>
struct SinCosPair {
    T sin, cos;
};
template <class T>
struct SinCosSecTriple {
    T sin, cos, sec;
};

namespace detail {
// The float kernels of fdlibm (k_sinf.c, k_cosf.c as in newlib), for |x| <= pi/4 with no tail
// (y = 0). Their notice: Copyright (C) 1993 by Sun Microsystems, Inc. All rights reserved.
// Developed at SunPro, a Sun Microsystems, Inc. business. Permission to use, copy, modify, and
// distribute this software is freely granted, provided that this notice is preserved.
inline SinCosPair<float> sinCosKernel(float x) noexcept {
    constexpr float s1 = -1.6666667163e-01f, s2 = 8.3333337680e-03f, s3 = -1.9841270114e-04f,
                    s4 = 2.7557314297e-06f, s5 = -2.5050759689e-08f, s6 = 1.5896910177e-10f;
    constexpr float c1 = 4.1666667908e-02f, c2 = -1.3888889225e-03f, c3 = 2.4801587642e-05f,
                    c4 = -2.7557314297e-07f, c5 = 2.0875723372e-09f, c6 = -1.1359647598e-11f;
    const float z = x * x;
    const float v = z * x;
    const float rs = s2 + z * (s3 + z * (s4 + z * (s5 + z * s6)));
    const float sinX = x + v * (s1 + z * rs);
    const float rc = z * (c1 + z * (c2 + z * (c3 + z * (c4 + z * (c5 + z * c6)))));
    const std::uint32_t ix = std::bit_cast<std::uint32_t>(x) & 0x7fffffffU;
    float cosX;
    if (ix < 0x3e99999aU) {  // |x| < 0.3
        cosX = 1.0f - (0.5f * z - z * rc);
    } else {
        // qx = |x| / 4 by the exponent (0.28125 above 0.78125), so 1 - qx is exact.
        const float qx = ix > 0x3f480000U ? 0.28125f : std::bit_cast<float>(ix - 0x01000000U);
        cosX = (1.0f - qx) - ((0.5f * z - qx) - z * rc);
    }
    return {sinX, cosX};
}
/// The largest |x| fdlibm's sinf/cosf hand to the kernels directly (0x3f490fd8, just below pi/4).
inline constexpr std::uint32_t kSinCosKernelMaxBits = 0x3f490fd8U;
}  // namespace detail

inline SinCosPair<float> sinCos(float x) noexcept {
#ifdef _NEWLIB_VERSION
    if ((std::bit_cast<std::uint32_t>(x) & 0x7fffffffU) <= detail::kSinCosKernelMaxBits) {
        return detail::sinCosKernel(x);
    }
#endif
    return {std::sin(x), std::cos(x)};
}
inline SinCosPair<double> sinCos(double x) noexcept { return {std::sin(x), std::cos(x)}; }
inline SinCosSecTriple<float> sinCosSec(float x) noexcept {
    const SinCosPair<float> p = sinCos(x);
    return {p.sin, p.cos, 1.0f / p.cos};
}
inline SinCosSecTriple<double> sinCosSec(double x) noexcept {
    const double c = std::cos(x);
    return {std::sin(x), c, 1.0 / c};
}

/// Round half away from zero to int32, saturating at the int32 limits (NaN gives 0).
template <class F>
[[nodiscard]] inline std::int32_t roundFloatToInt32(F x) noexcept {
#if defined(__x86_64__) || defined(__aarch64__)
    // std::round's value without its libm call (x86-64 without SSE4.1 has no rounding
    // instruction): for |x| < 2^30 the truncation t fits, x - t is exact (the fraction of x), and
    // half away from zero is one step of t. The boards keep the library call (a soft-float core
    // would pay more for the conversions than roundf costs).
    constexpr F safe = static_cast<F>(std::int32_t{1} << 30);
    if (x > -safe && x < safe) {
        const auto t = static_cast<std::int32_t>(x);
        const F frac = x - static_cast<F>(t);
        // Without branches: the fraction's side of +-1/2 is data, a branch on it mispredicts.
        return t + static_cast<std::int32_t>(frac >= F(0.5)) - static_cast<std::int32_t>(frac <= F(-0.5));
    }
#endif
    if (!(x == x)) return 0;  // NaN
    constexpr F lo = static_cast<F>(std::numeric_limits<std::int32_t>::min());
    constexpr F hi = static_cast<F>(std::numeric_limits<std::int32_t>::max());
    const F r = std::round(x);
    if (r <= lo) return std::numeric_limits<std::int32_t>::min();
    if (r >= hi) return std::numeric_limits<std::int32_t>::max();
    return static_cast<std::int32_t>(r);
}
[[nodiscard]] inline std::int32_t roundToInt32(float x) noexcept { return roundFloatToInt32(x); }
[[nodiscard]] inline std::int32_t roundToInt32(double x) noexcept { return roundFloatToInt32(x); }

/// x limited to [lo, hi].
template <class T>
[[nodiscard]] constexpr T clamp(T x, T lo, T hi) noexcept {
    return x < lo ? lo : (hi < x ? hi : x);
}

/// -1, 0 or +1.
template <class T>
[[nodiscard]] constexpr T sign(T x) noexcept {
    const T zero(0);
    return zero < x ? T(1) : (x < zero ? T(-1) : zero);
}

/// The unchecked operations of a Q-format type (fixed.hpp: mulUnchecked & co.) are plain
/// arithmetic for floating point, so the law writes them once for every scalar.
inline float mulUnchecked(float a, float b) noexcept { return a * b; }
inline double mulUnchecked(double a, double b) noexcept { return a * b; }
inline float addUnchecked(float a, float b) noexcept { return a + b; }
inline double addUnchecked(double a, double b) noexcept { return a + b; }
inline float subUnchecked(float a, float b) noexcept { return a - b; }
inline double subUnchecked(double a, double b) noexcept { return a - b; }

/// How a float sample from the HAL becomes the loop's scalar (Q-format types specialise this).
template <class T>
struct ScalarConvert {
    static constexpr T fromFloat(float x) noexcept { return static_cast<T>(x); }
};

/// Arithmetic status of a scalar type. takeOverflow(): did any operation saturate since the last
/// call (and forget it)? Floating point never saturates; Q-format types specialise this.
template <class T>
struct ScalarStatus {
    static bool takeOverflow() noexcept { return false; }
};

}  // namespace fsmc::math
