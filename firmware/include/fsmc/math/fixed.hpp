// Q-format fixed-point scalar for the control law: Fixed<FracBits> holds one raw signed integer r
// and stands for r * 2^-FracBits. Every operation rounds to nearest and SATURATES: a result out of
// range clamps to the limit and raises one sticky overflow flag; nothing wraps, nothing is UB.
// Firmware rules: header-only, constexpr, noexcept, no heap, no exceptions, no RTTI, and no
// floating-point operation at run time except inside the explicit float/double conversions (the
// boundary to the float world). Constants written as `constexpr Q16 k{0.25}` or `0.25_q16` are
// converted by the compiler and cost nothing on the target; a bare `Q16(0.25)` inside an
// expression is only folded by the optimiser (at -O0 it calls soft-float helpers) unless:
//
// Compile-time proof hook: with FSMC_FIXED_NO_RUNTIME_FLOAT defined, the float/double constructors
// become consteval (compile-time constants only, `T(0.5)` in generic code still works) and the
// conversions to float/double are deleted, so a translation unit that builds in that mode cannot
// convert between Fixed and floating point at run time, at any -O level. Checked for Cortex-M0
// (arm-none-eabi-g++ -mcpu=cortex-m0 -mthumb -fno-exceptions -fno-rtti, -O0 and -O2): the object
// of mul/div/sin/cos/tan/sec/tanh/sqrt references only __aeabi_lmul and __aeabi_ldivmod, no
// __aeabi_f* / __aeabi_d*. (GCC on ARM prints a harmless -Wpsabi note for class templates passed
// by value; -Wno-psabi silences it.)
#pragma once

#include <compare>
#include <concepts>
#include <cstdint>
#include <limits>
#include <type_traits>
#include <utility>

#ifdef FSMC_FIXED_NO_RUNTIME_FLOAT
#define FSMC_FIXED_FLOAT_CTOR consteval
#else
#define FSMC_FIXED_FLOAT_CTOR constexpr
#endif

namespace fsmc::fixed {

namespace detail {
/// The sticky overflow flag: one per program, set by every saturating operation that clamps.
/// Single global on purpose (the firmware is single-threaded). Not synchronised: do not clear it
/// from an interrupt while the loop may be setting it.
inline constinit bool overflowFlag = false;

/// Set by an unchecked operation (mulUnchecked & co.) whose result did not fit, when the build
/// verifies them (FSMC_FIXED_VERIFY_UNCHECKED); never touched otherwise.
inline constinit bool uncheckedViolationFlag = false;

/// Raises the flag, except during constant evaluation (there results just saturate).
constexpr void raiseOverflow() noexcept {
    if (!std::is_constant_evaluated()) overflowFlag = true;
}

/// Standard integer types (what std::cmp_less & co. accept): no bool, no character types.
template <class I>
concept StdInteger =
    std::integral<I> && !std::same_as<std::remove_cv_t<I>, bool> &&
    !std::same_as<std::remove_cv_t<I>, char> && !std::same_as<std::remove_cv_t<I>, wchar_t> &&
    !std::same_as<std::remove_cv_t<I>, char8_t> && !std::same_as<std::remove_cv_t<I>, char16_t> &&
    !std::same_as<std::remove_cv_t<I>, char32_t>;

/// 2^-f in T, exact (T is a binary floating-point type).
template <class T, int F>
inline constexpr T invScale = T(1) / static_cast<T>(std::int64_t{1} << F);
}  // namespace detail

/// True once an unchecked operation's result was out of range (only in a build that defines
/// FSMC_FIXED_VERIFY_UNCHECKED; the tests do). Sticky; clearUncheckedViolation() resets it.
[[nodiscard]] inline bool uncheckedViolated() noexcept { return detail::uncheckedViolationFlag; }
inline void clearUncheckedViolation() noexcept { detail::uncheckedViolationFlag = false; }

/// True once any Fixed operation or conversion saturated since the last clearOverflow() (sticky).
[[nodiscard]] inline bool overflowed() noexcept { return detail::overflowFlag; }
/// Resets the sticky overflow flag.
inline void clearOverflow() noexcept { detail::overflowFlag = false; }

/// Signed fixed point with FracBits fraction bits in Raw; Wide holds any product of two Raws.
/// Range [lowest, max] = [Raw_min, Raw_max] * 2^-FracBits, resolution (1 LSB) 2^-FracBits.
/// Q16 = Fixed<16>: [-32768, 32767.99998474], LSB 1.52587890625e-5.
template <int FracBits, class Raw = std::int32_t, class Wide = std::int64_t>
class Fixed {
    static_assert(std::is_integral_v<Raw> && std::is_signed_v<Raw>, "Raw must be a signed integer");
    static_assert(std::is_integral_v<Wide> && std::is_signed_v<Wide>, "Wide must be a signed integer");
    static_assert(std::numeric_limits<Wide>::digits >= 2 * std::numeric_limits<Raw>::digits + 1,
                  "Wide must hold the product of two Raw values");
    static_assert(FracBits >= 1 && FracBits < std::numeric_limits<Raw>::digits,
                  "FracBits must leave the value 1.0 representable");

public:
    using RawType = Raw;
    using WideType = Wide;
    static constexpr int fracBits = FracBits;
    static constexpr Raw rawMax = std::numeric_limits<Raw>::max();
    static constexpr Raw rawMin = std::numeric_limits<Raw>::min();
    /// Raw value of 1.0.
    static constexpr Raw rawOne = static_cast<Raw>(Raw{1} << FracBits);

