// The CAN nodes on the in-process bus: the flight-controller node acts only on good frames and
// counts the rest, setpoints and arming arrive as frames, the vehicle node rejects bad commands,
// and lock-step over frames tracks the paper's scenario.
#include "fsmc/can/protocol.hpp"
#include "fsmc/control/controller_config.hpp"
#include "fsmc/hal/host/sim_io.hpp"
#include "fsmc/hal/host/virtual_can_bus.hpp"
#include "fsmc/node/fc_node.hpp"
#include "fsmc/sim/controller_factory.hpp"
#include "fsmc/sim/lockstep.hpp"
#include "fsmc/sim/metrics.hpp"
#include "fsmc/sim/sil_runner.hpp"
#include "fsmc/sim/vehicle_node.hpp"

#include <gtest/gtest.h>

namespace {

using namespace fsmc;
using V3 = Eigen::Vector3d;
using V3f = math::Vec3<float>;

struct Bench {
    sim::SilConfig cfg = sim::defaultConfig();
    hal::host::SimClock clock;
    hal::host::VirtualCanNetwork net{&clock};
    hal::host::VirtualCanPort* fcPort = net.attach();
    hal::host::VirtualCanPort* tool = net.attach();  // the test plays vehicle and tools here
    control::FuzzySmc<float> ctl = control::makeController<control::FuzzySmc<float>>(cfg.controller());
    node::RangeCheckHooks<control::ControllerKind::Fsmc> hooks;
    node::FcNode<control::FuzzySmc<float>> fc{cfg.fc, *fcPort, clock, ctl, hooks};
    can::AliveCounter sensorCounter;

