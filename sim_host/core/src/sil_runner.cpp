#include "fsmc/sim/sil_runner.hpp"

#include "fsmc/hal/host/sim_io.hpp"
#include "fsmc/hal/host/virtual_can_bus.hpp"
#include "fsmc/node/fc_config.hpp"
#include "fsmc/node/estimated_attitude.hpp"
#include "fsmc/node/fc_node_concept.hpp"
#include "fsmc/sim/controller_factory.hpp"
#include "fsmc/sim/lockstep.hpp"
#include "fsmc/sim/protocol_profile.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <optional>
#include <span>
#include <stdexcept>
#include <type_traits>

namespace fsmc::sim {

namespace {

template <class T>
Eigen::Vector3d toDouble(const math::Vec3<T>& v) {
    return {static_cast<double>(v(0)), static_cast<double>(v(1)), static_cast<double>(v(2))};
}

/// The in-process bus: the FC's and the vehicle's ports, each with its node's receive filters
/// (the profile's).
struct VirtualBus {
    hal::host::SimClock clock;
    hal::host::VirtualCanNetwork net{&clock};
    hal::host::VirtualCanPort* fc = net.attach();
    hal::host::VirtualCanPort* vehicle = net.attach();
    template <class Profile>
    VirtualBus(const RunTaps& taps, Profile /*profile*/) {
        if (taps.bus) net.setTap(taps.bus);
        fc->setFilters(Profile::kFcFilters);
        vehicle->setFilters(Profile::kVehicleFilters);
    }
};

/// The setpoint schedule (SilConfig::setpoints) as the run steps: the setpoint due at step k, once.
class Schedule {
public:
    explicit Schedule(const SilConfig& cfg) noexcept : cfg_(cfg) {}
    /// The setpoint that takes effect at step k (the first step at or after its time), or null.
    [[nodiscard]] const TimedTarget* due(std::int64_t k) noexcept {
        if (next_ >= cfg_.setpoints.size()) return nullptr;
        const TimedTarget& s = cfg_.setpoints[next_];
        // Within 1e-9 s of the tick time counts as at it (t = 2.5 with dt = 1 ms is step 2500).
        if (static_cast<double>(k) * cfg_.dt() < s.t - 1e-9) return nullptr;
        ++next_;
        return &s;
    }

private:
    const SilConfig& cfg_;
    std::size_t next_ = 0;
};

/// Transport can: a ground station on the bus that sends the schedule's setpoints as a tool
/// would (fsmc-send), through its profile's GroundIo (SETPOINT frames, fsmc.AttitudeTarget).
/// Attached only when there is a schedule, so a run without one has the same bus as before.
template <class Profile>
class GroundStation {
public:
    GroundStation(VirtualBus& bus, const SilConfig& cfg) : schedule_(cfg) {
        if (cfg.setpoints.empty()) return;
        port_ = bus.net.attach();
        // It only sends: it takes standard ID 0x7FF alone, which CAN 2.0A reserves (no node sends it).
        static constexpr std::array<hal::IdFilter, 1> kNothing{hal::IdFilter{0x7FF, 0x7FF, false}};
        (void)port_->setFilters(kNothing);
        io_.emplace(*port_, cfg);
    }
    /// Send the setpoint due at step k, if any (before the FC's turn, so it flies it from step k).
    void beforeStep(std::int64_t k, std::uint64_t nowUs) {
        const TimedTarget* s = schedule_.due(k);
        if (s == nullptr) return;
        io_->sendTarget(s->target, nowUs);
    }

private:
    Schedule schedule_;
    hal::host::VirtualCanPort* port_ = nullptr;
    std::optional<typename Profile::GroundIo> io_;
};

/// The DroneCAN FC's view of the bus (a node with a node monitor), into r.fcBus.
template <class Fc>
void takeFcBus(SilResult& r, const Fc& fc, std::uint64_t nowUs, const SilConfig& cfg) {
    if constexpr (requires { fc.nodeMonitor(); }) r.fcBus = fcBusReport(fc, nowUs, node::drivesMotors(cfg.fc));
}

using WallClock = std::chrono::steady_clock;
double secondsSince(WallClock::time_point t0) {
    return std::chrono::duration<double>(WallClock::now() - t0).count();
}

/// A ground station's MAVLink endpoint on the FC node (RunTaps::gcs), or nothing: the FC's turn
/// in a step is begin(), node.poll(), afterPoll(), node.tick(), afterTick(). The endpoint runs on
/// the run's clock (the simulation's), so its message rates are per simulated second. The load it
/// reports (SYS_STATUS.load) is the FC's share of its period: the wall time of its turns (node and
/// endpoint) over a second of simulated time, divided by that second, as a board's loop would
/// measure it.
template <class Fc>
class GcsSide {
public:
    GcsSide(const RunTaps& taps, Fc& fc, const hal::Clock& clock, double dtS)
        : link_(taps.gcs), dtS_(dtS), window_(std::max<std::int64_t>(1, std::llround(1.0 / dtS))) {
        if (link_ != nullptr) ep_.emplace(taps.gcsConfig, fc, *link_, clock);
    }
    void begin() noexcept {
        if (ep_) t0_ = WallClock::now();
    }
    void afterPoll() noexcept {
        if (ep_) ep_->poll();
    }
    void afterTick() noexcept {
        if (!ep_) return;
        ep_->sendDue();
        busyS_ += secondsSince(t0_);
        ++ticks_;
        if (ticks_ % window_ == 0) {
            const double share = busyS_ / (static_cast<double>(window_) * dtS_);
            ep_->noteLoad(static_cast<std::uint16_t>(std::min(1000.0, std::round(share * 1000.0))));
            busyS_ = 0.0;
        }
    }
    /// The report for SilResult::gcs (nothing without a ground station).
    void report(SilResult& r) const {
        if (!ep_) return;
        GcsReport g;
        g.link = link_->counters();
        g.endpoint = ep_->counters();
        g.flightS = static_cast<double>(ticks_) * dtS_;
        r.gcs = g;
    }

private:
    hal::ByteLink* link_;
    double dtS_;
    std::int64_t window_;
    std::optional<node::GcsEndpoint<Fc>> ep_;
    WallClock::time_point t0_{};
    double busyS_ = 0.0;
    std::int64_t ticks_ = 0;
};

/// The step's pacing (RunTaps::pace), if any.
void paceStep(const RunTaps& taps, std::int64_t k) {
    if (taps.pace) taps.pace(k);
}

/// What every in-process run reports: its wall time, the FC's loop, the wire, the vehicle.
SilResult resultOf(WallClock::time_point wall0, const loop::LoopStatus& loop, const VirtualBus& bus,
                   VehicleNode& vehicle, bool keepRows) {
    SilResult r;
    r.wallSeconds = secondsSince(wall0);
    r.loopStatus = loop;
    r.framesOnWire = bus.net.framesOnWire();
    takeVehicleResults(vehicle, r, keepRows);
    return r;
}

/// The FC node's turn in a step: take what arrived, tick once (as its timer would: a period
/// without a fresh sample runs on the last one until the sensor timeout, then sends zero moments).
/// The FC node's estimate (sensors imu) into this step's row, for a node that makes one.
template <class Fc>
void takeEstimate(const Fc& fc, VehicleNode& vehicle) {
    if constexpr (requires { fc.estimate(); }) vehicle.setEstimate(fc.estimate());
}

/// With sensors imu, the FC's estimate goes into the vehicle's row of the step (a node that has one).
/// A ground station's endpoint (GcsSide) serves between the node's poll and its tick, sends after.
template <node::FlightControllerNode Node>
auto pollAndTick(Node& fc, VehicleNode& vehicle, GcsSide<Node>& gcs) {
    return [&fc, &vehicle, &gcs](std::int64_t) {
        gcs.begin();
        (void)fc.poll();
        gcs.afterPoll();
        fc.tick();
        gcs.afterTick();
        takeEstimate(fc, vehicle);
    };
}

/// Transport "hal": the bare loop reads the plant through the host HAL; only MOMENT_CMD crosses
/// the bus (a profile with kHalTransport).
template <class Profile, class Controller>
SilResult runHal(const SilConfig& cfg, Controller& ctl, bool keepRows, const RunTaps& taps) {
    static_assert(Profile::kHalTransport);
    VirtualBus bus(taps, Profile{});
    hal::host::SimAttitudeSensor sensor;
    hal::host::SimImuSensor imu;
    HalSensorOutput sensorOut(sensor, imu, bus.clock);
    VehicleNode vehicle(cfg, *bus.vehicle, &sensorOut);
    vehicle.setKeepRows(keepRows);
    if (taps.command) vehicle.setCommandTap(taps.command);
    // sensors imu: the loop flies the estimate, made from the raw samples the vehicle publishes.
    const bool flyImu = cfg.fc.sensors == node::SensorSource::Imu;
    node::EstimatedAttitude<typename Controller::Scalar> estimated(cfg.fc.estimator, cfg.dt(), cfg.fc.sensorTimeoutTicks);
    hal::AttitudeSensor& source = flyImu ? static_cast<hal::AttitudeSensor&>(estimated) : sensor;
    loop::AttitudeLoop<Controller> loop(fcNodeConfig(cfg).loop, source, *bus.fc, bus.clock, ctl);
    // The configured target, then the schedule's, set in the law (no frame carries a setpoint here).
    const Triple& target = cfg.controller().target;
    Eigen::Vector3d ref(target[0], target[1], target[2]);
    Schedule schedule(cfg);

    const auto wall0 = WallClock::now();
    (void)runSteps(
        vehicle, tickCount(cfg),
        [&](std::int64_t k) {
            paceStep(taps, k);
            bus.clock.set(stepMicros(cfg, k));
            if (const TimedTarget* s = schedule.due(k)) {
                (void)ctl.setTarget(control::toVec3<typename Controller::Scalar>(s->target));  // validate() checked it
                ref = Eigen::Vector3d(s->target[0], s->target[1], s->target[2]);
            }
        },
        [&](std::int64_t) {
            if (flyImu) {
                hal::MagSample m;
                if (imu.readMag(m)) estimated.takeMag(m);
                hal::ImuSample s;
                if (imu.readImu(s)) estimated.takeImu(s);
            }
            loop.tick();
            if (flyImu) estimated.ageOneTick();
            if (keepRows) {
                const auto& out = loop.lastOutput();
                vehicle.setFcView({ref, toDouble(out.s), toDouble(out.sdot), toDouble(out.eta),
                                   toDouble(loop.lastCommand())});
                if (flyImu) vehicle.setEstimate(estimated.report());
            }
        },
        kNoWait);
    return resultOf(wall0, loop.status(), bus, vehicle, keepRows);
}

/// Transport "can": the profile's FC node and the VehicleNode, as fsmc-fc and fsmc-plant fly them,
/// on the in-process bus, fault injection on each node's send path (a no-op without faults). The
/// rows show what the bus shows (as fsmc-plant's over a real interface): the command as received,
/// the reference and telemetry as the FC sends them (DroneCAN has no S/Sdot/eta telemetry).
/// A profile whose nodes may sit on two buses (DroneCAN's redundant transport).
template <class Profile>
concept RedundantProfile = requires { requires Profile::kRedundantInterfaces; };

const char* failureName(node::InterfaceFailure f) {
    switch (f) {
        case node::InterfaceFailure::None: return "";
        case node::InterfaceFailure::ErrorPassive: return "error_passive";
        case node::InterfaceFailure::BusOff: return "bus_off";
        case node::InterfaceFailure::Refused: return "refused";
        case node::InterfaceFailure::Silent: return "silent";
    }
    return "";
}

/// The longest the nodes may take to get their IDs before the flight [s]: the allocator answers a
/// request at once, a request goes out every 0.6 .. 1 s, three of them make an allocation.
constexpr double kMaxAllocationS = 10.0;

/// DroneCAN with dronecan.dynamic_ids: before the flight, the FC is polled (its allocator answers)
/// and the vehicle's nodes run their DNA clients, one period at a time from t = 0 on the bus clock,
/// until the AHRS node has its ID. Returns the flight's start on the bus clock [µs] (0 without).
/// Throws std::runtime_error when no ID came in kMaxAllocationS.
template <class Profile, class Fc, class Clocks>
std::uint64_t preflight(const SilConfig& cfg, Fc& fc, VehicleNode& vehicle, Clocks&& setClocks) {
    if constexpr (std::is_same_v<typename Profile::VehicleIo, DronecanVehicleIo>) {
        if (!cfg.vehicleDronecan.dynamicIds) return 0;
        auto* vio = dynamic_cast<DronecanVehicleIo*>(&vehicle.io());  // the profile's, as VehicleNode made it
        if (vio == nullptr) return 0;
        DronecanVehicleIo& io = *vio;
        const std::int64_t limit = static_cast<std::int64_t>(std::ceil(kMaxAllocationS / cfg.dt()));
        for (std::int64_t k = 0; k <= limit; ++k) {
            const std::uint64_t now = stepMicros(cfg, k);
            setClocks(now);
            io.preflight(now);
            (void)fc.poll();
            io.preflight(now);  // the allocator's answer of this period
            if (io.ahrsReady()) {
                const std::uint64_t start = stepMicros(cfg, k + 1);
                io.setFlightStartUs(start);
                return start;
            }
        }
        throw std::runtime_error("DroneCAN: the AHRS node got no node ID within 10 s of requests "
                                 "(dronecan.dynamic_ids: no allocator answered; set 'dronecan.dynamic_ids' false for static IDs)");
    } else {
        (void)cfg, (void)fc, (void)vehicle, (void)setClocks;
        return 0;
    }
}

/// The flight's start on the bus clock into `r` (DroneCAN's pre-flight).
void takeFlightStart(SilResult& r, std::uint64_t startUs) { r.flightStartS = static_cast<double>(startUs) * 1e-6; }

/// Transport "can" on two buses (dronecan.interfaces 2): the FC and the vehicle each on both, the
/// bus kill (faults.bus_kill) on both nodes' ports of the bus it names. The ground station and
/// bus.log stay on bus 1.
template <class Profile, class Controller>
SilResult runCanRedundant(const SilConfig& cfg, Controller& ctl, bool keepRows, const RunTaps& taps) {
    VirtualBus bus(taps, Profile{});
    VirtualBus bus2(RunTaps{}, Profile{});
    FaultyBus fcBus(*bus.fc, cfg.faults, 1, cfg.dt(), 1);
    FaultyBus vehBus(*bus.vehicle, cfg.faults, 2, cfg.dt(), 1);
    FaultyBus fcBus2(*bus2.fc, cfg.faults, 4, cfg.dt(), 2);
    FaultyBus vehBus2(*bus2.vehicle, cfg.faults, 5, cfg.dt(), 2);
    SilParamHooks hooks(cfg);
    auto fc = Profile::makeFcNode(cfg.fc, fcBus, fcBus2, bus.clock, ctl, hooks);
    VehicleNode vehicle(cfg, vehBus, nullptr, &vehBus2);
    vehicle.setKeepRows(keepRows);
    if (taps.command) vehicle.setCommandTap(taps.command);
    GroundStation<Profile> ground(bus, cfg);
    GcsSide<decltype(fc)> gcs(taps, fc, bus.clock, cfg.dt());

    const bool kill = cfg.faults.busKill.any();
    std::optional<std::int64_t> killTick;
    std::optional<double> failover;
    std::uint64_t missed = 0;
    const auto wall0 = WallClock::now();
    const std::uint64_t start = preflight<Profile>(cfg, fc, vehicle, [&](std::uint64_t now) {
        bus.clock.set(now);
        bus2.clock.set(now);
    });
    (void)runSteps(
        vehicle, tickCount(cfg),
        [&](std::int64_t k) {
            paceStep(taps, k);
            bus.clock.set(start + stepMicros(cfg, k));
            bus2.clock.set(start + stepMicros(cfg, k));
            fcBus.beginTick(k);
            vehBus.beginTick(k);
            fcBus2.beginTick(k);
            vehBus2.beginTick(k);
            if (kill && !killTick && (fcBus.killed() || fcBus2.killed())) killTick = k;
            ground.beforeStep(k, start + stepMicros(cfg, k));
        },
        [&](std::int64_t k) {
            gcs.begin();
            const std::uint32_t got = fc.poll();
            gcs.afterPoll();
            if (killTick && !failover) {
                if (got > 0) {
                    failover = static_cast<double>(stepMicros(cfg, k) - stepMicros(cfg, *killTick)) * 1e-6;
                } else {
                    ++missed;
                }
            }
            fc.tick();
            gcs.afterTick();
            takeEstimate(fc, vehicle);
        },
        kNoWait);
    SilResult r = resultOf(wall0, fc.loop().status(), bus, vehicle, keepRows);
    takeFlightStart(r, start);
    takeFcBus(r, fc, bus.clock.nowMicros(), cfg);
    gcs.report(r);
    r.fcFaults = fcBus.faults();
    r.vehicleFaults = vehBus.faults();
    RedundancyReport rep;
    const auto& vio = static_cast<const typename Profile::VehicleIo&>(vehicle.io());  // the profile's, as VehicleNode made it;
    const std::array<const FaultyBus*, 2> fcs{&fcBus, &fcBus2};
    const std::array<const FaultyBus*, 2> vehs{&vehBus, &vehBus2};
    const std::array<const VirtualBus*, 2> nets{&bus, &bus2};
    for (std::size_t i = 0; i < 2; ++i) {
        const node::InterfaceStatus st = fc.interfaceStatus(i);
        InterfaceReport ir;
        ir.bus = static_cast<int>(i + 1);
        ir.framesOnWire = nets[i]->net.framesOnWire();
        ir.fcSent = st.io.framesSent;
        ir.fcRefused = st.io.framesRefused;
        ir.fcReceived = st.io.framesReceived;
        ir.fcDuplicates = st.io.duplicatesDropped;
        ir.fcFailures = st.io.failures;
        if (st.io.failures > 0) ir.fcFailedAtS = static_cast<double>(st.io.failedAtUs) * 1e-6;
        ir.fcLastFailure = failureName(st.lastFailure);
        ir.fcFailedAtEnd = st.io.failed;
        const dronecan::InterfaceCounters v = vio.interfaceCounters(i);
        ir.vehicleSent = v.framesSent;
        ir.vehicleReceived = v.framesReceived;
        ir.vehicleDuplicates = v.duplicatesDropped;
        if (kill && cfg.faults.busKill.interface == ir.bus && killTick) {
            ir.killedAtS = static_cast<double>(stepMicros(cfg, *killTick)) * 1e-6;
        }
        ir.killedSent = fcs[i]->faults().killedSent + vehs[i]->faults().killedSent;
        ir.killedReceived = fcs[i]->faults().killedReceived + vehs[i]->faults().killedReceived;
        rep.interfaces.push_back(ir);
    }
    rep.failoverS = failover;
    rep.samplesMissed = killTick ? missed : 0;
    r.redundancy = rep;
    return r;
}

template <class Profile, class Controller>
SilResult runCan(const SilConfig& cfg, Controller& ctl, bool keepRows, const RunTaps& taps) {
    if constexpr (RedundantProfile<Profile>) {
        if (cfg.dronecanInterfaces == 2) return runCanRedundant<Profile>(cfg, ctl, keepRows, taps);
    }
    VirtualBus bus(taps, Profile{});
    FaultyBus fcBus(*bus.fc, cfg.faults, 1, cfg.dt());
    FaultyBus vehBus(*bus.vehicle, cfg.faults, 2, cfg.dt());
    SilParamHooks hooks(cfg);
    auto fc = Profile::makeFcNode(cfg.fc, fcBus, bus.clock, ctl, hooks);
    VehicleNode vehicle(cfg, vehBus);
    vehicle.setKeepRows(keepRows);
    if (taps.command) vehicle.setCommandTap(taps.command);
    GroundStation<Profile> ground(bus, cfg);
    GcsSide<decltype(fc)> gcs(taps, fc, bus.clock, cfg.dt());

    const auto wall0 = WallClock::now();
    const std::uint64_t start = preflight<Profile>(cfg, fc, vehicle, [&](std::uint64_t now) { bus.clock.set(now); });
    (void)runSteps(
        vehicle, tickCount(cfg),
        [&](std::int64_t k) {
            paceStep(taps, k);
            bus.clock.set(start + stepMicros(cfg, k));
            fcBus.beginTick(k);
            vehBus.beginTick(k);
            ground.beforeStep(k, start + stepMicros(cfg, k));
        },
        pollAndTick(fc, vehicle, gcs), kNoWait);
    SilResult r = resultOf(wall0, fc.loop().status(), bus, vehicle, keepRows);
    takeFlightStart(r, start);
    takeFcBus(r, fc, bus.clock.nowMicros(), cfg);
    gcs.report(r);
    r.fcFaults = fcBus.faults();
    r.vehicleFaults = vehBus.faults();
    return r;
}

}  // namespace

bool SilParamHooks::accept(const node::FcConfig& candidate) noexcept {
    try {
        SilConfig c = base_;
        c.fc = candidate;
        validate(c);
        return true;
    } catch (...) {
        return false;
    }
}

bool SilParamHooks::save(const node::FcConfig& c) noexcept {
    try {
        return save_ ? save_(c) : false;
    } catch (...) {
        return false;
    }
}

bool SilParamHooks::erase() noexcept {
    try {
        return erase_ ? erase_() : false;
    } catch (...) {
        return false;
    }
}

node::FcNodeConfig fcNodeConfig(const SilConfig& cfg) { return node::fcNodeConfig(cfg.fc); }

std::uint64_t stepMicros(const SilConfig& cfg, std::int64_t k) noexcept {
    return static_cast<std::uint64_t>(std::llround(static_cast<double>(k) * cfg.dt() * 1e6));
}

void takeVehicleResults(VehicleNode& vehicle, SilResult& r, bool keepRows) {
    r.vehicle = vehicle.counters();
    r.commandE2e = vehicle.commandE2e();
    // DroneCAN's simulated nodes, as they saw themselves (every runner and program that flies the vehicle).
    if (const auto* io = dynamic_cast<const DronecanVehicleIo*>(&vehicle.io())) {
        r.dronecanNodes = io->nodeReports();
        r.escNode = io->escCounters();
    }
    if (keepRows) r.rows = vehicle.takeRows();
}

void requireFcNodeForGcs(const SilConfig& cfg) {
    if (cfg.transport == Transport::Hal) {
        throw std::invalid_argument(
            "a MAVLink ground station needs transport \"can\": it talks to the flight-controller node "
            "(telemetry, commands, parameters), and transport \"hal\" flies the bare attitude loop without one");
    }
}

SilResult runSil(const SilConfig& cfg, bool keepRows, const RunTaps& taps) {
    validate(cfg);
    if (taps.gcs != nullptr) requireFcNodeForGcs(cfg);
    return withProfile(cfg.protocol, [&]<class Profile>(Profile) {
        return withController(cfg, [&](auto& ctl) -> SilResult {
            if constexpr (Profile::kHalTransport) {
                if (cfg.transport == Transport::Hal) return runHal<Profile>(cfg, ctl, keepRows, taps);
            }
            return runCan<Profile>(cfg, ctl, keepRows, taps);
        });
    });
}

}  // namespace fsmc::sim