    /// Zero.
    constexpr Fixed() noexcept = default;

    /// From an integer: exact in range, else saturates (and raises the flag at run time).
    template <detail::StdInteger I>
    constexpr explicit Fixed(I v) noexcept : raw_{fromInteger(v)} {}

    /// From float/double/long double: rounds to nearest (ties away from zero), saturates out of
    /// range (+-inf too); NaN gives 0. Flag raised at run time only. Exact at compile time.
    template <std::floating_point T>
    FSMC_FIXED_FLOAT_CTOR explicit Fixed(T v) noexcept : raw_{fromFloating(v)} {}

    /// The value raw * 2^-FracBits.
    [[nodiscard]] static constexpr Fixed fromRaw(Raw raw) noexcept {
        Fixed f;
        f.raw_ = raw;
        return f;
    }
    /// The raw integer.
    [[nodiscard]] constexpr Raw raw() const noexcept { return raw_; }

#ifdef FSMC_FIXED_NO_RUNTIME_FLOAT
    template <std::floating_point T>
    explicit operator T() const noexcept = delete;
#else
    /// To float/double: the nearest T (exact when Raw's digits fit T's mantissa, e.g. Q16 -> double).
    template <std::floating_point T>
    constexpr explicit operator T() const noexcept {
        return static_cast<T>(raw_) * detail::invScale<T, FracBits>;
    }
#endif

    /// To an integer: truncates toward zero (like float -> int); saturates to I's range (flag).
    /// See roundToInt32() in fixed_math.hpp for rounding.
    template <detail::StdInteger I>
    constexpr explicit operator I() const noexcept {
        const Wide t = Wide{raw_} / Wide{rawOne};
        if (std::cmp_greater(t, std::numeric_limits<I>::max())) {
            detail::raiseOverflow();
            return std::numeric_limits<I>::max();
        }
        if (std::cmp_less(t, std::numeric_limits<I>::min())) {
            detail::raiseOverflow();
            return std::numeric_limits<I>::min();
        }
        return static_cast<I>(t);
    }

    /// Largest value (Raw_max LSB), most negative value (Raw_min LSB), 1 LSB.
    [[nodiscard]] static constexpr Fixed max() noexcept { return fromRaw(rawMax); }
    [[nodiscard]] static constexpr Fixed lowest() noexcept { return fromRaw(rawMin); }
    [[nodiscard]] static constexpr Fixed epsilon() noexcept { return fromRaw(Raw{1}); }

    /// Clamps w (a raw value in Wide) to [Raw_min, Raw_max], raising the flag if it had to.
    /// One test: w fits iff it survives the round trip through Raw (the narrowing is modular,
    /// defined in C++20); on a 32-bit core that is one compare of the high word with the low
    /// word's sign instead of two 64-bit compares.
    [[nodiscard]] static constexpr Fixed saturate(Wide w) noexcept {
        if (static_cast<Wide>(static_cast<Raw>(w)) == w) return fromRaw(static_cast<Raw>(w));
        detail::raiseOverflow();
        return w > 0 ? max() : lowest();
    }

    /// round(w * 2^-s), ties away from zero, for 1 <= s < digits(Wide); never overflows for
    /// |w| < Wide_max / 2.
    [[nodiscard]] static constexpr Wide roundShift(Wide w, int s) noexcept {
        return (w + (Wide{1} << (s - 1)) - (w < 0 ? Wide{1} : Wide{0})) >> s;
    }