    Bench() { ctl.setTarget(V3f(0.3f, 0.7f, 1.2f)); }
    void sensors(const V3& euler, const V3& rates) {
        const std::uint8_t c = sensorCounter.take();
        ASSERT_EQ(tool->send(can::encodeAttitude<double>(euler, c)), hal::IoResult::Done);
        ASSERT_EQ(tool->send(can::encodeRates<double>(rates, c)), hal::IoResult::Done);
    }
    /// The MOMENT_CMD of the last tick, as the tool port received it (other frames skipped).
    std::optional<can::MomentCommandRaw> lastCommand() {
        hal::CanFrame f;
        std::optional<can::MomentCommandRaw> out;
        while (tool->receive(f) == hal::IoResult::Done) {
            if (f.id == can::kMomentCommandId) {
                EXPECT_TRUE(can::e2eCrcOk(f));
                out = can::unpackMomentCommand(f);
            }
        }
        return out;
    }
};

TEST(FcNode, StartsDisarmedAndFliesOnlyWhenArmedByFrame) {
    Bench b;
    b.sensors(V3::Zero(), V3::Zero());
    ASSERT_EQ(b.fc.poll(), 1u);
    b.fc.tick();
    auto cmd = b.lastCommand();
    ASSERT_TRUE(cmd);
    EXPECT_EQ(cmd->moment, (std::array<std::int16_t, 3>{0, 0, 0}));  // disarmed
    EXPECT_EQ(b.fc.mode(), node::FcMode::Disarmed);
    ASSERT_EQ(b.tool->send(can::packArmCommand(can::ArmRequest::Arm, 1)), hal::IoResult::Done);
    b.sensors(V3::Zero(), V3::Zero());
    ASSERT_EQ(b.fc.poll(), 1u);
    b.fc.tick();
    cmd = b.lastCommand();
    ASSERT_TRUE(cmd);
    EXPECT_EQ(b.fc.mode(), node::FcMode::Armed);
    EXPECT_EQ(cmd->moment[2], 1404);  // Jz (eta + eps) at S3 = -6: the paper's first command, 0.1404 N m
}

TEST(FcNode, ActsOnlyOnGoodFramesAndCountsEachClass) {
    Bench b;
    b.fc.setArmed(true);
    // A corrupted ATTITUDE: wrong CRC, so no sample.
    hal::CanFrame att = can::encodeAttitude<double>(V3(0.1, 0.2, 0.3), 0);
    att.data[0] ^= 0x01;
    ASSERT_EQ(b.tool->send(att), hal::IoResult::Done);
    ASSERT_EQ(b.tool->send(can::encodeRates<double>(V3::Zero(), 0)), hal::IoResult::Done);
    EXPECT_EQ(b.fc.poll(), 0u);
    EXPECT_EQ(b.fc.attitudeE2e().wrongCrc, 1u);
    // A repeated pair (same counters) is classified and ignored.
    b.sensorCounter = can::AliveCounter(1);
    b.sensors(V3::Zero(), V3::Zero());
    EXPECT_EQ(b.fc.poll(), 1u);
    b.sensorCounter = can::AliveCounter(1);
    b.sensors(V3::Zero(), V3::Zero());
    EXPECT_EQ(b.fc.poll(), 0u);
    EXPECT_EQ(b.fc.attitudeE2e().repeated, 1u);
    // One pair lost in between: accepted as OkSomeLost, one frame counted lost per ID.
    b.sensorCounter = can::AliveCounter(3);
    b.sensors(V3::Zero(), V3::Zero());
    EXPECT_EQ(b.fc.poll(), 1u);
    EXPECT_EQ(b.fc.attitudeE2e().okSomeLost, 1u);
    EXPECT_EQ(b.fc.attitudeE2e().framesLost, 1u);
    // A jump beyond MaxDeltaCounter (2): wrong sequence, not acted on; the next one resyncs.
    b.sensorCounter = can::AliveCounter(9);
    b.sensors(V3::Zero(), V3::Zero());
    EXPECT_EQ(b.fc.poll(), 0u);
    EXPECT_EQ(b.fc.attitudeE2e().wrongSequence, 1u);
    b.sensors(V3::Zero(), V3::Zero());
    EXPECT_EQ(b.fc.poll(), 1u);
    // A short frame is WrongLength.
    hal::CanFrame shortFrame = can::encodeRates<double>(V3::Zero(), 11);
    shortFrame.dlc = 6;
    ASSERT_EQ(b.tool->send(shortFrame), hal::IoResult::Done);
    EXPECT_EQ(b.fc.poll(), 0u);
    EXPECT_EQ(b.fc.ratesE2e().wrongLength, 1u);
}

TEST(FcNode, SetpointFramesChangeTheTargetOrAreRejected) {
    Bench b;
    ASSERT_EQ(b.tool->send(can::encodeSetpoint<double>(V3(0.1, -0.2, 0.5), 4)), hal::IoResult::Done);
    (void)b.fc.poll();
    EXPECT_NEAR(b.ctl.target()(0), 0.1, 1e-6);
    EXPECT_NEAR(b.ctl.target()(1), -0.2, 1e-6);
    EXPECT_EQ(b.fc.counters().setpointsAccepted, 1u);
    // Pitch beyond the law's 80 deg limit: rejected, target kept, counted.
    ASSERT_EQ(b.tool->send(can::encodeSetpoint<double>(V3(0.0, 1.45, 0.0), 5)), hal::IoResult::Done);
    (void)b.fc.poll();
    EXPECT_EQ(b.fc.counters().setpointsRejected, 1u);
    EXPECT_NEAR(b.ctl.target()(1), -0.2, 1e-6);
    // The same counter again: a repeat, not applied.
    ASSERT_EQ(b.tool->send(can::encodeSetpoint<double>(V3(0.3, 0.3, 0.3), 5)), hal::IoResult::Done);
    (void)b.fc.poll();
    EXPECT_EQ(b.fc.setpointE2e().repeated, 1u);
    EXPECT_NEAR(b.ctl.target()(0), 0.1, 1e-6);
}

TEST(FcNode, StaleSensorMeansZeroMoments) {
    Bench b;
    b.fc.setArmed(true);
    b.sensors(V3(0.1, 0.1, 0.1), V3::Zero());
    ASSERT_EQ(b.fc.poll(), 1u);
    for (int k = 0; k < 3; ++k) b.fc.tick();  // within the 3-tick timeout the last sample is used
    auto cmd = b.lastCommand();
    ASSERT_TRUE(cmd);
    EXPECT_NE(cmd->moment[0], 0);
    b.fc.tick();  // the fourth tick without a new sample
    b.fc.tick();
    cmd = b.lastCommand();
    ASSERT_TRUE(cmd);
    EXPECT_EQ(cmd->moment, (std::array<std::int16_t, 3>{0, 0, 0}));
    EXPECT_GT(b.fc.loop().status().sensorMisses, 0u);
}

/// The IDs of the frames the tool port received since the last call, in order.
std::vector<std::uint32_t> framesSeen(hal::host::VirtualCanPort& port, std::vector<hal::CanFrame>* out = nullptr) {
    std::vector<std::uint32_t> ids;
    hal::CanFrame f;
    while (port.receive(f) == hal::IoResult::Done) {
        ids.push_back(f.id);
        if (out != nullptr) out->push_back(f);
    }
    return ids;
}

TEST(FcNode, AnnouncesTheTargetItFliesAtStartOnEveryChangeAndWithStatus) {
    Bench b;
    b.fc.setArmed(true);
    b.sensors(V3::Zero(), V3::Zero());
    (void)b.fc.poll();
    b.fc.tick();
    std::vector<hal::CanFrame> frames;
    // The first tick: FC_TARGET before the MOMENT_CMD it belongs to.
    EXPECT_EQ(framesSeen(*b.tool, &frames), (std::vector<std::uint32_t>{can::kFcTargetId, can::kMomentCommandId}));
    const auto first = can::unpackFcTarget(frames.at(0));
    ASSERT_TRUE(first);
    EXPECT_EQ(first->value, (std::array<std::int16_t, 3>{3000, 7000, 12000}));
    EXPECT_TRUE(can::e2eCrcOk(frames[0]));
    // An accepted SETPOINT: the next tick announces the new target before its command.
    ASSERT_EQ(b.tool->send(can::encodeSetpoint<double>(V3(0.1, -0.2, 0.5), 4)), hal::IoResult::Done);
    b.sensors(V3::Zero(), V3::Zero());
    (void)b.fc.poll();
    b.fc.tick();
    frames.clear();
    EXPECT_EQ(framesSeen(*b.tool, &frames), (std::vector<std::uint32_t>{can::kFcTargetId, can::kMomentCommandId}));
    EXPECT_EQ(can::unpackFcTarget(frames.at(0))->value, (std::array<std::int16_t, 3>{1000, -2000, 5000}));
    EXPECT_EQ(can::e2eCounterOf(frames[0]), 1);  // FC_TARGET's own alive counter, one step on
    // A refused one (pitch beyond the limit) announces nothing.
    ASSERT_EQ(b.tool->send(can::encodeSetpoint<double>(V3(0.0, 1.45, 0.0), 5)), hal::IoResult::Done);
    b.sensors(V3::Zero(), V3::Zero());
    (void)b.fc.poll();
    b.fc.tick();
    EXPECT_EQ(framesSeen(*b.tool), (std::vector<std::uint32_t>{can::kMomentCommandId}));
    // The status period (100 ticks from the start): FC_STATUS, FC_E2E, FC_HEALTH, FC_CAN, FC_TARGET.
    for (int k = 3; k < 99; ++k) b.fc.tick();
    (void)framesSeen(*b.tool);
    b.fc.tick();
    EXPECT_EQ(framesSeen(*b.tool), (std::vector<std::uint32_t>{can::kTelemSId, can::kTelemSdotId, can::kTelemEtaId,
                                                               can::kMomentCommandId, can::kFcStatusId, can::kFcE2eId,
                                                               can::kFcHealthId, can::kFcCanId, can::kFcTargetId}));
}

TEST(FcNode, ModeIsFailsafeWhileArmedWithoutAUsableSample) {
    Bench b;
    b.fc.setArmed(true);
    EXPECT_EQ(b.fc.mode(), node::FcMode::Armed);
    b.sensors(V3::Zero(), V3::Zero());
    (void)b.fc.poll();
    for (int k = 0; k < 4; ++k) b.fc.tick();  // the sample, then 3 ticks within the timeout
    EXPECT_EQ(b.fc.mode(), node::FcMode::Armed);
    b.fc.tick();  // older than 3 ticks: zero moments, failsafe
    EXPECT_EQ(b.fc.mode(), node::FcMode::Failsafe);
    // FC_STATUS says so.
    std::vector<hal::CanFrame> frames;
    for (int k = 5; k < 100; ++k) {
        b.fc.tick();
        (void)framesSeen(*b.tool, &frames);
    }
    std::optional<can::FcStatusRaw> st;
    for (const auto& f : frames) {
        if (const auto s = can::unpackFcStatus(f)) st = s;
    }
    ASSERT_TRUE(st);
    EXPECT_EQ(st->mode, static_cast<std::uint8_t>(node::FcMode::Failsafe));
    EXPECT_TRUE(st->faults & can::fault::kSensorTimeout);
    // A fresh sample: armed again at once.
    b.sensors(V3::Zero(), V3::Zero());
    (void)b.fc.poll();
    b.fc.tick();
    EXPECT_EQ(b.fc.mode(), node::FcMode::Armed);
    // Disarmed, a missing sample is not a failsafe: nothing is flying.
    b.fc.setArmed(false);
    for (int k = 0; k < 10; ++k) b.fc.tick();
    EXPECT_EQ(b.fc.mode(), node::FcMode::Disarmed);
}

// ---- sensors imu: the FC flies its own estimate --------------------------------------------------

/// The FC node with sensors imu; the test plays the IMU (IMU_GYRO + IMU_ACCEL pairs, MAG).
struct ImuBench {
    hal::host::SimClock clock;
    hal::host::VirtualCanNetwork net{&clock};
    hal::host::VirtualCanPort* fcPort = net.attach();
    hal::host::VirtualCanPort* tool = net.attach();
    sim::SilConfig cfg = sim::defaultConfig();
    node::FcConfig fcCfg = [this] {
        node::FcConfig n = cfg.fc;
        n.sensors = node::SensorSource::Imu;
        n.imuRateHz = 0.0;  // one pair per tick, dt 1 ms: alignTime 0.1 s is 100 pairs
        return n;
    }();
    control::FuzzySmc<float> ctl = control::makeController<control::FuzzySmc<float>>(cfg.controller());
    node::RangeCheckHooks<control::ControllerKind::Fsmc> hooks;
    node::FcNode<control::FuzzySmc<float>> fc{fcCfg, *fcPort, clock, ctl, hooks};
    can::AliveCounter imuCounter, magCounter;
    int k = 0;

