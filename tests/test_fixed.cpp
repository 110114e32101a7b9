// Tests of the Q-format scalar (fsmc/math/fixed*.hpp): conversions, rounding, saturation and the
// sticky flag at every operation, numeric_limits, whole-range sweeps of the elementary functions
// against std:: in double with the bounds stated in fixed_math.hpp, Eigen with EIGEN_NO_MALLOC,
// and the generic `using std::sin; sin(x)` pattern for float and Q16.
#define EIGEN_NO_MALLOC
#include "fsmc/math/fixed_eigen.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <random>
#include <utility>

#include "fsmc/math/fixed.hpp"
#include "fsmc/math/fixed_math.hpp"
#include "fsmc/math/scalar.hpp"

namespace {

using fsmc::fixed::Fixed;
using fsmc::fixed::Q16;
using Q24 = Fixed<24>;                             // Q8.24, range [-128, 128)
using Q8s = Fixed<8, std::int16_t, std::int32_t>;  // Q8.8 in 16 bits
using fsmc::fixed::clearOverflow;
using fsmc::fixed::overflowed;

constexpr std::int32_t kMax = std::numeric_limits<std::int32_t>::max();
constexpr std::int32_t kMin = std::numeric_limits<std::int32_t>::min();

template <class Fx>
double toD(Fx x) {
    return static_cast<double>(x);
}
template <class Fx>
double lsb() {
    return std::ldexp(1.0, -Fx::fracBits);
}

// ---------------------------------------------------------------- conversions

static_assert(Q16(1.5).raw() == 98304);
static_assert(Q16(-1.5).raw() == -98304);
static_assert(Q16(0.5 / 65536).raw() == 1);  // tie away from zero
static_assert(Q16(-0.5 / 65536).raw() == -1);
static_assert(Q16(1.5 / 65536).raw() == 2);
static_assert(Q16(2.5 / 65536).raw() == 3);  // away from zero, not to even
static_assert(Q16(-2.5 / 65536).raw() == -3);
static_assert(Q16(0.49999 / 65536).raw() == 0);
static_assert(Q16(0.1f).raw() == 6554);  // 0.1f * 65536 = 6553.6001
static_assert(Q16(1e9).raw() == kMax);   // constexpr: saturates silently
static_assert(Q16(-1e9).raw() == kMin);
static_assert(Q16(32767).raw() == 32767 * 65536);
static_assert(Q16(-32768).raw() == kMin);
static_assert(Q16(40000).raw() == kMax);
static_assert(Q24(1.0).raw() == (1 << 24));
static_assert(Q8s(1.25).raw() == 320);
static_assert(Q8s(200.0).raw() == 32767);
static_assert(Q16::fromRaw(kMin).raw() == kMin && Q16::fromRaw(kMax).raw() == kMax);
static_assert(static_cast<int>(Q16(2.75)) == 2 && static_cast<int>(Q16(-2.75)) == -2);
static_assert(static_cast<double>(Q16::fromRaw(1)) == 1.0 / 65536.0);

using namespace fsmc::fixed::literals;
static_assert((0.25_q16).raw() == 16384 && (3_q16).raw() == 3 * 65536);

TEST(FixedConversion, RoundsToNearestTiesAwayFromZero) {
    clearOverflow();
    volatile double lsb16 = 1.0 / 65536.0;  // volatile: run-time conversions
    EXPECT_EQ(Q16(0.5 * lsb16).raw(), 1);
    EXPECT_EQ(Q16(-0.5 * lsb16).raw(), -1);
    EXPECT_EQ(Q16(std::nextafter(0.5, 0.0) * lsb16).raw(), 0);  // x + 0.5 would round up: not used
    EXPECT_EQ(Q16(-std::nextafter(0.5, 0.0) * lsb16).raw(), 0);
    EXPECT_EQ(Q16(12345.5 * lsb16).raw(), 12346);
    EXPECT_EQ(Q16(-12345.5 * lsb16).raw(), -12346);
    EXPECT_EQ(Q16(12345.49 * lsb16).raw(), 12345);
    EXPECT_EQ(Q16(3.14159265358979).raw(), 205887);  // pi * 65536 = 205887.416
    volatile float f = 0.1f;
    EXPECT_EQ(Q16(f).raw(), 6554);
    EXPECT_EQ(Q24(static_cast<double>(f)).raw(), 1677722);  // 0.1f * 2^24 = 1677721.625
    EXPECT_FALSE(overflowed());
}

TEST(FixedConversion, RoundTripsAndFromRaw) {
    clearOverflow();
    std::mt19937_64 rng(1);
    for (int i = 0; i < 200000; ++i) {
        const auto r = static_cast<std::int32_t>(static_cast<std::uint32_t>(rng()));
        const Q16 q = Q16::fromRaw(r);
        ASSERT_EQ(q.raw(), r);
        ASSERT_EQ(Q16(static_cast<double>(q)).raw(), r);  // Q16 -> double is exact
        ASSERT_EQ(Q24(static_cast<double>(Q24::fromRaw(r))).raw(), r);
        const auto small = static_cast<std::int32_t>(r >> 8);  // |x| < 128: exact in float
        ASSERT_EQ(Q16(static_cast<float>(Q16::fromRaw(small))).raw(), small);
        const int n = static_cast<int>(r >> 16);
        ASSERT_EQ(static_cast<int>(Q16(n)), n);
    }
    EXPECT_EQ(static_cast<float>(Q16::fromRaw(kMin)), -32768.0f);
    EXPECT_DOUBLE_EQ(static_cast<double>(Q16::fromRaw(kMax)), 32768.0 - 1.0 / 65536.0);
    EXPECT_FALSE(overflowed());
}

TEST(FixedConversion, OutOfRangeSaturatesAndRaisesFlag) {
    const double lsb16 = 1.0 / 65536.0;
    struct Case {
        double v;
        std::int32_t raw;
        bool flag;
    };
    const Case cases[] = {
        {1e6, kMax, true},
        {-1e6, kMin, true},
        {(2147483648.0 - 0.5) * lsb16, kMax, true},   // rounds to 2^31: out of range
        {(2147483648.0 - 0.6) * lsb16, kMax, false},  // rounds to max
        {-32768.0, kMin, false},
        {(-2147483648.0 - 0.4) * lsb16, kMin, false},  // rounds to lowest: in range
        {(-2147483648.0 - 0.5) * lsb16, kMin, true},
        {std::numeric_limits<double>::infinity(), kMax, true},
        {-std::numeric_limits<double>::infinity(), kMin, true},
        {std::numeric_limits<double>::quiet_NaN(), 0, true},
        {1e300, kMax, true},
    };
    for (const Case& c : cases) {
        clearOverflow();
        volatile double v = c.v;
        EXPECT_EQ(Q16(v).raw(), c.raw) << c.v;
        EXPECT_EQ(overflowed(), c.flag) << c.v;
    }
    clearOverflow();
    volatile float big = 1e20f;
    EXPECT_EQ(Q16(big).raw(), kMax);
    EXPECT_TRUE(overflowed());

    struct IntCase {
        long long v;
        std::int32_t raw;
        bool flag;
    };
    const IntCase ints[] = {{32767, 32767 * 65536, false},
                            {32768, kMax, true},
                            {-32768, kMin, false},
                            {-32769, kMin, true},
                            {std::numeric_limits<long long>::min(), kMin, true},
                            {std::numeric_limits<long long>::max(), kMax, true}};
    for (const IntCase& c : ints) {
        clearOverflow();
        volatile long long v = c.v;
        EXPECT_EQ(Q16(v).raw(), c.raw) << c.v;
        EXPECT_EQ(overflowed(), c.flag) << c.v;
    }
    clearOverflow();
    volatile std::uint64_t u = std::numeric_limits<std::uint64_t>::max();
    EXPECT_EQ(Q16(u).raw(), kMax);
    EXPECT_TRUE(overflowed());

    clearOverflow();  // to a narrow integer: saturates
    EXPECT_EQ(static_cast<std::int8_t>(Q16(300)), 127);
    EXPECT_TRUE(overflowed());
    clearOverflow();
    EXPECT_EQ(static_cast<std::int8_t>(Q16(-300)), -128);
    EXPECT_TRUE(overflowed());
    clearOverflow();
    EXPECT_EQ(static_cast<std::int16_t>(Q16(-32768)), -32768);
    EXPECT_FALSE(overflowed());
}

// ---------------------------------------------------------------- arithmetic

// A raw value with a random magnitude (log-uniform), random sign; the extremes now and then.
std::int32_t randomRaw(std::mt19937_64& rng) {
    const std::uint64_t pick = rng() % 128;
    if (pick == 0) return kMin;
    if (pick == 1) return kMax;
    const auto mag = static_cast<std::int64_t>(rng() >> (33 + rng() % 31));  // < 2^31
    return static_cast<std::int32_t>((rng() & 1) ? -mag : mag);
}

template <class Fx>
void checkMultiplication() {
    std::mt19937_64 rng(2);
    const long double scale = std::ldexp(1.0L, Fx::fracBits);
    int inRange = 0;
    for (int i = 0; i < 1000000; ++i) {
        const std::int32_t a = randomRaw(rng), b = randomRaw(rng);
        const long double exact = static_cast<long double>(a) * static_cast<long double>(b) / scale;  // exact
        const long double expected = std::roundl(exact);  // ties away from zero
        clearOverflow();
        const Fx p = Fx::fromRaw(a) * Fx::fromRaw(b);
        if (expected >= kMin && expected <= kMax) {
            ++inRange;
            ASSERT_EQ(p.raw(), static_cast<std::int32_t>(expected)) << a << " * " << b;
            ASSERT_LE(std::fabs(static_cast<long double>(p.raw()) - exact), 0.5L);
            ASSERT_FALSE(overflowed());
            if (a != kMin) {
                ASSERT_EQ((-Fx::fromRaw(a) * Fx::fromRaw(b)).raw(), -p.raw());  // symmetric
            }
        } else {
            ASSERT_EQ(p.raw(), expected > 0 ? kMax : kMin) << a << " * " << b;
            ASSERT_TRUE(overflowed());
        }
    }
    EXPECT_GT(inRange, 500000);
}

TEST(FixedArithmetic, MultiplyIsCorrectlyRoundedQ16) { checkMultiplication<Q16>(); }
TEST(FixedArithmetic, MultiplyIsCorrectlyRoundedQ24) { checkMultiplication<Q24>(); }

TEST(FixedArithmetic, MultiplyTies) {
    const Q16 half = Q16::fromRaw(1 << 15);                         // 0.5
    EXPECT_EQ((Q16::fromRaw(1) * half).raw(), 1);                   // 0.5 LSB -> 1
    EXPECT_EQ((Q16::fromRaw(-1) * half).raw(), -1);                 // -0.5 LSB -> -1
    EXPECT_EQ((Q16::fromRaw(3) * half).raw(), 2);                   // 1.5 -> 2
    EXPECT_EQ((Q16::fromRaw(5) * half).raw(), 3);                   // 2.5 -> 3
    EXPECT_EQ((Q16::fromRaw(5) * Q16::fromRaw(1 << 14)).raw(), 1);  // 1.25 -> 1
    EXPECT_EQ((Q16(3) * Q16(-7)).raw(), Q16(-21).raw());
    EXPECT_EQ((Q8s(1.5) * Q8s(-2.25)).raw(), Q8s(-3.375).raw());
}

template <class Fx>
void checkDivision() {
    std::mt19937_64 rng(3);
    const long double scale = std::ldexp(1.0L, Fx::fracBits);
    int inRange = 0;
    for (int i = 0; i < 1000000; ++i) {
        const std::int32_t a = randomRaw(rng), b = randomRaw(rng);
        if (b == 0) continue;
        const long double exact = static_cast<long double>(a) * scale / static_cast<long double>(b);
        const long double expected = std::roundl(exact);
        clearOverflow();
        const Fx q = Fx::fromRaw(a) / Fx::fromRaw(b);
        if (expected >= kMin && expected <= kMax) {
            ++inRange;
            ASSERT_EQ(q.raw(), static_cast<std::int32_t>(expected)) << a << " / " << b;
            ASSERT_LE(std::fabs(static_cast<long double>(q.raw()) - exact), 0.5L + 1e-9L);
            ASSERT_FALSE(overflowed());
        } else {
            ASSERT_EQ(q.raw(), expected > 0 ? kMax : kMin) << a << " / " << b;
            ASSERT_TRUE(overflowed());
        }
    }
    EXPECT_GT(inRange, 500000);
}

TEST(FixedArithmetic, DivideIsCorrectlyRoundedQ16) { checkDivision<Q16>(); }

TEST(FixedTrig, OctantPolynomialsIn32BitOperandsEqualTheReference) {
    // detail::sinOctant/cosOctant (32 x 32 -> 64 multiplies) against the 64-bit reference forms,
    // for z in [0, 2^31]: a stride through the whole range, the ends and random arguments.
    namespace d = fsmc::fixed::detail;
    // Both forms on every host: the 32-bit operands of a Cortex-M and the 64-bit registers of a
    // 64-bit core (sinOctant/cosOctant pick one by the pointer size).
    auto check = [](std::int64_t z) {
        ASSERT_EQ(d::sinOctant32(z), d::sinOctantReference(z)) << z;
        ASSERT_EQ(d::cosOctant32(z), d::cosOctantReference(z)) << z;
        ASSERT_EQ(d::sinOctant64(z), d::sinOctantReference(z)) << z;
        ASSERT_EQ(d::cosOctant64(z), d::cosOctantReference(z)) << z;
    };
    constexpr std::int64_t top = std::int64_t{1} << 31;
    for (std::int64_t z = 0; z <= top; z += 211) check(z);
    for (std::int64_t z = 0; z < 4096; ++z) {
        check(z);
        check(top - z);
    }
    std::mt19937_64 g(31);
    for (int i = 0; i < 2000000; ++i) check(static_cast<std::int64_t>(g() % (top + 1)));
    static_assert(d::sinOctant32(top) == d::sinOctantReference(top));
    static_assert(d::cosOctant32(123456789) == d::cosOctantReference(123456789));
    static_assert(d::sinOctant64(top) == d::sinOctantReference(top));
    static_assert(d::cosOctant64(123456789) == d::cosOctantReference(123456789));
}

TEST(FixedTrig, SecantDivisionEqualsTheSignedRoundedQuotient) {
    // detail::secFromQ32 (unsigned magnitudes; 32-bit steps on a 32-bit core) against
    // divToFixed(2^(32 + F), c), the signed rounded quotient it replaces, for Q.32 cosines of
    // either sign: a stride through [-2^32, 2^32], every c near the smallest magnitudes whose
    // quotient still fits, and random values.
    namespace d = fsmc::fixed::detail;
    auto check = [](std::int64_t c) {
        if (c == 0) return;
        ASSERT_EQ(d::secFromQ32<Q16>(c), d::divToFixed<Q16>(std::int64_t{1} << 48, c)) << c;
        ASSERT_EQ(d::secFromQ32<Q24>(c), d::divToFixed<Q24>(std::int64_t{1} << 56, c)) << c;
    };
    constexpr std::int64_t top = std::int64_t{1} << 32;
    for (std::int64_t c = -top; c <= top; c += 4099) check(c);
    for (std::int64_t c = 0; c < 70000; ++c) {
        check(c);
        check(-c);
        check((std::int64_t{1} << 24) + c - 35000);  // Q24's 32-bit limit
        check(top - c);
    }
    std::mt19937_64 g(48);
    for (int i = 0; i < 1000000; ++i) check(static_cast<std::int64_t>(g() % (2 * top + 1)) - top);
    clearOverflow();  // the smallest magnitudes saturate (in both forms)
}

TEST(FixedDivision, SixtyFourByThirtyTwoInThirtyTwoBitStepsIsExact) {
    // detail::divU64ByU32 (the secant's division on 32-bit cores) against the 64-bit operators:
    // random divisors of every width and numerators below d * 2^32, the secant's n = 2^48 over
    // every divisor it is used for, and the edges.
    namespace d = fsmc::fixed::detail;
    std::mt19937_64 g(12);
    auto check = [](std::uint64_t n, std::uint32_t v) {
        const d::DivU32 r = d::divU64ByU32(n, v);
        ASSERT_EQ(r.q, n / v) << n << " / " << v;
        ASSERT_EQ(r.r, n % v) << n << " % " << v;
    };
    for (int i = 0; i < 2000000; ++i) {
        const int bits = 1 + static_cast<int>(g() % 32);
        std::uint32_t v = static_cast<std::uint32_t>(g() >> (64 - bits));
        if (v == 0) v = 1;
        const std::uint64_t n = g() % (static_cast<std::uint64_t>(v) << 32);
        check(n, v);
    }
    for (std::uint64_t v = (std::uint64_t{1} << 16) + 1; v <= 0xFFFFFFFFULL; v += 997) {
        check(std::uint64_t{1} << 48, static_cast<std::uint32_t>(v));
    }
    for (std::uint32_t v : {1U, 2U, 3U, 0x7FFFFFFFU, 0x80000000U, 0x80000001U, 0xFFFFFFFEU, 0xFFFFFFFFU}) {
        check(0, v);
        check((static_cast<std::uint64_t>(v) << 32) - 1, v);
        check(static_cast<std::uint64_t>(v) * (v - 1), v);
    }
}

TEST(FixedArithmetic, DivideIsCorrectlyRoundedQ24) { checkDivision<Q24>(); }

TEST(FixedArithmetic, DivideExamplesAndByZero) {
    clearOverflow();
    EXPECT_EQ((Q16(1) / Q16(3)).raw(), 21845);  // 21845.33
    EXPECT_EQ((Q16(2) / Q16(3)).raw(), 43691);  // 43690.67
    EXPECT_EQ((Q16(-2) / Q16(3)).raw(), -43691);
    EXPECT_EQ((Q16::fromRaw(1) / Q16(2)).raw(), 1);  // 0.5 LSB -> 1
    EXPECT_EQ((Q16::fromRaw(-1) / Q16(2)).raw(), -1);
    EXPECT_EQ((Q16(7) / Q16(-0.5)).raw(), Q16(-14).raw());
    EXPECT_FALSE(overflowed());
    EXPECT_EQ((Q16(1) / Q16(0)).raw(), kMax);
    EXPECT_TRUE(overflowed());
    clearOverflow();
    EXPECT_EQ((Q16(-1) / Q16(0)).raw(), -kMax);
    EXPECT_TRUE(overflowed());
    clearOverflow();
    EXPECT_EQ((Q16(0) / Q16(0)).raw(), 0);
    EXPECT_TRUE(overflowed());
    clearOverflow();
    EXPECT_EQ((Q16::lowest() / Q16(-1)).raw(), kMax);
    EXPECT_TRUE(overflowed());
    clearOverflow();
    EXPECT_EQ((Q16::lowest() / Q16::epsilon()).raw(), kMin);
    EXPECT_TRUE(overflowed());
    clearOverflow();
    EXPECT_EQ((Q16::max() / Q16::max()).raw(), 65536);
    EXPECT_EQ((Q16::lowest() / Q16::lowest()).raw(), 65536);
    EXPECT_FALSE(overflowed());
}

TEST(FixedArithmetic, AddSubtractExact) {
    std::mt19937_64 rng(4);
    clearOverflow();
    for (int i = 0; i < 200000; ++i) {
        const std::int32_t a = randomRaw(rng) / 2, b = randomRaw(rng) / 2;  // no overflow
        ASSERT_EQ((Q16::fromRaw(a) + Q16::fromRaw(b)).raw(), a + b);
        ASSERT_EQ((Q16::fromRaw(a) - Q16::fromRaw(b)).raw(), a - b);
        ASSERT_EQ((-Q16::fromRaw(a)).raw(), -a);
    }
    EXPECT_FALSE(overflowed());
    EXPECT_EQ(+Q16(2.5), Q16(2.5));
    EXPECT_TRUE(Q16(1) < Q16(2) && Q16(-1) > Q16(-2) && Q16(3) == Q16(3.0) && Q16(1) != Q16(2));
    EXPECT_TRUE(Q16(1) <= Q16(1) && Q16::lowest() < Q16(0) && (Q16(1) <=> Q16(2)) < 0);
}

TEST(FixedSaturation, EveryOperationClampsRaisesStickyFlag) {
    const Q16 eps = Q16::epsilon(), mx = Q16::max(), lo = Q16::lowest();
    // Each op runs after clearOverflow(), so the flag seen is its own.
    const auto run = [](auto op) {
        clearOverflow();
        const Q16 r = op();
        return std::pair{r, overflowed()};
    };
    struct Case {
        const char* what;
        std::pair<Q16, bool> got;
        std::int32_t raw;
    };
    const Case cases[] = {
        {"max + eps", run([&] { return mx + eps; }), kMax},
        {"lowest - eps", run([&] { return lo - eps; }), kMin},
        {"max - -eps", run([&] { return mx - (-eps); }), kMax},
        {"-lowest", run([&] { return -lo; }), kMax},
        {"lowest * -1", run([&] { return lo * Q16(-1); }), kMax},
        {"max * max", run([&] { return mx * mx; }), kMax},
        {"lowest * lowest", run([&] { return lo * lo; }), kMax},
        {"lowest * max", run([&] { return lo * mx; }), kMin},
        {"max * 2", run([&] { return mx * Q16(2); }), kMax},
        {"max / 0.5", run([&] { return mx / Q16(0.5); }), kMax},
        {"lowest / 0.5", run([&] { return lo / Q16(0.5); }), kMin},
        {"x / 0", run([&] { return Q16(5) / Q16(0); }), kMax},
        {"1000 * 1000", run([&] { return Q16(1000) * Q16(1000); }), kMax},
        {"-1000 * 1000", run([&] { return Q16(-1000) * Q16(1000); }), kMin},
        {"abs(lowest)", run([&] { return abs(lo); }), kMax},
        {"ceil(max)", run([&] { return ceil(mx); }), kMax},
        {"max += 1", run([x = mx]() mutable { return x += Q16(1); }), kMax},
        {"lowest -= 1", run([x = lo]() mutable { return x -= Q16(1); }), kMin},
        {"max *= -2", run([x = mx]() mutable { return x *= Q16(-2); }), kMin},
        {"1 /= eps", run([x = Q16(1), eps]() mutable { return x /= eps; }), kMax},
    };
    for (const Case& c : cases) {
        EXPECT_EQ(c.got.first.raw(), c.raw) << c.what;
        EXPECT_TRUE(c.got.second) << c.what;
    }
    // In range at the extremes: no flag.
    const auto ok = [&](auto op, std::int32_t raw, const char* what) {
        const auto [r, flag] = run(op);
        EXPECT_EQ(r.raw(), raw) << what;
        EXPECT_FALSE(flag) << what;
    };
    ok([&] { return mx - eps + eps; }, kMax, "max - eps + eps");
    ok([&] { return lo + eps - eps; }, kMin, "lowest + eps - eps");
    ok([&] { return -mx; }, -kMax, "-max");
    ok([&] { return lo * Q16(1); }, kMin, "lowest * 1");
    ok([&] { return Q16(-128) * Q16(256); }, kMin, "-128 * 256");
    ok([&] { return mx * Q16(-1); }, -kMax, "max * -1");
    ok([&] { return abs(lo + eps); }, kMax, "abs(lowest + eps)");
    ok([&] { return floor(lo); }, kMin, "floor(lowest)");

    // Sticky: later in-range operations do not clear it; clearOverflow() does.
    clearOverflow();
    EXPECT_FALSE(overflowed());
    volatile std::int32_t big = kMax;
    Q16 x = Q16::fromRaw(big) + eps;
    EXPECT_TRUE(overflowed());
    x = Q16(1) + Q16(2);
    x = x * Q16(3);
    EXPECT_EQ(x, Q16(9));
    EXPECT_TRUE(overflowed());
    EXPECT_TRUE(overflowed());
    clearOverflow();
    EXPECT_FALSE(overflowed());

    // 16-bit raw: same rules.
    clearOverflow();
    EXPECT_EQ((Q8s::max() + Q8s::epsilon()).raw(), 32767);
    EXPECT_TRUE(overflowed());
    clearOverflow();
    EXPECT_EQ((-Q8s::lowest()).raw(), 32767);
    EXPECT_EQ((Q8s(100) * Q8s(-100)).raw(), -32768);
    EXPECT_EQ((Q8s(1) / Q8s(0)).raw(), 32767);
    EXPECT_TRUE(overflowed());
    clearOverflow();
}

// ---------------------------------------------------------------- numeric_limits

using L16 = std::numeric_limits<Q16>;
static_assert(L16::is_specialized && L16::is_signed && !L16::is_integer && L16::is_exact);
static_assert(L16::is_bounded && !L16::is_modulo && !L16::is_iec559 && !L16::has_infinity);
static_assert(!L16::has_quiet_NaN && !L16::has_signaling_NaN && !L16::traps);
static_assert(L16::round_style == std::round_to_nearest && L16::radix == 2);
static_assert(L16::digits == 31 && L16::digits10 == 9);
static_assert(L16::max().raw() == kMax && L16::lowest().raw() == kMin && L16::min().raw() == kMin);
static_assert(L16::epsilon().raw() == 1 && L16::round_error().raw() == 32768);
static_assert(std::numeric_limits<Q24>::epsilon().raw() == 1 && std::numeric_limits<Q8s>::digits == 15);
static_assert(std::numeric_limits<Q24>::round_error() == Q24(0.5));

TEST(FixedLimits, Values) {
    EXPECT_DOUBLE_EQ(toD(L16::max()), 32767.9999847412109375);
    EXPECT_DOUBLE_EQ(toD(L16::lowest()), -32768.0);
    EXPECT_DOUBLE_EQ(toD(L16::epsilon()), 1.52587890625e-5);
    EXPECT_DOUBLE_EQ(toD(std::numeric_limits<Q24>::max()), 128.0 - std::ldexp(1.0, -24));
    EXPECT_DOUBLE_EQ(toD(std::numeric_limits<Q8s>::lowest()), -128.0);
    EXPECT_EQ(Eigen::NumTraits<Q16>::epsilon().raw(), 1);
    EXPECT_EQ(Eigen::NumTraits<Q16>::dummy_precision().raw(), 4);
    EXPECT_EQ(Eigen::NumTraits<Q16>::highest().raw(), kMax);
    EXPECT_EQ(Eigen::NumTraits<Q16>::lowest().raw(), kMin);
    EXPECT_EQ(Eigen::NumTraits<Q16>::digits10(), 9);
    static_assert(!Eigen::NumTraits<Q16>::IsInteger && Eigen::NumTraits<Q16>::IsSigned &&
                  !Eigen::NumTraits<Q16>::RequireInitialization && !Eigen::NumTraits<Q16>::IsComplex);
}

// ---------------------------------------------------------------- elementary functions

// Visits raw values: a stride over the whole int32 range, every raw in [-dense, dense], extremes.
template <class Visit>
void sweepRaw(std::int64_t lo, std::int64_t hi, std::int64_t stride, std::int64_t dense, Visit visit) {
    for (std::int64_t r = lo; r <= hi; r += stride) visit(static_cast<std::int32_t>(r));
    for (std::int64_t r = std::max(lo, -dense); r <= std::min(hi, dense); ++r)
        visit(static_cast<std::int32_t>(r));
    for (std::int64_t r : {lo, lo + 1, hi - 1, hi, std::int64_t{0}, std::int64_t{1}, std::int64_t{-1}}) {
        if (r >= lo && r <= hi) visit(static_cast<std::int32_t>(r));
    }
}

struct MaxErr {
    double err = 0.0;
    double at = 0.0;
    long count = 0;
    void add(double e, double x) {
        ++count;
        if (e > err) {
            err = e;
            at = x;
        }
    }
};

// Bounds stated in fixed_math.hpp.
// tan, sec (stated in fixed_math.hpp): |err| <= 0.5 LSB + 2^-29 sec^2(x) for every x whose result
// is in range; in the pitch range |x| <= 1.4 (sec^2 <= 34.8) that is <= 0.5 LSB + 6.5e-8, i.e.
// relative error <= (0.5 LSB + 6.5e-8) / |f(x)|.
constexpr double kTanSecK = 1.862645149230957e-09;  // 2^-29
constexpr double kPitchExtra = 6.5e-8;

template <class Fx>
double sinCosTanhBound() {
    return 0.5 * lsb<Fx>() + std::ldexp(1.0, -29);
}

template <class Fx, class Fn, class Ref>
MaxErr sweepAbs(Fn fn, Ref ref, std::int64_t lo, std::int64_t hi, std::int64_t stride, std::int64_t dense) {
    MaxErr m;
    sweepRaw(lo, hi, stride, dense, [&](std::int32_t r) {
        const Fx x = Fx::fromRaw(r);
        const double xd = toD(x);
        m.add(std::fabs(toD(fn(x)) - ref(xd)), xd);
    });
    return m;
}

void report(const char* what, const MaxErr& m, double bound, double lsbValue) {
    std::printf("  %-22s max |err| %.3e (%.3f LSB) at x=%.9g over %ld points; bound %.3e\n", what, m.err,
                m.err / lsbValue, m.at, m.count, bound);
}

template <class Fx>
void sweepSinCosTanh(const char* name, std::int64_t stride) {
    clearOverflow();
    const double bound = sinCosTanhBound<Fx>();
    const auto s = sweepAbs<Fx>([](Fx x) { return sin(x); }, [](double x) { return std::sin(x); }, kMin, kMax,
                                stride, 1 << 20);
    const auto c = sweepAbs<Fx>([](Fx x) { return cos(x); }, [](double x) { return std::cos(x); }, kMin, kMax,
                                stride, 1 << 20);
    const auto t = sweepAbs<Fx>([](Fx x) { return tanh(x); }, [](double x) { return std::tanh(x); }, kMin,
                                kMax, stride, 1 << 20);
    std::printf("%s:\n", name);
    report("sin", s, bound, lsb<Fx>());
    report("cos", c, bound, lsb<Fx>());
    report("tanh", t, bound, lsb<Fx>());
    EXPECT_LE(s.err, bound);
    EXPECT_LE(c.err, bound);
    EXPECT_LE(t.err, bound);
    EXPECT_GT(s.count, 5000000);
    EXPECT_FALSE(overflowed());
}

TEST(FixedMath, SinCosTanhWholeRangeQ16) { sweepSinCosTanh<Q16>("Q16", 1021); }
TEST(FixedMath, SinCosTanhWholeRangeQ24) { sweepSinCosTanh<Q24>("Q24", 1021); }
TEST(FixedMath, SinCosTanhWholeRangeQ30) { sweepSinCosTanh<Fixed<30>>("Q30 (range +-2)", 1021); }

// sinCos and sinCosSec (one fold, both octant polynomials once) are bit for bit sin, cos and sec.
template <class Fx>
void sweepSinCosPairs(std::int64_t stride) {
    clearOverflow();
    long n = 0;
    sweepRaw(kMin, kMax, stride, 1 << 20, [&](std::int32_t r) {
        const Fx x = Fx::fromRaw(r);
        const auto p = sinCos(x);
        const auto t = sinCosSec(x);
        ASSERT_EQ(p.sin, sin(x)) << r;
        ASSERT_EQ(p.cos, cos(x)) << r;
        ASSERT_EQ(t.sin, sin(x)) << r;
        ASSERT_EQ(t.cos, cos(x)) << r;
        ASSERT_EQ(t.sec, sec(x)) << r;
        ++n;
    });
    EXPECT_GT(n, 5000000);
    clearOverflow();  // sec saturates near the poles
}
TEST(FixedMath, SinCosPairsAreSinCosSecBitForBitQ16) { sweepSinCosPairs<Q16>(1021); }
TEST(FixedMath, SinCosPairsAreSinCosSecBitForBitQ24) { sweepSinCosPairs<Q24>(1021); }

TEST(FixedMath, EveryRawValueOf16BitRaw) {  // Q8.8 in int16: exhaustive
    clearOverflow();
    const double bound = sinCosTanhBound<Q8s>();
    MaxErr s, c, t, q;
    for (int r = -32768; r <= 32767; ++r) {
        const Q8s x = Q8s::fromRaw(static_cast<std::int16_t>(r));
        const double xd = toD(x);
        s.add(std::fabs(toD(sin(x)) - std::sin(xd)), xd);
        c.add(std::fabs(toD(cos(x)) - std::cos(xd)), xd);
        t.add(std::fabs(toD(tanh(x)) - std::tanh(xd)), xd);
        if (r >= 0) q.add(std::fabs(toD(sqrt(x)) - std::sqrt(xd)), xd);
        const double cx = std::cos(xd), te = std::tan(xd), maxD = toD(Q8s::max());
        clearOverflow();
        const double tg = toD(tan(x)), sg = toD(sec(x));
        if (std::fabs(1.0 / cx) < 0.99 * maxD) {  // in range: the stated bound, no flag
            ASSERT_LE(std::fabs(tg - te), 0.5 * lsb<Q8s>() + kTanSecK / (cx * cx)) << xd;
            ASSERT_LE(std::fabs(sg - 1.0 / cx), 0.5 * lsb<Q8s>() + kTanSecK / (cx * cx)) << xd;
            ASSERT_FALSE(overflowed()) << xd;
        } else if (std::fabs(te) > 1.01 * maxD) {  // next to a pole: saturated (16-bit Wide, no wrap)
            ASSERT_GE(std::fabs(tg), maxD) << xd;
            ASSERT_GE(std::fabs(sg), maxD) << xd;
            ASSERT_TRUE(overflowed()) << xd;
        }
    }
    clearOverflow();
    EXPECT_EQ(sec(Q8s::fromRaw(402)).raw(), 32767);  // cos(1.5703) = 4.9e-4: sec = 2040 > 128
    EXPECT_EQ(tan(Q8s::fromRaw(-402)).raw(), -32768);
    EXPECT_TRUE(overflowed());
    clearOverflow();
    EXPECT_LE(s.err, bound);
    EXPECT_LE(c.err, bound);
    EXPECT_LE(t.err, bound);
    EXPECT_LE(q.err, 0.5 * lsb<Q8s>());
    EXPECT_FALSE(overflowed());
}

TEST(FixedMath, SinCosTanhExactPoints) {
    static_assert(sin(Q16(0)) == Q16(0) && cos(Q16(0)) == Q16(1) && tanh(Q16(0)) == Q16(0));
    static_assert(sqrt(Q16(4)) == Q16(2) && sqrt(Q16(0)) == Q16(0));
    constexpr Q16 halfPi(1.5707963267948966);
    static_assert(sin(halfPi) == Q16(1) && sin(-halfPi) == Q16(-1));
    EXPECT_EQ(tanh(Q16(12)), Q16(1));
    EXPECT_EQ(tanh(Q16(-12)), Q16(-1));
    EXPECT_EQ(tanh(Q16::max()), Q16(1));
    EXPECT_EQ(tanh(Q16::lowest()), Q16(-1));
    EXPECT_EQ(tanh(Q16(7)), Q16(1));  // 1 - tanh(7) = 1.7e-6 < 0.5 LSB
    std::mt19937_64 rng(5);
    for (int i = 0; i < 100000; ++i) {  // odd / even exactly
        const std::int32_t r = randomRaw(rng);
        if (r == kMin) continue;
        const Q16 x = Q16::fromRaw(r);
        ASSERT_EQ(sin(-x), -sin(x));
        ASSERT_EQ(cos(-x), cos(x));
        ASSERT_EQ(tanh(-x), -tanh(x));
        ASSERT_EQ(tan(-x), -tan(x));
    }
    for (std::int32_t r = 0; r < 1000; ++r) {  // tanh(x) == x for tiny x, as the exact value rounds
        ASSERT_EQ(tanh(Q16::fromRaw(r)).raw(), r);
    }
}

// The integer root (Newton on the top 32 bits, the rest bit by bit) against the bit-by-bit root it
// replaced, on the squares and their neighbours (k^2 - 1, k^2, k^2 + k, k^2 + k + 1: the floor's
// and the rounding's edges), every n < 2^16 and random n of every bit length below 2^62.
TEST(FixedMath, IntegerRootEqualsTheBitByBitRoot) {
    using fsmc::fixed::detail::sqrtRounded;
    const auto reference = [](std::uint64_t n) {
        std::uint64_t rem = n, root = 0, bit = std::uint64_t{1} << 62;
        while (bit > n) bit >>= 2;
        while (bit != 0) {
            if (rem >= root + bit) {
                rem -= root + bit;
                root = (root >> 1) + bit;
            } else {
                root >>= 1;
            }
            bit >>= 2;
        }
        return rem > root ? root + 1 : root;
    };
    for (std::uint64_t n = 0; n < 65536; ++n) ASSERT_EQ(sqrtRounded(n), reference(n)) << n;
    std::mt19937_64 rng(24);
    const std::uint64_t kLimit = std::uint64_t{1} << 62;
    for (int bits = 1; bits <= 62; ++bits) {
        for (int trial = 0; trial < 2000; ++trial) {
            const std::uint64_t n = (rng() >> (64 - bits)) | (std::uint64_t{1} << (bits - 1));
            ASSERT_EQ(sqrtRounded(n), reference(n)) << n;
            const std::uint64_t k = reference(n);
            for (const std::uint64_t e : {k * k - 1, k * k, k * k + k, k * k + k + 1}) {
                if (e < kLimit) {
                    ASSERT_EQ(sqrtRounded(e), reference(e)) << e;
                }
            }
        }
    }
    ASSERT_EQ(sqrtRounded(kLimit - 1), reference(kLimit - 1));
    static_assert(sqrtRounded(0) == 0 && sqrtRounded(2) == 1 && sqrtRounded(3) == 2 && sqrtRounded(1u << 30) == 1u << 15);
}

TEST(FixedMath, SqrtCorrectlyRounded) {
    clearOverflow();
    for (const int f : {16, 24}) {
        MaxErr m;
        const double l = std::ldexp(1.0, -f);
        sweepRaw(0, kMax, 397, 1 << 20, [&](std::int32_t r) {
            const double x = std::ldexp(static_cast<double>(r), -f);
            const double y = f == 16 ? toD(sqrt(Q16::fromRaw(r))) : toD(sqrt(Q24::fromRaw(r)));
            m.add(std::fabs(y - std::sqrt(x)), x);
        });
        report(f == 16 ? "sqrt Q16" : "sqrt Q24", m, 0.5 * l, l);
        EXPECT_LE(m.err, 0.5 * l * (1 + 1e-9)) << f;
    }
    EXPECT_FALSE(overflowed());
    EXPECT_EQ(sqrt(Q16::max()).raw(), 11863283);  // sqrt(32768) * 65536 = 11863283.2
    EXPECT_EQ(sqrt(Q16::fromRaw(1)).raw(), 256);
    EXPECT_EQ(sqrt(Q16(-1)).raw(), 0);
    EXPECT_TRUE(overflowed());
    clearOverflow();
    EXPECT_EQ(sqrt(Q8s(2)).raw(), 362);  // 1.41421 * 256 = 362.04
}

template <class Fx>
void sweepTanSec(const char* name, std::int64_t stride) {
    clearOverflow();
    const auto lim = static_cast<std::int64_t>(1.4 * std::ldexp(1.0, Fx::fracBits));
    MaxErr tanAbs, secAbs, tanRel, secRel, tanExcess, secExcess;
    const double half = 0.5 * lsb<Fx>();
    sweepRaw(-lim, lim, stride, 1 << 16, [&](std::int32_t r) {
        const Fx x = Fx::fromRaw(r);
        const double xd = toD(x);
        const double c = std::cos(xd), te = std::tan(xd), se = 1.0 / c;
        const double et = std::fabs(toD(tan(x)) - te), es = std::fabs(toD(sec(x)) - se);
        tanAbs.add(et, xd);
        secAbs.add(es, xd);
        if (std::fabs(xd) >= 0.1) tanRel.add(et / std::fabs(te), xd);
        secRel.add(es / se, xd);
        tanExcess.add((et - half) * c * c, xd);  // must stay <= 2^-29
        secExcess.add((es - half) * c * c, xd);
        ASSERT_LE(et, half + kPitchExtra) << xd;
        ASSERT_LE(es / se, half + kPitchExtra) << xd;
    });
    std::printf("%s, |x| <= 1.4:\n", name);
    report("tan", tanAbs, half + kPitchExtra, lsb<Fx>());
    report("sec", secAbs, half + kPitchExtra, lsb<Fx>());
    std::printf(
        "  relative: tan (|x| >= 0.1) max %.3e at %.6f, sec max %.3e; (|err| - 0.5 LSB) cos^2: tan %.3e, "
        "sec %.3e (bound 2^-29 = 1.9e-9)\n",
        tanRel.err, tanRel.at, secRel.err, tanExcess.err, secExcess.err);
    EXPECT_LE(tanExcess.err, kTanSecK);
    EXPECT_LE(secExcess.err, kTanSecK);
    EXPECT_LE(secRel.err, half + kPitchExtra);
    EXPECT_FALSE(overflowed());
}

TEST(FixedMath, TanSecPitchRangeQ16) { sweepTanSec<Q16>("Q16", 1); }  // every raw value
TEST(FixedMath, TanSecPitchRangeQ24) { sweepTanSec<Q24>("Q24", 7); }

// atan2 against std::atan2 in double of the same raw inputs: random pairs over the whole raw range
// and over small magnitudes, the octant boundaries, the axes. Bound: 0.5 LSB + 3e-9.
template <class Fx>
void sweepAtan2(const char* name) {
    clearOverflow();
    MaxErr m;
    std::mt19937_64 rng(12345);
    const double bound = 0.5 * lsb<Fx>() + 3e-9;
    auto check = [&](std::int32_t ry, std::int32_t rx) {
        const double exact = std::atan2(static_cast<double>(ry), static_cast<double>(rx));
        const double got = toD(atan2(Fx::fromRaw(ry), Fx::fromRaw(rx)));
        double e = std::fabs(got - exact);
        if (rx < 0 && ry == 0) e = std::fabs(got - M_PI);  // (0, negative): +pi
        m.add(e, exact);
        ASSERT_LE(e, bound) << ry << " " << rx;
    };
    std::uniform_int_distribution<std::int32_t> all(kMin, kMax), small(-3000, 3000);
    for (int i = 0; i < 200000; ++i) check(all(rng), all(rng));
    for (int i = 0; i < 100000; ++i) check(small(rng), small(rng));
    for (const std::int32_t a : {1, 2, 7, 1 << 16, 12345678, kMax}) {
        for (const std::int32_t sy : {1, -1}) {
            for (const std::int32_t sx : {1, -1}) {
                check(sy * a, sx * a);      // the diagonals
                check(sy * a, sx * (a - (a > 1 ? 1 : 0)));  // either side of them
                check(sy * a, 0);           // the axes
                check(0, sx * a);
            }
        }
    }
    check(kMin, 1);
    check(1, kMin);
    check(kMin, kMin);
    report(name, m, bound, lsb<Fx>());
    EXPECT_FALSE(overflowed());
}

TEST(FixedMath, Atan2Q16) { sweepAtan2<Q16>("atan2 Q16"); }
TEST(FixedMath, Atan2Q24) { sweepAtan2<Q24>("atan2 Q24"); }

TEST(FixedMath, Atan2ExactPointsAndSymmetry) {
    EXPECT_EQ(atan2(Q16(0), Q16(0)).raw(), 0);
    EXPECT_EQ(atan2(Q16(0), Q16(1)).raw(), 0);
    EXPECT_EQ(atan2(Q16(0), Q16(-1)).raw(), 205887);   // pi * 65536 = 205887.4
    EXPECT_EQ(atan2(Q16(1), Q16(0)).raw(), 102944);    // pi/2 * 65536 = 102943.7
    EXPECT_EQ(atan2(Q16(-1), Q16(0)).raw(), -102944);
    EXPECT_EQ(atan2(Q16(1), Q16(1)).raw(), 51472);     // pi/4 * 65536 = 51471.85
    EXPECT_EQ(atan2(Q16(-1), Q16(-1)).raw(), -154416);  // -3pi/4 * 65536 = -154415.6
    std::mt19937 rng(7);
    std::uniform_int_distribution<std::int32_t> d(-(1 << 30), 1 << 30);
    for (int i = 0; i < 10000; ++i) {  // odd in y, and scaling both arguments changes nothing
        const std::int32_t y = d(rng), x = d(rng);
        EXPECT_EQ(atan2(Q16::fromRaw(-y), Q16::fromRaw(x)).raw(), -atan2(Q16::fromRaw(y), Q16::fromRaw(x)).raw());
    }
    EXPECT_EQ(atan2(Q8s(1), Q8s(-1)).raw(), 603);  // 3pi/4 * 256 = 603.19, the 16-bit raw
    EXPECT_EQ(atan2(Q8s(0), Q8s(-1)).raw(), 804);  // pi * 256 = 804.25
}

TEST(FixedMath, TanSecWholeRangeSaturateNearPoles) {
    MaxErr tanE, secE;
    long saturated = 0;
    const double maxD = toD(Q16::max());
    const double half = 0.5 * lsb<Q16>();
    sweepRaw(kMin, kMax, 1021, 1 << 20, [&](std::int32_t r) {
        const Q16 x = Q16::fromRaw(r);
        const double xd = toD(x);
        const double c = std::cos(xd), te = std::tan(xd), se = 1.0 / c;
        clearOverflow();
        const double t = toD(tan(x)), s = toD(sec(x));
        const bool flag = overflowed();
        if (std::fabs(se) < maxD * 0.99) {
            ASSERT_FALSE(flag) << xd;
            tanE.add((std::fabs(t - te) - half) * c * c, xd);
            secE.add((std::fabs(s - se) - half) * c * c, xd);
        } else if (std::fabs(te) > maxD * 1.01) {
            ++saturated;
            ASSERT_TRUE(flag) << xd;
            ASSERT_GE(std::fabs(t), maxD) << xd;
            ASSERT_GE(std::fabs(s), maxD) << xd;
        }
    });
    std::printf(
        "Q16 whole range: (|err| - 0.5 LSB) cos^2 max: tan %.3e, sec %.3e (bound 2^-29 = 1.9e-9); %ld "
        "saturated points\n",
        tanE.err, secE.err, saturated);
    EXPECT_LE(tanE.err, kTanSecK);
    EXPECT_LE(secE.err, kTanSecK);
    EXPECT_GT(saturated, 10);
    // Around pi/2 = 102943.7 LSB: cos(102943 LSB) = +1.1e-5, cos(102944 LSB) = -4.5e-6.
    clearOverflow();
    EXPECT_EQ(sec(Q16::fromRaw(102943)).raw(), kMax);
    EXPECT_TRUE(overflowed());
    clearOverflow();
    EXPECT_EQ(sec(Q16::fromRaw(102944)).raw(), kMin);
    EXPECT_EQ(tan(Q16::fromRaw(102943)).raw(), kMax);
    EXPECT_EQ(tan(Q16::fromRaw(102944)).raw(), kMin);
    EXPECT_EQ(tan(Q16::fromRaw(-102944)).raw(), kMax);
    EXPECT_TRUE(overflowed());
    clearOverflow();
    EXPECT_NEAR(toD(tan(Q16::fromRaw(102900))), std::tan(102900.0 / 65536), 0.5 * lsb<Q16>() + 1e-3);
    EXPECT_NEAR(toD(sec(Q16(1.4))), 1.0 / std::cos(toD(Q16(1.4))), 0.5 * lsb<Q16>() + kPitchExtra);
    EXPECT_FALSE(overflowed());
}

TEST(FixedMath, AbsRoundFloorCeil) {
    clearOverflow();
    EXPECT_EQ(abs(Q16(-2.5)), Q16(2.5));
    EXPECT_EQ(abs(Q16(2.5)), Q16(2.5));
    EXPECT_EQ(abs(Q16::fromRaw(-1)).raw(), 1);
    EXPECT_EQ(fsmc::fixed::roundToInt32(Q16(2.5)), 3);
    EXPECT_EQ(fsmc::fixed::roundToInt32(Q16(-2.5)), -3);
    EXPECT_EQ(fsmc::fixed::roundToInt32(Q16(2.4999)), 2);
    EXPECT_EQ(fsmc::fixed::roundToInt32(Q16(-2.4999)), -2);
    EXPECT_EQ(fsmc::fixed::roundToInt32(Q16::max()), 32768);
    EXPECT_EQ(fsmc::fixed::roundToInt32(Q16::lowest()), -32768);
    EXPECT_EQ(fsmc::fixed::roundToInt32(Q8s(-0.5)), -1);
    EXPECT_EQ(floor(Q16(-0.5)), Q16(-1));
    EXPECT_EQ(floor(Q16(2.75)), Q16(2));
    EXPECT_EQ(floor(Q16(-3)), Q16(-3));
    EXPECT_EQ(ceil(Q16(-0.5)), Q16(0));
    EXPECT_EQ(ceil(Q16(2.25)), Q16(3));
    EXPECT_EQ(ceil(Q16(32767)), Q16(32767));
    EXPECT_FALSE(overflowed());
    std::mt19937_64 rng(6);
    for (int i = 0; i < 100000; ++i) {
        const std::int32_t r = randomRaw(rng);
        const double x = toD(Q16::fromRaw(r));
        ASSERT_EQ(fsmc::fixed::roundToInt32(Q16::fromRaw(r)), static_cast<std::int32_t>(std::round(x)));
        ASSERT_EQ(toD(floor(Q16::fromRaw(r))), std::floor(x));
        if (x <= 32767.0) {
            ASSERT_EQ(toD(ceil(Q16::fromRaw(r))), std::ceil(x));
        }
    }
}

// ---------------------------------------------------------------- generic code and Eigen

template <class T>
T generic(T x) {
    using std::sin;
    using std::tanh;
    return sin(x) * tanh(x);
}

template <class T>
T genericProjectHelpers(T x) {  // the pattern of fsmc/control: math::sec, math::clamp, math::sign
    using fsmc::math::sec;
    using std::abs;
    using std::cos;
    using std::sqrt;
    return fsmc::math::clamp(T(sec(x) * cos(x)), T(-2), T(2)) + fsmc::math::sign(x) * sqrt(abs(x));
}

TEST(FixedGeneric, SameTemplateForFloatAndQ16) {
    for (const double x : {-3.0, -0.7, 0.0, 0.3, 1.1, 5.0}) {
        const double ref = std::sin(x) * std::tanh(x);
        EXPECT_NEAR(generic(static_cast<float>(x)), ref, 1e-6);
        EXPECT_NEAR(toD(generic(Q16(x))), ref, 2 * lsb<Q16>());
        EXPECT_NEAR(toD(generic(Q24(x))), ref, 2 * lsb<Q24>());
        const double ref2 = 1.0 + (x > 0 ? 1 : x < 0 ? -1 : 0) * std::sqrt(std::fabs(x));
        EXPECT_NEAR(genericProjectHelpers(static_cast<float>(x)), ref2, 1e-5);
        EXPECT_NEAR(toD(genericProjectHelpers(Q16(x))), ref2, 3 * lsb<Q16>());
    }
}

template <class Fx, int R, int C>
Eigen::Matrix<double, R, C> toDouble(const Eigen::Matrix<Fx, R, C>& m) {
    Eigen::Matrix<double, R, C> d;
    for (int i = 0; i < R; ++i)
        for (int j = 0; j < C; ++j) d(i, j) = toD(m(i, j));
    return d;
}

TEST(FixedEigen, MatrixOpsMatchDoubleWithoutHeap) {
    using M3 = Eigen::Matrix<Q16, 3, 3>;
    using V3 = Eigen::Matrix<Q16, 3, 1>;
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> u(-4.0, 4.0);
    const double l = lsb<Q16>();
    clearOverflow();
    double worstMv = 0.0, worstMm = 0.0;
    for (int trial = 0; trial < 2000; ++trial) {
        M3 a, b;
        V3 v, w;
        for (int i = 0; i < 3; ++i) {
            v(i) = Q16(u(rng));
            w(i) = Q16(u(rng));
            for (int j = 0; j < 3; ++j) {
                a(i, j) = Q16(u(rng));
                b(i, j) = Q16(u(rng));
            }
        }
        const auto ad = toDouble(a), bd = toDouble(b);
        const auto vd = toDouble(v), wd = toDouble(w);
        const V3 av = a * v;
        const M3 ab = a * b;
        worstMv = std::max(worstMv, (toDouble(av) - ad * vd).cwiseAbs().maxCoeff());
        worstMm = std::max(worstMm, (toDouble(ab) - ad * bd).cwiseAbs().maxCoeff());
        ASSERT_LE((toDouble(V3(v + w)) - (vd + wd)).cwiseAbs().maxCoeff(), 0.0);  // exact
        ASSERT_LE((toDouble(V3(v.cwiseProduct(w))) - vd.cwiseProduct(wd)).cwiseAbs().maxCoeff(), 0.5 * l);
        ASSERT_LE(std::fabs(toD(v.dot(w)) - vd.dot(wd)), 1.5 * l);
        ASSERT_EQ(toD(v.sum()), vd.sum());
        ASSERT_LE((toDouble(V3(v.cwiseAbs())) - vd.cwiseAbs()).cwiseAbs().maxCoeff(), 0.0);
        ASSERT_LE((toDouble(V3(v.asDiagonal() * w)) - vd.asDiagonal() * wd).cwiseAbs().maxCoeff(), 0.5 * l);
        ASSERT_LE(std::fabs(toD(v.norm()) - vd.norm()), 2 * l);
    }
    std::printf("Eigen Q16: max |err| 3x3*3x1 %.2f LSB, 3x3*3x3 %.2f LSB (each <= 1.5 LSB)\n", worstMv / l,
                worstMm / l);
    EXPECT_LE(worstMv, 1.5 * l);
    EXPECT_LE(worstMm, 1.5 * l);
    EXPECT_FALSE(overflowed());

    const M3 id = M3::Identity();
    const V3 v(Q16(1), Q16(-2), Q16(0.5));
    EXPECT_EQ(V3(id * v), v);
    EXPECT_EQ(V3::Zero()(1), Q16(0));
    EXPECT_EQ(V3::Constant(Q16(0.25)).sum(), Q16(0.75));
    EXPECT_TRUE(V3(v * Q16(1)).isApprox(v));
    // Saturation inside Eigen raises the same flag.
    const V3 big = V3::Constant(Q16::max());
    const V3 sum = big + v;
    EXPECT_EQ(sum(0).raw(), kMax);
    EXPECT_EQ(sum(1).raw(), kMax - 2 * 65536);
    EXPECT_TRUE(overflowed());
    clearOverflow();
}

}  // namespace
