// The parameter service and the ground view of both flight-controller nodes (param_service.hpp,
// ground_view.hpp): a write through params() retunes the fsmc-protocol node as DroneCAN's GetSet
// retunes DronecanFcNode (the law's next moments are those of a law retuned the same way), refused
// writes leave the configuration and the moments as they were, the float32 read-back rule, and
// what groundView() shows against the node's own state (quaternion, arming, mode, faults after a
// sensor timeout, motors).
#include "fsmc/can/protocol.hpp"
#include "fsmc/control/controller_config.hpp"
#include "fsmc/control/mixer.hpp"
#include "fsmc/dronecan/node_io.hpp"
#include "fsmc/hal/host/sim_io.hpp"
#include "fsmc/hal/host/virtual_can_bus.hpp"
#include "fsmc/math/q16.hpp"
#include "fsmc/math/quaternion.hpp"
#include "fsmc/node/dronecan_fc_node.hpp"
#include "fsmc/node/fc_node.hpp"
#include "fsmc/node/fc_node_concept.hpp"
#include "fsmc/node/ground_view.hpp"
#include "fsmc/node/param_service.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

namespace {

using namespace fsmc;
namespace dc = fsmc::dronecan;
using V3 = Eigen::Vector3d;

static_assert(node::FlightControllerNode<node::FcNode<control::FuzzySmc<float>>>);
static_assert(node::FlightControllerNode<node::DronecanFcNode<control::FuzzySmc<fixed::Q16>>>);

/// A host rule the table lacks (as config.json's validation adds rules): lambda_y at most 40.
class Hooks final : public node::ParamHooks {
public:
    bool accept(const node::FcConfig& c) noexcept override {
        ++asked;
        return node::paramsInRange(c) && !(c.controller.lambda[1] > 40.0);
    }
    bool save(const node::FcConfig& c) noexcept override {
        saved = c;
        return saveOk;
    }
    bool erase() noexcept override { return true; }
    int asked = 0;
    bool saveOk = true;
    node::FcConfig saved{};
};

std::size_t indexOf(const node::ParamService& p, std::string_view name) {
    const auto i = p.find(name);
    EXPECT_TRUE(i.has_value()) << name;
    return i.value_or(0);
}

/// The attitude the tool sends at step k: a slow motion, so the law has state a retune keeps.
V3 eulerAt(std::int64_t k) {
    const double t = static_cast<double>(k) * 1e-3;
    return {0.2 * std::sin(3.0 * t), -0.1 * std::cos(2.0 * t), 0.3 * std::sin(t)};
}
V3 ratesAt(std::int64_t k) {
    const double t = static_cast<double>(k) * 1e-3;
    return {0.6 * std::cos(3.0 * t), 0.2 * std::sin(2.0 * t), 0.3 * std::cos(t)};
}

node::FcConfig armedConfig() {
    node::FcConfig c;
    c.armAtStart = true;
    c.telemetryHz = 0.0;
    return c;
}

/// The fsmc-protocol node on the in-process bus; the test plays the vehicle on the tool port.
template <class T>
struct FsmcRig {
    using Ctl = control::FuzzySmc<T>;
    hal::host::SimClock clock;
    hal::host::VirtualCanNetwork net{&clock};
    hal::host::VirtualCanPort* fcPort = net.attach();
    hal::host::VirtualCanPort* tool = net.attach();
    node::FcConfig cfg;
    Ctl ctl;
    Hooks hooks;
    node::FcNode<Ctl> fc;
    can::AliveCounter counter;
    std::vector<can::FcStatusRaw> status;
    can::MomentCommandRaw last{};

