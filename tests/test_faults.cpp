// Fault injection on the CAN transport, the paper's scenario with the fuzzy SMC: lost and delayed
// commands, corrupted frames, a sensor blackout, bursts of bus-off, a stuck sensor, a noisy sensor.
#include "fsmc/can/e2e.hpp"
#include "fsmc/can/protocol.hpp"
#include "fsmc/hal/host/sim_io.hpp"
#include "fsmc/hal/host/virtual_can_bus.hpp"
#include "fsmc/node/fc_node.hpp"
#include "fsmc/sim/config_json.hpp"
#include "fsmc/sim/controller_factory.hpp"
#include "fsmc/sim/fault_injection.hpp"
#include "fsmc/sim/lockstep.hpp"
#include "fsmc/sim/metrics.hpp"
#include "fsmc/sim/run_outputs.hpp"
#include "fsmc/sim/sil_config.hpp"
#include "fsmc/sim/sil_runner.hpp"
#include "fsmc/sim/vehicle_node.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <vector>

namespace {

using namespace fsmc::sim;

SilConfig canConfig() {
    SilConfig c = defaultConfig();
    c.transport = fsmc::sim::Transport::Can;
    return c;
}

void expectSettledBy(const SilResult& r, double t) {
    const RunMetrics m = computeMetrics(r.rows);
    for (const AxisMetrics& a : m.axes) {
        ASSERT_TRUE(a.settlingTime.has_value());
        EXPECT_LE(*a.settlingTime, t);
    }
}

TEST(Faults, FivePercentLossOfCommandFramesStillSettlesBy8s) {
    for (std::uint64_t seed : {1u, 2u, 3u}) {
        SilConfig c = canConfig();
        c.faults.loss["MOMENT_CMD"] = 0.05;
        c.faults.seed = seed;
        const SilResult r = runSil(c);
        EXPECT_NEAR(static_cast<double>(r.fcFaults.dropped), 500.0, 100.0);  // of 10,000 commands
        expectSettledBy(r, 8.0);
    }
}

TEST(Faults, OneTickDelayOfCommandsStillSettlesBy8s) {
    SilConfig c = canConfig();
    c.faults.delayTicks["MOMENT_CMD"] = 1;
    const SilResult r = runSil(c);
    EXPECT_EQ(r.fcFaults.delayed, 10000u);
    // The command computed at tick k acts over [t_k+1, t_k+2): the row of tick k+1 applies it.
    ASSERT_GT(r.rows.size(), 2u);
    EXPECT_EQ(r.rows[0].applied, Eigen::Vector3d::Zero());
    EXPECT_NE(r.rows[1].applied, Eigen::Vector3d::Zero());
    expectSettledBy(r, 8.0);
}

TEST(Faults, EveryCorruptedFrameIsRejectedAndNoneApplied) {
    SilConfig c = canConfig();
    c.faults.corrupt["MOMENT_CMD"] = 0.1;
    c.faults.corrupt["ATTITUDE"] = 0.05;
    const SilResult r = runSil(c);
    EXPECT_GT(r.fcFaults.corrupted, 800u);
    // Each corrupted command is refused for its CRC, exactly; the rest of the rejections are good
    // frames after two corrupted ones in a row (counter jump > 2: wrong sequence).
    EXPECT_EQ(r.commandE2e.wrongCrc, r.fcFaults.corrupted);
    EXPECT_EQ(r.vehicle.commandsApplied + r.vehicle.commandsRejected, 10000u);
    // An applied moment is always a well-formed command: never beyond the controller's range.
    for (const TrajectoryRow& row : r.rows) ASSERT_LT(row.applied.cwiseAbs().maxCoeff(), 0.2);
    expectSettledBy(r, 8.0);
}

TEST(Faults, SensorBlackoutZeroesTheMomentsAndTheVehicleRecovers) {
    SilConfig c = canConfig();
    c.faults.sensorBlackout = std::make_pair(3.0, 3.2);
    const SilResult r = runSil(c);
    EXPECT_EQ(r.vehicleFaults.blackedOut, 400u);  // 200 ticks x (ATTITUDE + RATES)
    // The FC uses the last sample for 3 ticks (its timeout), then commands zero moments.
    for (const TrajectoryRow& row : r.rows) {
        if (row.t >= 3.0045 && row.t < 3.2) {
            ASSERT_EQ(row.applied, Eigen::Vector3d::Zero()) << "t = " << row.t;
        }
    }
    bool nonZeroBefore = false;
    for (const TrajectoryRow& row : r.rows) {
        if (row.t >= 2.99 && row.t < 3.0) nonZeroBefore = nonZeroBefore || row.applied != Eigen::Vector3d::Zero();
    }
    EXPECT_TRUE(nonZeroBefore);
    EXPECT_GT(r.loopStatus.sensorMisses, 190u);
    // After the blackout it flies back into the band and stays.
    const RunMetrics m = computeMetrics(r.rows);
    for (const AxisMetrics& a : m.axes) {
        ASSERT_TRUE(a.settlingTime.has_value());
        EXPECT_LE(*a.settlingTime, 8.0);
        EXPECT_LT(std::abs(a.finalError), bandHalfWidth(a.target));
    }
}

TEST(Faults, ConfigurationIsValidatedAndRoundTrips) {
    SilConfig c = canConfig();
    c.faults.loss["MOMENT_CMD"] = 0.05;
    c.faults.delayTicks["RATES"] = 2;
    c.faults.sensorBlackout = std::make_pair(1.0, 1.5);
    const SilConfig back = fromJson(toJson(c));
    EXPECT_EQ(toJson(back), toJson(c));
    EXPECT_THROW((void)fromJson(nlohmann::json::parse(R"({"transport":"can","faults":{"loss":{"MOMENT":0.1}}})")),
                 std::invalid_argument);
    EXPECT_THROW((void)fromJson(nlohmann::json::parse(R"({"transport":"can","faults":{"loss":{"MOMENT_CMD":1.5}}})")),
                 std::invalid_argument);
    EXPECT_THROW((void)fromJson(nlohmann::json::parse(R"({"faults":{"loss":{"MOMENT_CMD":0.1}}})")),
                 std::invalid_argument);  // faults act on frames: transport "can" only
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Bus-off, stuck sensor, noisy sensor, determinism.

namespace {

/// Largest |error| of each axis over the rows with t in [t0, t1) [rad].
Eigen::Vector3d maxError(const SilResult& r, double t0, double t1) {
    Eigen::Vector3d m = Eigen::Vector3d::Zero();
    for (const TrajectoryRow& row : r.rows) {
        if (row.t >= t0 && row.t < t1) m = m.cwiseMax((row.euler - row.ref).cwiseAbs());
    }
    return m;
}

/// First time at or after t0 from which every axis stays inside its +-2 % band to the end [s];
/// -1 when some axis is outside at the end.
double backInBandFrom(const SilResult& r, double t0) {
    double last = -1.0;  // time of the last row (t >= t0) with some axis outside
    for (const TrajectoryRow& row : r.rows) {
        if (row.t < t0) continue;
        for (Eigen::Index a = 0; a < 3; ++a) {
            if (std::abs(row.euler(a) - row.ref(a)) > bandHalfWidth(row.ref(a))) last = row.t;
        }
    }
    if (last < 0.0) return t0;
    if (!r.rows.empty() && last >= r.rows.back().t) return -1.0;
    return last + defaultConfig().dt();
}

/// Largest |euler_a - euler_b| of each axis over the rows with t in [t0, t1) [rad].
Eigen::Vector3d maxDeviation(const SilResult& a, const SilResult& b, double t0, double t1) {
    Eigen::Vector3d m = Eigen::Vector3d::Zero();
    for (std::size_t k = 0; k < std::min(a.rows.size(), b.rows.size()); ++k) {
        const double t = a.rows[k].t;
        if (t >= t0 && t < t1) m = m.cwiseMax((a.rows[k].euler - b.rows[k].euler).cwiseAbs());
    }
    return m;
}

std::string readFile(const std::filesystem::path& p) {
    std::ifstream f(p, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}

/// trajectory.csv of a run, as written by fsmc-sil.
std::string trajectoryCsv(const SilConfig& c, const SilResult& r, const std::string& name) {
    const auto dir = std::filesystem::temp_directory_path() / ("fsmc_test_faults_" + name);
    writeRunOutputs(dir, c, r);
    std::string text = readFile(dir / "trajectory.csv");
    std::filesystem::remove_all(dir);
    return text;
}

/// The lock-step of fsmc-sil --transport can, set up here to watch the flight controller's own
/// commands (which the trajectory cannot show while the bus carries nothing). Returns the FC's
/// commanded moments per tick; `res` gets the vehicle's rows.
std::vector<Eigen::Vector3d> runWatchingFc(const SilConfig& cfg, SilResult& res) {
    return withController(cfg, [&](auto& ctl) {
        using Controller = std::decay_t<decltype(ctl)>;
        fsmc::hal::host::SimClock clock;
        fsmc::hal::host::VirtualCanNetwork net(&clock);
        auto* fcPort = net.attach();
        auto* vehPort = net.attach();
        FaultyBus fcBus(*fcPort, cfg.faults, 1, cfg.dt());
        FaultyBus vehBus(*vehPort, cfg.faults, 2, cfg.dt());
        fsmc::node::RangeCheckHooks<fsmc::control::kKindOf<Controller>> hooks;
        fsmc::node::FcNode<Controller> fc(cfg.fc, fcBus, clock, ctl, hooks);
        VehicleNode vehicle(cfg, vehBus);
        std::vector<Eigen::Vector3d> commands;
        (void)runSteps(
            vehicle, tickCount(cfg),
            [&](std::int64_t k) {
                clock.set(stepMicros(cfg, k));
                fcBus.beginTick(k);
                vehBus.beginTick(k);
            },
            [&](std::int64_t) {
                (void)fc.poll();
                fc.tick();
                const auto& u = fc.loop().lastCommand();
                commands.emplace_back(static_cast<double>(u(0)), static_cast<double>(u(1)), static_cast<double>(u(2)));
            },
            kNoWait);
        takeVehicleResults(vehicle, res);
        return commands;
    });
}

TEST(Faults, AKilledBusDeliversNothingEitherWayAndIsErrorPassive) {
    fsmc::hal::host::VirtualCanNetwork net;
    auto* a = net.attach();
    auto* b = net.attach();
    FaultConfig f;
    f.busKill = {2, 0.01};  // bus 2 from tick 10 at 1 ms
    FaultyBus other(*a, f, 1, 0.001, 1);  // on bus 1: never killed
    FaultyBus killedA(*a, f, 4, 0.001, 2);
    FaultyBus killedB(*b, f, 5, 0.001, 2);
    fsmc::hal::CanFrame fr{};
    fr.id = 0x123;
    fr.dlc = 1;
    killedA.beginTick(9);
    killedB.beginTick(9);
    other.beginTick(9);
    EXPECT_EQ(killedA.send(fr), fsmc::hal::IoResult::Done);
    fsmc::hal::CanFrame got{};
    EXPECT_EQ(killedB.receive(got), fsmc::hal::IoResult::Done);  // tick 9: alive
    EXPECT_EQ(killedB.counters().errorState, fsmc::hal::BusErrorState::Active);
    killedA.beginTick(10);
    killedB.beginTick(10);
    EXPECT_TRUE(killedA.killed());
    EXPECT_FALSE(other.killed());
    EXPECT_EQ(killedA.send(fr), fsmc::hal::IoResult::Done);  // taken, never delivered
    EXPECT_EQ(killedB.receive(got), fsmc::hal::IoResult::WouldBlock);
    EXPECT_EQ(net.framesOnWire(), 1u);
    (void)a->send(fr);  // a frame that reaches the dead bus's port from elsewhere is not handed over
    EXPECT_EQ(killedB.receive(got), fsmc::hal::IoResult::WouldBlock);
    EXPECT_EQ(killedB.faults().killedReceived, 1u);
    EXPECT_EQ(killedA.faults().killedSent, 1u);
    EXPECT_EQ(killedB.counters().errorState, fsmc::hal::BusErrorState::Passive);
    EXPECT_EQ(other.counters().errorState, fsmc::hal::BusErrorState::Active);
    // The keys: round trip, ranges.
    SilConfig c = defaultConfig();
    c.transport = Transport::Can;
    c.protocol = Protocol::Dronecan;
    c.fc.controller.dt = 0.002;
    c.substeps = 2;
    c.dronecanInterfaces = 2;
    c.faults.busKill = {1, 2.5};
    const nlohmann::json j = toJson(c);
    EXPECT_EQ(j["dronecan"]["interfaces"], 2);
    EXPECT_EQ(j["faults"]["bus_kill"]["interface"], 1);
    EXPECT_EQ(j["faults"]["bus_kill"]["t"], 2.5);
    EXPECT_EQ(toJson(fromJson(j)), j);
    for (const char* bad : {R"({"protocol":"dronecan","transport":"can","dronecan":{"interfaces":3}})",
                            R"({"protocol":"dronecan","transport":"can","dronecan":{"interfaces":2},"faults":{"bus_kill":{"interface":3}}})",
                            R"({"protocol":"dronecan","transport":"can","dronecan":{"interfaces":2},"faults":{"bus_kill":{"interface":1,"t":-1}}})"}) {
        EXPECT_THROW((void)fromJson(nlohmann::json::parse(bad)), std::invalid_argument) << bad;
    }
}

}  // namespace

TEST(Faults, FiftyMillisecondBusOffRefusesEveryFrameInTheWindowAndTheVehicleRecovers) {
    SilConfig c = canConfig();
    c.faults.busOff = {{2.0, 2.05}};
    const SilResult r = runSil(c);
    // 50 ms at 1 kHz: 50 ticks k = 2000 ... 2049, each with one MOMENT_CMD and one ATTITUDE + RATES.
    const auto n = static_cast<std::uint64_t>(std::llround(0.05 / c.dt()));
    const std::int64_t k0 = std::llround(2.0 / c.dt());
    EXPECT_EQ(r.loopStatus.txErrors, n);             // the FC counts its refused commands
    EXPECT_EQ(r.vehicleFaults.busOffRefused, 2 * n); // ATTITUDE + RATES
    EXPECT_EQ(r.vehicle.sendFailures, 2 * n);   // ... and the vehicle counts them
    // The FC's other frames in the window: three TELEM_* every telemetry tick (FcNode::tick counts
    // ticks from 1); the window is chosen so that no FC_STATUS tick falls in it.
    const fsmc::node::FcNodeConfig fs = fcNodeConfig(c);
    std::uint64_t telemetryTicks = 0, statusTicks = 0;
    for (std::int64_t k = k0; k < k0 + static_cast<std::int64_t>(n); ++k) {
        telemetryTicks += (static_cast<std::uint64_t>(k + 1) % fs.telemetryDivider == 0) ? 1 : 0;
        statusTicks += (static_cast<std::uint64_t>(k + 1) % fs.statusDivider == 0) ? 1 : 0;
    }
    ASSERT_EQ(statusTicks, 0u);
    EXPECT_EQ(telemetryTicks, 5u);
    EXPECT_EQ(r.fcFaults.busOffRefused, n + 3 * telemetryTicks);
    EXPECT_EQ(r.fcFaults.busOffLost + r.vehicleFaults.busOffLost, 0u);  // nothing was delayed
    // Both senders advance their alive counters on every tick, sent or not: the first frame after
    // the burst (k = 2050) arrives (n + 1) mod 16 = 3 counts after the last good one (k = 1999),
    // more than the receivers' largest accepted step (2), and is refused as a wrong sequence.
    const std::uint64_t jumpRefused = ((n + 1) % 16 > 2) ? 1 : 0;
    EXPECT_EQ(jumpRefused, 1u);
    EXPECT_EQ(r.vehicle.commandsApplied, 10000u - n - jumpRefused);
    EXPECT_EQ(r.vehicle.commandsRejected, jumpRefused);
    // Sensor timeout: the FC flies the last sample for 3 more ticks (2000-2002), then misses
    // 2003-2049, and 2050 (the refused sample above).
    const std::uint64_t timeout = fsmc::node::FcNodeConfig{}.sensorTimeoutTicks;
    EXPECT_EQ(r.loopStatus.sensorMisses, n - timeout + jumpRefused);
    // The vehicle holds the last command it received (k = 1999) through the burst and the refused one.
    for (const TrajectoryRow& row : r.rows) {
        const auto k = std::llround(row.t / c.dt());
        if (k >= k0 && k < k0 + static_cast<std::int64_t>(n + jumpRefused)) {
            ASSERT_EQ(row.applied, r.rows[static_cast<std::size_t>(k0 - 1)].applied) << "t = " << row.t;
        }
    }
    // The FC's own commands: zero from the first missed sample to the end of the burst.
    SilResult watched;
    const std::vector<Eigen::Vector3d> fcCmd = runWatchingFc(c, watched);
    ASSERT_EQ(watched.rows.size(), r.rows.size());
    for (std::size_t i = 0; i < r.rows.size(); ++i) ASSERT_EQ(watched.rows[i].euler, r.rows[i].euler);  // same run
    for (std::int64_t k = k0; k < k0 + static_cast<std::int64_t>(n + jumpRefused); ++k) {
        const bool afterTimeout = k >= k0 + static_cast<std::int64_t>(timeout);
        EXPECT_EQ(fcCmd[static_cast<std::size_t>(k)] == Eigen::Vector3d::Zero(), afterTimeout) << "k = " << k;
    }
    EXPECT_NE(fcCmd[static_cast<std::size_t>(k0 + static_cast<std::int64_t>(n + jumpRefused))], Eigen::Vector3d::Zero());
    // Back inside +-2 % of every target by 8 s.
    expectSettledBy(r, 8.0);
    // What the burst did: the largest deviation from the clean run (same disturbance draws).
    const SilResult clean = runSil(canConfig());
    const Eigen::Vector3d dev = maxDeviation(r, clean, 2.0, 10.0);
    const double back = backInBandFrom(r, 2.0), backClean = backInBandFrom(clean, 2.0);
    std::printf("[figures] bus-off 50 ms at 2 s: fc refused %llu (tx_errors %llu), vehicle refused %llu, "
                "sensor misses %llu, commands rejected %llu; max deviation from the clean run %.3e %.3e %.3e rad; "
                "all axes in band from %.3f s (clean %.3f s)\n",
                static_cast<unsigned long long>(r.fcFaults.busOffRefused),
                static_cast<unsigned long long>(r.loopStatus.txErrors),
                static_cast<unsigned long long>(r.vehicleFaults.busOffRefused),
                static_cast<unsigned long long>(r.loopStatus.sensorMisses),
                static_cast<unsigned long long>(r.vehicle.commandsRejected), dev(0), dev(1), dev(2), back, backClean);
    EXPECT_GT(dev.maxCoeff(), 0.0);  // the burst did change the flight
    EXPECT_GE(back, 0.0);
    EXPECT_LE(back, 8.0);
}

TEST(Faults, FramesDelayedIntoABusOffWindowAreLost) {
    SilConfig c = canConfig();
    c.faults.delayTicks["MOMENT_CMD"] = 5;
    c.faults.busOff = {{2.0, 2.05}};
    const SilResult r = runSil(c);
    // Sent at k = 1995 ... 1999, due at 2000 ... 2004: inside the window, lost; the 50 sent inside
    // the window are refused; those sent at 2045 ... 2049 never existed.
    EXPECT_EQ(r.fcFaults.busOffLost, 5u);
    EXPECT_EQ(r.loopStatus.txErrors, 50u);
    EXPECT_EQ(r.fcFaults.delayed, 10000u - 50u);
    // The last 5 delayed ones (sent at k >= 9995) are still queued at the end of the run; the
    // first one after the burst (sent at 2050) comes 56 counts after the last delivered one (1994),
    // 56 mod 16 = 8 > 2: refused by the vehicle's E2E check.
    EXPECT_EQ(r.vehicle.commandsRejected, 1u);
    EXPECT_EQ(r.vehicle.commandsApplied, 10000u - 50u - 5u - 5u - 1u);
    expectSettledBy(r, 8.0);
}

TEST(Faults, SeveralBusOffWindowsAllCount) {
    SilConfig c = canConfig();
    c.faults.busOff = {{1.0, 1.01}, {4.5, 4.53}, {7.0, 7.002}};
    const SilResult r = runSil(c);
    EXPECT_EQ(r.loopStatus.txErrors, 10u + 30u + 2u);
    EXPECT_EQ(r.vehicleFaults.busOffRefused, 2u * (10u + 30u + 2u));
    expectSettledBy(r, 8.0);
}

TEST(Faults, ABusOffWindowPutsTheBussCountersInBusOffAndCountsOneEntry) {
    // FaultyBus's counters(): the inner bus's, with the state the windows give it.
    SilConfig c = canConfig();
    c.faults.busOff = {{0.0, 0.002}, {0.005, 0.007}, {0.007, 0.008}};  // the last two touch: one burst
    fsmc::hal::host::SimClock clock;
    fsmc::hal::host::VirtualCanNetwork net(&clock);
    auto* port = net.attach();
    auto* probe = net.attach();
    FaultyBus bus(*port, c.faults, 1, c.dt());
    using fsmc::hal::BusErrorState;
    // Before the first beginTick the bus is at tick 0, inside the first window.
    EXPECT_EQ(bus.counters().errorState, BusErrorState::BusOff);
    EXPECT_EQ(bus.counters().busOffEntries, 1u);
    const std::vector<BusErrorState> state{BusErrorState::BusOff, BusErrorState::BusOff, BusErrorState::Active,
                                           BusErrorState::Active, BusErrorState::Active, BusErrorState::BusOff,
                                           BusErrorState::BusOff, BusErrorState::BusOff, BusErrorState::Active,
                                           BusErrorState::Active};
    const std::vector<std::uint64_t> entries{1, 1, 1, 1, 1, 2, 2, 2, 2, 2};
    for (std::int64_t k = 0; k < 10; ++k) {
        bus.beginTick(k);
        const auto i = static_cast<std::size_t>(k);
        EXPECT_EQ(bus.counters().errorState, state[i]) << "k = " << k;
        EXPECT_EQ(bus.counters().busOffEntries, entries[i]) << "k = " << k;
        // The state and the refusal agree: a send in bus-off fails, one outside reaches the wire.
        const auto sent = bus.send(fsmc::can::packFcStatus(fsmc::can::FcStatusRaw{}, 0));
        EXPECT_EQ(sent == fsmc::hal::IoResult::Error, state[i] == BusErrorState::BusOff) << "k = " << k;
    }
    // The rest is the inner bus's own: the 5 frames it sent (and nothing else changed).
    EXPECT_EQ(bus.counters().txFrames, 5u);
    EXPECT_EQ(bus.counters().txFrames, port->counters().txFrames);
    EXPECT_EQ(port->counters().busOffEntries, 0u);
    EXPECT_EQ(port->counters().errorState, BusErrorState::Active);
    fsmc::hal::CanFrame f;
    std::uint64_t got = 0;
    while (probe->receive(f) == fsmc::hal::IoResult::Done) ++got;
    EXPECT_EQ(got, 5u);
}

TEST(Faults, FcCanAfterABusOffWindowShowsOneBusOffEntry) {
    // The FC's bus is a FaultyBus (runCan wraps both nodes' ports), so FcNode's FC_CAN reports the
    // window: the frames after it say one bus-off entry; none is sent during it (the bus refuses).
    SilConfig c = canConfig();
    c.faults.busOff = {{2.0, 2.05}};
    std::vector<fsmc::hal::CanFrame> fcCan;
    RunTaps taps;
    taps.bus = [&](const fsmc::hal::CanFrame& f) {
        if (f.id == fsmc::can::kFcCanId) fcCan.push_back(f);
    };
    (void)runSil(c, false, taps);
    // One per status period (every 100 ticks, at k = 99, 199, ...): 100 in 10 s; the window
    // (k = 2000 ... 2049) holds no status tick, so none is missing.
    ASSERT_EQ(fcCan.size(), 100u);
    fsmc::can::E2eReceiver rx(fsmc::can::kFcCanId, 1);
    for (std::size_t i = 0; i < fcCan.size(); ++i) {
        const auto st = rx.check(fcCan[i]);
        ASSERT_TRUE(i == 0 || st == fsmc::can::E2eStatus::Ok) << i;  // good CRC, counter +1
        const auto raw = fsmc::can::unpackFcCan(fcCan[i]);
        ASSERT_TRUE(raw.has_value());
        const std::int64_t k = 100 * static_cast<std::int64_t>(i + 1) - 1;
        const std::uint8_t want = k >= 2050 ? 1 : 0;
        EXPECT_EQ(raw->busOffEntries, want) << "k = " << k;
        EXPECT_EQ(raw->errorState, 0u) << "k = " << k;  // active again: the window is over
        EXPECT_EQ(raw->txErrorCount, 0u);                // the virtual bus has no error counters
        EXPECT_EQ(raw->rxErrorCount, 0u);
        EXPECT_EQ(raw->txTimedOut, 0u);
        EXPECT_EQ(raw->rxFramesLost, 0u);
    }
    // Three windows: the last FC_CAN says three entries.
    c.faults.busOff = {{1.0, 1.01}, {4.5, 4.53}, {7.0, 7.002}};
    fcCan.clear();
    (void)runSil(c, false, taps);
    ASSERT_EQ(fcCan.size(), 100u);
    EXPECT_EQ(fsmc::can::unpackFcCan(fcCan.back())->busOffEntries, 3u);
    EXPECT_EQ(fsmc::can::unpackFcCan(fcCan[44])->busOffEntries, 1u);  // k = 4499, before the second
    EXPECT_EQ(fsmc::can::unpackFcCan(fcCan[45])->busOffEntries, 2u);  // k = 4599
}

TEST(Faults, StuckSensorSendsFreshFramesWithFrozenValues) {
    // The vehicle alone, its frames read back on a second port of the bus.
    SilConfig c = canConfig();
    c.plant.initialRates = {0.5, -0.4, 0.3};  // so every true sample differs from the one before
    c.faults.sensorStuck = std::make_pair(0.1, 0.12);
    fsmc::hal::host::SimClock clock;
    fsmc::hal::host::VirtualCanNetwork net(&clock);
    auto* vehPort = net.attach();
    auto* probe = net.attach();
    VehicleNode vehicle(c, *vehPort);
    fsmc::can::E2eReceiver attRx(fsmc::can::kAttitudeId, 1), ratesRx(fsmc::can::kRatesId, 1);
    std::vector<std::array<std::uint8_t, 6>> att, rates;  // payloads per tick
    for (int k = 0; k < 150; ++k) {
        vehicle.publishSensors();
        fsmc::hal::CanFrame f;
        while (probe->receive(f) == fsmc::hal::IoResult::Done) {
            auto& rx = f.id == fsmc::can::kAttitudeId ? attRx : ratesRx;
            const auto st = rx.check(f);
            // Every frame is good: valid CRC, alive counter +1 (maxDelta 1: not even a repeat).
            ASSERT_TRUE(k == 0 || st == fsmc::can::E2eStatus::Ok) << "k = " << k;
            std::array<std::uint8_t, 6> p{};
            std::copy_n(f.data.begin(), 6, p.begin());
            (f.id == fsmc::can::kAttitudeId ? att : rates).push_back(p);
        }
        vehicle.step();
    }
    ASSERT_EQ(att.size(), 150u);
    ASSERT_EQ(rates.size(), 150u);
    EXPECT_EQ(vehicle.counters().sensorStuckSamples, 20u);
    for (std::size_t k = 100; k < 120; ++k) {  // frozen at the sample of k = 99, the last before t0
        EXPECT_EQ(att[k], att[99]) << k;
        EXPECT_EQ(rates[k], rates[99]) << k;
    }
    for (std::size_t k = 1; k < 150; ++k) {
        if (k >= 100 && k < 120) continue;
        EXPECT_NE(att[k], att[k - 1]) << k;  // live values everywhere else
    }
}

TEST(Faults, StuckSensorFor200msAt3sIsNotDetectedAndTheVehicleRecovers) {
    SilConfig c = canConfig();
    c.faults.sensorStuck = std::make_pair(3.0, 3.2);
    const SilResult r = runSil(c);
    EXPECT_EQ(r.vehicle.sensorStuckSamples, 200u);
    // The frames are good: the FC never misses a sample; nothing tells it the values are old.
    EXPECT_EQ(r.loopStatus.sensorMisses, 0u);
    // The FC sees a constant attitude: its commands over the window come from a frozen state.
    SilResult watched;
    const std::vector<Eigen::Vector3d> fcCmd = runWatchingFc(c, watched);
    double cmdSpreadStuck = 0.0, cmdSpreadLive = 0.0;  // max |u_k - u_(k-1)| [N m]
    for (std::size_t k = 3001; k < 3200; ++k) cmdSpreadStuck = std::max(cmdSpreadStuck, (fcCmd[k] - fcCmd[k - 1]).cwiseAbs().maxCoeff());
    for (std::size_t k = 3201; k < 3400; ++k) cmdSpreadLive = std::max(cmdSpreadLive, (fcCmd[k] - fcCmd[k - 1]).cwiseAbs().maxCoeff());
    // The law's only memory is the Sdot filter: with a constant input its command settles.
    EXPECT_LT(cmdSpreadStuck, 0.1 * cmdSpreadLive);
    const SilResult clean = runSil(canConfig());
    const Eigen::Vector3d ex = maxError(r, 3.0, 4.0), exClean = maxError(clean, 3.0, 4.0);
    const Eigen::Vector3d dev = maxDeviation(r, clean, 3.0, 10.0);
    const Eigen::Vector3d devAtEnd = maxDeviation(r, clean, 3.199, 3.2);
    const double back = backInBandFrom(r, 3.0);
    std::printf("[figures] stuck 200 ms at 3 s: max |error| in [3, 4) s = %.3e %.3e %.3e rad (clean %.3e %.3e "
                "%.3e; bands %.3e %.3e %.3e); max deviation from clean %.3e %.3e %.3e rad (at 3.199 s %.3e %.3e "
                "%.3e); all axes in band from %.3f s; command step stuck/live %.2e/%.2e N m\n",
                ex(0), ex(1), ex(2), exClean(0), exClean(1), exClean(2), bandHalfWidth(c.controller().target[0]),
                bandHalfWidth(c.controller().target[1]), bandHalfWidth(c.controller().target[2]), dev(0), dev(1), dev(2), devAtEnd(0),
                devAtEnd(1), devAtEnd(2), back, cmdSpreadStuck, cmdSpreadLive);
    // Blind for 200 ms against the 1 dBW disturbance, the vehicle drifts off the clean run's path
    // by an open-loop random walk (order sigma dt sqrt(N) T / sqrt(3) = 1.8e-3 rad at 200 ticks),
    // then the loop pulls it back: the deviation has decayed well below its peak by the end.
    EXPECT_GT(dev.maxCoeff(), 5e-4);
    EXPECT_LT(maxDeviation(r, clean, 9.0, 10.0).maxCoeff(), 0.2 * dev.maxCoeff());
    // The excursion stays inside the bands: the vehicle never leaves +-2 % of its targets.
    for (Eigen::Index a = 0; a < 3; ++a) EXPECT_LT(ex(a), bandHalfWidth(c.controller().target[static_cast<std::size_t>(a)]));
    EXPECT_EQ(back, 3.0);
    expectSettledBy(r, 8.0);
    // A stuck sensor of 1 s at the same point, for the record (not pinned).
    SilConfig longer = c;
    longer.faults.sensorStuck = std::make_pair(3.0, 4.0);
    const SilResult rl = runSil(longer);
    const Eigen::Vector3d exl = maxError(rl, 3.0, 5.0);
    std::printf("[figures] stuck 1 s at 3 s: max |error| in [3, 5) s = %.3e %.3e %.3e rad; all axes in band from %.3f s\n",
                exl(0), exl(1), exl(2), backInBandFrom(rl, 3.0));
}

TEST(Faults, NoisySensorAtTheGivenSigmaStillSettlesBy8s) {
    SilConfig c = canConfig();
    c.faults.sensorNoise.attitudeRad = 0.001;
    c.faults.sensorNoise.ratesRadS = 0.01;
    const SilResult r = runSil(c);
    EXPECT_EQ(r.vehicle.sensorNoisySamples, 10000u);
    expectSettledBy(r, 8.0);
    const RunMetrics m = computeMetrics(r.rows);
    std::printf("[figures] sensor noise 0.001 rad / 0.01 rad/s: settled %.3f %.3f %.3f s, rms after 6 s %.2e %.2e %.2e rad\n",
                *m.axes[0].settlingTime, *m.axes[1].settlingTime, *m.axes[2].settlingTime, m.axes[0].rmsErrorAfter6s,
                m.axes[1].rmsErrorAfter6s, m.axes[2].rmsErrorAfter6s);
}

TEST(Faults, NoisySensorWindowOnlyActsInsideIt) {
    SilConfig c = canConfig();
    c.faults.sensorNoise.attitudeRad = 0.002;
    c.faults.sensorNoise.ratesRadS = 0.02;
    c.faults.sensorNoise.window = std::make_pair(4.0, 5.0);
    const SilResult r = runSil(c);
    const SilResult clean = runSil(canConfig());
    EXPECT_EQ(r.vehicle.sensorNoisySamples, 1000u);
    for (std::size_t k = 0; k <= 4000; ++k) ASSERT_EQ(r.rows[k].euler, clean.rows[k].euler) << k;
    EXPECT_NE(r.rows[4001].euler, clean.rows[4001].euler);
}

TEST(Faults, NoisySensorLargestSigmaThatStillSettlesBy8s) {
    // Sigma s on the attitude and 10 s on the rates (the ratio of the example 0.001 rad /
    // 0.01 rad/s). A sweep in steps of 0.001 rad over fault seeds 1-5 (docs/sil.md) found 0.013 rad
    // the largest that settles every axis by 8 s on all five seeds; at 0.014 seed 3 settles only at
    // 8.6 s; from 0.025 no seed does. The phi band (+-0.006 rad) goes first, through the rate noise.
    auto lastSettling = [](double s, std::uint64_t seed) {
        SilConfig c = canConfig();
        c.faults.sensorNoise.attitudeRad = s;
        c.faults.sensorNoise.ratesRadS = 10.0 * s;
        c.faults.seed = seed;
        const RunMetrics m = computeMetrics(runSil(c).rows);
        double worst = 0.0;
        for (const AxisMetrics& a : m.axes) worst = std::max(worst, a.settlingTime.value_or(1e9));
        return worst;
    };
    for (std::uint64_t seed = 1; seed <= 5; ++seed) {
        const double at13 = lastSettling(0.013, seed), at25 = lastSettling(0.025, seed);
        std::printf("[figures] sensor noise, fault seed %llu: 0.013 rad / 0.13 rad/s settled by %.3f s; "
                    "0.025 rad / 0.25 rad/s by %.3f s\n", static_cast<unsigned long long>(seed), at13, at25);
        EXPECT_LE(at13, 8.0) << "seed " << seed;
        EXPECT_GT(at25, 8.0) << "seed " << seed;
    }
    EXPECT_GT(lastSettling(0.014, 3), 8.0);
}

TEST(Faults, SameFaultSeedSameTrajectoryOtherSeedAnother) {
    SilConfig c = canConfig();
    c.faults.loss["MOMENT_CMD"] = 0.02;
    c.faults.corrupt["ATTITUDE"] = 0.01;
    c.faults.busOff = {{2.0, 2.05}};
    c.faults.sensorNoise.attitudeRad = 0.001;
    c.faults.sensorNoise.ratesRadS = 0.01;
    c.faults.seed = 7;
    const std::string a = trajectoryCsv(c, runSil(c), "a");
    const std::string b = trajectoryCsv(c, runSil(c), "b");
    EXPECT_GT(a.size(), 100000u);
    EXPECT_EQ(a, b);  // byte for byte
    SilConfig other = c;
    other.faults.seed = 8;
    const SilResult r8 = runSil(other);
    EXPECT_NE(trajectoryCsv(other, r8, "c"), a);
    // Only the faults changed: the disturbance (seed 1) is the same draw for draw.
    const SilResult r7 = runSil(c);
    for (std::size_t k = 0; k < r7.rows.size(); ++k) ASSERT_EQ(r7.rows[k].d, r8.rows[k].d);
    // The sensor noise alone also follows the fault seed.
    SilConfig n1 = canConfig(), n2 = canConfig();
    n1.faults.sensorNoise.attitudeRad = n2.faults.sensorNoise.attitudeRad = 0.001;
    n2.faults.seed = 2;
    EXPECT_NE(runSil(n1).rows.back().euler, runSil(n2).rows.back().euler);
}

TEST(Faults, NewFaultKeysRoundTripAndAreValidated) {
    SilConfig c = canConfig();
    c.faults.busOff = {{2.0, 2.05}, {5.0, 5.5}};
    c.faults.sensorStuck = std::make_pair(3.0, 3.2);
    c.faults.sensorNoise.attitudeRad = 0.001;
    c.faults.sensorNoise.ratesRadS = 0.01;
    c.faults.sensorNoise.window = std::make_pair(1.0, 2.0);
    c.faults.seed = 42;
    const nlohmann::json j = toJson(c);
    EXPECT_EQ(j["faults"]["bus_off"], nlohmann::json::parse("[[2.0, 2.05], [5.0, 5.5]]"));
    EXPECT_EQ(toJson(fromJson(j)), j);
    auto bad = [](const char* faults) {
        return nlohmann::json::parse(std::string(R"({"transport":"can","faults":)") + faults + "}");
    };
    for (const char* f : {R"({"bus_off": [[2.0, 2.0]]})", R"({"bus_off": [[-1, 2]]})", R"({"bus_off": [2, 3]})",
                          R"({"bus_off": [[2, 3, 4]]})", R"({"sensor_stuck": [3.2, 3.0]})",
                          R"({"sensor_noise": {"attitude_rad": -0.1}})", R"({"sensor_noise": {"rates_rad_s": 11}})",
                          R"({"sensor_noise": {"sigma": 1}})", R"({"sensor_noise": {"window": [1, 1]}})",
                          R"({"delay_ticks": {"MOMENT_CMD": 1.5}})", R"({"duplicate": {"MOMENT_CMD": -0.1}})"}) {
        EXPECT_THROW((void)fromJson(bad(f)), std::invalid_argument) << f;
    }
    // The same checks on a configuration built in code (the command line's path).
    SilConfig v = canConfig();
    v.faults.corrupt["NOT_A_MESSAGE"] = 0.1;
    EXPECT_THROW(validate(v), std::invalid_argument);
    v = canConfig();
    v.faults.busOff = {{3.0, 2.0}};
    EXPECT_THROW(validate(v), std::invalid_argument);
    v = canConfig();
    v.transport = Transport::Hal;
    v.faults.sensorStuck = std::make_pair(1.0, 2.0);
    EXPECT_THROW(validate(v), std::invalid_argument);  // sensor faults act on the CAN sensor frames
}
