// The control law in Q16.16 against the same templates in double/float: element-wise over random
// states, the paper's scenario tick by tick, the recorded command-stream hash, and the edges.
#include "fsmc/control/sliding_mode.hpp"
#include "fsmc/math/q16.hpp"
#include "fsmc/sim/metrics.hpp"
#include "fsmc/sim/plant.hpp"
#include "fsmc/sim/sil_config.hpp"
#include "fsmc/sim/run_record.hpp"
#include "fsmc/sim/sil_runner.hpp"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <fstream>
#include <random>
#include <string>

namespace {

using namespace fsmc;
using fsmc::fixed::Q16;
using V3 = Eigen::Vector3d;
using V3q = math::Vec3<Q16>;

V3q toQ(const V3& v) { return V3q(Q16(v(0)), Q16(v(1)), Q16(v(2))); }
V3 toD(const V3q& v) { return V3(static_cast<double>(v(0)), static_cast<double>(v(1)), static_cast<double>(v(2))); }

template <class T>
control::SmcParams<T> params() {
    const sim::SilConfig c = sim::defaultConfig();
    control::SmcParams<T> p{};
    p.inertia = math::Vec3<T>(T(c.controller().inertia[0]), T(c.controller().inertia[1]), T(c.controller().inertia[2]));
    p.lambda = math::Vec3<T>(T(5), T(5), T(5));
    p.epsilon = math::Vec3<T>(T(c.controller().epsilon[0]), T(c.controller().epsilon[1]), T(c.controller().epsilon[2]));
    p.delta = T(c.controller().delta);
    p.switching = control::Switching::Tanh;
    p.dt = T(c.dt());
    p.sdotFilterTau = T(c.controller().sdotFilterTau);
    p.pitchLimit = T(c.controller().pitchLimit);
    return p;
}

template <class T>
control::FuzzyParams<T> fuzzy() {
    const sim::SilConfig c = sim::defaultConfig();
    control::FuzzyParams<T> f{};
    f.sGain = math::Vec3<T>(T(4), T(4), T(4));
    f.sdotGain = math::Vec3<T>(T(1), T(1), T(1));
    for (std::size_t i = 0; i < 9; ++i) f.centres[i] = T(c.controller().fuzzy.centres[i]);
    return f;
}

TEST(Q16Boundary, FloatBitsConversionEqualsTheFloatConstructor) {
    std::mt19937 g(3);
    const float specials[] = {0.0f, -0.0f, 1.0f, -1.0f, 0.5f, 1.5258789e-5f, 7.62939453125e-6f,
                              -7.62939453125e-6f, 32767.99f, 32768.0f, -32768.0f, -40000.0f, 1e30f,
                              -1e30f, 1e-40f, INFINITY, -INFINITY, 3.14159265f};
    for (float f : specials) {
        fixed::clearOverflow();
        const Q16 a = fixed::fromFloatBits<Q16>(f);
        const bool fa = fixed::overflowed();
        fixed::clearOverflow();
        const Q16 b = Q16(f);
        EXPECT_EQ(a.raw(), b.raw()) << f;
        EXPECT_EQ(fa, fixed::overflowed()) << f;
    }
    fixed::clearOverflow();
    EXPECT_EQ(fixed::fromFloatBits<Q16>(NAN).raw(), 0);
    EXPECT_TRUE(fixed::overflowed());
    for (int i = 0; i < 2'000'000; ++i) {
        // Random bit patterns over every exponent that can matter, and plain values in range.
        const float f = (i % 2 == 0) ? std::bit_cast<float>(static_cast<std::uint32_t>(g()) & 0xC7FFFFFFu)
                                     : std::uniform_real_distribution<float>(-40.0f, 40.0f)(g);
        if (std::isnan(f)) continue;
        ASSERT_EQ(fixed::fromFloatBits<Q16>(f).raw(), Q16(f).raw()) << f;
    }
}

// Ranges of the element-wise comparison (docs/q-format.md): |phi|, |psi| <= pi, |theta| <= 1.4,
// |omega_i| <= 10 rad/s, targets |phi0|, |psi0| <= pi, |theta0| <= 1.2, eta_i in [0, 6].
struct Sample {
    V3 euler, omega, target;
};
Sample randomSample(std::mt19937_64& g) {
    std::uniform_real_distribution<double> ang(-3.14, 3.14), pitch(-1.4, 1.4), rate(-10, 10), tp(-1.2, 1.2);
    return {V3(ang(g), pitch(g), ang(g)), V3(rate(g), rate(g), rate(g)), V3(ang(g), tp(g), ang(g))};
}

TEST(Q16Elementwise, SlidingSurfaceWithinStatedBound) {
    std::mt19937_64 g(21);
    const auto pd = params<double>();
    const auto pq = params<Q16>();
    double worst = 0;
    for (int i = 0; i < 20000; ++i) {
        const Sample s = randomSample(g);
        const auto kd = control::attitudeTrig<double>(s.euler, pd.pitchLimit);
        const V3 sd = control::eulerRates(kd, s.omega) + pd.lambda.cwiseProduct(control::attitudeError<double>(s.euler, s.target));
        const auto kq = control::attitudeTrig<Q16>(toQ(s.euler), pq.pitchLimit);
        const V3q sq = control::eulerRates(kq, toQ(s.omega)) +
                       pq.lambda.cwiseProduct(control::attitudeError<Q16>(toQ(s.euler), toQ(s.target)));
        worst = std::max(worst, (toD(sq) - sd).cwiseAbs().maxCoeff());
    }
    std::printf("max |S_q16 - S_double| = %.3g rad/s\n", worst);
    EXPECT_LT(worst, 5e-3);  // stated bound (docs/q-format.md); |S| reaches ~100 rad/s in this range
}

TEST(Q16Elementwise, FuzzyBoundWithinStatedBound) {
    std::mt19937_64 g(22);
    const control::FuzzyBound<double> fd(fuzzy<double>());
    const control::FuzzyBound<Q16> fq(fuzzy<Q16>());
    std::uniform_real_distribution<double> s(-3, 3), sd(-10, 10);
    double worst = 0;
    for (int i = 0; i < 50000; ++i) {
        const double a = s(g), b = sd(g);
        const double ed = fd.evaluateAxis(0, a, b).eta;
        const double eq = static_cast<double>(fq.evaluateAxis(0, Q16(a), Q16(b)).eta);
        worst = std::max(worst, std::abs(eq - ed));
    }
    std::printf("max |eta_q16 - eta_double| = %.3g rad/s^2\n", worst);
    EXPECT_LT(worst, 2e-4);  // stated bound: ~13 LSB of Q16 on a 0..6 output
}

TEST(Q16Elementwise, ControlLawWithinStatedBound) {
    std::mt19937_64 g(23);
    const auto pd = params<double>();
    const auto pq = params<Q16>();
    const double gainD = control::tanhGain(pd);
    const Q16 gainQ(gainD);
    std::uniform_real_distribution<double> eta(0, 6);
    double worst = 0, worstRel = 0;
    for (int i = 0; i < 20000; ++i) {
        const Sample s = randomSample(g);
        const V3 e(eta(g), eta(g), eta(g));
        const auto kd = control::attitudeTrig<double>(s.euler, pd.pitchLimit);
        const V3 edot = control::eulerRates(kd, s.omega);
        const V3 sd = edot + pd.lambda.cwiseProduct(control::attitudeError<double>(s.euler, s.target));
        const V3 ud = control::slidingModeMoment<double>(pd, gainD, kd, s.omega, edot, sd, e);
        // The Q16 law fed with the same inputs rounded to Q16.
        const auto kq = control::attitudeTrig<Q16>(toQ(s.euler), pq.pitchLimit);
        const V3q edotq = control::eulerRates(kq, toQ(s.omega));
        const V3q uq = control::slidingModeMoment<Q16>(pq, gainQ, kq, toQ(s.omega), edotq, toQ(sd), toQ(e));
        const double err = (toD(uq) - ud).cwiseAbs().maxCoeff();
        worst = std::max(worst, err);
        worstRel = std::max(worstRel, err / std::max(0.01, ud.cwiseAbs().maxCoeff()));
    }
    std::printf("max |u_q16 - u_double| = %.3g N m (relative %.3g)\n", worst, worstRel);
    EXPECT_LT(worst, 1e-2);     // stated bounds (docs/q-format.md), moments up to ~40 N m here
    EXPECT_LT(worstRel, 1e-3);
}

// The saturation-free envelope stated in docs/q-format.md: no Q16 operation of the law clamps for
// |omega_i| <= 10 rad/s at any |theta| <= 80 deg, nor for |omega_i| <= 30 rad/s at |theta| <= 60 deg.
TEST(Q16Elementwise, NoSaturationInsideTheStatedEnvelope) {
    std::mt19937_64 g(24);
    for (const auto& [rateMax, pitchMax] : {std::pair{10.0, 1.3962}, std::pair{30.0, 1.0472}}) {
        control::FuzzySmc<Q16> q(params<Q16>(), control::FuzzyBound<Q16>(fuzzy<Q16>()));
        std::uniform_real_distribution<double> rate(-rateMax, rateMax);
        q.setTarget(V3q(Q16(0.3), Q16(0.7), Q16(1.2)));
        fixed::clearOverflow();
        V3 euler(0, 0, 0), omega(0, 0, 0);
        for (int i = 0; i < 20000; ++i) {
            // A physical random walk at 1 kHz: rates wander (angular accelerations up to
            // 0.05 * rateMax / 1 ms), the attitude integrates them, the pitch is held inside its range.
            for (int j = 0; j < 3; ++j) omega(j) = std::clamp(omega(j) + 0.05 * rate(g), -rateMax, rateMax);
            euler += fsmc::sim::eulerRateMatrix(euler) * omega * 1e-3;
            euler(1) = std::clamp(euler(1), -pitchMax, pitchMax);  // pinned there, rates continuous
            for (int j : {0, 2}) euler(j) = std::remainder(euler(j), 2 * M_PI);
            (void)q.update(toQ(euler), toQ(omega));
            ASSERT_FALSE(fixed::overflowed()) << "rate " << rateMax << " state " << i << " euler " << euler.transpose() << " omega " << omega.transpose();
        }
    }
}

struct Pair {
    sim::SilResult f, q;
};
Pair flyBoth(sim::SilConfig c) {
    c.numeric = fsmc::sim::Numeric::Float;
    Pair p{sim::runSil(c), {}};
    c.numeric = fsmc::sim::Numeric::Q16;
    p.q = sim::runSil(c);
    return p;
}

void expectCloseToFloat(const Pair& p) {
    ASSERT_EQ(p.f.rows.size(), p.q.rows.size());
    V3 peak = V3::Zero();
    for (const auto& r : p.f.rows) peak = peak.cwiseMax(r.cmd.cwiseAbs());
    double worstAngle = 0, worstMoment = 0;
    for (std::size_t k = 0; k < p.f.rows.size(); ++k) {
        worstAngle = std::max(worstAngle, (p.q.rows[k].euler - p.f.rows[k].euler).cwiseAbs().maxCoeff());
        worstMoment = std::max(worstMoment,
                               (p.q.rows[k].cmd - p.f.rows[k].cmd).cwiseAbs().cwiseQuotient(peak).maxCoeff());
    }
    std::printf("max |angle_q16 - angle_float| = %.3g rad, max |u_q16 - u_float| / peak = %.3g %%\n",
                worstAngle, 100 * worstMoment);
    EXPECT_LT(worstAngle, 2e-3);
    EXPECT_LT(worstMoment, 0.01);
    EXPECT_TRUE(sim::computeMetrics(p.q.rows).allSettledBy6s);
    EXPECT_EQ(p.q.loopStatus.arithmeticOverflows, 0u);
}

TEST(Q16Paper, TracksTheFloatRunWithoutNoise) {
    sim::SilConfig c = sim::defaultConfig();
    c.noiseDbw.reset();
    expectCloseToFloat(flyBoth(c));
}

TEST(Q16Paper, TracksTheFloatRunWithDefaultNoise) { expectCloseToFloat(flyBoth(sim::defaultConfig())); }

TEST(Q16Paper, ConstantBoundSmcTracksItsFloatRun) {
    sim::SilConfig c = sim::defaultConfig();
    c.controller().kind = fsmc::control::ControllerKind::Smc;
    const Pair p = flyBoth(c);
    double worstAngle = 0;
    for (std::size_t k = 0; k < p.f.rows.size(); ++k) {
        worstAngle = std::max(worstAngle, (p.q.rows[k].euler - p.f.rows[k].euler).cwiseAbs().maxCoeff());
    }
    EXPECT_LT(worstAngle, 2e-3);
}

std::string recordedHash() {
    std::ifstream f(std::string(FSMC_SOURCE_DIR) + "/tests/golden/q16_paper_nonoise.sha256");
    std::string h;
    f >> h;
    return h;
}

TEST(Q16Paper, CommandStreamHashIsTheRecordedOne) {
    sim::SilConfig c = sim::defaultConfig();
    c.noiseDbw.reset();
    c.numeric = fsmc::sim::Numeric::Q16;
    const std::string expected = recordedHash();
    ASSERT_EQ(expected.size(), 64u) << "tests/golden/q16_paper_nonoise.sha256 is missing";
    const sim::SilResult r = sim::runSilRecorded(c, {}, false);
    EXPECT_EQ(r.commandStreamSha256, expected);
    // The hash sees the stream: another seed of a noisy run, or float, gives another one.
    c.numeric = fsmc::sim::Numeric::Float;
    EXPECT_NE(sim::runSilRecorded(c, {}, false).commandStreamSha256, expected);
}

TEST(Q16Paper, CommandStreamOverCanFramesIsTheRecordedOne) {
    // The same scenario with every signal as a CAN frame (transport "can"): the stream the
    // processor-in-the-loop run of the Q16 image must reproduce bit for bit.
    std::ifstream f(std::string(FSMC_SOURCE_DIR) + "/tests/golden/q16_paper_nonoise_can.sha256");
    std::string expected;
    f >> expected;
    ASSERT_EQ(expected.size(), 64u);
    sim::SilConfig c = sim::defaultConfig();
    c.noiseDbw.reset();
    c.numeric = fsmc::sim::Numeric::Q16;
    c.transport = fsmc::sim::Transport::Can;
    EXPECT_EQ(sim::runSilRecorded(c, {}, false).commandStreamSha256, expected);
}

TEST(Q16Edges, ThirtyRadPerSecondSaturatesTheActuatorsAndTheLoopRecovers) {
    sim::SilConfig c = sim::defaultConfig();
    c.plant.initialRates = {30.0, -30.0, 30.0};
    c.numeric = fsmc::sim::Numeric::Q16;
    const sim::SilResult r = sim::runSil(c);
    EXPECT_EQ(r.loopStatus.arithmeticOverflows, 0u);  // the law itself stays inside Q16's range
    EXPECT_GT(r.loopStatus.saturatedFrames, 100u);  // the moments clamp at +-3.2767 N m
    EXPECT_EQ(std::abs(r.rows[0].applied(0)), 3.2767);
    for (const auto& row : r.rows) ASSERT_TRUE(row.euler.allFinite() && row.cmd.allFinite());
    const sim::RunMetrics m = sim::computeMetrics(r.rows);
    for (const auto& a : m.axes) {
        ASSERT_TRUE(a.settlingTime.has_value());
        EXPECT_LT(*a.settlingTime, 6.0);  // after tumbling through several turns (errors wrap)
    }
}

TEST(Q16Edges, PitchBeyondTheConstraintIsLimitedAndRecovers) {
    sim::SilConfig c = sim::defaultConfig();
    c.numeric = fsmc::sim::Numeric::Q16;
    c.plant.initialAttitude = {0.0, 1.5, 0.0};  // 86 deg, beyond the 80 deg limit of the law
    const sim::SilResult r = sim::runSil(c);
    EXPECT_GT(r.loopStatus.pitchLimitedTicks, 0u);
    EXPECT_EQ(r.loopStatus.arithmeticOverflows, 0u);
    const sim::RunMetrics m = sim::computeMetrics(r.rows);
    for (const auto& a : m.axes) {
        ASSERT_TRUE(a.settlingTime.has_value());
        EXPECT_LT(*a.settlingTime, 8.0);
    }
}

TEST(Q16Edges, HugeSdotSaturatesWithItsSignAndTheBoundIsExact) {
    // A 200 rad/s jump in S within one tick: Sdot = 2e5 rad/s^2 does not fit Q16 (max 32768): it
    // clamps, keeps its sign, raises the flag, and the fuzzy bound (which clamps to the universe
    // anyway) is the double law's.
    control::FuzzySmc<Q16> q(params<Q16>(), control::FuzzyBound<Q16>(fuzzy<Q16>()));
    control::FuzzySmc<double> d(params<double>(), control::FuzzyBound<double>(fuzzy<double>()));
    q.setTarget(V3q(Q16(0.3), Q16(0.7), Q16(1.2)));
    d.setTarget(V3(0.3, 0.7, 1.2));
    (void)q.update(V3q::Zero(), V3q::Zero());
    (void)d.update(V3::Zero(), V3::Zero());
    fixed::clearOverflow();
    const V3 euler(0.1, 0.2, 0.3), omega(200.0, -200.0, 200.0);
    const auto& oq = q.update(toQ(euler), toQ(omega));
    const auto& od = d.update(euler, omega);
    EXPECT_TRUE(fixed::overflowed());
    for (int i = 0; i < 3; ++i) {
        EXPECT_GT(std::abs(od.sdot(i)), 5000.0);
        EXPECT_EQ(oq.sdot(i) > Q16(0), od.sdot(i) > 0) << i;
        EXPECT_NEAR(static_cast<double>(oq.eta(i)), od.eta(i), 1e-3) << i;
        EXPECT_NEAR(static_cast<double>(oq.s(i)), od.s(i), 1e-2) << i;
    }
}

TEST(Q16Edges, TheLoopReportsSaturatedTicks) {
    // Beyond the envelope (omega = 200 rad/s at 79 deg pitch) the law's intermediate terms clamp:
    // every such tick is counted in the loop status, never silently wrapped.
    sim::SilConfig c = sim::defaultConfig();
    c.numeric = fsmc::sim::Numeric::Q16;
    c.duration = 0.05;
    c.plant.initialAttitude = {0.0, 1.38, 0.0};
    c.plant.initialRates = {200.0, 200.0, -200.0};
    const sim::SilResult r = sim::runSil(c);
    EXPECT_GT(r.loopStatus.arithmeticOverflows, 0u);
    for (const auto& row : r.rows) ASSERT_TRUE(row.cmd.allFinite());
}

}  // namespace
