// The motor mixer (firmware/include/fsmc/control/mixer.hpp): the allocation matrix against a hand
// derivation, the exact inverse when nothing saturates, the desaturation priorities, the thrust
// curve, the ESC command range, and Q16 against float against double.
#include "fsmc/control/mixer.hpp"
#include "fsmc/math/q16.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <vector>
#include <limits>
#include <array>
#include <cmath>
#include <cstdio>
#include <random>

namespace {

using namespace fsmc::control;
using fsmc::Q16;
using V3d = Eigen::Vector3d;

template <class T>
fsmc::math::Vec3<T> vec(double x, double y, double z) {
    return fsmc::math::Vec3<T>(static_cast<T>(x), static_cast<T>(y), static_cast<T>(z));
}

template <class T>
std::array<double, 4> thrustsOf(const MixerOutput<T>& o) {
    std::array<double, 4> f{};
    for (std::size_t i = 0; i < 4; ++i) f[i] = static_cast<double>(o.thrust[i]);
    return f;
}

/// (Mx, My, Mz, F) = B f, in double with the exact B.
Eigen::Vector4d produced(const MixerConfig& c, const std::array<double, 4>& f) {
    return allocationMatrix(c) * Eigen::Vector4d(f[0], f[1], f[2], f[3]);
}

// Hand derivation, quad X, the defaults: arm l = 0.25 m, a = l / sqrt(2) = 0.1767767 m,
// k_yaw = c_Q / c_T = 1.6e-7 / 1.0e-5 = 0.016 m. FRD body axes; a motor at (x, y) pushing f up
// (along -z) gives r x F = (x, y, 0) x (0, 0, -f) = (-y f, x f, 0); a CCW propeller adds +k f yaw.
// ArduPilot / PX4 order: 1 front-right (+a, +a) CCW, 2 rear-left (-a, -a) CCW, 3 front-left
// (+a, -a) CW, 4 rear-right (-a, +a) CW:
//
//        motor:   1        2        3        4
//   Mx = -y     -a       +a       +a       -a       = -0.1767767  0.1767767  0.1767767 -0.1767767
//   My = +x     +a       -a       +a       -a       =  0.1767767 -0.1767767  0.1767767 -0.1767767
//   Mz = k s    +k       +k       -k       -k       =  0.016      0.016     -0.016     -0.016
//   F           1        1        1        1
//
// The rows are orthogonal: B B^T = diag(4a^2, 4a^2, 4k^2, 4) = diag(0.125, 0.125, 0.001024, 4), so
// B^-1 = B^T diag(8, 8, 976.5625, 0.25): column Mx = (-1, 1, 1, -1) a * 8 = +-1.4142136 (= 1/(4a)),
// column My = (1, -1, 1, -1) * 1.4142136, column Mz = (1, 1, -1, -1) * 0.016 * 976.5625 = +-15.625
// (= 1/(4k)), column F = 0.25 each.
TEST(Allocation, QuadXMatchesTheHandDerivation) {
    const MixerConfig c{};
    const double a = 0.17677669529663687, k = 0.016;
    Eigen::Matrix4d want;
    want << -a, a, a, -a,  //
        a, -a, a, -a,      //
        k, k, -k, -k,      //
        1, 1, 1, 1;
    EXPECT_TRUE(allocationMatrix(c).isApprox(want, 1e-15)) << allocationMatrix(c);
    Eigen::Matrix4d inv;
    const double r = 1.4142135623730951, y = 15.625;
    inv << -r, r, y, 0.25,  //
        r, -r, y, 0.25,     //
        r, r, -y, 0.25,     //
        -r, -r, -y, 0.25;
    EXPECT_TRUE(allocationInverse(c).isApprox(inv, 1e-12)) << allocationInverse(c);
    EXPECT_TRUE((allocationMatrix(c) * allocationInverse(c)).isApprox(Eigen::Matrix4d::Identity(), 1e-14));
}

// Quad +, l = 0.25 m: 1 right (0, +l) CCW, 2 left (0, -l) CCW, 3 front (+l, 0) CW, 4 rear (-l, 0) CW:
//
//        motor:   1        2        3        4
//   Mx = -y     -0.25    +0.25     0        0
//   My = +x      0        0       +0.25    -0.25
//   Mz = k s    +0.016   +0.016   -0.016   -0.016
//   F            1        1        1        1
//
// B B^T = diag(2 l^2, 2 l^2, 4 k^2, 4) = diag(0.125, 0.125, 0.001024, 4): B^-1 columns
// Mx (-0.25, 0.25, 0, 0) * 8 = (-2, 2, 0, 0), My (0, 0, 2, -2), Mz +-15.625, F 0.25.
TEST(Allocation, QuadPlusMatchesTheHandDerivation) {
    MixerConfig c{};
    c.geometry = MixerGeometry::QuadPlus;
    Eigen::Matrix4d want;
    want << -0.25, 0.25, 0, 0,      //
        0, 0, 0.25, -0.25,          //
        0.016, 0.016, -0.016, -0.016,  //
        1, 1, 1, 1;
    EXPECT_TRUE(allocationMatrix(c).isApprox(want, 1e-15)) << allocationMatrix(c);
    Eigen::Matrix4d inv;
    inv << -2, 0, 15.625, 0.25,  //
        2, 0, 15.625, 0.25,      //
        0, 2, -15.625, 0.25,     //
        0, -2, -15.625, 0.25;
    EXPECT_TRUE(allocationInverse(c).isApprox(inv, 1e-12)) << allocationInverse(c);
}

TEST(Allocation, MotorOrdersAreTheDocumentedPermutations) {
    MixerConfig ap{}, px4{}, bf{};
    px4.order = MotorOrder::Px4;
    bf.order = MotorOrder::Betaflight;
    EXPECT_EQ(allocationMatrix(ap), allocationMatrix(px4));  // ArduPilot and PX4 agree on quad X
    // Betaflight: 1 rear-right CW, 2 front-right CCW, 3 rear-left CCW, 4 front-left CW, i.e. the
    // ArduPilot motors 4, 1, 2, 3.
    const Eigen::Matrix4d a = allocationMatrix(ap), b = allocationMatrix(bf);
    const int from[4] = {3, 0, 1, 2};
    for (int i = 0; i < 4; ++i) EXPECT_EQ(b.col(i), a.col(from[i])) << "Betaflight motor " << i + 1;
    ap.geometry = px4.geometry = MixerGeometry::QuadPlus;
    EXPECT_EQ(allocationMatrix(ap), allocationMatrix(px4));
    // Spin: diagonal pairs turn the same way, the yaw row sums to zero.
    EXPECT_NEAR(allocationMatrix(MixerConfig{}).row(2).sum(), 0.0, 1e-18);
}

TEST(Allocation, SignsArePhysical) {
    // A positive roll moment (right wing down) raises the left motors; a positive pitch moment
    // (nose up) raises the front motors; a positive yaw moment (nose right) raises the CCW motors.
    Mixer<double> m = makeMixer<double>(MixerConfig{});
    const auto& r = m.mix(V3d(0.1, 0, 0));
    EXPECT_GT(r.thrust[1], r.thrust[0]);  // rear-left above front-right
    EXPECT_GT(r.thrust[2], r.thrust[3]);  // front-left above rear-right
    const auto& p = m.mix(V3d(0, 0.1, 0));
    EXPECT_GT(p.thrust[0], p.thrust[1]);  // front-right above rear-left
    EXPECT_GT(p.thrust[2], p.thrust[3]);  // front-left above rear-right
    const auto& y = m.mix(V3d(0, 0, 0.05));
    EXPECT_GT(y.thrust[0], y.thrust[2]);  // CCW above CW
    EXPECT_GT(y.thrust[1], y.thrust[3]);
}

TEST(Config, DefaultsAreConsistentAndChecked) {
    const MixerConfig c{};
    EXPECT_EQ(checkMixerConfig(c), MixerCheck::Ok);
    EXPECT_DOUBLE_EQ(yawArm(c), 0.016);
    const double hoverFraction = hoverThrust(c) / 4.0 / c.maxThrust;
    EXPECT_GT(hoverFraction, 0.40);
    EXPECT_LT(hoverFraction, 0.50);
    MixerConfig bad = c;
    bad.armLength = 0;
    EXPECT_EQ(checkMixerConfig(bad), MixerCheck::ArmLength);
    bad = c;
    bad.torqueCoefficient = -1e-7;
    EXPECT_EQ(checkMixerConfig(bad), MixerCheck::Coefficients);
    bad = c;
    bad.maxThrust = 2.0;  // 4 * 2 N < 9.8 N
    EXPECT_EQ(checkMixerConfig(bad), MixerCheck::HoverAboveMax);
    bad = c;
    bad.thrustExpo = 1.5;
    EXPECT_EQ(checkMixerConfig(bad), MixerCheck::Expo);
    bad = c;
    bad.order = MotorOrder::Betaflight;
    EXPECT_EQ(checkMixerConfig(bad), MixerCheck::Ok);
    bad.geometry = MixerGeometry::QuadPlus;
    EXPECT_EQ(checkMixerConfig(bad), MixerCheck::OrderNotForFrame);
}

/// Moments well inside the authority at hover: |Mx|, |My| <= 0.4 N m, |Mz| <= 0.05 N m, each at
/// least 0.05 (resp. 0.01) N m so that a relative error means something.
std::vector<V3d> unsaturatedMoments() {
    std::mt19937 rng(12345);
    std::uniform_real_distribution<double> rp(0.05, 0.4), yw(0.01, 0.05);
    std::bernoulli_distribution sign(0.5);
    std::vector<V3d> v;
    for (int n = 0; n < 500; ++n) {
        V3d m(rp(rng), rp(rng), yw(rng));
        for (int i = 0; i < 3; ++i) m(i) *= sign(rng) ? 1.0 : -1.0;
        v.push_back(m);
    }
    return v;
}

TEST(Mixer, FloatIsTheExactInverseWhenNothingSaturates) {
    for (MixerGeometry g : {MixerGeometry::QuadX, MixerGeometry::QuadPlus}) {
        MixerConfig c{};
        c.geometry = g;
        Mixer<float> m = makeMixer<float>(c);
        for (const V3d& want : unsaturatedMoments()) {
            const auto& o = m.mix(vec<float>(want(0), want(1), want(2)));
            EXPECT_FALSE(o.rollPitchScaled || o.yawLimited || o.thrustShifted || o.invalidInput);
            const Eigen::Vector4d got = produced(c, thrustsOf(o));
            for (int i = 0; i < 3; ++i) EXPECT_NEAR(got(i), want(i), 1e-5 * std::abs(want(i))) << i << " " << want.transpose();
            EXPECT_NEAR(got(3), hoverThrust(c), 1e-5 * hoverThrust(c));
            // The moments the mixer reports are those the thrusts produce.
            for (int i = 0; i < 3; ++i) EXPECT_NEAR(static_cast<double>(o.moment(i)), got(i), 1e-6);
        }
    }
}

TEST(Mixer, Q16IsTheInverseWithinItsQuantisation) {
    const MixerConfig c{};
    Mixer<Q16> q = makeMixer<Q16>(c);
    Mixer<double> d = makeMixer<double>(c);
    fsmc::fixed::clearOverflow();
    double worstF = 0, worstM = 0;
    for (const V3d& want : unsaturatedMoments()) {
        const auto& o = q.mix(vec<Q16>(want(0), want(1), want(2)));
        const auto& r = d.mix(vec<double>(static_cast<double>(Q16(want(0))), static_cast<double>(Q16(want(1))),
                                          static_cast<double>(Q16(want(2)))));
        EXPECT_FALSE(o.rollPitchScaled || o.yawLimited || o.thrustShifted);
        for (std::size_t i = 0; i < 4; ++i) worstF = std::max(worstF, std::abs(static_cast<double>(o.thrust[i]) - r.thrust[i]));
        const Eigen::Vector4d got = produced(c, thrustsOf(o));
        for (int i = 0; i < 3; ++i) worstM = std::max(worstM, std::abs(got(i) - want(i)));
        for (std::size_t i = 0; i < 4; ++i) EXPECT_LE(std::abs(o.command[i] - r.command[i]), 2);
    }
    // The documented bounds (mixer.hpp): 1e-4 N per motor, 1e-4 N m per moment.
    EXPECT_LT(worstF, 1e-4);
    EXPECT_LT(worstM, 1e-4);
    EXPECT_FALSE(fsmc::fixed::overflowed());
    RecordProperty("worst_thrust_error_N", std::to_string(worstF));
    RecordProperty("worst_moment_error_Nm", std::to_string(worstM));
}

// mix() writes its output in place (no zeroed local copied at the end): a mixer reused for many
// mixes must give, field by field, what a fresh mixer gives for each one (every flag reset,
// nothing left of the mix before), saturating, desaturating and non-finite inputs among them.
template <class T>
void expectReusedIsFresh(const std::vector<std::array<double, 4>>& inputs) {
    const MixerConfig c{};
    Mixer<T> reused = makeMixer<T>(c);
    for (const auto& in : inputs) {
        Mixer<T> fresh = makeMixer<T>(c);
        const auto mv = vec<T>(in[0], in[1], in[2]);
        const T coll = static_cast<T>(in[3]);
        const auto& a = reused.mix(mv, coll);
        const auto& b = fresh.mix(mv, coll);
        for (std::size_t i = 0; i < 4; ++i) {
            ASSERT_EQ(a.thrust[i], b.thrust[i]);
            ASSERT_EQ(a.command[i], b.command[i]);
        }
        for (int i = 0; i < 3; ++i) ASSERT_EQ(a.moment(i), b.moment(i));
        ASSERT_EQ(a.collective, b.collective);
        ASSERT_EQ(a.rollPitchScale, b.rollPitchScale);
        ASSERT_EQ(a.yawScale, b.yawScale);
        ASSERT_EQ(a.rollPitchScaled, b.rollPitchScaled);
        ASSERT_EQ(a.yawLimited, b.yawLimited);
        ASSERT_EQ(a.thrustShifted, b.thrustShifted);
        ASSERT_EQ(a.invalidInput, b.invalidInput);
    }
    // Its own last moment as the next input (the output aliased): as a fresh mixer given a copy.
    const auto& prev = reused.lastOutput();
    const auto copy = prev.moment;
    Mixer<T> fresh = makeMixer<T>(c);
    const auto& b = fresh.mix(copy);
    const auto& a = reused.mix(reused.lastOutput().moment);
    for (std::size_t i = 0; i < 4; ++i) ASSERT_EQ(a.thrust[i], b.thrust[i]);
}

TEST(Mixer, AReusedMixerGivesWhatAFreshOneGives) {
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> roll(-3.0, 3.0), yaw(-0.4, 0.4), coll(-2.0, 25.0);
    std::vector<std::array<double, 4>> inputs;
    for (int k = 0; k < 3000; ++k) inputs.push_back({roll(rng), roll(rng), yaw(rng), coll(rng)});
    inputs.push_back({5.0, -5.0, 1.0, 30.0});  // everything saturates
    inputs.push_back({0.0, 0.0, 0.0, 9.81 * 0.5});
    expectReusedIsFresh<Q16>(inputs);
    const double nan = std::numeric_limits<double>::quiet_NaN();
    inputs.push_back({nan, 0.1, 0.0, 10.0});
    inputs.push_back({0.1, 0.1, 0.01, nan});
    inputs.push_back({0.1, 0.1, 0.01, 10.0});  // after an invalid input: the flag reset
    expectReusedIsFresh<float>(inputs);
}

TEST(Mixer, BigYawWithRollKeepsTheRollAndLimitsTheYaw) {
    const MixerConfig c{};
    Mixer<float> m = makeMixer<float>(c);
    // Yaw authority at hover is 4 k min(m g / 4, f_max - m g / 4) = 0.157 N m (0.176 moving the
    // collective): 0.5 N m does not fit, least of all beside 0.8 N m roll.
    const auto& o = m.mix(vec<float>(0.8, 0.0, 0.5));
    EXPECT_FALSE(o.rollPitchScaled);
    EXPECT_TRUE(o.yawLimited);
    EXPECT_NEAR(o.moment(0), 0.8, 1e-5 * 0.8);
    EXPECT_NEAR(o.moment(1), 0.0, 1e-6);
    EXPECT_GT(o.moment(2), 0.0);
    EXPECT_LT(o.moment(2), 0.5);
    EXPECT_NEAR(o.moment(2), 0.5 * o.yawScale, 1e-6);
    // Yaw is as large as fits: a motor at each end of its range.
    const auto [lo, hi] = std::minmax_element(o.thrust.begin(), o.thrust.end());
    EXPECT_NEAR(*lo, 0.0f, 1e-5);
    EXPECT_NEAR(*hi, 5.5f, 1e-5);
    for (float f : o.thrust) {
        EXPECT_GE(f, 0.0f);
        EXPECT_LE(f, 5.5f);
    }
    // The same in Q16 and double.
    Mixer<double> d = makeMixer<double>(c);
    const auto& r = d.mix(V3d(0.8, 0.0, 0.5));
    EXPECT_TRUE(r.yawLimited);
    EXPECT_NEAR(o.moment(2), r.moment(2), 1e-5);
    Mixer<Q16> q = makeMixer<Q16>(c);
    const auto& s = q.mix(vec<Q16>(0.8, 0.0, 0.5));
    EXPECT_TRUE(s.yawLimited);
    EXPECT_FALSE(s.rollPitchScaled);
    EXPECT_NEAR(static_cast<double>(s.moment(0)), 0.8, 1e-4);
    EXPECT_NEAR(static_cast<double>(s.moment(2)), r.moment(2), 1e-4);
}

TEST(Mixer, RollBeyondAuthorityIsScaledAndFlagged) {
    const MixerConfig c{};
    Mixer<float> m = makeMixer<float>(c);
    // Quad X roll authority: rp = +-Mx / (4a), spread Mx / (2a) <= f_max  ->  |Mx| <= 2 a f_max = 1.9445 N m
    // (the collective moves to the middle). Pure roll of 3 N m: scaled to 1.9445, and the two
    // motors at f_max (2 CCW, 3 CW) and the two at 0 (1 CCW, 4 CW) leave no room for any yaw.
    const auto& p = m.mix(vec<float>(3.0, 0.0, 0.1));
    EXPECT_TRUE(p.rollPitchScaled);
    EXPECT_TRUE(p.yawLimited);
    EXPECT_TRUE(p.thrustShifted);
    EXPECT_NEAR(p.moment(0), 2 * 0.17677669529663687 * 5.5, 1e-5);
    EXPECT_NEAR(p.moment(2), 0.0f, 1e-6);
    EXPECT_EQ(p.yawScale, 0.0f);
    // 3 N m roll and 1.5 N m pitch keep their 2:1 ratio. rp = (-0.917, 0.917, 2.75, -2.75) N after
    // the scale 5.5 / 12.73 = 0.4321; yaw still fits partly: the pair (2 CCW, 4 CW) allows
    // g = (5.5 - 3.667) / 3.125 = 0.587 of the 0.1 N m.
    const auto& o = m.mix(vec<float>(3.0, 1.5, 0.1));
    EXPECT_TRUE(o.rollPitchScaled);
    EXPECT_TRUE(o.yawLimited);
    EXPECT_TRUE(o.thrustShifted);
    EXPECT_NEAR(o.moment(0) / o.moment(1), 2.0f, 1e-5);
    EXPECT_NEAR(o.moment(0), 3.0f * o.rollPitchScale, 1e-5);
    // Spread (|Mx| + |My|) / (4a) * 2 = 4.5 / (2a) = 12.73 N -> scale f_max / 12.73 = 0.4321.
    EXPECT_NEAR(o.rollPitchScale, 5.5 / (4.5 / (2 * 0.17677669529663687)), 1e-6);
    EXPECT_NEAR(o.yawScale, (5.5 - 2 * 5.5 / 3) / 3.125, 1e-5);
    EXPECT_NEAR(o.moment(2), 0.1f * o.yawScale, 1e-6);
    // Pure roll just inside the authority is not scaled.
    const auto& edge = m.mix(vec<float>(1.9, 0.0, 0.0));
    EXPECT_FALSE(edge.rollPitchScaled);
    EXPECT_NEAR(edge.moment(0), 1.9f, 1e-5);
}

TEST(Mixer, CollectiveMovesToMakeRoomButOnlyWhenNeeded) {
    const MixerConfig c{};
    Mixer<float> m = makeMixer<float>(c);
    const auto& full = m.mix(vec<float>(0.5, 0.0, 0.0), 21.0f);  // 5.25 N per motor: no room for roll
    EXPECT_TRUE(full.thrustShifted);
    EXPECT_FALSE(full.rollPitchScaled);
    EXPECT_NEAR(full.moment(0), 0.5f, 1e-5);
    EXPECT_LT(full.collective, 21.0f);
    const auto& idle = m.mix(vec<float>(0.0, -0.3, 0.0), 0.0f);  // no collective: pitch lifts it
    EXPECT_TRUE(idle.thrustShifted);
    EXPECT_NEAR(idle.moment(1), -0.3f, 1e-5);
    const auto& hover = m.mix(vec<float>(0.2, 0.1, 0.02));
    EXPECT_FALSE(hover.thrustShifted);
    EXPECT_NEAR(hover.collective, hoverThrust(c), 1e-5 * hoverThrust(c));
}

TEST(ThrustCurve, InverseRoundTrip) {
    for (double e : {0.0, 0.2, 0.65, 1.0}) {
        for (double t = 0.0; t <= 1.0; t += 0.001) {
            const double cmd = normalisedCommand(t, e);
            EXPECT_NEAR(normalisedThrust(cmd, e), t, 1e-12) << e << " " << t;
        }
    }
    // The mixer's own inverse (in T) against the double one.
    MixerConfig c{};
    Mixer<float> f = makeMixer<float>(c);
    Mixer<Q16> q = makeMixer<Q16>(c);
    for (double t = 0.0; t <= 1.0; t += 0.01) {
        const double want = normalisedCommand(t, c.thrustExpo);
        EXPECT_NEAR(f.normalisedCommand(static_cast<float>(t * c.maxThrust)), want, 1e-6);
        EXPECT_NEAR(static_cast<double>(q.normalisedCommand(Q16(t * c.maxThrust))), want, 1e-4);
    }
    // ArduPilot's curve with e = 0.65: hover (44.58 % thrust) needs 60.16 % command:
    // c = 2 t / (0.35 + sqrt(0.35^2 + 2.6 t)), t = 9.80665 / 22 = 0.445757.
    EXPECT_NEAR(normalisedCommand(hoverThrust(c) / 4 / c.maxThrust, 0.65), 0.601553, 1e-6);
}

TEST(RawCommand, EndpointsAndRange) {
    const MixerConfig c{};
    Mixer<float> f = makeMixer<float>(c);
    Mixer<Q16> q = makeMixer<Q16>(c);
    EXPECT_EQ(f.rawCommand(0.0f), 0);
    EXPECT_EQ(f.rawCommand(5.5f), 8191);
    EXPECT_EQ(f.rawCommand(100.0f), 8191);
    EXPECT_EQ(f.rawCommand(-1.0f), 0);
    EXPECT_EQ(q.rawCommand(Q16(0)), 0);
    EXPECT_EQ(q.rawCommand(Q16(5.5)), 8191);
    EXPECT_EQ(q.rawCommand(Q16(-3)), 0);
    EXPECT_EQ(q.rawCommand(Q16(30000)), 8191);
    const auto hover = static_cast<int>(std::lround(8191 * normalisedCommand(hoverThrust(c) / 4 / 5.5, 0.65)));
    EXPECT_EQ(f.rawCommand(static_cast<float>(hoverThrust(c) / 4)), hover);
    EXPECT_LE(std::abs(q.rawCommand(Q16(hoverThrust(c) / 4)) - hover), 1);
    // Saturated mixes command the ends exactly.
    const auto& o = f.mix(vec<float>(3.0, 0.0, 0.0));
    EXPECT_EQ(*std::min_element(o.command.begin(), o.command.end()), 0);
    EXPECT_EQ(*std::max_element(o.command.begin(), o.command.end()), 8191);
}

TEST(Mixer, Q16AgreesWithFloatAcrossTheCommandRange) {
    for (MixerGeometry g : {MixerGeometry::QuadX, MixerGeometry::QuadPlus}) {
        MixerConfig c{};
        c.geometry = g;
        Mixer<float> f = makeMixer<float>(c);
        Mixer<Q16> q = makeMixer<Q16>(c);
        std::mt19937 rng(777);
        std::uniform_real_distribution<double> mom(-3.2, 3.2), col(-5.0, 30.0);
        fsmc::fixed::clearOverflow();
        double worst = 0;
        for (int n = 0; n < 2000; ++n) {
            const V3d m(mom(rng), mom(rng), mom(rng) * 0.2);
            const double F = col(rng);
            const auto& a = f.mix(vec<float>(m(0), m(1), m(2)), static_cast<float>(F));
            const auto& b = q.mix(vec<Q16>(m(0), m(1), m(2)), Q16(F));
            for (std::size_t i = 0; i < 4; ++i) {
                worst = std::max(worst, std::abs(static_cast<double>(b.thrust[i]) - a.thrust[i]));
                EXPECT_NEAR(static_cast<double>(b.thrust[i]), a.thrust[i], 5e-4) << n;
                EXPECT_LE(std::abs(a.command[i] - b.command[i]), 3) << n;
            }
            for (int i = 0; i < 3; ++i) EXPECT_NEAR(static_cast<double>(b.moment(i)), a.moment(i), 5e-4) << n;
            // Flags agree unless the float mix sits at a boundary.
            if (std::abs(a.rollPitchScale - 1.0f) > 1e-3f) {
                EXPECT_EQ(a.rollPitchScaled, b.rollPitchScaled) << n;
            }
            if (std::abs(a.yawScale - 1.0f) > 1e-3f) {
                EXPECT_EQ(a.yawLimited, b.yawLimited) << n;
            }
        }
        EXPECT_FALSE(fsmc::fixed::overflowed()) << "a Q16 mix saturated an intermediate";
        RecordProperty(g == MixerGeometry::QuadX ? "worst_x_N" : "worst_plus_N", std::to_string(worst));
        std::printf("Q16 vs float, saturating mixes included: worst thrust difference %.3g N\n", worst);
    }
}

TEST(Mixer, NonFiniteInputCountsAsZero) {
    Mixer<float> m = makeMixer<float>(MixerConfig{});
    const auto& o = m.mix(vec<float>(std::nan(""), 0.1, 0.0));
    EXPECT_TRUE(o.invalidInput);
    EXPECT_NEAR(o.moment(0), 0.0f, 1e-6);
    EXPECT_NEAR(o.moment(1), 0.1f, 1e-6);
    const auto& p = m.mix(vec<float>(0, 0, 0), std::numeric_limits<float>::infinity());
    EXPECT_TRUE(p.invalidInput);
    for (auto cmd : p.command) EXPECT_EQ(cmd, 0);
    EXPECT_FALSE(m.mix(vec<float>(0, 0, 0)).invalidInput);
}

// The constant-expression inverse (the airframe's authority and PX4's torque unit use it) rests on
// B's rows being orthogonal: true for both geometries, every motor order and any arm or yaw arm;
// then it is Eigen's inverse.
TEST(Mixer, TheConstantExpressionInverseIsEigens) {
    int checked = 0;
    for (const auto geometry : {MixerGeometry::QuadX, MixerGeometry::QuadPlus}) {
        for (const auto order : {MotorOrder::Ardupilot, MotorOrder::Px4, MotorOrder::Betaflight}) {
            MixerConfig c;
            c.geometry = geometry;
            c.order = order;
            c.torqueCoefficient = 3.7e-7;
            c.armLength = 0.31;
            if (checkMixerConfig(c) != MixerCheck::Ok) continue;
            const Eigen::Matrix4d b = allocationMatrix(c);
            const Eigen::Matrix4d bbt = b * b.transpose();
            EXPECT_TRUE(bbt.isApprox(Eigen::Matrix4d(bbt.diagonal().asDiagonal()), 1e-15)) << bbt;
            const Matrix4 inv = allocationInverseRows(c);
            const Eigen::Matrix4d ref = allocationInverse(c);
            for (Eigen::Index i = 0; i < 4; ++i) {
                for (Eigen::Index j = 0; j < 4; ++j) {
                    EXPECT_NEAR(inv[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)], ref(i, j), 1e-12);
                }
            }
            ++checked;
        }
    }
    EXPECT_EQ(checked, 5);  // Betaflight has no quad +
}

}  // namespace