    /// One IMU pair at rest with attitude (phi, theta); the gyro and accelerometer dither by one
    /// LSB (a sensor's noise: a bit-for-bit repeat is a stuck sensor).
    void imu(double phi = 0.0, double theta = 0.0, bool dither = true) {
        const double g = 9.80665;
        const float d = dither ? ((k % 2 == 0) ? 1e-3f : -1e-3f) : 0.0f;
        const std::array<float, 3> gyro{d, -d, d};
        const std::array<float, 3> accel{static_cast<float>(g * std::sin(theta)),
                                         static_cast<float>(-g * std::sin(phi) * std::cos(theta)),
                                         static_cast<float>(-g * std::cos(phi) * std::cos(theta)) + 5.0f * d};
        const std::uint8_t c = imuCounter.take();
        ASSERT_EQ(tool->send(can::encodeImuGyro(gyro, c)), hal::IoResult::Done);
        ASSERT_EQ(tool->send(can::encodeImuAccel(accel, c)), hal::IoResult::Done);
        ++k;
    }
    /// One period: an IMU pair, poll, tick; the frames the FC sent.
    std::vector<hal::CanFrame> step(double phi = 0.0, double theta = 0.0, bool dither = true) {
        clock.set(static_cast<std::uint64_t>(k) * 1000u);
        imu(phi, theta, dither);
        EXPECT_EQ(fc.poll(), 1u);
        fc.tick();
        std::vector<hal::CanFrame> out;
        hal::CanFrame f;
        while (tool->receive(f) == hal::IoResult::Done) out.push_back(f);
        return out;
    }
    static std::optional<can::MomentCommandRaw> commandIn(const std::vector<hal::CanFrame>& frames) {
        std::optional<can::MomentCommandRaw> c;
        for (const auto& f : frames) {
            if (f.id == can::kMomentCommandId) c = can::unpackMomentCommand(f);
        }
        return c;
    }
    static std::optional<can::FcStatusRaw> statusIn(const std::vector<hal::CanFrame>& frames) {
        std::optional<can::FcStatusRaw> s;
        for (const auto& f : frames) {
            if (f.id == can::kFcStatusId) s = can::unpackFcStatus(f);
        }
        return s;
    }
};

TEST(FcNodeImu, TicksOnImuPairsAlignsThenFliesTheEstimate) {
    ImuBench b;
    b.fc.setArmed(true);
    // Aligning (100 pairs): no attitude, zero moments, mode failsafe while armed.
    for (int i = 0; i < 99; ++i) {
        const auto frames = b.step(0.3, -0.2);
        ASSERT_EQ(b.commandIn(frames)->moment, (std::array<std::int16_t, 3>{0, 0, 0})) << i;
        ASSERT_EQ(b.fc.mode(), node::FcMode::Failsafe) << i;
    }
    EXPECT_FALSE(b.fc.estimate().aligned);
    EXPECT_TRUE(b.fc.estimate().valid);
    for (int i = 99; i < 120; ++i) (void)b.step(0.3, -0.2);
    EXPECT_EQ(b.fc.mode(), node::FcMode::Armed);
    EXPECT_TRUE(b.fc.loop().lastTickHadSample());
    // The loop flies the estimate: the tilt of the accelerometer within the estimator's accuracy
    // on a dithered sample (IMU_ACCEL's 5e-3 m/s^2 LSB: 5e-4 rad).
    const node::EstimateReport e = b.fc.estimate();
    EXPECT_TRUE(e.aligned);
    EXPECT_NEAR(e.phi, 0.3, 2e-3);
    EXPECT_NEAR(e.theta, -0.2, 2e-3);
    EXPECT_NEAR(e.psi, 0.0, 2e-3);
    // The law's sliding variable of the last tick is the one of that attitude: S = omega + lambda e,
    // e = estimate - target (0.3, 0.7, 1.2 from the bench's default target), omega ~ 0.
    const auto& o = b.fc.loop().lastOutput();
    const auto lambda = b.cfg.controller().lambda;
    EXPECT_NEAR(o.s(0), lambda[0] * (0.3 - b.ctl.target()(0)), 0.02);
    EXPECT_NEAR(o.s(1), lambda[1] * (-0.2 - b.ctl.target()(1)), 0.02);
    EXPECT_EQ(b.fc.samples(), 120u);
    EXPECT_EQ(b.fc.counters().unpairedSensorFrames, 0u);
    EXPECT_EQ(b.fc.estimatedAttitude().imuSamples(), 120u);
    EXPECT_EQ(b.fc.imuGyroE2e().initial + b.fc.imuGyroE2e().ok, 120u);
    EXPECT_EQ(b.fc.imuAccelE2e().initial + b.fc.imuAccelE2e().ok, 120u);
}

TEST(FcNodeImu, AttitudeAndRatesAreIgnoredAndCountedAndImuFramesUnderState) {
    ImuBench b;
    ASSERT_EQ(b.tool->send(can::encodeAttitude<double>(V3(0.1, 0.2, 0.3), 0)), hal::IoResult::Done);
    ASSERT_EQ(b.tool->send(can::encodeRates<double>(V3::Zero(), 0)), hal::IoResult::Done);
    EXPECT_EQ(b.fc.poll(), 0u);
    EXPECT_EQ(b.fc.counters().sensorIgnored, 2u);
    EXPECT_EQ(b.fc.attitudeE2e().ok, 0u);  // not even checked
    // An IMU_GYRO whose IMU_ACCEL has another counter: no pair, counted when the next pair comes.
    ASSERT_EQ(b.tool->send(can::encodeImuGyro(std::array<float, 3>{0, 0, 0}, 0)), hal::IoResult::Done);
    ASSERT_EQ(b.tool->send(can::encodeImuAccel(std::array<float, 3>{0, 0, -9.8f}, 1)), hal::IoResult::Done);
    EXPECT_EQ(b.fc.poll(), 0u);
    EXPECT_EQ(b.fc.counters().unpairedSensorFrames, 1u);
    // A MAG frame goes to the estimator.
    ASSERT_EQ(b.tool->send(can::encodeMag(std::array<float, 3>{0.2f, 0.0f, 0.4f}, 0)), hal::IoResult::Done);
    EXPECT_EQ(b.fc.poll(), 0u);
    EXPECT_EQ(b.fc.counters().magSamples, 1u);
    EXPECT_EQ(b.fc.estimatedAttitude().estimator().counters().magSamples, 1u);
    // The other way round: sensors state ignores the raw frames (and flies ATTITUDE + RATES).
    Bench s;
    ASSERT_EQ(s.tool->send(can::encodeImuGyro(std::array<float, 3>{0, 0, 0}, 0)), hal::IoResult::Done);
    ASSERT_EQ(s.tool->send(can::encodeImuAccel(std::array<float, 3>{0, 0, -9.8f}, 0)), hal::IoResult::Done);
    ASSERT_EQ(s.tool->send(can::encodeMag(std::array<float, 3>{0.2f, 0.0f, 0.4f}, 0)), hal::IoResult::Done);
    EXPECT_EQ(s.fc.poll(), 0u);
    EXPECT_EQ(s.fc.counters().sensorIgnored, 3u);
    EXPECT_FALSE(s.fc.estimate().valid);
    EXPECT_EQ(s.fc.estimatedAttitude().imuSamples(), 0u);
}

TEST(FcNodeImu, AStuckGyroIsTheFailsafeWithTheEstimatorBitInFcStatus) {
    ImuBench b;
    b.fc.setArmed(true);
    for (int i = 0; i < 150; ++i) (void)b.step();
    ASSERT_EQ(b.fc.mode(), node::FcMode::Armed);
    // The gyro (and accelerometer) repeat their sample bit for bit: after stuckTime (0.1 s, 100
    // samples) the estimator flags it, the loop has no attitude: zero moments, failsafe.
    int failsafeAt = -1;
    std::optional<can::FcStatusRaw> status;
    for (int i = 0; i < 200; ++i) {
        const auto frames = b.step(0.0, 0.0, false);
        if (failsafeAt < 0 && b.fc.mode() == node::FcMode::Failsafe) failsafeAt = i;
        if (failsafeAt >= 0) {
            ASSERT_EQ(b.commandIn(frames)->moment, (std::array<std::int16_t, 3>{0, 0, 0})) << i;
        }
        if (const auto s = b.statusIn(frames)) status = s;
    }
    EXPECT_GE(failsafeAt, 98);
    EXPECT_LE(failsafeAt, 101);
    EXPECT_NE(b.fc.estimatedAttitude().faults() & estimation::kEstGyroStuck, 0);
    ASSERT_TRUE(status);
    EXPECT_EQ(status->mode, static_cast<std::uint8_t>(node::FcMode::Failsafe));
    EXPECT_NE(status->faults & node::kEstimatorFault, 0);
    EXPECT_NE(status->faults & can::fault::kSensorTimeout, 0);  // the loop had no sample
    // The 99 ticks of the alignment (no attitude yet) and the stuck ones.
    EXPECT_EQ(b.fc.counters().estimatorFailsafeTicks, 99u + static_cast<std::uint64_t>(200 - failsafeAt));
    // The gyro moves again: the estimate flies at once.
    (void)b.step();
    EXPECT_EQ(b.fc.mode(), node::FcMode::Armed);
}

TEST(VehicleNode, TheReferenceColumnsAreTheTargetTheFcFlies) {
    // The issue a user found with cansend and fsmc-plant: retargeted in flight, the trajectory must
    // show the FC's target, switching the step the FC's commands did. Here in lock-step: a tool
    // sends a SETPOINT during step 2000.
    sim::SilConfig cfg = sim::defaultConfig();
    cfg.transport = sim::Transport::Can;
    cfg.duration = 8.0;
    cfg.noiseDbw.reset();
    hal::host::SimClock clock;
    hal::host::VirtualCanNetwork net{&clock};
    auto* fcPort = net.attach();
    auto* vehPort = net.attach();
    auto* tool = net.attach();
    fcPort->setFilters(can::kFcNodeFilters);
    vehPort->setFilters(can::kVehicleNodeFilters);
    auto ctl = control::makeController<control::FuzzySmc<float>>(cfg.controller());
    node::RangeCheckHooks<control::ControllerKind::Fsmc> hooks;
    node::FcNode<control::FuzzySmc<float>> fc(cfg.fc, *fcPort, clock, ctl, hooks);
    sim::VehicleNode vehicle(cfg, *vehPort);
    const V3 newTarget(-0.2, 0.1, 0.7);
    (void)sim::runSteps(
        vehicle, sim::tickCount(cfg),
        [&](std::int64_t k) {
            clock.set(sim::stepMicros(cfg, k));
            if (k == 2000) {
                ASSERT_EQ(tool->send(can::encodeSetpoint<double>(newTarget, 1)), hal::IoResult::Done);
            }
        },
        [&](std::int64_t) {
            (void)fc.poll();
            fc.tick();
        },
        sim::kNoWait);
    const auto& rows = vehicle.rows();
    ASSERT_EQ(rows.size(), 8000u);
    for (std::size_t k = 0; k < rows.size(); ++k) {
        // Exactly the decimal values (FC_TARGET decodes by division: 0.7, not 0.7000000000000001).
        ASSERT_EQ(rows[k].ref, k < 2000 ? V3(0.3, 0.7, 1.2) : newTarget) << k;
    }
    EXPECT_EQ(vehicle.counters().targetFrames, 1u + 80u + 1u);  // start, 10 Hz, the change
    const sim::RunMetrics m = sim::computeMetrics(rows);
    for (std::size_t a = 0; a < 3; ++a) {
        EXPECT_EQ(m.axes[a].target, newTarget(static_cast<Eigen::Index>(a)));
        ASSERT_TRUE(m.axes[a].settlingTime.has_value()) << a;
        EXPECT_GT(*m.axes[a].settlingTime, 2.0) << a;  // settled on the new target after the change
        EXPECT_LT(*m.axes[a].settlingTime, 6.0) << a;
    }
}

TEST(VehicleNode, RejectsCorruptedCommandsAndNeverAppliesThem) {
    sim::SilConfig cfg = sim::defaultConfig();
    cfg.duration = 0.01;
    hal::host::VirtualCanNetwork net;
    auto* veh = net.attach();
    auto* fc = net.attach();
    sim::VehicleNode v(cfg, *veh);
    hal::CanFrame good = can::encodeMomentCommand(V3f(0.01f, 0.02f, 0.03f), 0);
    hal::CanFrame badCrc = can::encodeMomentCommand(V3f(1.0f, 1.0f, 1.0f), 1);
    badCrc.data[7] ^= 0x5A;
    ASSERT_EQ(fc->send(good), hal::IoResult::Done);
    ASSERT_EQ(fc->send(badCrc), hal::IoResult::Done);
    EXPECT_TRUE(v.poll());
    EXPECT_EQ(v.counters().commandsApplied, 1u);
    EXPECT_EQ(v.counters().commandsRejected, 1u);
    EXPECT_EQ(v.commandE2e().wrongCrc, 1u);
    v.step();
    EXPECT_NEAR(v.rows().back().applied(2), 0.03, 1e-9);  // the corrupted 1 N m never acted
}

TEST(CanTransport, LockStepOverFramesFliesThePaperScenario) {
    sim::SilConfig cfg = sim::defaultConfig();
    cfg.transport = fsmc::sim::Transport::Can;
    const sim::SilResult r = sim::runSil(cfg);
    const sim::RunMetrics m = sim::computeMetrics(r.rows);
    EXPECT_TRUE(m.allSettledBy6s);
    EXPECT_EQ(r.vehicle.commandsApplied, 10000u);
    EXPECT_EQ(r.vehicle.stepsWithoutCommand, 0u);
    EXPECT_EQ(r.loopStatus.sensorMisses, 0u);
    // Frames: 3 per tick (ATTITUDE, RATES, MOMENT), 3 telemetry at 100 Hz, 5 status at 10 Hz
    // (FC_STATUS, FC_E2E, FC_HEALTH, FC_CAN, FC_TARGET) and the FC_TARGET of the first tick.
    EXPECT_EQ(r.framesOnWire, 30000u + 3000u + 500u + 1u);
    EXPECT_EQ(r.vehicle.targetFrames, 101u);
    // Against the HAL transport (float sensor, exact internals): the int16 sensor frames
    // (1e-4 rad, 1e-3 rad/s) change the run by little.
    cfg.transport = fsmc::sim::Transport::Hal;
    const sim::SilResult h = sim::runSil(cfg);
    double worst = 0;
    for (std::size_t k = 0; k < r.rows.size(); ++k) worst = std::max(worst, (r.rows[k].euler - h.rows[k].euler).cwiseAbs().maxCoeff());
    EXPECT_LT(worst, 2e-3);
    EXPECT_GT(worst, 0.0);
}

}  // namespace