    explicit FsmcRig(const node::FcConfig& c = armedConfig())
        : cfg(c), ctl(control::makeController<Ctl>(c.controller)), fc(c, *fcPort, clock, ctl, hooks) {
        EXPECT_TRUE(ctl.setTarget(control::toVec3<T>(std::array<double, 3>{0.3, 0.2, 0.5})));
    }
    /// Step k: the sample (unless `sensor` is false), poll, tick; the tick's MOMENT_CMD in `last`.
    void step(std::int64_t k, bool sensor = true) {
        clock.set(static_cast<std::uint64_t>(k) * 1000u);
        if (sensor) {
            const std::uint8_t c = counter.take();
            ASSERT_EQ(tool->send(can::encodeAttitude<double>(eulerAt(k), c)), hal::IoResult::Done);
            ASSERT_EQ(tool->send(can::encodeRates<double>(ratesAt(k), c)), hal::IoResult::Done);
        }
        (void)fc.poll();
        fc.tick();
        hal::CanFrame f;
        while (tool->receive(f) == hal::IoResult::Done) {
            if (const auto m = can::unpackMomentCommand(f)) last = *m;
            if (const auto s = can::unpackFcStatus(f)) status.push_back(*s);
        }
    }
    [[nodiscard]] std::array<double, 3> moment() const {
        const auto& m = fc.loop().lastCommand();
        return {static_cast<double>(m(0)), static_cast<double>(m(1)), static_cast<double>(m(2))};
    }
};

template <class T>
class ParamServiceFsmc : public ::testing::Test {};
using Scalars = ::testing::Types<float, fixed::Q16>;
TYPED_TEST_SUITE(ParamServiceFsmc, Scalars);

TYPED_TEST(ParamServiceFsmc, AWriteRetunesTheLawAsARetuneWouldKeepingItsState) {
    FsmcRig<TypeParam> a;  // written through params()
    FsmcRig<TypeParam> b;  // its law retuned directly at the same step
    FsmcRig<TypeParam> c;  // unchanged
    for (std::int64_t k = 0; k < 300; ++k) {
        a.step(k);
        b.step(k);
        c.step(k);
    }
    ASSERT_EQ(a.moment(), c.moment());
    node::ParamService& p = a.fc.params();
    const std::size_t lx = indexOf(p, "fsmc.lambda_x");
    const double lambda = p.value(lx);
    EXPECT_EQ(lambda, node::FcConfig{}.controller.lambda[0]);
    ASSERT_EQ(p.write(lx, 3.0 * lambda), node::ParamWrite::Ok);
    EXPECT_EQ(a.fc.config().controller.lambda[0], 3.0 * lambda);
    EXPECT_EQ(p.value(lx), 3.0 * lambda);
    EXPECT_EQ(p.writes(), 1u);
    EXPECT_EQ(a.hooks.asked, 1);
    node::FcConfig retuned = b.cfg;
    retuned.controller.lambda[0] = 3.0 * lambda;
    control::retuneController(b.ctl, retuned.controller);
    double largest = 0.0;
    for (std::int64_t k = 300; k < 400; ++k) {
        a.step(k);
        b.step(k);
        c.step(k);
        ASSERT_EQ(a.moment(), b.moment()) << k;  // the retuned law, bit for bit, state kept
        ASSERT_EQ(a.last.moment, b.last.moment) << k;
        largest = std::max(largest, std::abs(a.moment()[0] - c.moment()[0]));
    }
    // S_x = e_dot + lambda_x e: a lambda three times larger moves l by more than 1e-3 N m here.
    EXPECT_GT(largest, 1e-3);
    // The other axes do not depend on lambda_x.
    EXPECT_EQ(a.moment()[1], c.moment()[1]);
    EXPECT_EQ(a.moment()[2], c.moment()[2]);
}

TYPED_TEST(ParamServiceFsmc, AMomentLimitWriteHoldsTheNextCommand) {
    FsmcRig<TypeParam> r;
    for (std::int64_t k = 0; k < 50; ++k) r.step(k);
    ASSERT_GT(std::abs(r.moment()[0]), 0.02);
    node::ParamService& p = r.fc.params();
    ASSERT_EQ(p.write(indexOf(p, "fsmc.moment_limit_l"), 0.01), node::ParamWrite::Ok);
    r.step(50);
    // Clamped to 0.01 N m: the frame says 100 LSB of 1e-4 N m, flagged saturated on l.
    EXPECT_NEAR(std::abs(r.moment()[0]), 0.01, 1e-4);
    EXPECT_EQ(std::abs(r.last.moment[0]), 100);
    EXPECT_EQ(r.last.saturated & 1u, 1u);
}

TYPED_TEST(ParamServiceFsmc, RefusedWritesChangeNothing) {
    FsmcRig<TypeParam> a;
    FsmcRig<TypeParam> c;
    for (std::int64_t k = 0; k < 100; ++k) {
        a.step(k);
        c.step(k);
    }
    node::ParamService& p = a.fc.params();
    const node::FcConfig before = a.fc.config();
    const std::size_t lx = indexOf(p, "fsmc.lambda_x");
    const std::size_t ly = indexOf(p, "fsmc.lambda_y");
    const std::size_t timeout = indexOf(p, "fsmc.sensor_timeout_ticks");
    EXPECT_EQ(p.write(lx, -1.0), node::ParamWrite::OutOfRange);        // lambda > 0
    EXPECT_EQ(p.write(lx, std::nan("")), node::ParamWrite::OutOfRange);
    EXPECT_EQ(p.write(timeout, 2.5), node::ParamWrite::WrongType);     // an integer with a fraction
    EXPECT_EQ(p.write(timeout, 1001.0), node::ParamWrite::OutOfRange); // 0 .. 1000 ticks
    EXPECT_EQ(p.writeReal(timeout, 4.0f), node::ParamWrite::WrongType);  // a real for an integer
    EXPECT_EQ(p.write(ly, 41.0), node::ParamWrite::Refused);           // the hooks' rule
    EXPECT_EQ(p.write(p.count(), 1.0), node::ParamWrite::UnknownParam);
    EXPECT_EQ(p.counters().refused, 6u);
    EXPECT_EQ(p.counters().unknown, 1u);
    EXPECT_EQ(p.writes(), 0u);
    EXPECT_EQ(a.hooks.asked, 1);  // only the write that passed the table's checks was put to the hooks
    EXPECT_TRUE(a.fc.config() == before);
    for (std::int64_t k = 100; k < 150; ++k) {
        a.step(k);
        c.step(k);
        ASSERT_EQ(a.moment(), c.moment()) << k;
    }
    // An integer written as an integer: taken (the sensor timeout follows at once).
    EXPECT_EQ(p.writeInteger(timeout, 10), node::ParamWrite::Ok);
    EXPECT_EQ(a.fc.config().sensorTimeoutTicks, 10u);
}

TEST(ParamService, AFloat32ReadBackKeepsTheDoubleAndDefaultsAndSave) {
    node::FcConfig cfg = armedConfig();
    cfg.controller.delta = 0.1;  // no float32 holds it
    FsmcRig<float> r(cfg);
    node::ParamService& p = r.fc.params();
    const std::size_t d = indexOf(p, "fsmc.delta");
    EXPECT_EQ(p.read(d), 0.1);
    EXPECT_EQ(p.counters().reads, 1u);
    EXPECT_EQ(p.writeReal(d, 0.1f), node::ParamWrite::Ok);
    EXPECT_EQ(p.value(d), 0.1);  // unchanged: the double kept
    EXPECT_EQ(p.writeReal(d, 0.25f), node::ParamWrite::Ok);
    EXPECT_EQ(p.value(d), 0.25);
    EXPECT_EQ(p.writeReal(d, 0.2f), node::ParamWrite::Ok);
    EXPECT_EQ(p.value(d), static_cast<double>(0.2f));  // the float's own double, not 0.2
    EXPECT_EQ(p.defaultValue(d), 0.1);  // the configuration it was built with (Hooks::defaults)
    EXPECT_FALSE(p.read(p.count()).has_value());
    EXPECT_EQ(p.count(), node::kServedParams<control::ControllerKind::Fsmc>.size());
    EXPECT_EQ(p.info(d).name, "fsmc.delta");
    EXPECT_TRUE(p.save());
    EXPECT_EQ(r.hooks.saved.controller.delta, static_cast<double>(0.2f));
    r.hooks.saveOk = false;
    EXPECT_FALSE(p.save());
    EXPECT_EQ(p.counters().saves, 1u);
}

TEST(ParamService, TheBoardHooksRefuseWhatTheTableRefusesAndStoreNothing) {
    node::RangeCheckHooks<control::ControllerKind::Fsmc> hooks;
    node::FcConfig c;
    EXPECT_TRUE(hooks.accept(c));
    c.mixer.mass = 100.0;  // hover above 4 f_max: the mixer's cross rule
    EXPECT_FALSE(hooks.accept(c));
    EXPECT_FALSE(hooks.save(c));
    EXPECT_FALSE(hooks.erase());
}

TEST(GroundView, QuaternionOfEulerIsZyxBodyToNedWithWNonNegative) {
    // Z-Y-X: q = qz(psi) qy(theta) qx(phi), computed here in double from its factors.
    const auto expected = [](double phi, double theta, double psi) {
        const double a[4] = {std::cos(psi / 2), 0, 0, std::sin(psi / 2)};      // w, x, y, z
        const double b[4] = {std::cos(theta / 2), 0, std::sin(theta / 2), 0};
        const double c[4] = {std::cos(phi / 2), std::sin(phi / 2), 0, 0};
        const auto mul = [](const double* p, const double* q, double* o) {
            o[0] = p[0] * q[0] - p[1] * q[1] - p[2] * q[2] - p[3] * q[3];
            o[1] = p[0] * q[1] + p[1] * q[0] + p[2] * q[3] - p[3] * q[2];
            o[2] = p[0] * q[2] - p[1] * q[3] + p[2] * q[0] + p[3] * q[1];
            o[3] = p[0] * q[3] + p[1] * q[2] - p[2] * q[1] + p[3] * q[0];
        };
        double ab[4], q[4];
        mul(a, b, ab);
        mul(ab, c, q);
        const double s = q[0] < 0 ? -1.0 : 1.0;
        return std::array<double, 4>{s * q[0], s * q[1], s * q[2], s * q[3]};
    };
    // The last one's w is negative before the sign is chosen (phi and psi near pi, theta < 0).
    for (const auto& e : {std::array<float, 3>{0.3f, -0.2f, 1.0f}, std::array<float, 3>{0.0f, 0.0f, 0.0f},
                          std::array<float, 3>{3.0f, -1.3f, 3.0f}}) {
        const auto q = node::quaternionOfEuler(e);
        const auto x = expected(e[0], e[1], e[2]);
        for (std::size_t i = 0; i < 4; ++i) EXPECT_NEAR(q[i], x[i], 1e-6) << i;
        EXPECT_GE(q[0], 0.0f);
    }
    // A yaw of 90 deg: (cos 45, 0, 0, sin 45).
    const auto yaw = node::quaternionOfEuler({0.0f, 0.0f, static_cast<float>(M_PI / 2)});
    EXPECT_NEAR(yaw[0], std::sqrt(0.5), 1e-6);
    EXPECT_NEAR(yaw[3], std::sqrt(0.5), 1e-6);
}

TYPED_TEST(ParamServiceFsmc, GroundViewShowsTheNodesOwnState) {
    FsmcRig<TypeParam> r;
    for (std::int64_t k = 0; k < 150; ++k) r.step(k);
    node::GroundView v = r.fc.groundView();
    EXPECT_TRUE(v.armed);
    EXPECT_EQ(v.mode, can::FcMode::Armed);
    EXPECT_TRUE(v.hasSample);
    EXPECT_FALSE(v.sensorsImu);
    EXPECT_EQ(v.estimatorFaults, 0u);
    // The sample as the FC took it: ATTITUDE's 1e-4 rad steps of step 149's attitude.
    const V3 e = eulerAt(149);
    for (std::size_t i = 0; i < 3; ++i) EXPECT_NEAR(v.euler[i], e(static_cast<Eigen::Index>(i)), 0.6e-4) << i;
    const auto q = math::quaternionFromEuler<double>({v.euler[0], v.euler[1], v.euler[2]});
    EXPECT_NEAR(v.quaternion[0], q.w, 1e-6);
    EXPECT_NEAR(v.quaternion[1], q.x, 1e-6);
    EXPECT_NEAR(v.quaternion[2], q.y, 1e-6);
    EXPECT_NEAR(v.quaternion[3], q.z, 1e-6);
    const V3 w = ratesAt(149);
    for (std::size_t i = 0; i < 3; ++i) EXPECT_NEAR(v.rates[i], w(static_cast<Eigen::Index>(i)), 0.6e-3) << i;
    for (std::size_t i = 0; i < 3; ++i) {
        EXPECT_EQ(v.moment[i], static_cast<float>(r.moment()[i])) << i;
        EXPECT_EQ(v.target[i], static_cast<float>(r.ctl.target()(static_cast<Eigen::Index>(i)))) << i;
    }
    EXPECT_NEAR(v.target[0], 0.3f, 1e-4f);
    EXPECT_EQ(v.ticks, 150u);
    EXPECT_EQ(v.sensorMisses, 0u);
    EXPECT_EQ(v.motorCount, 0u);  // actuators moments
    EXPECT_EQ(v.lastSampleStampUs, r.fc.lastSampleStampUs());
    r.fc.noteOverrun();
    EXPECT_EQ(r.fc.groundView().overruns, 1u);

    // A sensor timeout: 3 ticks the held sample flies, then none (timeout 3 ticks).
    for (std::int64_t k = 150; k < 160; ++k) r.step(k, false);
    v = r.fc.groundView();
    EXPECT_TRUE(v.armed);
    EXPECT_EQ(v.mode, can::FcMode::Failsafe);
    EXPECT_EQ(v.mode, r.fc.mode());
    EXPECT_FALSE(v.hasSample);
    EXPECT_EQ(v.sensorMisses, 7u);
    EXPECT_EQ(v.sensorMisses, r.fc.loop().status().sensorMisses);
    EXPECT_NE(v.faults & can::fault::kSensorTimeout, 0);
    EXPECT_NE(v.faults & can::fault::kLoopOverrun, 0);
    EXPECT_EQ(v.moment, (std::array<float, 3>{0.0f, 0.0f, 0.0f}));
    // Past the next FC_STATUS (tick 200) the view still shows what it carried.
    for (std::int64_t k = 160; k < 201; ++k) r.step(k, false);
    ASSERT_FALSE(r.status.empty());
    const std::uint8_t carried = r.status.back().faults;
    EXPECT_NE(carried & can::fault::kSensorTimeout, 0);
    EXPECT_EQ(r.fc.groundView().faults & carried, carried);
    r.fc.setArmed(false);
    v = r.fc.groundView();
    EXPECT_FALSE(v.armed);
    EXPECT_EQ(v.mode, can::FcMode::Disarmed);
}

TEST(GroundView, FsmcMotorsAreTheMixersShareOfTheLastCommandAtHover) {
    node::FcConfig cfg = armedConfig();
    cfg.actuators = node::Actuators::Motors;
    {
        // Disarmed: zero moments, the collective m g alone: each motor the command of a quarter of it.
        node::FcConfig d = cfg;
        d.armAtStart = false;
        FsmcRig<float> r(d);
        r.step(0);
        const node::GroundView v = r.fc.groundView();
        ASSERT_EQ(v.motorCount, 4u);
        const double t = control::hoverThrust(cfg.mixer) / 4.0 / cfg.mixer.maxThrust;
        const double c = control::normalisedCommand(t, cfg.mixer.thrustExpo);
        for (std::size_t i = 0; i < 4; ++i) EXPECT_NEAR(v.motors[i], c, 1.0 / 8191.0) << i;
        for (std::size_t i = 4; i < 8; ++i) EXPECT_EQ(v.motors[i], 0.0f) << i;
    }
    FsmcRig<float> r(cfg);
    for (std::int64_t k = 0; k < 100; ++k) r.step(k);
    const node::GroundView v = r.fc.groundView();
    ASSERT_EQ(v.motorCount, 4u);
    auto mixer = control::makeMixer<float>(cfg.mixer);
    const auto& out = mixer.mix(math::Vec3<float>(v.moment[0], v.moment[1], v.moment[2]));
    float sum = 0.0f;
    for (std::size_t i = 0; i < 4; ++i) {
        EXPECT_EQ(v.motors[i], static_cast<float>(out.command[i]) / 8191.0f) << i;
        EXPECT_GE(v.motors[i], 0.0f);
        EXPECT_LE(v.motors[i], 1.0f);
        sum += v.motors[i];
    }
    EXPECT_GT(std::abs(v.moment[0]), 0.01f);  // a real command: the motors differ
    EXPECT_NE(v.motors[0], v.motors[1]);
    // The moments the mixer produced from them are the command's (within the mixer's 1e-4 N m).
    for (Eigen::Index i = 0; i < 3; ++i) EXPECT_NEAR(out.moment(i), v.moment[static_cast<std::size_t>(i)], 1e-4);
    // A mixer write changes the view's motors (the mixer the view computes with follows).
    node::ParamService& p = r.fc.params();
    ASSERT_EQ(p.write(indexOf(p, "fsmc.mixer.max_thrust"), 2.0 * cfg.mixer.maxThrust), node::ParamWrite::Ok);
    node::FcConfig stronger = cfg;
    stronger.mixer.maxThrust = 2.0 * cfg.mixer.maxThrust;
    auto mixer2 = control::makeMixer<float>(stronger.mixer);
    const node::GroundView v2 = r.fc.groundView();
    const auto& out2 = mixer2.mix(math::Vec3<float>(v2.moment[0], v2.moment[1], v2.moment[2]));
    float sum2 = 0.0f;
    for (std::size_t i = 0; i < 4; ++i) {
        EXPECT_EQ(v2.motors[i], static_cast<float>(out2.command[i]) / 8191.0f) << i;
        sum2 += v2.motors[i];
    }
    EXPECT_LT(sum2, sum);  // twice the thrust per command: lower commands for the same moments
}

/// DronecanFcNode on the in-process bus: an AHRS (node 20) and a tool (node 127).
struct DronecanRig {
    using Ctl = control::FuzzySmc<float>;
    hal::host::SimClock clock;
    hal::host::VirtualCanNetwork net{&clock};
    hal::CanBus& fcPort = *net.attach();
    hal::CanBus& toolPort = *net.attach();
    node::FcConfig cfg;
    Ctl ctl;
    Hooks hooks;
    node::DronecanFcNode<Ctl> fc;
    dc::NodeIo<4, 400> ahrs{toolPort, 20, {}};
    dc::NodeIo<8, 400> tool{toolPort, 127, node::kFcNodeSentTypes};
    std::vector<dc::ParamGetSet::Response> responses;

