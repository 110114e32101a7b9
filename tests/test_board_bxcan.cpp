// The bxCAN images' composition flown on the host (sim_host/board/): the link, the protocol's
// node and the bxCAN driver as the images build them, against the register-level model of the
// peripheral, the vehicle on the virtual bus. QEMU has no bxCAN: these are the tests that say the
// real-bus images work.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <stdexcept>
#include <string>

#include "fsmc/node/dronecan_fc_node.hpp"
#include "fsmc/sim/board_run.hpp"
#include "fsmc/sim/metrics.hpp"
#include "fsmc/sim/run_record.hpp"
#include "fsmc/sim/sil_runner.hpp"

namespace {

using namespace fsmc::sim;

std::string golden(const std::string& name) {
    std::ifstream f(std::string(FSMC_SOURCE_DIR) + "/tests/golden/" + name);
    std::string s;
    f >> s;
    return s;
}

SilConfig fsmcCan(Numeric numeric) {
    SilConfig c = defaultConfig();
    c.noiseDbw.reset();
    c.numeric = numeric;
    c.transport = Transport::Can;
    return c;
}

SilConfig dronecanCan(Numeric numeric, double duration) {
    SilConfig c = fsmcCan(numeric);
    c.protocol = Protocol::Dronecan;
    c.fc.controller.dt = 0.002;
    c.substeps = 2;
    c.duration = duration;
    return c;
}

/// The board run with the command-stream digest (the recorder's taps, as runSilRecorded has them).
BoardRunResult recorded(const SilConfig& c, const BoardRunOptions& o = {}) {
    RunRecorder rec(RecordOptions{});
    BoardRunResult r = runBoard(c, o, rec.taps());
    rec.finish(r.sil);
    return r;
}

TEST(BoardBxcan, FsmcQ16PaperScenarioIsTheRecordedCommandStream) {
    const std::string want = golden("q16_paper_nonoise_can.sha256");
    ASSERT_EQ(want.size(), 64u);
    const BoardRunResult r = recorded(fsmcCan(Numeric::Q16));
    EXPECT_EQ(r.sil.commandStreamSha256, want);
    EXPECT_EQ(r.sampleLessTicks, 0u);
    EXPECT_EQ(r.failsafeTicks, 0u);
    ASSERT_EQ(r.interfaces.size(), 1u);
    EXPECT_EQ(r.interfaces[0].driver.errorState, fsmc::hal::BusErrorState::Active);
    EXPECT_EQ(r.interfaces[0].driver.txTimedOut, 0u);
    EXPECT_EQ(r.interfaces[0].driver.rxOverflows, 0u);
    // Every tick's MOMENT_CMD reached the vehicle in its own step.
    EXPECT_EQ(r.commandsApplied, 10000u);
}

TEST(BoardBxcan, DronecanQ16IsTheRecordedCommandStream) {
    const std::string want = golden("dronecan_q16_nonoise_2s.sha256");
    ASSERT_EQ(want.size(), 64u);
    const BoardRunResult r = recorded(dronecanCan(Numeric::Q16, 2.0));
    EXPECT_EQ(r.sil.commandStreamSha256, want);
    EXPECT_EQ(r.failsafeTicks, 0u);
    for (const BoardInterfaceReport& i : r.interfaces) {
        EXPECT_EQ(i.driver.rxOverflows, 0u);
        EXPECT_EQ(i.driver.errorState, fsmc::hal::BusErrorState::Active);
    }
}

SilConfig onRawSamples(SilConfig c) {
    c.fc.sensors = fsmc::node::SensorSource::Imu;
    return c;
}

TEST(BoardBxcan, DronecanQ16OnRawSamplesIsTheRecordedCommandStream) {
    // fsmc-fw-bxcan-dronecan-q16-imu: ahrs.RawIMU's seven frames every period (and
    // MagneticFieldStrength2 at 100 Hz) through the model's three-deep FIFO 0 and the driver's
    // ring, the Q16 estimator in the node. The same file pil.dronecan_q16_imu (M4) and
    // pil.stm32f2_dronecan_q16_imu (M3) hold the images to in QEMU, and the host's in-process run
    // gives it too: Q16 bit-exact on the host, the bxCAN composition, M4 and M3. The node ticks
    // when RawIMU completes; the vehicle's MagneticFieldStrength2 goes on the wire ahead of it (the
    // same priority, the lower type ID), so each step's field is taken before the tick, as in the
    // lock-step runs (behind RawIMU it came 0.1 ms after the tick and the stream was another).
    const std::string want = golden("dronecan_q16_imu_nonoise_2s.sha256");
    ASSERT_EQ(want.size(), 64u) << "tests/golden/dronecan_q16_imu_nonoise_2s.sha256 is missing";
    SilConfig c = onRawSamples(dronecanCan(Numeric::Q16, 2.0));
    c.fc.controller.dt = fsmc::node::kDronecanImuPeriodS;  // one RawIMU a tick at 250 Hz: the bus's 60 % rule
    const BoardRunResult r = recorded(c);
    EXPECT_EQ(r.sil.commandStreamSha256, want);
    EXPECT_EQ(runSilRecorded(c, {}, false).commandStreamSha256, want);
    EXPECT_EQ(r.ticks, 500u);
    EXPECT_EQ(r.sampleLessTicks, 0u);  // a tick per RawIMU, none timed
    EXPECT_EQ(r.commandsApplied, 1000u);  // 500 ticks, an ArrayCommand of two frames each
    // The rows carry the FC's estimate as the in-process run's do, step for step.
    const SilResult s = runSil(c);
    ASSERT_EQ(r.sil.rows.size(), s.rows.size());
    for (std::size_t k = 0; k < s.rows.size(); k += 7) {
        ASSERT_TRUE(r.sil.rows[k].hasEstimate) << k;
        EXPECT_EQ(r.sil.rows[k].estEuler, s.rows[k].estEuler) << k;
        EXPECT_EQ(r.sil.rows[k].estBias, s.rows[k].estBias) << k;
    }
    for (const BoardInterfaceReport& i : r.interfaces) {
        EXPECT_EQ(i.driver.rxOverflows, 0u);  // seven frames a period: the ring keeps up
        EXPECT_EQ(i.driver.errorState, fsmc::hal::BusErrorState::Active);
    }
    // The state image's stream is another one: the hash sees the sensor source.
    EXPECT_NE(recorded(dronecanCan(Numeric::Q16, 2.0)).sil.commandStreamSha256, want);
}

TEST(BoardBxcan, FsmcQ16OnRawSamplesHostRunIsTheRecordedCommandStream) {
    // What pil.q16_imu and pil.stm32f2_q16_imu hold the fsmc-fw-q16-imu images to: the host's
    // in-process run over the virtual bus (IMU_GYRO + IMU_ACCEL each tick, MAG at 100 Hz), 2 s.
    const std::string want = golden("q16_imu_nonoise_can_2s.sha256");
    ASSERT_EQ(want.size(), 64u) << "tests/golden/q16_imu_nonoise_can_2s.sha256 is missing";
    SilConfig c = onRawSamples(fsmcCan(Numeric::Q16));
    c.duration = 2.0;
    EXPECT_EQ(runSilRecorded(c, {}, false).commandStreamSha256, want);
}

TEST(BoardBxcan, RawSamplesAreFlownByTheDronecanQ16CompositionOnly) {
    // The host builds one composition on raw samples (the flight image fsmc-fw-bxcan-dronecan-q16-imu):
    // another is refused with one sentence, not flown on the state image.
    SilConfig dronecanFloat = onRawSamples(dronecanCan(Numeric::Float, 0.1));
    dronecanFloat.fc.controller.dt = 0.004;
    for (const SilConfig& c : {onRawSamples(fsmcCan(Numeric::Q16)), dronecanFloat}) {
        try {
            (void)runBoard(c);
            ADD_FAILURE() << "no refusal";
        } catch (const std::invalid_argument& e) {
            EXPECT_NE(std::string(e.what()).find("fsmc-fw-bxcan-dronecan-q16-imu"), std::string::npos) << e.what();
        }
    }
    BoardRunOptions f205;
    f205.board = BoardKind::Stm32f205;
    SilConfig m3 = onRawSamples(dronecanCan(Numeric::Q16, 0.1));
    m3.fc.controller.dt = 0.004;
    EXPECT_THROW((void)runBoard(m3, f205), std::invalid_argument);
}

TEST(BoardBxcan, FloatImageFliesTheSilsTrajectory) {
    // The same frames as the SIL's virtual bus, so the same trajectory, row for row.
    const SilConfig c = fsmcCan(Numeric::Float);
    const BoardRunResult b = runBoard(c);
    const SilResult s = runSil(c);
    ASSERT_EQ(b.sil.rows.size(), s.rows.size());
    for (std::size_t k = 0; k < s.rows.size(); k += 101) {
        EXPECT_EQ(b.sil.rows[k].euler, s.rows[k].euler) << k;
    }
}

}  // namespace