    /// Saturating sum, difference, negation (-lowest gives max). The sum and the difference test
    /// the processor's overflow flag (adds + bvs on ARM) instead of widening: the same results.
    /// On overflow the exact result has a's sign (a sum overflows only for operands of one sign, a
    /// difference only for operands of opposite signs).
    friend constexpr Fixed operator+(Fixed a, Fixed b) noexcept {
        Raw r{};
        if (!__builtin_add_overflow(a.raw_, b.raw_, &r)) return fromRaw(r);
        detail::raiseOverflow();
        return a.raw_ < 0 ? lowest() : max();
    }
    friend constexpr Fixed operator-(Fixed a, Fixed b) noexcept {
        Raw r{};
        if (!__builtin_sub_overflow(a.raw_, b.raw_, &r)) return fromRaw(r);
        detail::raiseOverflow();
        return a.raw_ < 0 ? lowest() : max();
    }
    friend constexpr Fixed operator-(Fixed a) noexcept { return saturate(-Wide{a.raw_}); }
    friend constexpr Fixed operator+(Fixed a) noexcept { return a; }

    /// Product rounded to nearest (ties away from zero, so (-a)*b == -(a*b)) through Wide:
    /// |error| <= 0.5 LSB in range; saturates otherwise.
    friend constexpr Fixed operator*(Fixed a, Fixed b) noexcept {
        return saturate(roundShift(Wide{a.raw_} * Wide{b.raw_}, FracBits));
    }

    /// Quotient rounded to nearest (ties away from zero): |error| <= 0.5 LSB in range; saturates
    /// otherwise. x/0 gives +max for x > 0, -max for x < 0, 0 for 0/0, and always raises the flag.
    friend constexpr Fixed operator/(Fixed a, Fixed b) noexcept {
        if (b.raw_ == 0) {
            detail::raiseOverflow();
            return a.raw_ > 0 ? max() : (a.raw_ < 0 ? fromRaw(static_cast<Raw>(-rawMax)) : Fixed{});
        }
        const Wide n = Wide{a.raw_} * Wide{rawOne};  // |n| <= 2^(digits(Raw) + FracBits): fits
        const Wide d{b.raw_};
        Wide q = n / d;
        const Wide r = n % d;
        if (2 * (r < 0 ? -r : r) >= (d < 0 ? -d : d)) q += ((n < 0) != (d < 0)) ? -1 : 1;
        return saturate(q);
    }

    /// Unchecked sum, difference and product: the same result as +, - and * whenever that result
    /// is in range, without the saturation test. Only for operations whose range is PROVEN in
    /// range for every input the law accepts (docs/q-format.md, "Range analysis"); out of range
    /// the raw value wraps (two's complement, defined in C++20), it never saturates or flags.
    /// With FSMC_FIXED_VERIFY_UNCHECKED defined (the verifying tests), each one also checks its
    /// result and raises uncheckedViolated() if it did not fit.
    [[nodiscard]] friend constexpr Fixed addUnchecked(Fixed a, Fixed b) noexcept {
        return fromUnchecked(Wide{a.raw_} + Wide{b.raw_});
    }
    [[nodiscard]] friend constexpr Fixed subUnchecked(Fixed a, Fixed b) noexcept {
        return fromUnchecked(Wide{a.raw_} - Wide{b.raw_});
    }
    [[nodiscard]] friend constexpr Fixed mulUnchecked(Fixed a, Fixed b) noexcept {
        return fromUnchecked(roundShift(Wide{a.raw_} * Wide{b.raw_}, FracBits));
    }

    constexpr Fixed& operator+=(Fixed o) noexcept { return *this = *this + o; }
    constexpr Fixed& operator-=(Fixed o) noexcept { return *this = *this - o; }
    constexpr Fixed& operator*=(Fixed o) noexcept { return *this = *this * o; }
    constexpr Fixed& operator/=(Fixed o) noexcept { return *this = *this / o; }

    /// Exact comparisons of the raw values.
    friend constexpr bool operator==(const Fixed&, const Fixed&) noexcept = default;
    friend constexpr std::strong_ordering operator<=>(const Fixed&, const Fixed&) noexcept = default;

private:
    static constexpr Fixed fromUnchecked(Wide w) noexcept {
#ifdef FSMC_FIXED_VERIFY_UNCHECKED
        if ((w > Wide{rawMax} || w < Wide{rawMin}) && !std::is_constant_evaluated()) {
            detail::uncheckedViolationFlag = true;
        }
#endif
        return fromRaw(static_cast<Raw>(w));
    }