    explicit DronecanRig(const node::FcConfig& c)
        : cfg(c), ctl(control::makeController<Ctl>(c.controller)), fc(c, fcPort, clock, ctl, hooks) {}
    void step(std::int64_t k, bool sensor = true) {
        clock.set(static_cast<std::uint64_t>(k) * 1000u);
        if (sensor) {
            const V3 e = eulerAt(k), w = ratesAt(k);
            const auto q = math::quaternionFromEuler<double>({e(0), e(1), e(2)});
            dc::AhrsSolution s{};
            s.timestamp.usec = clock.nowMicros();
            s.orientation_xyzw = {static_cast<float>(q.x), static_cast<float>(q.y), static_cast<float>(q.z),
                                  static_cast<float>(q.w)};
            s.angular_velocity = {static_cast<float>(w(0)), static_cast<float>(w(1)), static_cast<float>(w(2))};
            ASSERT_TRUE(ahrs.publish(s, 8, clock.nowMicros()));
        }
        (void)fc.poll();
        fc.tick();
        drain();
    }
    void drain() {
        tool.poll(clock.nowMicros(), [&](const dc::RxTransfer& t) {
            if (t.dataTypeId != dc::ParamGetSet::kDataTypeId || t.kind != dc::TransferKind::Response) return;
            dc::ParamGetSet::Response r{};
            EXPECT_EQ(dc::decode(t.payload, r), dc::Error::None);
            responses.push_back(r);
        });
    }
    dc::ParamGetSet::Response getSet(std::string_view name, dc::ParamValue v) {
        dc::ParamGetSet::Request q{};
        q.value = v;
        (void)dc::assignText(q.name, name);
        responses.clear();
        EXPECT_TRUE(tool.request<dc::ParamGetSet>(q, cfg.dronecan.nodeId, 24, clock.nowMicros()));
        (void)fc.poll();
        drain();
        EXPECT_EQ(responses.size(), 1u);
        return responses.empty() ? dc::ParamGetSet::Response{} : responses[0];
    }
};

TEST(ParamServiceDronecan, GetSetAndParamsAreOneService) {
    DronecanRig r(armedConfig());
    for (std::int64_t k = 0; k < 10; ++k) r.step(k);
    node::ParamService& p = r.fc.params();
    // A GetSet write is the service's write.
    auto g = r.getSet("fsmc.lambda_y", dc::ParamValue::makeRealValue(7.5f));
    EXPECT_EQ(g.value, dc::ParamValue::makeRealValue(7.5f));
    EXPECT_EQ(p.writes(), 1u);
    EXPECT_EQ(r.fc.counters().paramWrites, 1u);
    EXPECT_EQ(p.value(indexOf(p, "fsmc.lambda_y")), 7.5);
    // A write through params() (a ground station's) shows in GetSet and retunes the law.
    ASSERT_EQ(p.write(indexOf(p, "fsmc.lambda_z"), 12.0), node::ParamWrite::Ok);
    EXPECT_EQ(r.ctl.params().lambda(2), 12.0f);
    g = r.getSet("fsmc.lambda_z", dc::ParamValue::makeEmpty());
    EXPECT_EQ(g.value, dc::ParamValue::makeRealValue(12.0f));
    EXPECT_EQ(p.counters().reads, 1u);
    EXPECT_EQ(r.fc.counters().paramWrites, 1u);  // GetSet's own: the params() write is not one
    EXPECT_EQ(p.writes(), 2u);
    // Refused through either way: counted by the service.
    g = r.getSet("fsmc.lambda_y", dc::ParamValue::makeRealValue(41.0f));  // the hooks' rule
    EXPECT_EQ(g.value, dc::ParamValue::makeRealValue(7.5f));
    EXPECT_EQ(p.write(indexOf(p, "fsmc.lambda_y"), 0.0), node::ParamWrite::OutOfRange);
    EXPECT_EQ(p.counters().refused, 2u);
    EXPECT_EQ(r.fc.counters().paramWritesRefused, 1u);
    EXPECT_EQ(r.fc.config().controller.lambda[1], 7.5);
}

TEST(ParamServiceDronecan, GroundViewShowsTheNodesOwnState) {
    node::FcConfig cfg = armedConfig();
    cfg.actuators = node::Actuators::Motors;
    DronecanRig r(cfg);
    for (std::int64_t k = 0; k < 100; ++k) r.step(k);
    node::GroundView v = r.fc.groundView();
    EXPECT_TRUE(v.armed);
    EXPECT_EQ(v.mode, can::FcMode::Armed);
    EXPECT_TRUE(v.hasSample);
    // The Euler angles from the Solution's float16 quaternion (about 1e-3 rad), and the quaternion
    // of the angles the node took.
    const V3 e = eulerAt(99);
    for (std::size_t i = 0; i < 3; ++i) EXPECT_NEAR(v.euler[i], e(static_cast<Eigen::Index>(i)), 2e-3) << i;
    const auto q = math::quaternionFromEuler<double>({v.euler[0], v.euler[1], v.euler[2]});
    EXPECT_NEAR(v.quaternion[0], q.w, 1e-6);
    EXPECT_NEAR(v.quaternion[1], q.x, 1e-6);
    EXPECT_NEAR(v.quaternion[2], q.y, 1e-6);
    EXPECT_NEAR(v.quaternion[3], q.z, 1e-6);
    const V3 w = ratesAt(99);
    for (std::size_t i = 0; i < 3; ++i) EXPECT_NEAR(v.rates[i], w(static_cast<Eigen::Index>(i)), 5e-4) << i;  // float16
    for (std::size_t i = 0; i < 3; ++i) {
        EXPECT_EQ(v.moment[i], r.fc.loop().lastCommand()(static_cast<Eigen::Index>(i)));
        EXPECT_EQ(v.target[i], r.ctl.target()(static_cast<Eigen::Index>(i)));
    }
    ASSERT_EQ(v.motorCount, 4u);
    for (std::size_t i = 0; i < 4; ++i) {
        EXPECT_EQ(v.motors[i], static_cast<float>(r.fc.lastMix().command[i]) / 8191.0f) << i;
        EXPECT_GT(v.motors[i], 0.0f);
        EXPECT_LT(v.motors[i], 1.0f);
    }
    EXPECT_EQ(v.ticks, 100u);
    // A sensor timeout (3 ticks): FAILSAFE, the fault as NodeStatus carries it, zero moments.
    for (std::int64_t k = 100; k < 110; ++k) r.step(k, false);
    v = r.fc.groundView();
    EXPECT_TRUE(v.armed);
    EXPECT_EQ(v.mode, can::FcMode::Failsafe);
    EXPECT_FALSE(v.hasSample);
    EXPECT_EQ(v.sensorMisses, 7u);
    EXPECT_NE(v.faults & can::fault::kSensorTimeout, 0);
    EXPECT_EQ(v.faults, static_cast<std::uint8_t>(r.fc.nodeStatus().vendor_specific_status_code & 0xFFu));
    EXPECT_EQ(v.moment, (std::array<float, 3>{0.0f, 0.0f, 0.0f}));
    r.fc.setArmed(false);
    r.step(110, false);
    v = r.fc.groundView();
    EXPECT_FALSE(v.armed);
    EXPECT_EQ(v.mode, can::FcMode::Disarmed);
    for (std::size_t i = 0; i < 4; ++i) EXPECT_EQ(v.motors[i], 0.0f) << i;  // RawCommand zeros
}

}  // namespace