namespace {

BoardRunResult withFault(BoardBusFault::Kind kind, double t0, double t1, int count = 0) {
    BoardRunOptions o;
    BoardBusFault f;
    f.kind = kind;
    f.t0 = t0;
    f.t1 = t1;
    f.count = count;
    o.faults.push_back(f);
    SilConfig c = fsmcCan(Numeric::Q16);
    c.duration = 3.0;
    return runBoard(c, o);
}

TEST(BoardBxcan, BitErrorsAreRetransmittedWithoutLosingACommand) {
    // 20 bit errors in a row at t = 1 s: TEC climbs by 8 per error to 160 (error-passive from
    // 128), each frame is sent again (NART = 0), and 1 per success brings it back to 0.
    const BoardRunResult r = withFault(BoardBusFault::Kind::BitErrors, 1.0, 1.0, 20);
    EXPECT_EQ(r.interfaces[0].maxTec, 160u);
    EXPECT_EQ(r.interfaces[0].driver.txErrorCount, 0u);
    EXPECT_EQ(r.interfaces[0].driver.errorState, fsmc::hal::BusErrorState::Active);
    EXPECT_EQ(r.interfaces[0].busOffEntries, 0u);
    EXPECT_EQ(r.commandsApplied, 3000u);  // every tick's command, in its own step
    EXPECT_EQ(r.failsafeTicks, 0u);
}

TEST(BoardBxcan, StuckDominantBusGoesBusOffRecoversAndTheFcFailsSafeMeanwhile) {
    const BoardRunResult r = withFault(BoardBusFault::Kind::StuckDominant, 1.0, 1.1);
    const BoardInterfaceReport& i = r.interfaces[0];
    EXPECT_EQ(i.busOffEntries, 1u);
    EXPECT_EQ(i.driver.busOffEntries, 1u);  // the driver saw it through its status interrupt
    EXPECT_EQ(i.recoveries, 1u);             // ABOM: 128 x 11 recessive bits after the release
    EXPECT_EQ(i.driver.errorState, fsmc::hal::BusErrorState::Active);
    EXPECT_EQ(i.driver.txErrorCount, 0u);
    // No sample for 100 ms: the timed ticks (every 1.5 periods) find the sensor timed out and
    // command the fail-safe; the samples come back after the recovery.
    EXPECT_GT(r.sampleLessTicks, 60u);
    EXPECT_LT(r.sampleLessTicks, 70u);
    EXPECT_GT(r.failsafeTicks, 55u);
    EXPECT_LE(r.failsafeTicks, r.sampleLessTicks);
    // The first command after the release: the recovery's 1.408 ms (1,408 bit times at 1 Mbit/s),
    // then the next step's sample and tick; the vehicle applies it at the end of that step.
    EXPECT_GE(r.recoverySeconds, 0.001408);
    EXPECT_LE(r.recoverySeconds, 0.003);
    // On the wire: the first frame after the release ends 1,408 bit times plus a frame later.
    EXPECT_GE(r.firstFrameSeconds, 0.001408);
    EXPECT_LE(r.firstFrameSeconds, 0.0016);
    // No command of the stuck window reaches the vehicle after the recovery: each had a deadline
    // of one period and was dropped or aborted in its mailbox (the fsmc node's frames use sendBy).
    // (Measured: 88 frames timed out, the 66 timed ticks' commands and status frames; 2,898
    // commands applied, none from 1.0 s to 1.1 s.)
    EXPECT_GE(i.driver.txTimedOut, r.sampleLessTicks);
    EXPECT_LE(i.driver.txTimedOut, 110u);
    EXPECT_GE(r.commandsApplied, 2890u);
    EXPECT_LE(r.commandsApplied, 2900u);
}

TEST(BoardBxcan, DisconnectedBusStaysErrorPassiveWithoutBusOff) {
    // Alone on a cut wire every frame misses its acknowledgement: TEC stops at 128 (ISO
    // 11898-1's acknowledge-error exception), no bus-off, and the flight resumes on reconnection.
    const BoardRunResult r = withFault(BoardBusFault::Kind::Disconnected, 1.0, 1.1);
    EXPECT_EQ(r.interfaces[0].maxTec, 128u);
    EXPECT_EQ(r.interfaces[0].busOffEntries, 0u);
    EXPECT_GT(r.failsafeTicks, 55u);
    EXPECT_GE(r.recoverySeconds, 0.0);
    EXPECT_LE(r.recoverySeconds, 0.002);
}

}  // namespace

