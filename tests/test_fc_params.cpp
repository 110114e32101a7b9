// The flight controller's parameter table (fc_params.hpp), the quaternion conversion of the
// DroneCAN attitude input, and live retuning of the law.
#include "fsmc/control/controller_config.hpp"
#include "fsmc/math/q16.hpp"
#include "fsmc/math/quaternion.hpp"
#include "fsmc/node/fc_params.hpp"
#include "fsmc/sim/sil_config.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <utility>
#include <cstring>
#include <set>
#include <stdexcept>
#include <string>

namespace {

using namespace fsmc;
using node::kParams;

TEST(FcParams, NamesAreUniqueAndFitGetSet) {
    std::set<std::string_view> names;
    for (const node::ParamInfo& p : kParams) {
        EXPECT_TRUE(names.insert(p.name).second) << p.name;
        EXPECT_LE(p.name.size(), 92u) << p.name;  // GetSet's name field
        // fsmc's own, or the specification's standard ones (uavcan.dtid-X: a data type ID).
        EXPECT_TRUE(p.name.substr(0, 5) == "fsmc." || p.name.substr(0, 12) == "uavcan.dtid-") << p.name;
    }
    EXPECT_FALSE(node::findParam("fsmc.lambda"));
}

// The bus table is the schema, entry by entry and element by element: its indices are the
// entries' places (docs/dronecan.md's index column), each parameter has its entry's type and
// range, and a node flying another law serves the table up to the PID's (the last group).
TEST(FcParams, TheBusTableIsTheSchemaInOrder) {
    std::size_t index = 0;
    for (std::size_t s = 0; s < node::kParamSchema.size(); ++s) {
        const node::ParamSpec& spec = node::kParamSchema[s];
        ASSERT_GE(spec.count(), 1u) << spec.key;
        EXPECT_EQ(node::findParamSpec(spec.key), s) << spec.key;
        for (std::size_t e = 0; e < spec.count(); ++e, ++index) {
            ASSERT_LT(index, kParams.size());
            EXPECT_EQ(kParams[index].name, spec.names[e]);
            EXPECT_EQ(kParams[index].type, spec.type()) << spec.names[e];
            EXPECT_EQ(kParams[index].range.lo, spec.range.lo) << spec.names[e];
            EXPECT_EQ(kParams[index].range.hi, spec.range.hi) << spec.names[e];
            EXPECT_EQ(node::findParam(spec.names[e]), index);
            const node::ParamSlot at = node::paramSlot(index);
            EXPECT_EQ(at.spec, s);
            EXPECT_EQ(at.element, e);
            EXPECT_EQ(index >= node::kPidParamsFirst, spec.laws == node::ParamLaws::Pid) << spec.names[e];
        }
    }
    EXPECT_EQ(index, kParams.size());
    EXPECT_EQ(node::kParamCount, kParams.size());
    EXPECT_EQ(node::kServedParams<control::ControllerKind::Fsmc>.size(), node::kPidParamsFirst);
    EXPECT_FALSE(node::findParamSpec("fuzzy"));
}

TEST(FcParams, EachEntryReadsAndWritesItsOwnMember) {
    const node::FcConfig base{};
    for (std::size_t i = 0; i < kParams.size(); ++i) {
        node::FcConfig c = base;
        const double v = kParams[i].get(c) + 1.0;
        kParams[i].set(c, v);
        EXPECT_EQ(kParams[i].get(c), v) << kParams[i].name;
        for (std::size_t j = 0; j < kParams.size(); ++j) {
            if (j == i) continue;
            EXPECT_EQ(kParams[j].get(c), kParams[j].get(base)) << kParams[i].name << " moved " << kParams[j].name;
        }
    }
    EXPECT_EQ(kParams[0].get(base), 5.0);  // the paper's lambda
    EXPECT_EQ(kParams[*node::findParam("fsmc.centre_nh")].get(base), -6.0);
    EXPECT_TRUE(node::paramsInRange(base));
}

// Each entry sets exactly the accessor its kind names (the compile-time code reads only the kind).
TEST(FcParams, EachEntrysKindIsItsAccessor) {
    using K = node::ParamAccess::Kind;
    for (const node::ParamSpec& s : node::kParamSchema) {
        const node::ParamAccess& a = s.at;
        EXPECT_EQ(a.real != nullptr, a.kind == K::Real) << s.key;
        EXPECT_EQ(a.axes != nullptr, a.kind == K::Axes) << s.key;
        EXPECT_EQ(a.nine != nullptr, a.kind == K::Nine) << s.key;
        EXPECT_EQ(a.getInteger != nullptr, a.kind == K::Integer) << s.key;
        EXPECT_EQ(a.setInteger != nullptr, a.kind == K::Integer) << s.key;
    }
}

// The board refuses what config.json refuses: for every parameter, a value at or just past the
// edge of its range passes or fails sim::validate exactly as ParamRange::contains says.
TEST(FcParams, RangesAreTheConfigFileRanges) {
    int probes = 0;
    for (const node::ParamInfo& p : kParams) {
        const auto& r = p.range;
        for (double v : {r.lo, r.hi, r.lo - 0.5, r.hi + 0.5, r.lo + 0.25, r.hi - 0.25, 1e300, -1e300}) {
            if (!std::isfinite(v)) continue;
            sim::SilConfig c = sim::defaultConfig();
            p.set(c.fc, v);
            if (p.get(c.fc) != v) continue;  // an integer member cannot hold it
            bool accepted = true;
            try {
                sim::validate(c);
            } catch (const std::invalid_argument&) {
                accepted = false;
            }
            if (!r.contains(v)) {
                EXPECT_FALSE(accepted) << p.name << " = " << v;
            } else if (!accepted) {
                // In its own range, refused by a rule across keys: only the mixer's have such.
                EXPECT_NE(control::checkMixerConfig(c.fc.mixer), control::MixerCheck::Ok) << p.name << " = " << v;
            }
            ++probes;
        }
    }
    EXPECT_GE(probes, 120);
}

TEST(FcParams, RangeEdges) {
    EXPECT_FALSE(node::range::kLambda.contains(0.0));
    EXPECT_TRUE(node::range::kLambda.contains(1e-9));
    EXPECT_FALSE(node::range::kLambda.contains(std::nan("")));
    EXPECT_FALSE(node::range::kAny.contains(INFINITY));
    EXPECT_TRUE(node::range::kSensorTimeoutTicks.contains(1000.0));
    EXPECT_FALSE(node::range::kSensorTimeoutTicks.contains(2.5));
    EXPECT_FALSE(node::range::kMomentLimit.contains(0.0));
    EXPECT_TRUE(node::range::kMomentLimit.contains(3.2767));
}

math::EulerAngles<double> euler(double phi, double theta, double psi) { return {phi, theta, psi}; }

TEST(Quaternion, RoundTripsAcrossTheEnvelope) {
    int n = 0;
    for (double phi = -3.1; phi <= 3.1; phi += 0.31) {
        for (double theta = -1.39; theta <= 1.39; theta += 0.139) {
            for (double psi = -3.1; psi <= 3.1; psi += 0.62) {
                const auto e = math::eulerFromQuaternion(math::quaternionFromEuler(euler(phi, theta, psi)));
                ASSERT_TRUE(e);
                EXPECT_NEAR(e->phi, phi, 1e-9);
                EXPECT_NEAR(e->theta, theta, 1e-9);
                EXPECT_NEAR(e->psi, psi, 1e-9);
                ++n;
            }
        }
    }
    EXPECT_GT(n, 2000);
}

TEST(Quaternion, KnownValues) {
    // 90 deg yaw: (0, 0, sin 45, cos 45).
    const auto yaw = math::quaternionFromEuler(euler(0, 0, M_PI / 2));
    EXPECT_NEAR(yaw.z, std::sqrt(0.5), 1e-15);
    EXPECT_NEAR(yaw.w, std::sqrt(0.5), 1e-15);
    EXPECT_NEAR(yaw.x, 0.0, 1e-15);
    // dronecan.md's ahrs.Solution vector (0.1, 0.2, 0.3, 0.927), |q| = 0.99985: normalised first.
    // The expected angles come from the rotation matrix (phi = atan2(R32, R33), theta = -asin(R31),
    // psi = atan2(R21, R11)), computed separately.
    const auto e = math::eulerFromQuaternion<double>({0.1, 0.2, 0.3, 0.927});
    ASSERT_TRUE(e);
    EXPECT_NEAR(e->phi, 0.32736782002118, 1e-12);
    EXPECT_NEAR(e->theta, 0.31625416924351, 1e-12);
    EXPECT_NEAR(e->psi, 0.67863539169462, 1e-12);
    EXPECT_FALSE(math::eulerFromQuaternion<double>({0, 0, 0, 0}));
    EXPECT_FALSE(math::eulerFromQuaternion<float>({NAN, 0, 0, 1}));
    // A scaled quaternion is the same attitude.
    const auto s = math::eulerFromQuaternion<double>({0.2, 0.4, 0.6, 1.854});
    EXPECT_NEAR(s->psi, e->psi, 1e-12);
}

// At the pitch limit only psi - phi (theta = +90 deg) or psi + phi (-90 deg) is defined: the
// conversion gives theta = +-pi/2, phi = 0, and the defined combination in psi.
TEST(Quaternion, PitchLimit) {
    for (double sgn : {1.0, -1.0}) {
        for (double phi : {0.0, 0.3, -1.0}) {
            for (double psi : {0.0, 0.5, -2.0, 3.0}) {
                const auto e = math::eulerFromQuaternion(math::quaternionFromEuler(euler(phi, sgn * M_PI / 2, psi)));
                ASSERT_TRUE(e);
                EXPECT_DOUBLE_EQ(e->theta, sgn * M_PI / 2);
                EXPECT_EQ(e->phi, 0.0);
                double expect = sgn > 0 ? psi - phi : psi + phi;
                expect = std::remainder(expect, 2 * M_PI);
                EXPECT_NEAR(std::remainder(e->psi - expect, 2 * M_PI), 0.0, 1e-9) << phi << " " << psi;
                // The reported angles are the same attitude.
                const auto q1 = math::quaternionFromEuler(euler(phi, sgn * M_PI / 2, psi));
                const auto q2 = math::quaternionFromEuler(*e);
                const double dot = q1.x * q2.x + q1.y * q2.y + q1.z * q2.z + q1.w * q2.w;
                EXPECT_NEAR(std::abs(dot), 1.0, 1e-12);
            }
        }
    }
    // Just outside the lock band (0.11 deg short of 90) the full formulas still hold in double.
    const double theta = M_PI / 2 - 2e-3;
    const auto e = math::eulerFromQuaternion(math::quaternionFromEuler(euler(0.2, theta, 0.4)));
    EXPECT_NEAR(e->theta, theta, 1e-9);
    EXPECT_NEAR(e->phi, 0.2, 1e-5);
    // The law's own limit, 80 deg, in float (the board's precision): better than 1e-5 rad.
    const float t80 = 1.3962634f;
    const auto qd = math::quaternionFromEuler(euler(0.3, t80, -0.7));
    const auto ef = math::eulerFromQuaternion<float>({static_cast<float>(qd.x), static_cast<float>(qd.y),
                                                      static_cast<float>(qd.z), static_cast<float>(qd.w)});
    EXPECT_NEAR(ef->theta, t80, 2e-5);
    EXPECT_NEAR(ef->phi, 0.3, 2e-5);
    EXPECT_NEAR(ef->psi, -0.7, 2e-5);
}

// The integer conversion for the Q-format law (eulerFromQuaternionFixed): against the double
// conversion of the same float quaternion, 0.5 LSB + 1e-8 away from the lock band.
math::Quaternion<float> toFloat(const math::Quaternion<double>& q) {
    return {static_cast<float>(q.x), static_cast<float>(q.y), static_cast<float>(q.z), static_cast<float>(q.w)};
}
math::Quaternion<double> toDouble(const math::Quaternion<float>& q) { return {q.x, q.y, q.z, q.w}; }
double d(Q16 x) { return static_cast<double>(x); }

TEST(QuaternionFixed, MatchesDoubleWithinHalfAnLsb) {
    const double bound = 0.5 / 65536 + 1e-8;
    double worst = 0;
    int n = 0;
    for (double phi = -3.1; phi <= 3.1; phi += 0.31) {
        for (double theta = -1.5; theta <= 1.5; theta += 0.1) {
            for (double psi = -3.1; psi <= 3.1; psi += 0.62) {
                for (double scale : {1.0, 0.9985, 1e-3, 300.0}) {  // float16's |q| error, tiny, large
                    auto qd = math::quaternionFromEuler(euler(phi, theta, psi));
                    qd = {qd.x * scale, qd.y * scale, qd.z * scale, qd.w * scale};
                    const auto qf = toFloat(qd);
                    const auto ref = math::eulerFromQuaternion(toDouble(qf));
                    const auto got = math::eulerFromQuaternionFixed<Q16>(qf);
                    ASSERT_TRUE(ref && got);
                    for (const auto& [g, r] : {std::pair{d(got->phi), ref->phi}, std::pair{d(got->theta), ref->theta},
                                               std::pair{d(got->psi), ref->psi}}) {
                        const double e = std::abs(std::remainder(g - r, 2 * M_PI));
                        worst = std::max(worst, e);
                        ASSERT_LE(e, bound) << phi << " " << theta << " " << psi << " x" << scale;
                    }
                    ++n;
                }
            }
        }
    }
    std::printf("  Q16 Euler from %d float quaternions: max |err| %.3e (%.3f LSB)\n", n, worst, worst * 65536);
    EXPECT_GT(n, 10000);
}

TEST(QuaternionFixed, KnownValuesAndRefusals) {
    const auto e = math::eulerFromQuaternionFixed<Q16>({0.1f, 0.2f, 0.3f, 0.927f});
    ASSERT_TRUE(e);
    EXPECT_NEAR(d(e->phi), 0.32736782002118, 0.5 / 65536 + 1e-7);  // float's 0.927f vs 0.927
    EXPECT_NEAR(d(e->theta), 0.31625416924351, 0.5 / 65536 + 1e-7);
    EXPECT_NEAR(d(e->psi), 0.67863539169462, 0.5 / 65536 + 1e-7);
    // Scaling by a power of two changes no bit (the components are read as bits and rescaled).
    for (float k : {0.25f, 2.0f, 1024.0f, 1.0f / 4096}) {
        const auto s = math::eulerFromQuaternionFixed<Q16>({0.1f * k, 0.2f * k, 0.3f * k, 0.927f * k});
        ASSERT_TRUE(s);
        EXPECT_EQ(s->phi.raw(), e->phi.raw());
        EXPECT_EQ(s->theta.raw(), e->theta.raw());
        EXPECT_EQ(s->psi.raw(), e->psi.raw());
    }
    EXPECT_FALSE(math::eulerFromQuaternionFixed<Q16>({0, 0, 0, 0}));
    EXPECT_FALSE(math::eulerFromQuaternionFixed<Q16>({0, 0, 0, -0.0f}));
    EXPECT_FALSE(math::eulerFromQuaternionFixed<Q16>({NAN, 0, 0, 1}));
    EXPECT_FALSE(math::eulerFromQuaternionFixed<Q16>({0, INFINITY, 0, 1}));
    // float16's largest value and a subnormal float: still an attitude.
    const auto big = math::eulerFromQuaternionFixed<Q16>({0, 0, 65504.0f, 65504.0f});  // 90 deg yaw
    ASSERT_TRUE(big);
    EXPECT_EQ(big->psi.raw(), 102944);
    EXPECT_EQ(big->phi.raw(), 0);
    const auto tiny = math::eulerFromQuaternionFixed<Q16>({1e-40f, 0, 0, 1e-40f});  // 90 deg roll
    ASSERT_TRUE(tiny);
    EXPECT_EQ(tiny->phi.raw(), 102944);
    // Identity and a half turn in yaw.
    EXPECT_EQ(math::eulerFromQuaternionFixed<Q16>({0, 0, 0, 1})->psi.raw(), 0);
    EXPECT_EQ(math::eulerFromQuaternionFixed<Q16>({0, 0, 1, 0})->psi.raw(), 205887);
}

TEST(QuaternionFixed, PitchLimit) {
    for (double sgn : {1.0, -1.0}) {
        for (double phi : {0.0, 0.3, -1.0}) {
            for (double psi : {0.0, 0.5, -2.0, 3.0}) {
                const auto qf = toFloat(math::quaternionFromEuler(euler(phi, sgn * M_PI / 2, psi)));
                const auto e = math::eulerFromQuaternionFixed<Q16>(qf);
                const auto ref = math::eulerFromQuaternion(toDouble(qf));
                ASSERT_TRUE(e && ref);
                EXPECT_EQ(e->theta.raw(), sgn > 0 ? 102944 : -102944);
                EXPECT_EQ(e->phi.raw(), 0);
                EXPECT_NEAR(std::remainder(d(e->psi) - ref->psi, 2 * M_PI), 0.0, 0.5 / 65536 + 1e-8) << phi << " " << psi;
            }
        }
    }
    // The law's limit, 80 deg, and 0.1 deg short of 90 (outside the lock band): theta to 0.5 LSB.
    for (double theta : {1.3962634, M_PI / 2 - 2e-3, -(M_PI / 2 - 2e-3)}) {
        const auto qf = toFloat(math::quaternionFromEuler(euler(0.3, theta, -0.7)));
        const auto e = math::eulerFromQuaternionFixed<Q16>(qf);
        const auto ref = math::eulerFromQuaternion(toDouble(qf));
        EXPECT_NEAR(d(e->theta), ref->theta, 0.5 / 65536 + 1e-8) << theta;
        EXPECT_NEAR(d(e->theta), theta, 2e-5) << theta;  // the float quaternion's own rounding
    }
}

template <class C>
void expectSameBits(const C& a, const C& b) {
    using T = typename C::Scalar;
    const math::Vec3<T> euler(T(0.1f), T(-0.2f), T(0.3f)), omega(T(0.5f), T(0.1f), T(-0.2f));
    C x = a, y = b;
    for (int i = 0; i < 5; ++i) {
        const auto& ox = x.update(euler, omega);
        const auto& oy = y.update(euler, omega);
        for (Eigen::Index k = 0; k < 3; ++k) {
            EXPECT_TRUE(ox.moment(k) == oy.moment(k));
            EXPECT_TRUE(ox.eta(k) == oy.eta(k));
        }
    }
}

// A retuned controller holds exactly the bits a fresh one of the new configuration would, and
// keeps its state: its next output continues its own Sdot history.
template <class T>
void retuneCase() {
    using C = control::FuzzySmc<T>;
    control::ControllerConfig c1{}, c2{};
    c2.lambda = {7.0, 3.5, 2.25};
    c2.fuzzy.centres[0] = 6.5;
    c2.delta = 0.05;
    C fresh2 = control::makeController<C>(c2);
    C tuned = control::makeController<C>(c1);
    control::retuneController(tuned, c2);
    expectSameBits(fresh2, tuned);  // same params, same (empty) state: same bits
    // Retuning mid-run keeps the Sdot history: after an update, retuned to c2 and updated again,
    // the Sdot differs from a fresh c2 controller's first Sdot (zero) and equals c1's own update
    // history under the new lambda.
    C running = control::makeController<C>(c1);
    const math::Vec3<T> e0(T(0.1f), T(0.2f), T(0.3f)), w0(T(0.5f), T(0.1f), T(-0.2f));
    const math::Vec3<T> e1(T(0.15f), T(0.2f), T(0.3f));
    (void)running.update(e0, w0);
    control::retuneController(running, c2);
    const auto& o = running.update(e1, w0);
    C first = control::makeController<C>(c2);
    const auto& f = first.update(e0, w0);
    EXPECT_TRUE(f.sdot(0) == T(0));
    EXPECT_FALSE(o.sdot(0) == T(0));
    EXPECT_TRUE(running.target() == control::makeController<C>(c1).target());
    EXPECT_TRUE(running.params().lambda(0) == static_cast<T>(7.0));
}

TEST(Retune, FloatHoldsFreshBitsAndKeepsState) { retuneCase<float>(); }
TEST(Retune, Q16HoldsFreshBitsAndKeepsState) { retuneCase<Q16>(); }

}  // namespace
