// Integer-only elementary functions of Fixed, as free functions in fsmc::fixed so that generic code
// written as `using std::sin; sin(x)` finds them by argument-dependent lookup. constexpr, noexcept,
// no floating point, no writable table: the few coefficients are constexpr integers (flash).
//
// Method. sin/cos/tan/sec: |x| * 2/pi with a 64-bit constant gives the phase in quarter turns
// (Q.32, within 0.6 * 2^-32 quarter turn for every representable x, no float, no 128-bit), folded
// to an octant and fed to a minimax polynomial (sin: 5 odd terms, cos: 5 even terms; Q.31
// coefficients, Q.32 argument and result; internal error <= 1.6 * 2^-32). tanh: (1 - e)/(1 + e),
// e = exp(-2|x|) = 2^-k * exp(-r), |r| <= ln2/2, degree-7 minimax (internal error <= 1.3 * 2^-32).
// sqrt: integer square root of raw * 2^F (Newton on its top 32 bits, then the rest bit by bit),
// correctly rounded. The Q.32 cores sit far below 1 LSB, so for F <= 24 results are (all but)
// correctly rounded.
//
// Guaranteed maximum absolute error over the WHOLE input range (every raw value), against the
// exact function of the exact input; LSB = 2^-F (Q16: 1.526e-5). Swept in tests/test_fixed.cpp
// for Q16, Q24 (and Q30 / 16-bit raw), measured maxima in brackets:
//   sin, cos   <= 0.5 LSB + 2^-29       Q16: <= 7.65e-6 (0.500 LSB)  Q24: (0.508 LSB)  Q30: (0.97 LSB)
//   tanh       <= 0.5 LSB + 2^-29       Q16: <= 7.65e-6 (0.500 LSB)  Q24: (0.504 LSB)
//              exactly +-1 for |x| >= 12, exactly 0 at 0, tanh(x) == x for tiny x; odd.
//   sqrt       <= 0.5 LSB (correctly rounded); x < 0 gives 0 and raises the flag.
//   atan2      <= 0.5 LSB + 3e-9 (octant fold, then an odd series in Q.31); 0 at (0, 0); odd in y.
//   tan, sec   <= 0.5 LSB + 2^-29 * sec^2(x), for every x whose result is in range; closer to a
//              pole (pi/2 + k pi) the result saturates (max or lowest, flag raised).
//     pitch range |x| <= 1.4 rad (sec^2 <= 34.8): |err| <= 0.5 LSB + 6.5e-8, so
//              sec: relative error <= 0.5 LSB + 6.5e-8      (Q16: 7.7e-6;  measured 7.63e-6)
//              tan: relative error <= (0.5 LSB + 6.5e-8) / |tan x|
//                   (Q16: <= 7.8e-5 for |x| >= 0.1, measured 7.5e-5; <= 1.4e-6 at |x| = 1.4)
//   abs, floor, ceil, roundToInt32: exact (abs(lowest) and ceil above the largest integer saturate).
// sin(-x) == -sin(x), cos(-x) == cos(x), tan(-x) == -tan(x) exactly (magnitude-based reduction).
#pragma once

#include <array>
#include <bit>
#include <cstddef>
#include <cstdint>

#include "fsmc/math/fixed.hpp"

