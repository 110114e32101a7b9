// Scalar-generic helpers for the control law. The law is written once, as templates on the scalar
// type T; float (and double in tests) use these overloads, a Q-format type brings its own
// overloads in its namespace and generic code finds them by argument-dependent lookup.
#pragma once

#include <Eigen/Core>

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
/// after `using fsmc::math::sinCos; using fsmc::math::sinCosSec;`. The values equal
/// std::sin(x), std::cos(x) and sec(x) bit for bit.
template <class T>
struct SinCosPair {
    T sin, cos;
};
template <class T>
struct SinCosSecTriple {
    T sin, cos, sec;
};
inline SinCosPair<float> sinCos(float x) noexcept { return {std::sin(x), std::cos(x)}; }
inline SinCosPair<double> sinCos(double x) noexcept { return {std::sin(x), std::cos(x)}; }
inline SinCosSecTriple<float> sinCosSec(float x) noexcept {
    const float c = std::cos(x);
    return {std::sin(x), c, 1.0f / c};
}
inline SinCosSecTriple<double> sinCosSec(double x) noexcept {
    const double c = std::cos(x);
    return {std::sin(x), c, 1.0 / c};
}

/// Round half away from zero to int32, saturating at the int32 limits (NaN gives 0).
template <class F>
[[nodiscard]] inline std::int32_t roundFloatToInt32(F x) noexcept {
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