namespace {

TEST(BoardBxcan, DronecanFliesOnCan2WhenCan1IsCut) {
    // DroneCAN's redundant transport on the board's two controllers: every transfer on both, the
    // vehicle's on both; CAN1's wire cut at 1 s for the rest of the run. The node switches to
    // CAN2 after its interface-switch delay and the flight goes on.
    const SilConfig c = dronecanCan(Numeric::Q16, 3.0);
    const BoardRunResult both = runBoard(c);
    BoardRunOptions o;
    BoardBusFault f;
    f.kind = BoardBusFault::Kind::Disconnected;
    f.interface = 0;
    f.t0 = 1.0;
    f.t1 = 10.0;
    o.faults.push_back(f);
    const BoardRunResult cut = runBoard(c, o);
    ASSERT_EQ(cut.interfaces.size(), 2u);
    EXPECT_EQ(cut.interfaces[0].driver.errorState, fsmc::hal::BusErrorState::Passive);  // no acknowledgement
    EXPECT_EQ(cut.interfaces[1].driver.errorState, fsmc::hal::BusErrorState::Active);
    EXPECT_EQ(cut.failsafeTicks, 0u);
    double worst = 0.0;
    ASSERT_EQ(cut.sil.rows.size(), both.sil.rows.size());
    for (std::size_t k = 0; k < both.sil.rows.size(); ++k) {
        for (int i = 0; i < 3; ++i) worst = std::max(worst, std::abs(cut.sil.rows[k].euler[i] - both.sil.rows[k].euler[i]));
    }
    // Measured: the FC loses no sample (the copy on CAN2 arrives as CAN1's 2 ms of silence end);
    // the vehicle's ESC side, listening to CAN1 as well, switches after its own 2 ms and misses
    // one ArrayCommand (two frames): the plant holds the previous one for a period. The bound is
    // float16's resolution of the transferred attitude.
    EXPECT_EQ(cut.sampleLessTicks, 0u);
    EXPECT_EQ(cut.commandsApplied, both.commandsApplied - 2u);
    EXPECT_LE(worst, 1.0 / 4096.0);
}

}  // namespace