namespace fsmc::fixed {

namespace detail {
using I64 = std::int64_t;
using U64 = std::uint64_t;

/// Raw Fixed types the math supports: Raw of at most 32 bits (so FracBits <= 30).
template <class R>
inline constexpr bool mathRaw = sizeof(R) <= 4;

/// round(a*b * 2^-s), ties up; caller keeps |a*b| < 2^62.
constexpr I64 mulShift(I64 a, I64 b, int s) noexcept { return (a * b + (I64{1} << (s - 1))) >> s; }

/// 2/pi * 2^64, rounded (0xA2F9836E4E441529FC...).
inline constexpr U64 kTwoOverPiQ64 = 0xA2F9836E4E44152AULL;
/// sin(pi/2 z) ~ z * sum c_i z^(2i), z in [0, 1/2]: minimax, |error| 6.2e-12. Q.31.
inline constexpr std::array<I64, 5> kSinQ31 = {3373259426, -1387197335, 171138545, -10053087, 339985};
/// cos(pi/2 z) ~ sum c_i z^(2i), z in [0, 1/2]: minimax, |error| 4.7e-11. Q.31.
inline constexpr std::array<I64, 5> kCosQ31 = {2147483648, -2649351738, 544750467, -44796662, 1940534};
/// exp(-r) ~ sum c_i r^i, |r| <= ln2/2: minimax, |error| 4.0e-11. Q.31.
inline constexpr std::array<I64, 8> kExpQ31 = {2147483648, -2147483648, 1073741847, -357913948,
                                               89477522,   -17895515,   2995435,    -427868};
inline constexpr I64 kLn2Q40 = 762123384786;  // ln2 * 2^40
inline constexpr I64 kInvLn2Q16 = 94548;      // 2^16 / ln2

/// Horner tail sum_{i>=1} c_i x^(i-1) of Q.31 coefficients at x (Q.32, |x| <= 2^31); Q.31.
template <std::size_t N>
constexpr I64 hornerTail(const std::array<I64, N>& c, I64 x) noexcept {
    I64 p = c[N - 1];
    for (std::size_t i = N - 1; i-- > 1;) p = c[i] + mulShift(p, x, 32);
    return p;
}
/// sum c_i x^i in Q.32 (one more bit than the Q.31 coefficients).
template <std::size_t N>
constexpr I64 polyQ32(const std::array<I64, N>& c, I64 x) noexcept {
    return 2 * c[0] + mulShift(hornerTail(c, x), x, 31);
}

/// The reference forms of the octant polynomials below, in 64-bit products throughout (the tests
/// check that the 32-bit forms give the same values for every argument).
constexpr I64 sinOctantReference(I64 z) noexcept {
    const I64 w = mulShift(z, z, 32);
    const I64 p = kSinQ31[0] + mulShift(hornerTail(kSinQ31, w), w, 32);  // Q.31, < 2^31.7
    return mulShift(p, z, 31);
}
constexpr I64 cosOctantReference(I64 z) noexcept { return polyQ32(kCosQ31, mulShift(z, z, 32)); }

/// round(a b 2^-32) for 32-bit a, b: mulShift(a, b, 32) through one 32 x 32 -> 64 multiply
/// (smull), where the 64-bit form costs three multiplies on a 32-bit core.
constexpr std::int32_t mulShift32(std::int32_t a, std::int32_t b) noexcept {
    return static_cast<std::int32_t>((I64{a} * I64{b} + (I64{1} << 31)) >> 32);
}

/// x^2 in Q.32 for a Q.32 z in [0, 2^31]: in [0, 2^30].
constexpr std::int32_t squareQ32(I64 z) noexcept {
    const auto u = static_cast<std::uint32_t>(z);
    return static_cast<std::int32_t>((U64{u} * U64{u} + (U64{1} << 31)) >> 32);
}

/// sin(pi/2 z), cos(pi/2 z) for z in [0, 2^31] (Q.32, i.e. [0, 1/2] quarter turn); Q.32 results.
/// Horner in 32-bit operands: for w = z^2 in [0, 2^30] every partial sum of the tails fits int32
/// (sin: within [-1.39e9, 1.72e8]; cos up to its last step, which is in [-2.65e9, -2.51e9] and
/// multiplies as a negated magnitude), the sine's head p = c0 + ... in [3.02e9, 3.38e9] is a
/// uint32. Exactly the reference forms above, in a third of the multiplies.
constexpr I64 sinOctant32(I64 z) noexcept {
    const std::int32_t w = squareQ32(z);
    std::int32_t t = static_cast<std::int32_t>(kSinQ31[4]);
    t = static_cast<std::int32_t>(kSinQ31[3]) + mulShift32(t, w);
    t = static_cast<std::int32_t>(kSinQ31[2]) + mulShift32(t, w);
    t = static_cast<std::int32_t>(kSinQ31[1]) + mulShift32(t, w);
    const auto p = static_cast<std::uint32_t>(kSinQ31[0] + mulShift32(t, w));
    return static_cast<I64>((U64{p} * U64{static_cast<std::uint32_t>(z)} + (U64{1} << 30)) >> 31);
}
constexpr I64 cosOctant32(I64 z) noexcept {
    const std::int32_t w = squareQ32(z);
    std::int32_t t = static_cast<std::int32_t>(kCosQ31[4]);
    t = static_cast<std::int32_t>(kCosQ31[3]) + mulShift32(t, w);
    t = static_cast<std::int32_t>(kCosQ31[2]) + mulShift32(t, w);
    const auto m = static_cast<std::uint32_t>(-(kCosQ31[1] + mulShift32(t, w)));  // the tail's magnitude
    const I64 prod = -static_cast<I64>(U64{m} * U64{static_cast<std::uint32_t>(w)});
    return 2 * kCosQ31[0] + ((prod + (I64{1} << 30)) >> 31);
}

/// c + round(t w 2^-32) as one rounded shift: (t w + c 2^32 + 2^31) >> 32, exact (the added
/// c 2^32 leaves the low word alone). The sum is formed modulo 2^64 and is, as an integer, the
/// true value whenever that fits int64, which it does for every Horner step below (|c| < 2^31,
/// |t w| < 2^61).
constexpr I64 hornerStep64(I64 t, I64 w, I64 c) noexcept {
    return static_cast<I64>(static_cast<U64>(t * w) + (static_cast<U64>(c) << 32) + (U64{1} << 31)) >> 32;
}

/// The same values as sinOctant32 / cosOctant32 (the same products, the same roundings), for a
/// 64-bit core: the partial sums stay in 64-bit registers (no narrowing and re-widening between
/// the steps) and each coefficient rides on the rounding constant, so a Horner step is one
/// multiply, one add and one shift. The sine's head c0 + round(t w 2^-32) is in [3.02e9, 3.38e9]:
/// the unsigned sum c0 2^32 + t w + 2^31 is below 2^64, so its high word is that head. The
/// cosine's last step keeps its own form (c1 2^32 does not fit 64 bits).
constexpr I64 sinOctant64(I64 z) noexcept {
    const I64 w = squareQ32(z);
    I64 t = kSinQ31[4];
    t = hornerStep64(t, w, kSinQ31[3]);
    t = hornerStep64(t, w, kSinQ31[2]);
    t = hornerStep64(t, w, kSinQ31[1]);
    const U64 p = (static_cast<U64>(t * w) + (static_cast<U64>(kSinQ31[0]) << 32) + (U64{1} << 31)) >> 32;
    return static_cast<I64>((p * static_cast<U64>(z) + (U64{1} << 30)) >> 31);
}
constexpr I64 cosOctant64(I64 z) noexcept {
    const I64 w = squareQ32(z);
    I64 t = kCosQ31[4];
    t = hornerStep64(t, w, kCosQ31[3]);
    t = hornerStep64(t, w, kCosQ31[2]);
    const U64 m = static_cast<U64>(-(kCosQ31[1] + ((t * w + (I64{1} << 31)) >> 32)));  // the tail's magnitude
    const I64 prod = -static_cast<I64>(m * static_cast<U64>(w));
    return 2 * kCosQ31[0] + ((prod + (I64{1} << 30)) >> 31);
}

/// The octant polynomials in the form that suits the core: 32-bit operands (one smull/umull each
/// on a Cortex-M) or 64-bit registers. Both equal the reference forms (test_fixed checks both).
constexpr I64 sinOctant(I64 z) noexcept { return sizeof(void*) < 8 ? sinOctant32(z) : sinOctant64(z); }
constexpr I64 cosOctant(I64 z) noexcept { return sizeof(void*) < 8 ? cosOctant32(z) : cosOctant64(z); }

/// Phase of |x| = mag * 2^-F rad in quarter turns, Q.32 (only the low 34 bits matter), mag <= 2^31.
template <int F>
constexpr U64 quarterTurns(U64 mag) noexcept {
    // mag < 2^32: mag * (2/pi * 2^64) >> 32 without 128-bit arithmetic; < 2^64.
    const U64 s = mag * (kTwoOverPiQ64 >> 32) + ((mag * (kTwoOverPiQ64 & 0xFFFFFFFFULL)) >> 32);
    return (s + (U64{1} << (F - 1))) >> F;  // rounded: |error| < 0.6 * 2^-32 quarter turn
}

/// sin(pi/2 t) for a phase t in quarter turns (Q.32, taken modulo 4); Q.32 result in [-1, 1].
constexpr I64 sinTurns(U64 t) noexcept {
    constexpr U64 half = U64{1} << 31;
    constexpr U64 one = U64{1} << 32;
    const unsigned quadrant = static_cast<unsigned>(t >> 32) & 3U;
    const U64 f = t & (one - 1);
    const bool odd = (quadrant & 1U) != 0;  // quadrants 1, 3 follow the cosine
    I64 v;
    if (f <= half)
        v = odd ? cosOctant(static_cast<I64>(f)) : sinOctant(static_cast<I64>(f));
    else
        v = odd ? sinOctant(static_cast<I64>(one - f)) : cosOctant(static_cast<I64>(one - f));
    return (quadrant & 2U) != 0 ? -v : v;
}

/// exp(-y) for y >= 0, y < 2^38 (Q.32); Q.32 result.
constexpr I64 expNegQ32(I64 y) noexcept {
    I64 k = (y * kInvLn2Q16 + (I64{1} << 47)) >> 48;  // ~round(y / ln2), may be off by one
    I64 r = y * 256 - k * kLn2Q40;                    // Q.40, exact
    if (r > kLn2Q40 / 2) {
        r -= kLn2Q40;
        ++k;
    } else if (r < -kLn2Q40 / 2) {
        r += kLn2Q40;
        --k;
    }
    const I64 e = polyQ32(kExpQ31, (r + 128) >> 8);  // exp(-r), Q.32, in [0.70, 1.42]
    if (k == 0) return e;
    if (k > 40) return 0;
    return (e + (I64{1} << (k - 1))) >> k;
}

/// q saturated into Fx (flag).
template <class Fx>
constexpr Fx saturateFromI64(I64 q) noexcept {
    // Pre-clamp so that a narrow Wide (16-bit Raw) cannot wrap; saturate() then raises the flag.
    if (q > I64{Fx::rawMax}) q = I64{Fx::rawMax} + 1;
    if (q < I64{Fx::rawMin}) q = I64{Fx::rawMin} - 1;
    return Fx::saturate(static_cast<typename Fx::WideType>(q));
}

/// round(n / d), ties away from zero, d != 0, saturated into Fx (flag).
template <class Fx>
constexpr Fx divToFixed(I64 n, I64 d) noexcept {
    I64 q = n / d;
    const I64 r = n % d;
    if (2 * (r < 0 ? -r : r) >= (d < 0 ? -d : d)) q += ((n < 0) != (d < 0)) ? -1 : 1;
    return saturateFromI64<Fx>(q);
}

/// Quotient and remainder of a 64-bit by a 32-bit unsigned division whose quotient fits 32 bits.
struct DivU32 {
    std::uint32_t q, r;
};

/// floor(n / d) and n mod d for 0 < d < 2^32 and n < d * 2^32 (so the quotient fits 32 bits), with
/// 32-bit divisions only (Knuth's algorithm D in 16-bit digits, Hacker's Delight's divlu): two
/// hardware divides on a Cortex-M3/M4 instead of libgcc's 64-bit __aeabi_uldivmod. Exact.
constexpr DivU32 divU64ByU32(U64 n, std::uint32_t d) noexcept {
    using U32 = std::uint32_t;
    constexpr U32 b = 0x10000U;
    const int s = std::countl_zero(d);  // normalise: the divisor's top bit set
    const U32 v = d << s;
    const U32 vn1 = v >> 16, vn0 = v & 0xFFFFU;
    const auto u1 = static_cast<U32>(n >> 32), u0 = static_cast<U32>(n);
    const U32 un32 = s == 0 ? u1 : (u1 << s) | (u0 >> (32 - s));  // < v: u1 < d
    const U32 un10 = u0 << s;
    const U32 un1 = un10 >> 16, un0 = un10 & 0xFFFFU;
    U32 q1 = un32 / vn1;
    U32 rhat = un32 - q1 * vn1;
    while (q1 >= b || q1 * vn0 > ((rhat << 16) | un1)) {
        --q1;
        rhat += vn1;
        if (rhat >= b) break;
    }
    const U32 un21 = (un32 << 16) + un1 - q1 * v;  // modulo 2^32: the true value is < v
    U32 q0 = un21 / vn1;
    rhat = un21 - q0 * vn1;
    while (q0 >= b || q0 * vn0 > ((rhat << 16) | un0)) {
        --q0;
        rhat += vn1;
        if (rhat >= b) break;
    }
    return {(q1 << 16) | q0, ((un21 << 16) + un0 - q0 * v) >> s};
}

/// A Q.32 value (|v| <= 2^33) rounded into Fx.
template <class Fx>
constexpr Fx fromQ32(I64 v) noexcept {
    constexpr int s = 32 - Fx::fracBits;
    return Fx::fromRaw(static_cast<typename Fx::RawType>((v + (I64{1} << (s - 1)) - (v < 0 ? 1 : 0)) >> s));
}

template <class R>
constexpr U64 magnitude(R raw) noexcept {
    return raw < 0 ? U64{0} - static_cast<U64>(static_cast<I64>(raw)) : static_cast<U64>(raw);
}

/// floor(sqrt(m)) for a 32-bit m: Newton's iteration from 2^ceil(bits(m) / 2) >= sqrt(m), which
/// falls monotonically to the floor (one hardware division per step, at most 6 steps).
constexpr std::uint32_t sqrtFloor32(std::uint32_t m) noexcept {
    if (m == 0) return 0;
    std::uint32_t x = std::uint32_t{1} << ((33 - std::countl_zero(m)) / 2);  // x <= 2^16
    while (true) {
        const std::uint32_t y = (x + m / x) >> 1;
        if (y >= x) return x;
        x = y;
    }
}

/// round(sqrt(n)), n < 2^62 (the correctly rounded integer root). Without a 64-bit division: the
/// top of n (shifted right by an even 2s until it fits 32 bits) gives r = floor(sqrt(n >> 2s)) 2^s,
/// and floor(sqrt(n)) - r < 2^s is found bit by bit with exact 32 x 32 -> 64-bit squares; then
/// n - root^2 > root  <=>  sqrt(n) > root + 1/2. The same result as the bit-by-bit root (the
/// tests compare them), at about a fifth of the instructions on a Cortex-M for n near 2^34.
constexpr U64 sqrtRounded(U64 n) noexcept {
    const int bits = 64 - std::countl_zero(n);
    const int half = bits > 32 ? (bits - 31) / 2 : 0;  // n >> 2 half < 2^32
    std::uint32_t root = sqrtFloor32(static_cast<std::uint32_t>(n >> (2 * half))) << half;
    for (int i = half; i-- > 0;) {
        const std::uint32_t t = root + (std::uint32_t{1} << i);  // < 2^31 + 2^15
        if (U64{t} * t <= n) root = t;
    }
    return n - U64{root} * root > root ? U64{root} + 1 : U64{root};
}

/// round(n / d) for d > 0, ties away from zero.
constexpr I64 divRound(I64 n, I64 d) noexcept {
    return n >= 0 ? (n + d / 2) / d : -((-n + d / 2) / d);
}

/// atan(u) for |u| <= tan(pi/12) (Q.31 in and out): the odd Taylor series to u^15, whose
/// truncation error there is below 1.2e-11 rad. Coefficients (-1)^k / (2k + 1), Q.31.
inline constexpr std::array<I64, 8> kAtanQ31 = {2147483648, -715827883, 429496730, -306783378,
                                                238609294,  -195225786, 165191050, -143165577};
inline constexpr I64 kPiQ31 = 6746518852;        // pi * 2^31
inline constexpr I64 kHalfPiQ31 = 3373259426;    // pi/2 * 2^31
inline constexpr I64 kSixthPiQ31 = 1124419809;   // pi/6 * 2^31
inline constexpr I64 kSqrt3Q31 = 3719550787;     // sqrt(3) * 2^31
inline constexpr I64 kTanTwelfthPiQ31 = 575416509;  // tan(pi/12) * 2^31

constexpr I64 atanSmallQ31(I64 u) noexcept {
    const I64 w = mulShift(u, u, 31);
    I64 p = kAtanQ31[kAtanQ31.size() - 1];
    for (std::size_t i = kAtanQ31.size() - 1; i-- > 0;) p = kAtanQ31[i] + mulShift(p, w, 31);
    return mulShift(p, u, 31);
}

/// atan2(y, x) in radians, Q.31 (|result| <= pi), for any integers |x|, |y| <= 2^31 in the same
/// scale (only their ratio matters); atan2(0, 0) = 0. The ratio min/max (Q.31, rounded) is folded
/// to |u| <= tan(pi/12) by atan(t) = pi/6 + atan((sqrt(3) t - 1) / (sqrt(3) + t)), then the
/// series: |error| < 3e-9 rad. Odd in y exactly (the sign is applied to the magnitude's angle).
constexpr I64 atan2Q31(I64 y, I64 x) noexcept {
    if (x == 0 && y == 0) return 0;
    const U64 ax = magnitude(x), ay = magnitude(y);
    const bool swap = ay > ax;
    const U64 n = swap ? ax : ay, d = swap ? ay : ax;  // n <= d, d > 0
    const I64 t = static_cast<I64>(((n << 31) + d / 2) / d);  // tan of the octant angle, Q.31 in [0, 2^31]
    I64 a;
    if (t > kTanTwelfthPiQ31) {
        const I64 num = mulShift(kSqrt3Q31, t, 31) - (I64{1} << 31);  // |num| < 2^31
        a = kSixthPiQ31 + atanSmallQ31(divRound(num * (I64{1} << 31), kSqrt3Q31 + t));
    } else {
        a = atanSmallQ31(t);
    }
    if (swap) a = kHalfPiQ31 - a;
    if (x < 0) a = kPiQ31 - a;
    return y < 0 ? -a : a;
}

/// round(sqrt(n)) for n < 2^62, the same value as sqrtRounded(n), by Newton's iteration on
/// integers from `seed` (the caller's previous root: the attitude estimator's cos(theta) changes
/// little from one sample to the next), 64/32-bit divisions by divU64ByU32 only: two or three
/// divisions from a close seed, where sqrtRounded's bit loop costs ~500 instructions on a
/// Cortex-M3. A seed of 0 (or one too small for the first quotient to fit 32 bits) starts from
/// 2^ceil(bits(n)/2) >= sqrt(n). Exact for any seed: one step from any x > 0 lands on or above
/// floor(sqrt(n)) (the integer AM-GM), the steps then descend to it and stop.
constexpr U64 sqrtRoundedFrom(U64 n, U64 seed) noexcept {
    if (n == 0) return 0;
    U64 x = seed;
    if (x == 0 || x > 0xFFFF'FFFFULL || (n >> 32) >= x) x = U64{1} << ((std::bit_width(n) + 1) / 2);
    if (x > 0xFFFF'FFFFULL) x = 0xFFFF'FFFFULL;  // sqrt(n) < 2^31 for n < 2^62
    x = (x + divU64ByU32(n, static_cast<std::uint32_t>(x)).q) >> 1;  // now >= floor(sqrt(n))
    for (;;) {
        const U64 y = (x + divU64ByU32(n, static_cast<std::uint32_t>(x)).q) >> 1;
        if (y >= x) break;
        x = y;
    }
    return n - x * x > x ? x + 1 : x;  // n - x^2 > x  <=>  sqrt(n) > x + 1/2
}

/// atan(t) / t ~ sum c_k t^(2k) for t in [0, 1]: a near-minimax fit at the Chebyshev nodes of t^2,
/// |t sum - atan(t)| < 9.8e-9 rad. Q.31.
inline constexpr std::array<std::int32_t, 9> kAtanFitQ31 = {2147483609, -715821513, 429322183, -304895386, 228027773, -160134738, 90489858, -33782600, 5940549};

/// atan2(y, x) in radians, Q.31 (|result| <= pi), for |x|, |y| < 2^31 in the same scale; atan2(0,
/// 0) = 0; odd in y for y != 0 (pi at y = 0, x < 0). The cheap form for the attitude estimator's Euler angles: one
/// division (the octant ratio, by divU64ByU32: 32-bit divides) and a degree-17 odd polynomial on
/// [0, 1] in 32 x 32-bit products: |error| < 2e-8 rad. About half of atan2Q31's cost on a
/// Cortex-M3; not bit-equal to it (atan2Q31 stays what the other conversions use).
constexpr I64 atan2Q31Fast(I64 y, I64 x) noexcept {
    if (x == 0 && y == 0) return 0;
    const U64 ax = magnitude(x), ay = magnitude(y);
    const bool swap = ay > ax;
    const U64 n = swap ? ax : ay, d = swap ? ay : ax;  // n <= d, 0 < d < 2^31
    // t = n / d in Q.31, rounded: the dividend (n 2^31 + d/2) < d 2^32; t in [0, 2^31].
    const U64 t = divU64ByU32((n << 31) + (d >> 1), static_cast<std::uint32_t>(d)).q;
    const auto w = static_cast<std::int32_t>((t * t + (U64{1} << 31)) >> 32);  // t^2, Q.30
    std::int32_t p = kAtanFitQ31[8];
    for (std::size_t k = 8; k-- > 0;) {
        p = static_cast<std::int32_t>(kAtanFitQ31[k] + ((I64{p} * I64{w} + (I64{1} << 29)) >> 30));
    }
    I64 a = (static_cast<I64>(t) * I64{p} + (I64{1} << 30)) >> 31;
    if (swap) a = kHalfPiQ31 - a;
    if (x < 0) a = kPiQ31 - a;
    return y < 0 ? -a : a;
}

/// A Q.31 value rounded (half away from zero) into Fx, saturating.
template <class Fx>
constexpr Fx fromQ31(I64 v) noexcept {
    constexpr int s = 31 - Fx::fracBits;
    const I64 m = v < 0 ? -v : v;
    I64 r = s > 0 ? (m + (I64{1} << (s > 0 ? s - 1 : 0))) >> s : m;
    if (r > I64{Fx::rawMax}) r = I64{Fx::rawMax} + 1;  // pre-clamp: a 16-bit Raw's Wide cannot wrap
    return Fx::saturate(static_cast<typename Fx::WideType>(v < 0 ? -r : r));
}

/// sin and cos of the angle raw * 2^-F from one range reduction, Q.32 (sin with the angle's sign):
/// what tan, sec and the pairs below share with sin() and cos().
struct SinCosQ32 {
    I64 s, c;
};
/// sinTurns(t) and sinTurns(t + 1 quarter turn), bit for bit, from one fold: both share the
/// octant argument z (f or 1 - f), so the two octant polynomials are evaluated once each on one
/// z^2 and only swapped and signed (sinTurns(t + 1) is in the next quadrant: the other
/// polynomial of the same z, negated in quadrants 1 and 2).
constexpr SinCosQ32 sinCosTurns(U64 t) noexcept {
    constexpr U64 half = U64{1} << 31;
    constexpr U64 one = U64{1} << 32;
    const unsigned quadrant = static_cast<unsigned>(t >> 32) & 3U;
    const U64 f = t & (one - 1);
    const bool low = f <= half;
    const I64 z = static_cast<I64>(low ? f : one - f);
    const I64 so = sinOctant(z);
    const I64 co = cosOctant(z);
    // sinTurns(t) takes cosOctant where (low, odd quadrant) agree; sinTurns(t + 1), whose
    // quadrant has the other parity, takes the other one.
    const bool cosFirst = low == ((quadrant & 1U) != 0);
    const I64 s = cosFirst ? co : so;
    const I64 c = cosFirst ? so : co;
    return {(quadrant & 2U) != 0 ? -s : s, ((quadrant + 1U) & 2U) != 0 ? -c : c};
}

template <int F, class R>
constexpr SinCosQ32 sinCosQ32(R raw) noexcept {
    const SinCosQ32 v = sinCosTurns(quarterTurns<F>(magnitude(raw)));
    return {raw < 0 ? -v.s : v.s, v.c};
}

/// 1 / c for a Q.32 cosine c, rounded into Fx; at a pole (c == 0) max, with the flag.
template <class Fx>
constexpr Fx secFromQ32(I64 c) noexcept {
    if (c == 0) {
        raiseOverflow();
        return Fx::max();
    }
    constexpr I64 n = I64{1} << (32 + Fx::fracBits);
    const U64 m = magnitude(c);
    // The quotient of the magnitudes fits 32 bits (|c| > 2^F: every |cos| > 2^(F - 32)): the
    // same rounded quotient as divToFixed(n, c), as floor(n / |c|) and the remainder's rounding
    // bit, unsigned. On a 32-bit core (no 64-bit divide instruction) through 32-bit divisions; a
    // 64-bit core divides in one unsigned instruction (cheaper than the signed division and its
    // sign fix-ups). The quotient is the same either way.
    if (m <= 0xFFFFFFFFULL && static_cast<U64>(n >> 32) < m) {
        const DivU32 qr = sizeof(void*) < 8
                              ? divU64ByU32(static_cast<U64>(n), static_cast<std::uint32_t>(m))
                              : DivU32{static_cast<std::uint32_t>(static_cast<U64>(n) / m),
                                       static_cast<std::uint32_t>(static_cast<U64>(n) % m)};
        const I64 q = I64{qr.q} + (2 * U64{qr.r} >= m ? 1 : 0);
        return saturateFromI64<Fx>(c < 0 ? -q : q);
    }
    return divToFixed<Fx>(n, c);
}
}  // namespace detail

/// sin(x), any x: |error| <= 0.5 LSB + 2^-29.
template <int F, class R, class W>
requires detail::mathRaw<R>
[[nodiscard]] constexpr Fixed<F, R, W> sin(Fixed<F, R, W> x) noexcept {
    const detail::I64 v = detail::sinTurns(detail::quarterTurns<F>(detail::magnitude(x.raw())));
    return detail::fromQ32<Fixed<F, R, W>>(x.raw() < 0 ? -v : v);
}

/// cos(x), any x: |error| <= 0.5 LSB + 2^-29.
template <int F, class R, class W>
requires detail::mathRaw<R>
[[nodiscard]] constexpr Fixed<F, R, W> cos(Fixed<F, R, W> x) noexcept {
    const detail::U64 t = detail::quarterTurns<F>(detail::magnitude(x.raw()));
    return detail::fromQ32<Fixed<F, R, W>>(detail::sinTurns(t + (detail::U64{1} << 32)));
}

/// tan(x): |error| <= 0.5 LSB + 2^-29 sec^2(x) (|x| <= 1.4: <= 0.5 LSB + 6.5e-8); saturates next
/// to pi/2 + k pi (flag). Same reduction as sin, then one rounded integer division.
template <int F, class R, class W>
requires detail::mathRaw<R>
[[nodiscard]] constexpr Fixed<F, R, W> tan(Fixed<F, R, W> x) noexcept {
    using Fx = Fixed<F, R, W>;
    const auto [s, c] = detail::sinCosQ32<F>(x.raw());
    const detail::I64 n = s * (detail::I64{1} << F);  // |n| <= 2^62
    if (c == 0) {
        detail::raiseOverflow();
        return n < 0 ? -Fx::max() : Fx::max();
    }
    return detail::divToFixed<Fx>(n, c);
}

/// sec(x) = 1/cos(x): |error| <= 0.5 LSB + 2^-29 sec^2(x) (|x| <= 1.4: <= 0.5 LSB + 6.5e-8);
/// saturates next to pi/2 + k pi (flag).
template <int F, class R, class W>
requires detail::mathRaw<R>
[[nodiscard]] constexpr Fixed<F, R, W> sec(Fixed<F, R, W> x) noexcept {
    const detail::U64 t = detail::quarterTurns<F>(detail::magnitude(x.raw()));
    return detail::secFromQ32<Fixed<F, R, W>>(detail::sinTurns(t + (detail::U64{1} << 32)));
}

/// sin, cos and sec of one angle from ONE range reduction: bit for bit sin(x), cos(x) and sec(x)
/// above (the same phase, the same octant polynomials, the same rounded division), so the law can
/// take the three from one call without changing a result. The secant's division is the only
/// division. A pole (c == 0) gives sec = max with the flag, as sec().
template <int F, class R, class W>
requires detail::mathRaw<R>
struct SinCosSec {
    Fixed<F, R, W> sin, cos, sec;
};

template <int F, class R, class W>
requires detail::mathRaw<R>
[[nodiscard]] constexpr SinCosSec<F, R, W> sinCosSec(Fixed<F, R, W> x) noexcept {
    using Fx = Fixed<F, R, W>;
    const auto [s, c] = detail::sinCosQ32<F>(x.raw());
    return {detail::fromQ32<Fx>(s), detail::fromQ32<Fx>(c), detail::secFromQ32<Fx>(c)};
}

/// sin and cos of one angle from one range reduction, bit for bit sin(x) and cos(x).
template <int F, class R, class W>
requires detail::mathRaw<R>
struct SinCos {
    Fixed<F, R, W> sin, cos;
};

template <int F, class R, class W>
requires detail::mathRaw<R>
[[nodiscard]] constexpr SinCos<F, R, W> sinCos(Fixed<F, R, W> x) noexcept {
    using Fx = Fixed<F, R, W>;
    const auto [s, c] = detail::sinCosQ32<F>(x.raw());
    return {detail::fromQ32<Fx>(s), detail::fromQ32<Fx>(c)};
}

/// tanh(x), any x: |error| <= 0.5 LSB + 2^-29; exactly +-1 for |x| >= 12, exactly 0 at 0, odd.
template <int F, class R, class W>
requires detail::mathRaw<R>
[[nodiscard]] constexpr Fixed<F, R, W> tanh(Fixed<F, R, W> x) noexcept {
    using Fx = Fixed<F, R, W>;
    const detail::U64 mag = detail::magnitude(x.raw());
    detail::I64 v = detail::I64{1} << F;  // 1.0 in raw units
    if (mag < (detail::U64{12} << F)) {
        const detail::I64 e = detail::expNegQ32(static_cast<detail::I64>(mag << (33 - F)));  // exp(-2|x|)
        const detail::I64 n = ((detail::I64{1} << 32) - e) * (detail::I64{1} << F);          // <= 2^62
        v = detail::divToFixed<Fx>(n, (detail::I64{1} << 32) + e).raw();
    }
    return Fx::fromRaw(static_cast<R>(x.raw() < 0 ? -v : v));
}

/// sqrt(x), correctly rounded (|error| <= 0.5 LSB); x < 0 gives 0 and raises the flag.
template <int F, class R, class W>
requires detail::mathRaw<R>
[[nodiscard]] constexpr Fixed<F, R, W> sqrt(Fixed<F, R, W> x) noexcept {
    if (x.raw() < 0) {
        detail::raiseOverflow();
        return Fixed<F, R, W>{};
    }
    const detail::U64 root = detail::sqrtRounded(static_cast<detail::U64>(x.raw()) << F);
    return Fixed<F, R, W>::fromRaw(static_cast<R>(root));
}

/// atan2(y, x) in [-pi, pi], any y and x: |error| <= 0.5 LSB + 3e-9; atan2(0, 0) = 0; odd in y.
template <int F, class R, class W>
requires detail::mathRaw<R>
[[nodiscard]] constexpr Fixed<F, R, W> atan2(Fixed<F, R, W> y, Fixed<F, R, W> x) noexcept {
    return detail::fromQ31<Fixed<F, R, W>>(detail::atan2Q31(y.raw(), x.raw()));
}

/// |x|, exact; abs(lowest) saturates to max (flag).
template <int F, class R, class W>
[[nodiscard]] constexpr Fixed<F, R, W> abs(Fixed<F, R, W> x) noexcept {
    return x.raw() < 0 ? -x : x;
}

/// x rounded to the nearest integer, ties away from zero (2.5 -> 3, -2.5 -> -3), exact.
template <int F, class R, class W>
requires detail::mathRaw<R>
[[nodiscard]] constexpr std::int32_t roundToInt32(Fixed<F, R, W> x) noexcept {
    return static_cast<std::int32_t>(Fixed<F, R, W>::roundShift(W{x.raw()}, F));
}

/// Largest integer <= x, exact (never overflows).
template <int F, class R, class W>
[[nodiscard]] constexpr Fixed<F, R, W> floor(Fixed<F, R, W> x) noexcept {
    constexpr W mask = (W{1} << F) - 1;
    return Fixed<F, R, W>::fromRaw(static_cast<R>(W{x.raw()} & ~mask));
}

/// Smallest integer >= x, exact; saturates to max (flag) above the largest integer in range.
template <int F, class R, class W>
[[nodiscard]] constexpr Fixed<F, R, W> ceil(Fixed<F, R, W> x) noexcept {
    constexpr W mask = (W{1} << F) - 1;
    return Fixed<F, R, W>::saturate((W{x.raw()} + mask) & ~mask);
}

/// Classification for generic code (and Eigen): a Fixed is always finite, never NaN or inf.
template <int F, class R, class W>
[[nodiscard]] constexpr bool isfinite(Fixed<F, R, W>) noexcept {
    return true;
}
template <int F, class R, class W>
[[nodiscard]] constexpr bool isnan(Fixed<F, R, W>) noexcept {
    return false;
}
template <int F, class R, class W>
[[nodiscard]] constexpr bool isinf(Fixed<F, R, W>) noexcept {
    return false;
}

}  // namespace fsmc::fixed