    template <class I>
    static constexpr Raw fromInteger(I v) noexcept {
        constexpr Raw hi = static_cast<Raw>(rawMax >> FracBits);  // largest integer in range
        constexpr Raw lo = static_cast<Raw>(rawMin >> FracBits);  // most negative, exact
        if (std::cmp_greater(v, hi)) {
            detail::raiseOverflow();
            return rawMax;
        }
        if (std::cmp_less(v, lo)) {
            detail::raiseOverflow();
            return rawMin;
        }
        return static_cast<Raw>(static_cast<Wide>(v) * Wide{rawOne});
    }

    template <class T>
    static constexpr Raw fromFloating(T v) noexcept {
        if (!(v == v)) {  // NaN
            detail::raiseOverflow();
            return Raw{0};
        }
        // Twice the range: beyond it saturate at once, inside it the truncation fits Wide.
        constexpr T limit = static_cast<T>(Wide{1} << (std::numeric_limits<Raw>::digits + 1));
        const T scaled = v * static_cast<T>(rawOne);  // exact: a power of two
        if (!(scaled < limit)) return saturate(Wide{rawMax} + 1).raw_;
        if (!(scaled > -limit)) return saturate(Wide{rawMin} - 1).raw_;
        Wide t = static_cast<Wide>(scaled);         // toward zero
        const T frac = scaled - static_cast<T>(t);  // exact
        if (frac >= T(0.5))
            ++t;
        else if (frac <= T(-0.5))
            --t;
        return saturate(t).raw_;
    }

    Raw raw_{};
};

/// Q16.16 in 32 bits: range [-32768, 32768), LSB 2^-16.
using Q16 = Fixed<16>;

/// True for any Fixed<...>.
template <class T>
inline constexpr bool isFixed = false;
template <int F, class R, class W>
inline constexpr bool isFixed<Fixed<F, R, W>> = true;

namespace literals {
/// `0.25_q16`, `3_q16`: a Q16 constant converted at compile time (rounded, saturated).
consteval Q16 operator""_q16(long double v) noexcept { return Q16(v); }
consteval Q16 operator""_q16(unsigned long long v) noexcept { return Q16(v); }
}  // namespace literals

}  // namespace fsmc::fixed

/// numeric_limits of a Fixed: exact, bounded, rounds to nearest, no inf/NaN. min() is the most
/// negative value (as for integers, = lowest()); epsilon() is 1 LSB; round_error() is 0.5 (LSB).
template <int F, class R, class W>
class std::numeric_limits<fsmc::fixed::Fixed<F, R, W>> {
    using T = fsmc::fixed::Fixed<F, R, W>;

public:
    static constexpr bool is_specialized = true;
    static constexpr T min() noexcept { return T::lowest(); }
    static constexpr T max() noexcept { return T::max(); }
    static constexpr T lowest() noexcept { return T::lowest(); }
    static constexpr int digits = std::numeric_limits<R>::digits;  // radix-2 digits of Raw
    static constexpr int digits10 = digits * 643 / 2136;           // floor(digits*log10(2))
    static constexpr int max_digits10 = 2 + digits * 643 / 2136;
    static constexpr bool is_signed = true;
    static constexpr bool is_integer = false;
    static constexpr bool is_exact = true;
    static constexpr int radix = 2;
    static constexpr T epsilon() noexcept { return T::epsilon(); }
    static constexpr T round_error() noexcept { return T::fromRaw(static_cast<R>(R{1} << (F - 1))); }
    static constexpr int min_exponent = 0;
    static constexpr int min_exponent10 = 0;
    static constexpr int max_exponent = 0;
    static constexpr int max_exponent10 = 0;
    static constexpr bool has_infinity = false;
    static constexpr bool has_quiet_NaN = false;
    static constexpr bool has_signaling_NaN = false;
    static constexpr std::float_denorm_style has_denorm = std::denorm_absent;
    static constexpr bool has_denorm_loss = false;
    static constexpr T infinity() noexcept { return T{}; }
    static constexpr T quiet_NaN() noexcept { return T{}; }
    static constexpr T signaling_NaN() noexcept { return T{}; }
    static constexpr T denorm_min() noexcept { return T{}; }
    static constexpr bool is_iec559 = false;
    static constexpr bool is_bounded = true;
    static constexpr bool is_modulo = false;
    static constexpr bool traps = false;
    static constexpr bool tinyness_before = false;
    static constexpr std::float_round_style round_style = std::round_to_nearest;
};
