#include "fsmc/sim/sil_runner.hpp"

#include "fsmc/can/moment_frame.hpp"
#include "fsmc/control/sliding_mode.hpp"
#include "fsmc/hal/host/sim_io.hpp"
#include "fsmc/math/q16.hpp"
#include "fsmc/hal/host/virtual_can_bus.hpp"
#include "fsmc/sim/controller_factory.hpp"
#include "fsmc/hal/linux/socketcan_bus.hpp"
#include "fsmc/node/fc_node.hpp"
#include "fsmc/sim/candump_log.hpp"
#include "fsmc/sim/metrics.hpp"
#include "fsmc/sim/vehicle_node.hpp"
#include "fsmc/sim/noise.hpp"
#include "fsmc/sim/plant.hpp"
#include "fsmc/sim/sha256.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <stdexcept>
#include <string>

namespace fsmc::sim {

namespace {


template <class T>
Eigen::Vector3d toDouble(const math::Vec3<T>& v) {
    return {static_cast<double>(v(0)), static_cast<double>(v(1)), static_cast<double>(v(2))};
}
Eigen::Vector3d toVector(const Triple& a) { return {a[0], a[1], a[2]}; }

/// The vehicle's side of the bus: takes moment frames and holds the last one over each tick.
class ActuatorNode {
public:
    explicit ActuatorNode(hal::CanBus& bus) : bus_(bus) {}
    /// Drain the bus; the newest moment command wins. Returns the moments to apply [N m].
    const Eigen::Vector3d& poll(ActuatorStats& stats, Sha256& stream) {
        hal::CanFrame f;
        bool got = false;
        while (bus_.receive(f) == hal::IoResult::Done) {
            if (const auto raw = can::decodeMomentCommand(f)) {
                stream.update(f.data.data(), 6);  // l, m, n as sent: int16 little-endian
                for (std::size_t i = 0; i < 3; ++i) {
                    applied_(static_cast<Eigen::Index>(i)) = can::momentFromRaw(raw->moment[i]);
                }
                ++stats.framesApplied;
                got = true;
            } else {
                ++stats.foreignFrames;
            }
        }
        if (!got) ++stats.ticksWithoutFrame;
        return applied_;
    }

private:
    hal::CanBus& bus_;
    Eigen::Vector3d applied_ = Eigen::Vector3d::Zero();
};

/// bus.log: every frame on the wire, candump format, streamed as the run goes.
class BusLog {
public:
    BusLog(const RunIo& io) : iface_(io.logInterface) {
        if (io.busLogPath.empty()) return;
        std::string err;
        if (!w_.open(io.busLogPath, err)) throw std::runtime_error(err);
        on_ = true;
    }
    void operator()(const hal::CanFrame& f) {
        if (on_ && !w_.write(f, iface_, f.timestampUs)) throw std::runtime_error("bus.log: " + w_.error());
    }
    std::uint64_t close() {
        if (!on_) return 0;
        on_ = false;
        if (!w_.close()) throw std::runtime_error("bus.log: " + w_.error());
        return w_.linesWritten();
    }

private:
    CandumpLogWriter w_;
    std::string iface_;
    bool on_ = false;
};

template <class Controller>
SilResult runWith(const SilConfig& cfg, Controller& ctl, bool keepRows, const RunIo& io) {
    SilResult res;
    Sha256 commandStream;
    BusLog busLog(io);
    hal::host::SimClock clock;
    hal::host::VirtualCanNetwork net(&clock);
    net.setTap([&busLog](const hal::CanFrame& f) { busLog(f); });
    hal::host::VirtualCanPort* fcPort = net.attach();
    hal::host::VirtualCanPort* actPort = net.attach();
    hal::host::SimAttitudeSensor sensor;
    ActuatorNode actuator(*actPort);

    loop::AttitudeLoop<Controller> loop(fcNodeConfig(cfg).loop, sensor, *fcPort, clock, ctl);

    PlantParams pp;
    pp.inertia = toVector(cfg.plantInertia);
    pp.jxz = cfg.plantJxz;
    Plant plant(pp);
    Vector6d x0;
    x0 << toVector(cfg.initialAttitude), toVector(cfg.initialRates);
    plant.setState(x0);
    DisturbanceGenerator noise(cfg.seed, cfg.noiseDbw);

    const std::int64_t n = tickCount(cfg);
    if (keepRows) res.rows.reserve(static_cast<std::size_t>(n));
    const Eigen::Vector3d ref = toVector(cfg.target);

    const auto wall0 = std::chrono::steady_clock::now();
    for (std::int64_t k = 0; k < n; ++k) {
        const double t = static_cast<double>(k) * cfg.dt;
        clock.set(static_cast<std::uint64_t>(std::llround(t * 1e6)));
        const Vector6d& x = plant.state();
        hal::AttitudeSample s;
        s.phi = static_cast<float>(x(0));
        s.theta = static_cast<float>(x(1));
        s.psi = static_cast<float>(x(2));
        s.p = static_cast<float>(x(3));
        s.q = static_cast<float>(x(4));
        s.r = static_cast<float>(x(5));
        s.stampUs = clock.nowMicros();
        sensor.publish(s);

        loop.tick();
        const Eigen::Vector3d u = actuator.poll(res.actuator, commandStream);
        const Eigen::Vector3d d = noise.next();

        if (keepRows) {
            const auto& out = loop.lastOutput();
            TrajectoryRow row;
            row.t = t;
            row.euler = x.head<3>();
            row.rates = x.tail<3>();
            row.ref = ref;
            row.s = toDouble(out.s);
            row.sdot = toDouble(out.sdot);
            row.eta = toDouble(out.eta);
            row.cmd = toDouble(loop.lastCommand());
            row.applied = u;
            row.d = d;
            res.rows.push_back(row);
        }
        plant.step(cfg.dt, cfg.substeps, u, d);
    }
    res.wallSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
    res.loopStatus = loop.status();
    res.commandStreamSha256 = commandStream.hex();
    res.framesOnWire = net.framesOnWire();
    res.busLogLines = busLog.close();
    return res;
}


/// Transport "can" on the in-process bus: the same FcNode and VehicleNode as fsmc-fc and
/// fsmc-plant, stepped in lock-step: sensors k out, the FC's tick, command k in, the plant's step.
template <class Controller>
SilResult runCanInProcess(const SilConfig& cfg, Controller& ctl, bool keepRows, const RunIo& io) {
    SilResult res;
    BusLog busLog(io);
    hal::host::SimClock clock;
    hal::host::VirtualCanNetwork net(&clock);
    net.setTap([&busLog](const hal::CanFrame& f) { busLog(f); });
    hal::host::VirtualCanPort* fcPort = net.attach();
    hal::host::VirtualCanPort* vehPort = net.attach();
    // Fault injection sits on each node's send path (a no-op without faults).
    FaultyBus fcBus(*fcPort, cfg.faults, 1, cfg.dt);
    FaultyBus vehBus(*vehPort, cfg.faults, 2, cfg.dt);
    node::FcNode<Controller> fc(fcNodeConfig(cfg), fcBus, clock, ctl);
    VehicleNode vehicle(cfg, vehBus);
    const std::int64_t n = tickCount(cfg);
    const auto wall0 = std::chrono::steady_clock::now();
    for (std::int64_t k = 0; k < n; ++k) {
        clock.set(static_cast<std::uint64_t>(std::llround(static_cast<double>(k) * cfg.dt * 1e6)));
        fcBus.beginTick(k);
        vehBus.beginTick(k);
        vehicle.publishSensors();
        // The FC ticks every period, as its timer would: a period without a fresh sample runs on
        // the last one until the sensor timeout, then sends zero moments.
        (void)fc.poll();
        fc.tick();
        (void)vehicle.poll();
        vehicle.step();
    }
    res.fcFaults = fcBus.faults();
    res.vehicleFaults = vehBus.faults();
    res.wallSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
    res.loopStatus = fc.loop().status();
    res.framesOnWire = net.framesOnWire();
    vehicle.exportTo(res, keepRows);
    res.busLogLines = busLog.close();
    return res;
}

/// Transport "can" over a real interface in one process: the FC and the vehicle on two sockets of
/// `io.canInterface`, a third socket records the bus; lock-step as above, waiting on the sockets.
template <class Controller>
SilResult runCanOnInterface(const SilConfig& cfg, Controller& ctl, bool keepRows, const RunIo& io) {
    using hal::linux_can::CanFilter;
    using hal::linux_can::SocketCanBus;
    using hal::linux_can::SocketCanOptions;
    SilResult res;
    BusLog busLog(io);
    std::string err;
    SocketCanOptions fo;
    fo.interface = io.canInterface;
    fo.filters = {CanFilter::standard(can::kArmCommandId), CanFilter::standardMasked(0x110, 0x7FE),
                  CanFilter::standard(can::kSetpointId)};
    fo.rcvbufBytes = 1 << 20;
    auto fcBus = SocketCanBus::open(fo, err);
    if (!fcBus) throw std::runtime_error(err);
    SocketCanOptions vo = fo;
    vo.filters = {CanFilter::standardMasked(0x100, 0x7F0), CanFilter::standardMasked(0x300, 0x7F0)};
    auto vehBus = SocketCanBus::open(vo, err);
    if (!vehBus) throw std::runtime_error(err);
    SocketCanOptions lo = fo;
    lo.filters.clear();
    lo.rcvbufBytes = 8 << 20;
    auto logBus = SocketCanBus::open(lo, err);
    if (!logBus) throw std::runtime_error(err);

    hal::host::SimClock clock;
    node::FcNode<Controller> fc(fcNodeConfig(cfg), *fcBus, clock, ctl);
    VehicleNode vehicle(cfg, *vehBus);
    const std::int64_t n = tickCount(cfg);
    constexpr int kTimeoutMs = 2000;
    auto drainLog = [&] {
        hal::CanFrame f;
        while (logBus->receive(f) == hal::IoResult::Done) {
            f.timestampUs = clock.nowMicros();  // the simulation's time, as the in-process log
            busLog(f);
            ++res.framesOnWire;
        }
    };
    const auto wall0 = std::chrono::steady_clock::now();
    for (std::int64_t k = 0; k < n; ++k) {
        clock.set(static_cast<std::uint64_t>(std::llround(static_cast<double>(k) * cfg.dt * 1e6)));
        vehicle.publishSensors();
        while (fc.poll() == 0) {
            if (!fcBus->waitReadable(kTimeoutMs)) throw std::runtime_error("the sensor frames did not come back on " + io.canInterface);
        }
        fc.tick();
        while (!vehicle.poll() && !vehicle.commandPending()) {
            if (!vehBus->waitReadable(kTimeoutMs)) throw std::runtime_error("the command frame did not come back on " + io.canInterface);
        }
        vehicle.step();
        drainLog();
    }
    res.wallSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
    (void)logBus->waitReadable(10);
    drainLog();
    res.loopStatus = fc.loop().status();
    vehicle.exportTo(res, keepRows);
    res.busLogLines = busLog.close();
    return res;
}

/// Shortest text that reads back to the same double.
void appendDouble(std::string& out, double v) {
    char buf[32];
    const auto r = std::to_chars(buf, buf + sizeof buf, v);
    out.append(buf, r.ptr);
}

void appendVec(std::string& out, const Eigen::Vector3d& v) {
    for (Eigen::Index i = 0; i < 3; ++i) {
        out.push_back(',');
        appendDouble(out, v(i));
    }
}

void writeText(const std::filesystem::path& p, const std::string& text) {
    std::ofstream f(p, std::ios::binary | std::ios::trunc);
    if (!f) throw std::runtime_error("cannot open " + p.string() + " for writing");
    f.write(text.data(), static_cast<std::streamsize>(text.size()));
    f.close();
    if (!f) throw std::runtime_error("cannot write " + p.string());
}

nlohmann::json optionalJson(const std::optional<double>& v) {
    return v ? nlohmann::json(*v) : nlohmann::json(nullptr);
}

}  // namespace

const char* trajectoryCsvHeader() noexcept {
    return "t,phi,theta,psi,p,q,r,phi_ref,theta_ref,psi_ref,s1,s2,s3,sdot1,sdot2,sdot3,eta1,eta2,"
           "eta3,l_cmd,m_cmd,n_cmd,l,m,n,d1,d2,d3";
}

node::FcNodeConfig fcNodeConfig(const SilConfig& cfg, double statusHz) {
    const double rate = 1.0 / cfg.dt;
    node::FcNodeConfig nc;
    nc.armAtStart = true;  // the scenario starts flying at t = 0
    nc.telemetryDivider = cfg.telemetryHz > 0
                              ? static_cast<std::uint32_t>(std::max(1.0, std::round(rate / cfg.telemetryHz)))
                              : 0;
    nc.statusDivider = static_cast<std::uint32_t>(std::max(1.0, std::round(rate / statusHz)));
    nc.loop.rateHz = static_cast<std::uint32_t>(std::lround(rate));
    for (std::size_t i = 0; i < 3; ++i) nc.loop.momentLimit[i] = static_cast<float>(cfg.momentLimit[i]);
    nc.sensorTimeoutTicks = static_cast<std::uint32_t>(cfg.sensorTimeoutTicks);
    return nc;
}

SilResult runSil(const SilConfig& cfg, bool keepRows, const RunIo& io) {
    validate(cfg);
    if (!io.canInterface.empty() && cfg.transport != "can") {
        throw std::invalid_argument("a real bus (--bus) carries the sensors too: use transport \"can\"");
    }
    return withController(cfg, [&](auto& ctl) {
        if (cfg.transport == "can") {
            return io.canInterface.empty() ? runCanInProcess(cfg, ctl, keepRows, io)
                                           : runCanOnInterface(cfg, ctl, keepRows, io);
        }
        return runWith(cfg, ctl, keepRows, io);
    });
}

void writeRunOutputs(const std::filesystem::path& dir, const SilConfig& cfg, const SilResult& r) {
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    if (ec) throw std::runtime_error("cannot create " + dir.string() + ": " + ec.message());

    writeText(dir / "config.json", toJson(cfg).dump(2) + "\n");

    std::string csv;
    csv.reserve(r.rows.size() * 28 * 24 + 256);
    csv += trajectoryCsvHeader();
    csv += '\n';
    for (const TrajectoryRow& row : r.rows) {
        appendDouble(csv, row.t);
        appendVec(csv, row.euler);
        appendVec(csv, row.rates);
        appendVec(csv, row.ref);
        appendVec(csv, row.s);
        appendVec(csv, row.sdot);
        appendVec(csv, row.eta);
        appendVec(csv, row.cmd);
        appendVec(csv, row.applied);
        appendVec(csv, row.d);
        csv += '\n';
    }
    writeText(dir / "trajectory.csv", csv);

    const RunMetrics m = computeMetrics(r.rows);
    nlohmann::json s;
    s["controller"] = cfg.controller;
    s["numeric"] = cfg.numeric;
    s["seed"] = cfg.seed;
    s["noise_dbw"] = optionalJson(cfg.noiseDbw);
    s["noise_sample_rate_hz"] = 1.0 / cfg.dt;
    s["dt"] = cfg.dt;
    s["duration_s"] = cfg.duration;
    s["ticks"] = r.rows.size();
    static constexpr const char* kAxis[3] = {"phi", "theta", "psi"};
    for (std::size_t a = 0; a < 3; ++a) {
        const AxisMetrics& ax = m.axes[a];
        s["axes"][kAxis[a]] = {{"target", ax.target},
                               {"band_half_width", bandHalfWidth(ax.target)},
                               {"final_error", ax.finalError},
                               {"settling_time_s", optionalJson(ax.settlingTime)},
                               {"settled", ax.settlingTime.has_value()},
                               {"rms_error_after_6s", ax.rmsErrorAfter6s},
                               {"peak_moment", ax.peakMoment},
                               {"moment_total_variation", ax.momentTotalVariation}};
    }
    s["all_settled_by_6s"] = m.allSettledBy6s;
    s["loop"] = {{"ticks", r.loopStatus.ticks},
                 {"sensor_misses", r.loopStatus.sensorMisses},
                 {"tx_would_block", r.loopStatus.txWouldBlock},
                 {"tx_errors", r.loopStatus.txErrors},
                 {"saturated_frames", r.loopStatus.saturatedFrames},
                 {"saturated_ticks_per_axis", r.loopStatus.saturatedAxis},
                 {"non_finite_inputs", r.loopStatus.nonFiniteInputs},
                 {"non_finite_outputs", r.loopStatus.nonFiniteOutputs},
                 {"pitch_limited_ticks", r.loopStatus.pitchLimitedTicks},
                 {"arithmetic_overflow_ticks", r.loopStatus.arithmeticOverflows}};
    s["command_stream_sha256"] = r.commandStreamSha256;
    s["bus"] = {{"frames_on_wire", r.framesOnWire},
                {"frames_applied", r.actuator.framesApplied},
                {"commands_rejected", r.actuator.commandsRejected},
                {"commands_wrong_crc", r.actuator.commandsWrongCrc},
                {"ticks_without_frame", r.actuator.ticksWithoutFrame}};
    auto faultJson = [](const FaultCounters& f) {
        return nlohmann::json{{"sent", f.sent},
                              {"dropped", f.dropped},
                              {"delayed", f.delayed},
                              {"duplicated", f.duplicated},
                              {"corrupted", f.corrupted},
                              {"blacked_out", f.blackedOut},
                              {"bus_off_refused", f.busOffRefused},
                              {"bus_off_lost", f.busOffLost}};
    };
    if (cfg.faults.any()) {
        s["faults"] = {{"fc_frames", faultJson(r.fcFaults)},
                       {"vehicle_frames", faultJson(r.vehicleFaults)},
                       {"sensor", {{"stuck_samples", r.sensorFaults.stuckSamples},
                                   {"noisy_samples", r.sensorFaults.noisySamples},
                                   {"send_failures", r.sensorFaults.sendFailures}}}};
    }
    s["wall_s"] = r.wallSeconds;
    s["realtime_factor"] = r.wallSeconds > 0.0 ? nlohmann::json(cfg.duration / r.wallSeconds) : nlohmann::json(nullptr);
    writeText(dir / "summary.json", s.dump(2) + "\n");
}

}  // namespace fsmc::sim
