// Everything the control templates need to run in Q16.16: the type, its integer-only math, its
// Eigen traits, and its arithmetic status for the loop. Include this one header for Q-format.
#pragma once

#include "fsmc/math/fixed.hpp"
#include "fsmc/math/fixed_eigen.hpp"
#include "fsmc/math/fixed_math.hpp"
#include "fsmc/math/scalar.hpp"

#include <bit>
#include <cstdint>

namespace fsmc::fixed {

/// An IEEE-754 binary32 value to Fixed with integer operations only (the float is read as bits):
/// round to nearest, ties away from zero, saturating with the flag, NaN gives 0 with the flag.
/// Equal to Fixed(float) for every input; used where a float sample enters the Q path (the HAL
/// boundary), so that the Q path performs no floating-point operation at all.
template <class FixedT>
[[nodiscard]] constexpr FixedT fromFloatBits(float x) noexcept {
    using Wide = typename FixedT::WideType;
    const auto bits = std::bit_cast<std::uint32_t>(x);
    const bool negative = (bits >> 31) != 0;
    const int exponent = static_cast<int>((bits >> 23) & 0xFFu);
    const std::uint32_t fraction = bits & 0x7FFFFFu;
    if (exponent == 0xFF) {  // inf or NaN
        if (fraction != 0) {
            detail::raiseOverflow();
            return FixedT();
        }
        return FixedT::saturate(negative ? Wide{FixedT::rawMin} - 1 : Wide{FixedT::rawMax} + 1);
    }
    if (exponent == 0) return FixedT();  // zero or subnormal (< 2^-126): rounds to 0
    if constexpr (FixedT::fracBits <= 23 && sizeof(typename FixedT::RawType) == 4) {
        // |x| < 2^(31 - F): the magnitude fits 31 bits, the same steps in 32-bit integers
        // (the IMU's and magnetometer's samples, every one: no 64-bit shift on a 32-bit core).
        const int shift32 = exponent - 150 + FixedT::fracBits;
        if (shift32 <= 7) {  // m < 2^24, so m << 7 < 2^31: no saturation, the same value
            const std::uint32_t m32 = fraction | 0x800000u;
            std::uint32_t mag32 = 0;
            if (shift32 >= 0) mag32 = m32 << shift32;
            else if (shift32 >= -25) mag32 = (m32 + (std::uint32_t{1} << (-shift32 - 1))) >> (-shift32);
            const auto r = static_cast<std::int32_t>(mag32);
            return FixedT::fromRaw(static_cast<typename FixedT::RawType>(negative ? -r : r));
        }
    }
    // |x| = m * 2^(exponent - 150), m in [2^23, 2^24); raw = |x| * 2^F = m * 2^shift.
    const Wide m = static_cast<Wide>(fraction | 0x800000u);
    const int shift = exponent - 150 + FixedT::fracBits;
    Wide magnitude;
    if (shift >= 0) {
        if (shift > 38) return FixedT::saturate(negative ? Wide{FixedT::rawMin} - 1 : Wide{FixedT::rawMax} + 1);
        magnitude = m << shift;
    } else if (shift < -25) {
        return FixedT();
    } else {
        magnitude = (m + (Wide{1} << (-shift - 1))) >> (-shift);  // half away from zero
    }
    return FixedT::saturate(negative ? -magnitude : magnitude);
}

}  // namespace fsmc::fixed

namespace fsmc::math {

/// Float samples enter the Q path bit-wise, without a floating-point operation.
template <int F, class R, class W>
struct ScalarConvert<fixed::Fixed<F, R, W>> {
    static constexpr fixed::Fixed<F, R, W> fromFloat(float x) noexcept {
        return fixed::fromFloatBits<fixed::Fixed<F, R, W>>(x);
    }
};

/// The sticky saturation flag of the Fixed types, read and cleared once per loop tick.
template <int F, class R, class W>
struct ScalarStatus<fixed::Fixed<F, R, W>> {
    static bool takeOverflow() noexcept {
        const bool f = fixed::overflowed();
        fixed::clearOverflow();
        return f;
    }
};

}  // namespace fsmc::math

namespace fsmc {
using fixed::Q16;
}  // namespace fsmc
