// The unchecked Q16 operations (fixed.hpp: addUnchecked, subUnchecked, mulUnchecked) and the law's
// use of them. This suite is compiled with FSMC_FIXED_VERIFY_UNCHECKED: every unchecked operation
// also tests its result and raises fixed::uncheckedViolated() if it did not fit, so a law update
// that leaves the flag down has used them only where the range analysis of docs/q-format.md says
// they are safe. The inputs here cover the whole Q16 range, not only the flight envelope.
#ifndef FSMC_FIXED_VERIFY_UNCHECKED
#error "test_unchecked must be compiled with FSMC_FIXED_VERIFY_UNCHECKED"
#endif
#include "fsmc/control/sliding_mode.hpp"
#include "fsmc/math/q16.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdint>
#include <limits>
#include <random>
#include <string>

namespace {

using namespace fsmc;
using fixed::Q16;
using V3q = math::Vec3<Q16>;

Q16 raw(std::int32_t r) { return Q16::fromRaw(r); }

TEST(UncheckedOps, EqualTheCheckedOnesWheneverTheResultFits) {
    std::mt19937_64 g(7);
    std::uniform_int_distribution<std::int32_t> any(std::numeric_limits<std::int32_t>::min(),
                                                    std::numeric_limits<std::int32_t>::max());
    std::uniform_int_distribution<std::int32_t> small(-(1 << 20), 1 << 20);
    for (int i = 0; i < 200000; ++i) {
        const Q16 a = raw(i % 2 ? any(g) : small(g)), b = raw(i % 3 ? small(g) : any(g));
        for (int op = 0; op < 3; ++op) {
            fixed::clearOverflow();
            fixed::clearUncheckedViolation();
            const Q16 checked = op == 0 ? a + b : (op == 1 ? a - b : a * b);
            const bool saturated = fixed::overflowed();
            const Q16 unchecked = op == 0 ? addUnchecked(a, b) : (op == 1 ? subUnchecked(a, b) : mulUnchecked(a, b));
            EXPECT_EQ(fixed::uncheckedViolated(), saturated) << op << " " << a.raw() << " " << b.raw();
            if (!saturated) {
                ASSERT_EQ(unchecked.raw(), checked.raw()) << op << " " << a.raw() << " " << b.raw();
            }
            EXPECT_FALSE(fixed::overflowed() && !saturated);  // the unchecked ones never raise the overflow flag
        }
    }
}

TEST(UncheckedOps, TheVerifyingBuildCatchesAResultOutOfRange) {
    fixed::clearUncheckedViolation();
    (void)mulUnchecked(Q16::max(), Q16(2));
    EXPECT_TRUE(fixed::uncheckedViolated());
    fixed::clearUncheckedViolation();
    (void)addUnchecked(Q16::max(), Q16::epsilon());
    EXPECT_TRUE(fixed::uncheckedViolated());
    fixed::clearUncheckedViolation();
    (void)subUnchecked(Q16::lowest(), Q16::epsilon());
    EXPECT_TRUE(fixed::uncheckedViolated());
    fixed::clearUncheckedViolation();
    (void)mulUnchecked(Q16(0.5), Q16(3));
    EXPECT_FALSE(fixed::uncheckedViolated());
}

template <class T>
control::SmcParams<T> lawParams(control::Switching sw, double pitchLimit) {
    control::SmcParams<T> p{};
    p.inertia = math::Vec3<T>(T(0.0144), T(0.0254), T(0.0312));
    p.lambda = math::Vec3<T>(T(5), T(5), T(5));
    p.epsilon = math::Vec3<T>(T(0.5), T(0.5), T(0.5));
    p.delta = T(0.1);
    p.switching = sw;
    p.dt = T(0.001);
    p.sdotFilterTau = T(0.02);
    p.pitchLimit = T(pitchLimit);
    return p;
}

/// Any state at all: raw values over the whole range, the extremes, and small physical ones.
Q16 anyValue(std::mt19937_64& g) {
    static constexpr std::int32_t extremes[] = {std::numeric_limits<std::int32_t>::min(),
                                                std::numeric_limits<std::int32_t>::max(), 0, 1, -1,
                                                65536, -65536, 102944, -102944};
    switch (g() % 4) {
        case 0: return raw(extremes[g() % std::size(extremes)]);
        case 1: return raw(static_cast<std::int32_t>(g()));
        case 2: return raw(static_cast<std::int32_t>(g() % (40u << 16)) - (20 << 16));
        default: return raw(static_cast<std::int32_t>(g() % (4u << 16)) - (2 << 16));
    }
}

TEST(UncheckedInTheLaw, NoUncheckedOperationLeavesItsRangeForAnyInputOrCentres) {
    std::mt19937_64 g(11);
    for (control::Switching sw : {control::Switching::Tanh, control::Switching::Sign}) {
        for (control::Conjunction conj : {control::Conjunction::Product, control::Conjunction::Min}) {
            for (double pitchLimit : {1.3962634015954636, 1.5707}) {
                control::FuzzyParams<Q16> f{};
                f.sGain = V3q(Q16(4), Q16(4), Q16(4));
                f.sdotGain = V3q(Q16(1), Q16(1), Q16(1));
                for (auto& c : f.centres) c = anyValue(g);  // any representable centre (kAny)
                f.conjunction = conj;
                control::FuzzySmc<Q16> ctl(lawParams<Q16>(sw, pitchLimit), control::FuzzyBound<Q16>(f));
                control::Smc<Q16> smc(lawParams<Q16>(sw, pitchLimit),
                                      control::ConstantBound<Q16>(V3q(Q16(0.05), Q16::max(), Q16(0))));
                fixed::clearUncheckedViolation();
                for (int i = 0; i < 50000; ++i) {
                    const V3q euler(anyValue(g), anyValue(g), anyValue(g));
                    const V3q omega(anyValue(g), anyValue(g), anyValue(g));
                    if (i % 1000 == 0) (void)ctl.setTarget(V3q(Q16(0.3), Q16(0.7), Q16(1.2)));
                    (void)ctl.update(euler, omega);
                    (void)smc.update(euler, omega);
                    ASSERT_FALSE(fixed::uncheckedViolated())
                        << "update " << i << " euler raw " << euler(0).raw() << " " << euler(1).raw() << " "
                        << euler(2).raw() << " omega raw " << omega(0).raw() << " " << omega(1).raw() << " "
                        << omega(2).raw();
                }
            }
        }
    }
}

TEST(UncheckedInTheLaw, TheMinimalFormsAtTheirExtremes) {
    // The unchecked operations of the minimal forms at the edges of their premises: the Sdot
    // filter's (1 - alpha) Sdot with 1 - alpha = 1 (the largest a rounded tau / (tau + dt) can be)
    // and Sdot at +-32768; cos(th) v3 at th = 0 (cos exactly 1) with v3 = -32768; the fuzzy
    // inputs with the largest gains (g / 8 = 4096), x exactly -1 and below, and centres at the
    // extremes of Q16, so d c and r (d1 c1 + d2 c2) meet their bounds.
    std::mt19937_64 g(13);
    control::FuzzyParams<Q16> f{};
    f.sGain = V3q(Q16::max(), Q16(8), Q16::epsilon());
    f.sdotGain = V3q(Q16::max(), Q16(8), Q16(1));
    const std::int32_t centres[9] = {std::numeric_limits<std::int32_t>::min(), std::numeric_limits<std::int32_t>::max(),
                                     std::numeric_limits<std::int32_t>::min(), -1, 0, 1,
                                     std::numeric_limits<std::int32_t>::max(), std::numeric_limits<std::int32_t>::min(),
                                     std::numeric_limits<std::int32_t>::max()};
    for (std::size_t i = 0; i < 9; ++i) f.centres[i] = raw(centres[i]);
    const auto p = lawParams<Q16>(control::Switching::Tanh, 1.3962634015954636);
    const control::SmcDerived<Q16> keepAll{Q16(1), Q16(1000), control::tanhGain(p)};
    control::FuzzySmc<Q16> ctl(p, control::FuzzyBound<Q16>(f), keepAll);
    fixed::clearUncheckedViolation();
    const std::int32_t big[] = {std::numeric_limits<std::int32_t>::min(), std::numeric_limits<std::int32_t>::max(), 0,
                                -65536, 65536};
    for (int i = 0; i < 20000; ++i) {
        // Alternating extreme rates drive S, dS and Sdot to the ends of the range.
        const V3q euler(anyValue(g), i % 3 == 0 ? Q16(0) : anyValue(g), anyValue(g));
        const V3q omega(raw(big[g() % 5]), raw(big[g() % 5]), raw(big[g() % 5]));
        (void)ctl.update(euler, omega);
        ASSERT_FALSE(fixed::uncheckedViolated()) << "update " << i;
    }
    for (std::int32_t x : {-65536, -65537, -65535, std::numeric_limits<std::int32_t>::min(), 65536, 0}) {
        for (std::size_t axis = 0; axis < 3; ++axis) {
            (void)control::FuzzyBound<Q16>(f).evaluateAxis(axis, raw(x), raw(x / -2));
            (void)control::FuzzyBound<Q16>(f).evaluateEta(axis, raw(x), raw(x));
        }
    }
    const control::AttitudeTrig<Q16> level = control::attitudeTrig(V3q(Q16(0), Q16(0), Q16(0)), p.pitchLimit);
    ASSERT_EQ(level.cosTheta.raw(), 65536);
    (void)control::inverseEulerRates(level, V3q(Q16::lowest(), Q16::lowest(), Q16::lowest()));
    EXPECT_FALSE(fixed::uncheckedViolated());
}

template <class T>
void expectEtaFastPathEqualsEvaluateAxis(control::Conjunction conj, std::uint64_t seed) {
    std::mt19937_64 g(seed);
    control::FuzzyParams<T> f{};
    f.sGain = math::Vec3<T>(T(4), T(2), T(0.5));
    f.sdotGain = math::Vec3<T>(T(1), T(3), T(0.25));
    const double c[9] = {9.5, 7.25, 5.0, 2.5, 0.0, -1.5, -3.75, -6.0, -8.5};
    for (std::size_t i = 0; i < 9; ++i) f.centres[i] = T(c[i]);
    f.conjunction = conj;
    const control::FuzzyBound<T> fb(f);
    std::uniform_real_distribution<double> wide(-40, 40), narrow(-3, 3);
    const double specials[] = {0.0, 2.0, -2.0, 8.0, -8.0, 1e-5, -1e-5, 100.0, -100.0};
    for (int i = 0; i < 100000; ++i) {
        const double s = i < 81 ? specials[i % 9] : (i % 2 ? wide(g) : narrow(g));
        const double sd = i < 81 ? specials[i / 9] : (i % 3 ? wide(g) : narrow(g));
        for (std::size_t axis = 0; axis < 3; ++axis) {
            const T a = fb.evaluateAxis(axis, T(s), T(sd)).eta;
            const T b = fb.evaluateEta(axis, T(s), T(sd));
            ASSERT_TRUE(a == b) << "axis " << axis << " s " << s << " sdot " << sd;
        }
    }
}

TEST(FuzzyBoundFastPath, EtaIsBitForBitTheFullEvaluation) {
    for (control::Conjunction conj : {control::Conjunction::Product, control::Conjunction::Min}) {
        expectEtaFastPathEqualsEvaluateAxis<Q16>(conj, 1);
        expectEtaFastPathEqualsEvaluateAxis<float>(conj, 2);
        expectEtaFastPathEqualsEvaluateAxis<double>(conj, 3);
    }
    EXPECT_FALSE(fixed::uncheckedViolated());
}

TEST(SharedTrig, SinCosSecEqualSinCosAndSecBitForBit) {
    for (std::int64_t r = -(std::int64_t{4} << 16); r <= (std::int64_t{4} << 16); r += 7) {
        const Q16 x = raw(static_cast<std::int32_t>(r));
        const auto t = sinCosSec(x);
        const auto p = sinCos(x);
        using std::cos;
        using std::sin;
        ASSERT_EQ(t.sin.raw(), sin(x).raw()) << r;
        ASSERT_EQ(t.cos.raw(), cos(x).raw()) << r;
        ASSERT_EQ(t.sec.raw(), sec(x).raw()) << r;
        ASSERT_EQ(p.sin.raw(), t.sin.raw()) << r;
        ASSERT_EQ(p.cos.raw(), t.cos.raw()) << r;
    }
}

TEST(SharedTerms, TheUpdatesMomentAgreesWithSlidingModeMoment) {
    // The update's path (slidingModeMomentFromTerms: Mdot omega from the Euler rates, seven
    // multiplications) and the general form (slidingModeMoment: Mdot omega from omega, nine) are
    // the same in exact arithmetic and round differently. Measured: at most 1 LSB of a moment
    // (1.53e-5 N m) over these 20,000 states; the bound allows 4.
    std::mt19937_64 g(5);
    std::uniform_real_distribution<double> ang(-3, 3), pitch(-1.5, 1.5), rate(-20, 20), eta(0, 6);
    const auto p = lawParams<Q16>(control::Switching::Tanh, 1.3962634015954636);
    const Q16 gain = control::tanhGain(p);
    double worst = 0;
    for (int i = 0; i < 20000; ++i) {
        const V3q euler(Q16(ang(g)), Q16(pitch(g)), Q16(ang(g)));
        const V3q omega(Q16(rate(g)), Q16(rate(g)), Q16(rate(g)));
        const V3q s(Q16(rate(g) / 4), Q16(rate(g) / 4), Q16(rate(g) / 4));
        const V3q e(Q16(eta(g)), Q16(eta(g)), Q16(eta(g)));
        const auto k = control::attitudeTrig(euler, p.pitchLimit);
        const auto terms = control::eulerRateTerms(k, omega);
        const V3q a = control::slidingModeMoment(p, gain, k, omega, terms.eulerDot, s, e);
        const V3q b = control::slidingModeMomentFromTerms(p, gain, k, omega, terms.eulerDot, terms.a, s, e,
                                                          control::momentCoefficients(p));
        for (int j = 0; j < 3; ++j) {
            worst = std::max(worst, std::abs(static_cast<double>(a(j)) - static_cast<double>(b(j))));
        }
    }
    RecordProperty("worst_difference_Nm", std::to_string(worst));
    std::printf("worst difference %.3g N m\n", worst);
    EXPECT_LE(worst, 4.0 / 65536.0);
}

}  // namespace
