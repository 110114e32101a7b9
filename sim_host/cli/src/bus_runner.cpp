#include "fsmc/sim/bus_runner.hpp"

#include "fsmc/hal/host/sim_io.hpp"
#include "fsmc/sim/controller_factory.hpp"
#include "fsmc/sim/lockstep.hpp"
#include "fsmc/sim/protocol_profile.hpp"

#include <chrono>
#include <optional>
#include <stdexcept>

namespace fsmc::sim {

namespace {

/// The run over `iface` in the protocol of `Profile`: its FC node and the vehicle, each on a
/// socket with its node's receive filters.
template <class Profile, class Controller>
SilResult runOn(const SilConfig& cfg, Controller& ctl, const std::string& iface, bool keepRows, const RunTaps& taps) {
    auto fcBus = openNodeBus(iface, Profile::kFcFilters);
    auto vehBus = openNodeBus(iface, Profile::kVehicleFilters);
    auto logBus = openNodeBus(iface, {}, 8 << 20);  // every frame

    hal::host::SimClock clock;
    SilParamHooks hooks(cfg);
    auto fc = Profile::makeFcNode(cfg.fc, *fcBus, clock, ctl, hooks);
    // A ground station (taps.gcs): the FC node's MAVLink endpoint, served between poll and tick.
    std::optional<node::GcsEndpoint<decltype(fc)>> gcs;
    if (taps.gcs != nullptr) gcs.emplace(taps.gcsConfig, fc, *taps.gcs, clock);
    VehicleNode vehicle(cfg, *vehBus);
    vehicle.setKeepRows(keepRows);
    if (taps.command) vehicle.setCommandTap(taps.command);
    SilResult r;
    auto drainLog = [&] {
        hal::CanFrame f;
        while (logBus->receive(f) == hal::IoResult::Done) {
            f.timestampUs = clock.nowMicros();  // the simulation's time, as the in-process log
            if (taps.bus) taps.bus(f);
            ++r.framesOnWire;
        }
    };
    constexpr int kTimeoutMs = 2000;
    const auto wall0 = std::chrono::steady_clock::now();
    (void)runSteps(
        vehicle, tickCount(cfg),
        [&](std::int64_t k) {
            if (taps.pace) taps.pace(k);
            if (k > 0) drainLog();
            clock.set(stepMicros(cfg, k));
        },
        [&](std::int64_t) {
            while (fc.poll() == 0) {
                if (!fcBus->waitReadable(kTimeoutMs)) {
                    throw std::runtime_error("the sensor frames did not come back on " + iface);
                }
            }
            if (gcs) gcs->poll();
            fc.tick();
            if (gcs) gcs->sendDue();
        },
        [&](std::int64_t) {
            if (!vehBus->waitReadable(kTimeoutMs)) throw std::runtime_error("the command frame did not come back on " + iface);
            return true;
        });
    drainLog();
    r.wallSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
    (void)logBus->waitReadable(10);
    drainLog();
    r.loopStatus = fc.loop().status();
    takeVehicleResults(vehicle, r, keepRows);
    if (gcs) {
        GcsReport g;
        g.link = taps.gcs->counters();
        g.endpoint = gcs->counters();
        g.flightS = static_cast<double>(fc.loop().status().ticks) * cfg.dt();
        r.gcs = g;
    }
    return r;
}

}  // namespace

std::unique_ptr<hal::linux_can::SocketCanBus> openNodeBus(const std::string& iface,
                                                          std::span<const hal::IdFilter> filters, int rcvbufBytes) {
    hal::linux_can::SocketCanOptions o;
    o.interface = iface;
    for (const hal::IdFilter& f : filters) o.filters.push_back(hal::linux_can::CanFilter::from(f));
    o.rcvbufBytes = rcvbufBytes;
    std::string err;
    auto bus = hal::linux_can::SocketCanBus::open(o, err);
    if (!bus) throw std::runtime_error(err);
    return bus;
}

SilResult runSilOnInterface(const SilConfig& cfg, const std::string& iface, bool keepRows, const RunTaps& taps) {
    validate(cfg);
    requireNoSetpoints(cfg, "over a real interface (--bus)");
    if (taps.gcs != nullptr) requireFcNodeForGcs(cfg);
    if (cfg.transport != Transport::Can) {
        throw std::invalid_argument("a real bus (--bus) carries the sensors too: use transport \"can\"");
    }
    return withProfile(cfg.protocol, [&]<class Profile>(Profile) {
        return withController(cfg, [&](auto& ctl) { return runOn<Profile>(cfg, ctl, iface, keepRows, taps); });
    });
}

}  // namespace fsmc::sim
