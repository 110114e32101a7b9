// The control law: kinematics, the cancelled form against the paper's C^-1(-A - B) form, and the
// closed-loop properties of Theorem 1 with the model exact (no CAN, double precision).
#include "fsmc/control/sliding_mode.hpp"
#include "fsmc/sim/plant.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <vector>

namespace {

using namespace fsmc::control;
using V3 = Eigen::Vector3d;
using M3 = Eigen::Matrix3d;

SmcParams<double> paperParams(Switching sw) {
    SmcParams<double> p{};
    p.inertia = V3(0.0144, 0.0254, 0.0312);
    p.lambda = V3(5, 5, 5);
    p.epsilon = V3(0.5, 0.5, 0.5);
    p.delta = 0.1;
    p.switching = sw;
    p.dt = 1e-3;
    p.sdotFilterTau = 0.01;
    p.pitchLimit = 1.3962634015954636;
    return p;
}

FuzzyParams<double> paperFuzzy() {
    FuzzyParams<double> f{};
    f.sGain = V3(4, 4, 4);
    f.sdotGain = V3(2, 2, 2);
    f.centres = {6, 4, 2, 1, 0, -1, -2, -4, -6};
    f.conjunction = Conjunction::Product;
    return f;
}

M3 kinematicMatrix(const V3& e) {
    const double sp = std::sin(e(0)), cp = std::cos(e(0)), t = std::tan(e(1)), c = std::cos(e(1));
    M3 m;
    m << 1, sp * t, cp * t, 0, cp, -sp, 0, sp / c, cp / c;
    return m;
}

// dM/dt along eulerDot, written out independently of mDotOmega.
M3 kinematicMatrixDot(const V3& e, const V3& ed) {
    const double sp = std::sin(e(0)), cp = std::cos(e(0));
    const double st = std::sin(e(1)), ct = std::cos(e(1)), t = st / ct, sec2 = 1 / (ct * ct);
    const double pd = ed(0), td = ed(1);
    M3 m;
    m << 0, cp * pd * t + sp * td * sec2, -sp * pd * t + cp * td * sec2,  //
        0, -sp * pd, -cp * pd,                                           //
        0, (cp * pd * ct + sp * st * td) * sec2, (-sp * pd * ct + cp * st * td) * sec2;
    return m;
}

struct RandomState {
    V3 euler, omega, target, eta;
};

RandomState randomState(std::mt19937_64& g) {
    std::uniform_real_distribution<double> ang(-1.2, 1.2), rate(-3, 3), pitch(-1.3, 1.3),
        eta(0, 5);
    RandomState r;
    r.euler = V3(ang(g), pitch(g), ang(g));
    r.omega = V3(rate(g), rate(g), rate(g));
    r.target = V3(ang(g), 0.5 * pitch(g), ang(g));
    r.eta = V3(eta(g), eta(g), eta(g));
    return r;
}

TEST(FloatSinCos, TheNewlibKernelsAreAccurateAndTheHostUsesLibm) {
    // math::detail::sinCosKernel: fdlibm's float kernels, which math::sinCos(float) evaluates for
    // |x| <= pi/4 on newlib (the boards); 2.4 million points of [-pi/4, pi/4] and tiny values,
    // against double, in ulps of the exact value. Measured here (x86-64, no FMA): sin 0.74,
    // cos 1.30 ulp (glibc's sinf/cosf 0.56, which is why the host keeps them).
    double worstUlp = 0;
    auto ulpErr = [](float got, double exact) {
        int e = 0;
        (void)std::frexp(exact, &e);
        return std::abs(static_cast<double>(got) - exact) / std::ldexp(1.0, e - 24);
    };
    std::vector<float> xs;
    for (int i = 0; i <= 1570796; ++i) xs.push_back(static_cast<float>(-0.785398 + 1e-6 * i));
    for (float t : {1e-30f, 1e-10f, 3e-8f, 1e-5f, 0.3f, 0.29999998f, 0.78125f, 0.78125006f}) {
        xs.push_back(t);
        xs.push_back(-t);
    }
    for (float x : xs) {
        const auto p = fsmc::math::detail::sinCosKernel(x);
        worstUlp = std::max({worstUlp, ulpErr(p.sin, std::sin(static_cast<double>(x))),
                             ulpErr(p.cos, std::cos(static_cast<double>(x)))});
        const auto t = fsmc::math::sinCosSec(x);
        ASSERT_EQ(t.sec, 1.0f / t.cos);
    }
    EXPECT_LT(worstUlp, 1.5);
    // The host (glibc) takes libm's sin and cos for every angle.
    for (float x : {0.1f, -0.7f, 1.0f, -2.5f, 3.2f, 100.0f, -1e4f}) {
        const auto p = fsmc::math::sinCos(x);
        EXPECT_EQ(p.sin, std::sin(x));
        EXPECT_EQ(p.cos, std::cos(x));
    }
}

// math::roundToInt32 for float and double (the frames' scaling): on a 64-bit host it rounds without
// libm's roundf/round; it must give std::round's value, half away from zero, saturating at the
// int32 limits, NaN 0. Every 97th float bit pattern (44 million values of every sign and
// exponent, the infinities and NaNs included), every half-integer and its neighbours up to 2^17,
// the edges of the 2^30 fast range, and random doubles. (All 2^32 floats were checked once.)
template <class F>
std::int32_t roundReference(F x) {
    if (!(x == x)) return 0;
    constexpr F lo = static_cast<F>(std::numeric_limits<std::int32_t>::min());
    constexpr F hi = static_cast<F>(std::numeric_limits<std::int32_t>::max());
    const F r = std::round(x);
    if (r <= lo) return std::numeric_limits<std::int32_t>::min();
    if (r >= hi) return std::numeric_limits<std::int32_t>::max();
    return static_cast<std::int32_t>(r);
}

TEST(ScalarRounding, RoundToInt32IsStdRoundHalfAwayFromZero) {
    using fsmc::math::roundToInt32;
    for (std::uint64_t b = 0; b <= 0xFFFFFFFFull; b += 97) {
        const float x = std::bit_cast<float>(static_cast<std::uint32_t>(b));
        ASSERT_EQ(roundToInt32(x), roundReference(x)) << x;
    }
    for (std::int32_t k = -(1 << 17); k <= (1 << 17); ++k) {
        for (double h : {0.5, 0.49999999999999994, 0.5000000000000001}) {
            const double d = k + h;
            ASSERT_EQ(roundToInt32(d), roundReference(d)) << d;
            ASSERT_EQ(roundToInt32(-d), roundReference(-d)) << d;
            const float f = static_cast<float>(d);
            ASSERT_EQ(roundToInt32(f), roundReference(f)) << f;
            ASSERT_EQ(roundToInt32(-f), roundReference(-f)) << f;
            ASSERT_EQ(roundToInt32(std::nextafter(f, 0.0f)), roundReference(std::nextafter(f, 0.0f))) << f;
        }
    }
    for (double e : {0x1p30, 0x1p31, 0x1p31 - 0.5, 0x1p31 + 0.5, 0x1p31 - 1, 0x1p32, 1e300}) {
        for (double x : {e, -e, std::nextafter(e, 0.0), -std::nextafter(e, 0.0), std::nextafter(e, 1e308)}) {
            ASSERT_EQ(roundToInt32(x), roundReference(x)) << x;
            ASSERT_EQ(roundToInt32(static_cast<float>(x)), roundReference(static_cast<float>(x))) << x;
        }
    }
    EXPECT_EQ(roundToInt32(2.5f), 3);
    EXPECT_EQ(roundToInt32(-2.5), -3);
    EXPECT_EQ(roundToInt32(-0.0f), 0);
    EXPECT_EQ(roundToInt32(std::numeric_limits<double>::quiet_NaN()), 0);
    std::mt19937_64 g(5);
    for (int i = 0; i < 2000000; ++i) {
        const double x = std::bit_cast<double>(g());
        ASSERT_EQ(roundToInt32(x), roundReference(x)) << x;
        const double y = std::ldexp(static_cast<double>(g() >> 11) * 0x1p-53 - 0.5, static_cast<int>(g() % 33));
        ASSERT_EQ(roundToInt32(y), roundReference(y)) << y;
    }
}

TEST(Kinematics, MatchesMatrixFormAndClosedFormInverse) {
    std::mt19937_64 g(7);
    for (int i = 0; i < 2000; ++i) {
        const RandomState r = randomState(g);
        const auto k = attitudeTrig<double>(r.euler, 1.4);
        const M3 m = kinematicMatrix(r.euler);
        EXPECT_LT((eulerRates(k, r.omega) - m * r.omega).norm(), 1e-12 * (1 + (m * r.omega).norm()));
        const V3 back = inverseEulerRates<double>(k, m * r.omega);
        EXPECT_LT((back - r.omega).norm(), 1e-11 * (1 + r.omega.norm()));
    }
}

TEST(Kinematics, MdotOmegaMatchesNumericalDerivativeOfM) {
    std::mt19937_64 g(8);
    for (int i = 0; i < 500; ++i) {
        const RandomState r = randomState(g);
        const V3 ed = kinematicMatrix(r.euler) * r.omega;
        const double h = 1e-6;
        const M3 num = (kinematicMatrix(r.euler + h * ed) - kinematicMatrix(r.euler - h * ed)) / (2 * h);
        EXPECT_LT((num - kinematicMatrixDot(r.euler, ed)).norm(), 1e-5 * (1 + num.norm()));
        const auto k = attitudeTrig<double>(r.euler, 1.4);
        EXPECT_LT((mDotOmega(k, ed, r.omega) - kinematicMatrixDot(r.euler, ed) * r.omega).norm(),
                  1e-11 * (1 + ed.norm() * r.omega.norm() * 100));
    }
}

TEST(Kinematics, PitchLimitKeepsTermsFinite) {
    const auto k = attitudeTrig<double>(V3(0.1, 1.5707963267948966, 0.0), 1.4);
    EXPECT_TRUE(k.pitchLimited);
    EXPECT_NEAR(k.cosTheta, std::cos(1.4), 1e-15);
    EXPECT_NEAR(k.tanTheta, std::tan(1.4), 1e-12);
    const auto k2 = attitudeTrig<double>(V3(0.1, -2.0, 0.0), 1.4);
    EXPECT_TRUE(k2.pitchLimited);
    EXPECT_NEAR(k2.sinTheta, std::sin(-1.4), 1e-15);
    EXPECT_FALSE(attitudeTrig<double>(V3(0.1, 1.39, 0.0), 1.4).pitchLimited);
}

// The paper's form: w_dot_c = C^-1 (-A - B), C = diag(S') M, A = diag(S') Mdot w,
// B_i = S'_i lambda_i Theta_dot_i + (eta_i + eps_i) S'_i switch(S'_i), S' = S with zeros -> 1e-4.
V3 paperFormMoment(const SmcParams<double>& p, const V3& euler, const V3& omega, const V3& target,
                   const V3& eta) {
    const M3 m = kinematicMatrix(euler);
    const V3 ed = m * omega;
    V3 s = ed + p.lambda.cwiseProduct(euler - target);
    for (int i = 0; i < 3; ++i) {
        if (s(i) == 0.0) s(i) = 1e-4;
    }
    const M3 c = s.asDiagonal() * m;
    const V3 a = s.asDiagonal() * (kinematicMatrixDot(euler, ed) * omega);
    V3 b;
    for (int i = 0; i < 3; ++i) {
        const double sw = p.switching == Switching::Sign ? (s(i) > 0 ? 1.0 : -1.0)
                                                         : std::tanh(5 * s(i) / p.delta);
        b(i) = s(i) * p.lambda(i) * ed(i) + (eta(i) + p.epsilon(i)) * s(i) * sw;
    }
    const V3 wd = c.inverse() * (-a - b);
    const V3& j = p.inertia;
    return V3(j(0) * wd(0) - (j(1) - j(2)) * omega(1) * omega(2),
              j(1) * wd(1) - (j(2) - j(0)) * omega(2) * omega(0),
              j(2) * wd(2) - (j(0) - j(1)) * omega(0) * omega(1));
}

TEST(ControlLaw, CancelledFormEqualsPaperForm) {
    for (Switching sw : {Switching::Tanh, Switching::Sign}) {
        const SmcParams<double> p = paperParams(sw);
        std::mt19937_64 g(11);
        int compared = 0;
        for (int i = 0; i < 5000; ++i) {
            const RandomState r = randomState(g);
            const auto k = attitudeTrig<double>(r.euler, p.pitchLimit);
            const V3 ed = eulerRates(k, r.omega);
            const V3 s = ed + p.lambda.cwiseProduct(r.euler - r.target);
            if (s.cwiseAbs().minCoeff() < 1e-3) continue;  // the paper's form is ill-conditioned there
            const V3 ours = slidingModeMoment(p, tanhGain(p), k, r.omega, ed, s, r.eta);
            const V3 paper = paperFormMoment(p, r.euler, r.omega, r.target, r.eta);
            ASSERT_LT((ours - paper).norm(), 1e-9 * std::max(1.0, paper.norm())) << "state " << i;
            ++compared;
        }
        EXPECT_GT(compared, 4500);
    }
}

TEST(ControlLaw, PaperSubstitutionForZeroSurfaceAgreesInTheLimit) {
    // With S_i exactly 0 the paper substitutes S'_i = 1e-4; the cancelled form needs nothing.
    // For sign switching the two then differ only by the switch term of that axis.
    SmcParams<double> p = paperParams(Switching::Tanh);
    const V3 euler(0.2, 0.3, 0.4), omega(0, 0, 0), target(0.2, 0.5, 0.1);  // S1 = 0
    const auto k = attitudeTrig<double>(euler, p.pitchLimit);
    const V3 s = eulerRates(k, omega) + p.lambda.cwiseProduct(euler - target);
    ASSERT_EQ(s(0), 0.0);
    const V3 eta(0.3, 0.3, 0.3);
    const V3 ours = slidingModeMoment<double>(p, tanhGain(p), k, omega, V3::Zero(), s, eta);
    const V3 paper = paperFormMoment(p, euler, omega, target, eta);
    // tanh(5 * 1e-4 / 0.1) * (eta + eps) = 0.004 rad/s^2 on axis 1 in the paper's form.
    EXPECT_LT((ours - paper).norm(), 0.0144 * 0.8 * std::tanh(5e-3) * 1.5);
    EXPECT_GT((ours - paper).norm(), 0.0);
}

// Closed loop, model exact, no disturbance, controller in double directly on the plant.
struct ClosedLoop {
    std::vector<V3> s, eta, sw;
    std::vector<double> v;
};

template <class Bound>
ClosedLoop flyExact(const SmcParams<double>& p, const Bound& bound, double duration) {
    SlidingModeController<double, Bound> ctl(p, bound);
    ctl.setTarget(V3(0.3, 0.7, 1.2));
    fsmc::sim::Plant plant(fsmc::sim::PlantParams{});
    ClosedLoop out;
    const int n = static_cast<int>(std::lround(duration / p.dt));
    for (int k = 0; k <= n; ++k) {
        const auto& x = plant.state();
        const auto& o = ctl.update(x.head<3>(), x.tail<3>());
        out.s.push_back(o.s);
        out.eta.push_back(o.eta);
        V3 sw;
        for (int i = 0; i < 3; ++i) {
            sw(i) = p.switching == Switching::Sign ? fsmc::math::sign(o.s(i))
                                                   : std::tanh(5 * o.s(i) / p.delta);
        }
        out.sw.push_back(sw);
        out.v.push_back(0.5 * o.s.squaredNorm());
        plant.step(p.dt, 4, o.moment, V3::Zero());
    }
    return out;
}

double maxSdotError(const SmcParams<double>& p, const ClosedLoop& c) {
    double worst = 0;
    for (std::size_t k = 0; k + 1 < c.s.size(); ++k) {
        if (p.switching == Switching::Sign && (c.s[k + 1].array() * c.s[k].array() <= 0).any()) continue;
        const V3 sdot = (c.s[k + 1] - c.s[k]) / p.dt;
        const V3 law = -(c.eta[k] + p.epsilon).cwiseProduct(c.sw[k]);
        worst = std::max(worst, (sdot - law).cwiseAbs().maxCoeff());
    }
    return worst;
}

TEST(ClosedLoop, SdotFollowsTheReachingLawToIntegrationAccuracy) {
    // Over one hold period the law is exact at its start; the residual is the zero-order-hold
    // error, O(dt): it must shrink about tenfold when dt does.
    SmcParams<double> p = paperParams(Switching::Tanh);
    const double e1 = maxSdotError(p, flyExact(p, FuzzyBound<double>(paperFuzzy()), 4.0));
    p.dt = 1e-4;
    const double e2 = maxSdotError(p, flyExact(p, FuzzyBound<double>(paperFuzzy()), 4.0));
    EXPECT_LT(e1, 0.05);   // against |Sdot| up to ~6 rad/s^2
    EXPECT_LT(e2, e1 / 7);
    EXPECT_GT(e2, e1 / 14);
    // Sign switching, away from the surface crossings.
    SmcParams<double> ps = paperParams(Switching::Sign);
    EXPECT_LT(maxSdotError(ps, flyExact(ps, FuzzyBound<double>(paperFuzzy()), 4.0)), 0.05);
}

TEST(ClosedLoop, LyapunovFunctionNeverIncreases) {
    const SmcParams<double> p = paperParams(Switching::Tanh);
    for (int which = 0; which < 2; ++which) {
        const ClosedLoop c = which == 0 ? flyExact(p, FuzzyBound<double>(paperFuzzy()), 10.0)
                                        : flyExact(p, ConstantBound<double>(V3(0.05, 0.05, 0.05)), 10.0);
        for (std::size_t k = 0; k + 1 < c.v.size(); ++k) {
            ASSERT_LE(c.v[k + 1], c.v[k] * (1 + 1e-12) + 1e-18) << "tick " << k << " bound " << which;
        }
        if (which == 0) {
            EXPECT_LT(c.v.back(), 1e-6 * c.v.front());
        } else {
            // The constant bound reaches at eta + eps = 0.55 rad/s^2: S_psi(10 s) = -6 + 5.5.
            EXPECT_NEAR(c.s.back()(2), -0.5, 0.01);
        }
    }
}

TEST(ClosedLoop, ReachingTimeObeysEq25WithSignSwitching) {
    const SmcParams<double> p = paperParams(Switching::Sign);
    for (int which = 0; which < 2; ++which) {
        const ClosedLoop c = which == 0 ? flyExact(p, FuzzyBound<double>(paperFuzzy()), 14.0)
                                        : flyExact(p, ConstantBound<double>(V3(0.05, 0.05, 0.05)), 14.0);
        for (int i = 0; i < 3; ++i) {
            const double bound = std::abs(c.s[0](i)) / p.epsilon(i);
            std::size_t k = 0;
            while (k + 1 < c.s.size() && c.s[k + 1](i) * c.s[0](i) > 0) ++k;
            const double tReach = static_cast<double>(k + 1) * p.dt;
            EXPECT_LE(tReach, bound) << "axis " << i << " bound " << which;
            if (which == 1) {
                // The constant bound reaches at the rate eta + eps exactly: t = |S0| / (eta + eps).
                EXPECT_NEAR(tReach, std::abs(c.s[0](i)) / (0.05 + p.epsilon(i)), 2e-3);
            }
        }
    }
}

TEST(ClosedLoop, HeadingErrorTakesTheShortWay) {
    const V3 e = attitudeError<double>(V3(0, 0, 3.0), V3(0, 0, -3.0));
    EXPECT_NEAR(e(2), 6.0 - 2 * 3.141592653589793, 1e-12);
    const V3 e2 = attitudeError<double>(V3(0, 0, -3.0), V3(0, 0, 3.0));
    EXPECT_NEAR(e2(2), -6.0 + 2 * 3.141592653589793, 1e-12);
    EXPECT_NEAR(attitudeError<double>(V3(0.1, 0.2, 0.3), V3(0.3, 0.7, 1.2))(2), -0.9, 1e-15);
}

TEST(Controller, SdotIsContinuousWhereTheHeadingErrorWraps) {
    // Spinning in yaw at 1 rad/s through psi - psi0 = +-pi: S jumps by 2 pi lambda = 31.4 rad/s
    // there (the error wraps), but the Sdot estimate must not see a 31,000 rad/s^2 spike.
    FuzzySmc<double> ctl(paperParams(Switching::Tanh), FuzzyBound<double>(paperFuzzy()));
    ASSERT_TRUE(ctl.setTarget(V3(0, 0, 0)));
    double worst = 0;
    bool wrapped = false;
    double prevS = 0;
    for (int k = 0; k < 400; ++k) {
        const double psi = 3.0 + 1e-3 * k;  // crosses pi at k = 142
        const auto& o = ctl.update(V3(0, 0, psi), V3(0, 0, 1.0));
        if (k > 0 && std::abs(o.s(2) - prevS) > 30) wrapped = true;
        prevS = o.s(2);
        worst = std::max(worst, std::abs(o.sdot(2)));
    }
    EXPECT_TRUE(wrapped);
    EXPECT_LT(worst, 6.0);  // the true Sdot is lambda * 1 rad/s = 5 rad/s^2
}

TEST(Controller, RefusesPitchTargetsAtTheConstraint) {
    FuzzySmc<double> ctl(paperParams(Switching::Tanh), FuzzyBound<double>(paperFuzzy()));
    EXPECT_TRUE(ctl.setTarget(V3(0.3, 0.7, 1.2)));
    EXPECT_FALSE(ctl.setTarget(V3(0.0, 1.3962634015954636, 0.0)));
    EXPECT_FALSE(ctl.setTarget(V3(0.0, std::nan(""), 0.0)));
    EXPECT_EQ(ctl.target(), V3(0.3, 0.7, 1.2));
}

}  // namespace