namespace {

TEST(BoardBxcan, Stm32f205CompositionAtItsOwnBitTimingGivesTheSameStreams) {
    // The F205's APB1 of 30 MHz: 15 quanta per bit (CAN_BTR 0x001B0001); the model times every
    // bit from BTR and that clock, so a wrong timing would be another bit rate here.
    BoardRunOptions o;
    o.board = BoardKind::Stm32f205;
    RunRecorder rec(RecordOptions{});
    BoardRunResult r = runBoard(fsmcCan(Numeric::Q16), o, rec.taps());
    rec.finish(r.sil);
    EXPECT_EQ(r.sil.commandStreamSha256, golden("q16_paper_nonoise_can.sha256"));
    EXPECT_EQ(r.commandsApplied, 10000u);
    RunRecorder rec2(RecordOptions{});
    BoardRunResult d = runBoard(dronecanCan(Numeric::Q16, 2.0), o, rec2.taps());
    rec2.finish(d.sil);
    EXPECT_EQ(d.sil.commandStreamSha256, golden("dronecan_q16_nonoise_2s.sha256"));
    BoardRunOptions f = o;
    f.faults.push_back(BoardBusFault{BoardBusFault::Kind::StuckDominant, 0, 1.0, 1.1, 0});
    SilConfig c = fsmcCan(Numeric::Q16);
    c.duration = 2.0;
    const BoardRunResult s = runBoard(c, f);
    EXPECT_EQ(s.interfaces[0].recoveries, 1u);
    EXPECT_GE(s.firstFrameSeconds, 0.001408);  // 1,408 bit times at 1 Mbit/s, whatever the clock
    EXPECT_LE(s.firstFrameSeconds, 0.0016);
}

TEST(BoardBxcan, DronecanKeepsFlyingOnCan1WhileCan2IsBusOffAndTakesCan2BackAfterASecond) {
    // CAN2 stuck dominant for 100 ms: bus-off after 32 attempts, the node marks it failed
    // (error-passive first) and sends on CAN1 alone; what was queued for CAN2 meets its deadline
    // (a command's is one period, 2 ms) and is dropped or aborted in its mailbox. After the
    // release CAN2 recovers (1,408 bit times) and the node takes it back after 1 s of health.
    SilConfig c = dronecanCan(Numeric::Q16, 3.0);
    const BoardRunResult clean = runBoard(c);
    BoardRunOptions o;
    // From 1.05 s: clear of the node's timers at 1.0 s (NodeStatus, SafetyState, ArmingStatus, whose
    // deadlines of 1 and 0.5 s would let the frames queued for CAN2 at 1.000 s wait out the fault in
    // its mailboxes and leave after the recovery, before the node takes CAN2 back).
    o.faults.push_back(BoardBusFault{BoardBusFault::Kind::StuckDominant, 1, 1.05, 1.15, 0});
    const BoardRunResult r = runBoard(c, o);
    ASSERT_EQ(r.interfaces.size(), 2u);
    const BoardInterfaceReport& can2 = r.interfaces[1];
    EXPECT_EQ(can2.busOffEntries, 1u);
    EXPECT_EQ(can2.recoveries, 1u);
    EXPECT_EQ(can2.driver.busOffEntries, 1u);
    EXPECT_GE(can2.driver.txTimedOut, 1u);
    EXPECT_EQ(can2.driver.errorState, fsmc::hal::BusErrorState::Active);
    EXPECT_EQ(r.interfaces[0].driver.txTimedOut, 0u);
    EXPECT_EQ(r.failsafeTicks, 0u);
    EXPECT_EQ(r.sampleLessTicks, 0u);
    ASSERT_EQ(r.sil.rows.size(), clean.sil.rows.size());
    for (std::size_t k = 0; k < r.sil.rows.size(); k += 7) EXPECT_EQ(r.sil.rows[k].euler, clean.sil.rows[k].euler) << k;
    // CAN1 never stopped; CAN2 carries frames again once the node has taken it back.
    EXPECT_LE(r.interfaces[0].firstFrameSeconds, 0.002);
    EXPECT_GE(can2.firstFrameSeconds, 1.0);
    EXPECT_LE(can2.firstFrameSeconds, 1.01);
}

}  // namespace

namespace {

TEST(BoardBxcan, DronecanFloatImageFliesThePapersTenSecondsAsTheSilOnTwoBuses) {
    // The whole paper scenario in DroneCAN through the model, on CAN1 and CAN2: the SIL's
    // trajectory on two virtual buses, row for row (the same transfers, each taken once).
    SilConfig c = dronecanCan(Numeric::Float, 10.0);
    const BoardRunResult b = runBoard(c);
    c.dronecanInterfaces = 2;
    const SilResult s = runSil(c);
    ASSERT_EQ(b.sil.rows.size(), s.rows.size());
    for (std::size_t k = 0; k < s.rows.size(); k += 53) EXPECT_EQ(b.sil.rows[k].euler, s.rows[k].euler) << k;
    EXPECT_EQ(b.failsafeTicks, 0u);
    EXPECT_EQ(b.commandsApplied, 10000u);  // 5,000 ticks, an ArrayCommand of two frames each
}

}  // namespace
