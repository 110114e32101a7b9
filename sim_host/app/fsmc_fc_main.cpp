// fsmc-fc: the firmware attitude loop on the host HAL, talking only CAN. It takes ATTITUDE and
// RATES from the vehicle, SETPOINT and ARM_CMD from tools, and sends MOMENT_CMD, FC_STATUS,
// FC_E2E and telemetry; with --protocol dronecan it is the DroneCAN node instead (the protocol's
// profile gives the node, its filters and its defaults: protocol_profile.hpp).
//
//   fsmc-fc --can vcan0 --arm                         lock-step: one tick per sensor sample
//   fsmc-fc --can vcan0 --arm --mode realtime --duration 10     paced at 1 kHz
//   fsmc-fc --slcan /tmp/fsmc-pty --arm --mode realtime --tick-on arrival --rt-priority 80 --lock-memory
//                                       ticks on each sample's arrival, with a deadline, under SCHED_FIFO
//   fsmc-fc --can vcan0 --arm --mode realtime --mavlink udp:127.0.0.1:14550   QGroundControl watches and tunes
#include "fsmc/hal/linux/monotonic_clock.hpp"
#include "fsmc/node/fc_config.hpp"
#include "fsmc/node/fc_node_concept.hpp"
#include "fsmc/sim/bus_runner.hpp"
#include "fsmc/sim/cli_common.hpp"
#include "fsmc/sim/config_fields.hpp"
#include "fsmc/sim/config_json.hpp"
#include "fsmc/sim/controller_factory.hpp"
#include "fsmc/sim/mavlink_link.hpp"
#include "fsmc/sim/node_link.hpp"
#include "fsmc/sim/node_table_file.hpp"
#include "fsmc/sim/protocol_profile.hpp"
#include "fsmc/sim/run_outputs.hpp"
#include "fsmc/sim/sil_runner.hpp"
#include "fsmc/hal/linux/rt_pacer.hpp"

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace {

int fail(const std::string& msg, int code = 1) { return fsmc::sim::reportError("fsmc-fc", msg, code); }

struct RunOptions {
    std::string mode = "lockstep";
    std::string tickOn = "clock";  // realtime: "clock" (the pacer's deadlines) or "arrival" (each sample)
    double deadlineMarginUs = 250.0;  // arrival: a tick is forced a period plus this after the last
    fsmc::hal::linux_can::RtSettings rt;
    double durationS = 0.0;  // 0: until stopped or idle
    int idleExitMs = 3000;
    bool quiet = false;
    std::string statsPath;
};

nlohmann::json e2eJson(const fsmc::can::E2eCounters& c) {
    return {{"ok", c.ok},           {"initial", c.initial},         {"repeated", c.repeated},
            {"ok_some_lost", c.okSomeLost}, {"frames_lost", c.framesLost}, {"wrong_sequence", c.wrongSequence},
            {"wrong_crc", c.wrongCrc},   {"wrong_length", c.wrongLength}};
}

nlohmann::json statsJson(const fsmc::hal::linux_can::JitterStats& s) {
    return {{"periods", s.periods}, {"p50_us", s.p50Us}, {"p99_us", s.p99Us}, {"max_us", s.maxUs},
            {"deadline_misses", s.deadlineMisses}};
}

bool arrivalMode(const RunOptions& ro) { return ro.mode == "realtime" && ro.tickOn == "arrival"; }

/// The realtime modes' period jitter and the settings that produced it, for --stats.
void timingJson(nlohmann::json& j, const RunOptions& ro, const fsmc::hal::linux_can::JitterStats& jit,
                const fsmc::sim::NodeLink& link) {
    j["link"] = link.name();
    j["realtime"] = {{"fifo_priority", ro.rt.fifoPriority}, {"lock_memory", ro.rt.lockMemory}, {"cpu", ro.rt.cpu},
                     {"spin_us", ro.rt.spinUs}};
    if (ro.mode != "realtime") return;
    j["tick_on"] = ro.tickOn;
    nlohmann::json pj = statsJson(jit);
    if (arrivalMode(ro)) {
        pj["measure"] = "|tick interval - period|; deadline_misses: ticks forced by the deadline (no sample in time)";
        pj["deadline_margin_us"] = ro.deadlineMarginUs;
    } else {
        pj["measure"] = "wake-up lateness after the clock deadline; deadline_misses: a period or more late";
    }
    j["period_jitter"] = pj;
}

void printJitter(const RunOptions& ro, const fsmc::hal::linux_can::JitterStats& jit) {
    if (ro.mode != "realtime") return;
    std::printf("  %s p50 %.1f us, p99 %.1f us, max %.1f us, deadline misses %llu of %llu\n",
                arrivalMode(ro) ? "tick-interval jitter" : "period jitter", jit.p50Us, jit.p99Us, jit.maxUs,
                static_cast<unsigned long long>(jit.deadlineMisses), static_cast<unsigned long long>(jit.periods));
}

/// A ground station's MAVLink endpoint beside the node (--mavlink), or none: served after the
/// node's poll() (and, in lock-step, while no sample comes, so HEARTBEAT keeps its rate), sending
/// after its tick(). The load it reports (SYS_STATUS.load) is the node's share of its period: the
/// wall time from poll to after the tick, over the ticks of about a second, divided by their periods.
template <class Node>
class GcsBeside {
public:
    GcsBeside(const fsmc::sim::MavlinkOptions& o, fsmc::hal::ByteLink* link, Node& node, const fsmc::hal::Clock& clock,
              std::uint64_t periodNs)
        : periodNs_(periodNs), window_(std::max<std::uint64_t>(1, 1'000'000'000ull / std::max<std::uint64_t>(1, periodNs))) {
        if (link == nullptr) return;
        fsmc::node::GcsConfig c;
        c.systemId = static_cast<std::uint8_t>(o.systemId);
        ep_.emplace(c, node, *link, clock);
    }
    void begin() noexcept { t0_ = fsmc::hal::linux_can::RtPacer::nowNs(); }
    void afterPoll() noexcept {
        if (ep_) ep_->poll();
    }
    void afterTick() noexcept {
        if (!ep_) return;
        ep_->sendDue();
        busyNs_ += fsmc::hal::linux_can::RtPacer::nowNs() - t0_;
        if (++ticks_ % window_ == 0) {
            const double share = static_cast<double>(busyNs_) / static_cast<double>(window_ * periodNs_);
            ep_->noteLoad(static_cast<std::uint16_t>(std::min(1000.0, std::round(share * 1000.0))));
            busyNs_ = 0;
        }
    }
    /// Between ticks (no sample yet): what came in and what is due.
    void idle() noexcept {
        if (!ep_) return;
        ep_->poll();
        ep_->sendDue();
    }
    [[nodiscard]] const std::optional<fsmc::node::GcsEndpoint<Node>>& endpoint() const noexcept { return ep_; }

private:
    std::uint64_t periodNs_, window_;
    std::optional<fsmc::node::GcsEndpoint<Node>> ep_;
    std::uint64_t t0_ = 0, busyNs_ = 0, ticks_ = 0;
};

/// The node's loop until the duration, a stop signal, the SLCAN peer's hang-up or (lock-step)
/// --idle-exit-ms without a sample: lock-step ticks once per fresh sample; realtime on the clock
/// ticks every period and notes overruns; realtime on arrival ticks as soon as a sample is complete
/// or, when none came, at the deadline. `afterFresh()` runs after each tick on a fresh sample; the
/// ground station's endpoint (`gcs`) is served around each tick.
/// Returns the realtime modes' period jitter.
template <fsmc::node::FlightControllerNode Node, class AfterFresh>
fsmc::hal::linux_can::JitterStats driveNode(const RunOptions& ro, std::uint64_t periodNs, fsmc::sim::NodeLink& link,
                                            Node& node, GcsBeside<Node>& gcs, AfterFresh&& afterFresh) {
    using fsmc::hal::linux_can::RtPacer;
    const std::uint64_t spinNs = std::uint64_t{ro.rt.spinUs} * 1000u;
    const std::uint64_t t0 = RtPacer::nowNs();
    const std::uint64_t endNs = ro.durationS > 0 ? t0 + static_cast<std::uint64_t>(ro.durationS * 1e9) : UINT64_MAX;
    auto running = [&] { return !fsmc::sim::gStopRequested && !link.peerClosed() && RtPacer::nowNs() < endNs; };
    std::uint64_t lastSampleNs = 0;
    bool sawSample = false;
    fsmc::hal::linux_can::JitterStats jit;
    if (ro.mode == "lockstep") {
        while (running()) {
            gcs.begin();
            if (node.poll() > 0) {
                gcs.afterPoll();
                node.tick();
                gcs.afterTick();
                afterFresh();
                sawSample = true;
                lastSampleNs = RtPacer::nowNs();
                continue;
            }
            const std::uint64_t now = RtPacer::nowNs();
            if (sawSample && now - lastSampleNs > static_cast<std::uint64_t>(ro.idleExitMs) * 1'000'000u) break;
            // At least every 10 ms without frames: a DroneCAN node's timers (NodeStatus 1 Hz,
            // ArmingStatus 2 Hz) run in poll(), so they keep their due times within 10 ms with
            // no AHRS on the bus. The ground station's endpoint too (HEARTBEAT, its answers).
            gcs.idle();
            (void)link.waitReadable(10);
        }
    } else if (arrivalMode(ro)) {
        fsmc::hal::linux_can::ArrivalPacer pacer(periodNs, static_cast<std::uint64_t>(ro.deadlineMarginUs * 1000.0));
        pacer.start(RtPacer::nowNs());
        while (running()) {
            const std::uint64_t deadline = pacer.deadlineNs();
            bool fresh = false;
            if (spinNs > 0) {
                // Sleep in the link's wait until spinNs before the sample is due (a period after
                // the last tick), then poll it without sleeping until it comes or the deadline.
                const std::uint64_t due = deadline - static_cast<std::uint64_t>(ro.deadlineMarginUs * 1000.0);
                if (due > spinNs) (void)link.waitReadableUntil(due - spinNs);
                while (!fsmc::sim::gStopRequested && !link.peerClosed() && RtPacer::nowNs() < deadline) {
                    if (node.poll() > 0) {
                        fresh = true;
                        break;
                    }
                }
            }
            for (;;) {
                if (fresh) break;
                if (node.poll() > 0) {
                    fresh = true;
                    break;
                }
                if (!link.waitReadableUntil(deadline) &&
                    (RtPacer::nowNs() >= deadline || fsmc::sim::gStopRequested)) {
                    break;
                }
                if (link.peerClosed()) break;
            }
            const std::uint64_t now = RtPacer::nowNs();
            gcs.begin();
            gcs.afterPoll();
            node.tick();
            gcs.afterTick();
            if (fresh) afterFresh();
            pacer.noteTick(now, fresh);
        }
        jit = pacer.stats();
    } else {
        RtPacer pacer(periodNs, spinNs);
        pacer.start();
        while (running()) {
            const bool startedLate = pacer.waitNext();  // woke a whole period or more late
            gcs.begin();
            const bool fresh = node.poll() > 0;
            gcs.afterPoll();
            node.tick();
            gcs.afterTick();
            if (fresh) afterFresh();
            if (startedLate || pacer.behind()) node.noteOverrun();  // late start, or ran past the next deadline
        }
        jit = pacer.stats();
    }
    link.finish();
    return jit;
}

// ---- what fsmc-fc reports of its node: one overload per node type (their own counters differ:
// the fsmc node's end-to-end checks per frame and its sensor-to-command latency; the DroneCAN
// node's transport and services). Everything else is the same for every protocol (runNode).

/// The fsmc node: the sensor-to-command latency of each fresh sample (its stamp is the frame's
/// receive time on the realtime clock).
template <class Controller>
void noteFreshSample(const fsmc::node::FcNode<Controller>& node, std::vector<double>& latencyUs) {
    const std::uint64_t stamp = node.lastSampleStampUs();
    if (stamp != 0) latencyUs.push_back(static_cast<double>(fsmc::hal::linux_can::realtimeMicros() - stamp));
}
/// The DroneCAN node stamps a sample with its own clock at the poll that completed it: no latency.
template <class Controller>
void noteFreshSample(const fsmc::node::DronecanFcNode<Controller>&, std::vector<double>&) {}

/// The estimator as the node ran it (sensors imu): its last output's faults and its counters.
template <class T>
nlohmann::json estimatorJson(const fsmc::node::EstimatedAttitude<T>& est) {
    const auto& c = est.estimator().counters();
    const fsmc::node::EstimateReport r = est.report();
    return {{"imu_samples", est.imuSamples()},
            {"mag_samples", est.magSamples()},
            {"aligned", r.aligned},
            {"faults", r.faults},
            {"attitude", {r.phi, r.theta, r.psi}},
            {"bias", {r.bp, r.bq, r.br}},
            {"accel_rejected", c.accelRejected},
            {"non_finite", c.nonFinite},
            {"mag_rejected", c.magRejected},
            {"gyro_saturated", c.gyroSaturated},
            {"accel_saturated", c.accelSaturated},
            {"gyro_stuck", c.gyroStuck},
            {"accel_stuck", c.accelStuck},
            {"mag_stuck", c.magStuck},
            {"mag_timeouts", c.magTimeouts},
            {"alignments", c.alignments}};
}

template <class Controller>
void nodeJson(nlohmann::json& j, const fsmc::node::FcNode<Controller>& node, const fsmc::sim::SilConfig& cfg,
              const fsmc::hal::linux_can::JitterStats& lat, const fsmc::sim::NodeLink& link) {
    const auto& ls = node.loop().status();
    const auto& nc2 = node.counters();
    j["setpoints_rejected_by_reason"] = {{"non_finite", nc2.setpointsNonFinite},
                                         {"pitch_at_limit", nc2.setpointsPitchAtLimit},
                                         {"out_of_range", nc2.setpointsOutOfRange}};
    j["loop_overruns"] = nc2.loopOverruns;
    j["saturated_frames"] = ls.saturatedFrames;
    j["saturated_ticks_per_axis"] = ls.saturatedAxis;
    j["non_finite_ticks"] = ls.nonFiniteInputs + ls.nonFiniteOutputs;
    j["e2e"] = {{"attitude", e2eJson(node.attitudeE2e())}, {"rates", e2eJson(node.ratesE2e())},
                {"imu_gyro", e2eJson(node.imuGyroE2e())}, {"imu_accel", e2eJson(node.imuAccelE2e())},
                {"mag", e2eJson(node.magE2e())},
                {"setpoint", e2eJson(node.setpointE2e())}, {"arm", e2eJson(node.armE2e())}};
    j["sensors"] = {{"source", cfg.fc.sensors == fsmc::node::SensorSource::Imu ? "imu" : "state"},
                    {"ignored_frames", nc2.sensorIgnored}, {"unpaired_frames", nc2.unpairedSensorFrames},
                    {"mag_frames", nc2.magSamples}, {"imu_clipped", nc2.imuClipped}, {"mag_clipped", nc2.magClipped},
                    {"estimator_failsafe_ticks", nc2.estimatorFailsafeTicks}};
    if (cfg.fc.sensors == fsmc::node::SensorSource::Imu) j["estimator"] = estimatorJson(node.estimatedAttitude());
    j["sensor_to_command_latency"] = statsJson(lat);
    j["sensor_to_command_latency"].erase("deadline_misses");
    j["sensor_to_command_latency"]["measure"] =
        "from the sample's receive stamp (SocketCAN: the kernel's; SLCAN: when its line was parsed) to after MOMENT_CMD was sent";
    const auto& bc = link.counters();
    j["socket"] = {{"tx_frames", bc.txFrames}, {"tx_would_block", bc.txWouldBlock},
                   {"rx_frames", bc.rxFrames}, {"rx_overflows", bc.rxOverflows},
                   {"filtered_frames", link.filteredFrames()}};
}

template <class Controller>
void nodeJson(nlohmann::json& j, const fsmc::node::DronecanFcNode<Controller>& node, const fsmc::sim::SilConfig& cfg,
              const fsmc::hal::linux_can::JitterStats& /*lat*/, const fsmc::sim::NodeLink& /*link*/) {
    const auto& c = node.counters();
    const auto& rx = node.rxCounters();
    j["node_id"] = cfg.fc.dronecan.nodeId;
    j["params"] = {{"reads", c.paramReads}, {"writes", c.paramWrites}, {"writes_refused", c.paramWritesRefused},
                   {"unknown", c.paramUnknown}, {"opcodes", c.opcodes}};
    j["node_info_requests"] = c.nodeInfoRequests;
    j["restarts"] = c.restarts;
    j["arming"] = {{"commands", c.armCommands}, {"ignored", c.armIgnored}, {"refused_source", c.armRefused},
                   {"armed", node.mode() == fsmc::node::FcMode::Armed || node.mode() == fsmc::node::FcMode::Failsafe}};
    j["setpoints"] = {{"accepted", c.setpointsAccepted}, {"rejected", c.setpointsRejected},
                      {"refused_source", c.setpointsRefusedSource}};
    j["log_messages"] = {{"sent", c.logMessages}, {"suppressed", c.logSuppressed}};
    j["sensors"] = {{"source", cfg.fc.sensors == fsmc::node::SensorSource::Imu ? "imu" : "state"},
                    {"ignored_transfers", c.sensorIgnored}, {"bad_solutions", c.badSolutions},
                    {"mag_samples", c.magSamples}, {"estimator_failsafe_ticks", c.estimatorFailsafeTicks}};
    if (cfg.fc.sensors == fsmc::node::SensorSource::Imu) j["estimator"] = estimatorJson(node.estimatedAttitude());
    const auto& ts = node.timeSync();
    j["time_sync"] = {{"messages", ts.counters().messages}, {"adjustments", ts.counters().adjustments},
                      {"master", ts.masterNodeId()},
                      {"offset_us", ts.offsetUs() ? nlohmann::json(*ts.offsetUs()) : nlohmann::json(nullptr)}};
    j["rx_frames"] = {{"accepted", rx.accepted},       {"not_for_us", rx.notForUs},   {"malformed", rx.malformed},
                      {"unknown_type", rx.unknownType}, {"missing_start", rx.missingStart},
                      {"bad_toggle", rx.badToggle},     {"wrong_transfer_id", rx.wrongTransferId},
                      {"crc_mismatch", rx.crcMismatch}, {"overlong", rx.overlong},   {"no_slot", rx.noSlot},
                      {"table_full", rx.tableFull},     {"stateless_transfers", rx.stateless}};
    j["transfers_sent"] = node.txCounters().transfers;
    j["transfers_deadline_missed"] = node.txCounters().deadlineMissed;
    j["bus"] = fsmc::sim::fcBusJson(fsmc::sim::fcBusReport(node, node.nowMicros(), fsmc::node::drivesMotors(cfg.fc)));
    j["lambda"] = node.config().controller.lambda;
}

template <class Controller>
void printNode(const fsmc::node::FcNode<Controller>& node, const RunOptions& ro, const fsmc::sim::SilConfig& /*cfg*/,
               const fsmc::hal::linux_can::JitterStats& jit, const fsmc::hal::linux_can::JitterStats& lat,
               const fsmc::math::Vec3<typename Controller::Scalar>& target) {
    const auto& ls = node.loop().status();
    std::printf("fsmc-fc: %s, %llu ticks, %llu samples, target %.4f %.4f %.4f, %s\n", ro.mode.c_str(),
                static_cast<unsigned long long>(ls.ticks), static_cast<unsigned long long>(node.samples()),
                static_cast<double>(target(0)), static_cast<double>(target(1)), static_cast<double>(target(2)),
                node.mode() == fsmc::node::FcMode::Armed ? "armed" : "disarmed");
    std::printf("  sensor-to-command latency p50 %.1f us, p99 %.1f us, max %.1f us\n", lat.p50Us, lat.p99Us, lat.maxUs);
    printJitter(ro, jit);
    const auto& a = node.attitudeE2e();
    std::printf("  e2e attitude: ok %llu, repeated %llu, lost %llu, wrong sequence %llu, wrong crc %llu\n",
                static_cast<unsigned long long>(a.ok + a.initial), static_cast<unsigned long long>(a.repeated),
                static_cast<unsigned long long>(a.framesLost), static_cast<unsigned long long>(a.wrongSequence),
                static_cast<unsigned long long>(a.wrongCrc));
}

template <class Controller>
void printNode(const fsmc::node::DronecanFcNode<Controller>& node, const RunOptions& ro, const fsmc::sim::SilConfig& cfg,
               const fsmc::hal::linux_can::JitterStats& jit, const fsmc::hal::linux_can::JitterStats& /*lat*/,
               const fsmc::math::Vec3<typename Controller::Scalar>& /*target*/) {
    const auto& rx = node.rxCounters();
    std::printf("fsmc-fc: DroneCAN node %u, %s, %llu ticks, %llu samples, %llu parameter writes, %s\n",
                static_cast<unsigned>(cfg.fc.dronecan.nodeId), ro.mode.c_str(),
                static_cast<unsigned long long>(node.loop().status().ticks), static_cast<unsigned long long>(node.samples()),
                static_cast<unsigned long long>(node.counters().paramWrites),
                node.mode() == fsmc::node::FcMode::Armed ? "armed" : "disarmed");
    std::printf("  frames accepted %llu, refused %llu\n", static_cast<unsigned long long>(rx.accepted),
                static_cast<unsigned long long>(rx.refused()));
    printJitter(ro, jit);
}

/// fsmc-fc's parameter hooks: SilParamHooks (config.json's validation, SAVE into --params, ERASE
/// removes it) and the defaults a start without saved parameters reads (config.json and the
/// command line without --params' file): what ERASE then RestartNode return to, and GetSet's
/// default_value.
class FcParamHooks final : public fsmc::node::ParamHooks {
public:
    FcParamHooks(fsmc::sim::SilParamHooks& inner, const fsmc::node::FcConfig& defaults,
                 fsmc::dronecan::DnaStorage* nodeTable = nullptr)
        : inner_(inner), defaults_(defaults), nodeTable_(nodeTable) {}
    bool accept(const fsmc::node::FcConfig& c) noexcept override { return inner_.accept(c); }
    bool save(const fsmc::node::FcConfig& c) noexcept override { return inner_.save(c); }
    bool erase() noexcept override { return inner_.erase(); }
    [[nodiscard]] fsmc::node::FcConfig defaults(const fsmc::node::FcConfig& /*built*/) const noexcept override { return defaults_; }
    /// The allocator's table: --node-table's file (none: the node's RAM).
    [[nodiscard]] fsmc::dronecan::DnaStorage* nodeTable() noexcept override { return nodeTable_; }

private:
    fsmc::sim::SilParamHooks& inner_;
    fsmc::node::FcConfig defaults_;
    fsmc::dronecan::DnaStorage* nodeTable_;
};

/// The flight controller of `cfg` in the protocol of `Profile` on `link`, until driveNode stops;
/// then its stats (--stats) and summary. A node with parameter services (DroneCAN's) writes SAVE's
/// configuration to `paramsPath` (the next start with --params reads it).
template <class Profile, class Controller>
int runNode(const RunOptions& ro, const fsmc::sim::SilConfig& cfg, const fsmc::node::FcConfig& defaults,
            const std::string& paramsPath, fsmc::dronecan::DnaStorage* nodeTable, fsmc::sim::NodeLink& link,
            const fsmc::sim::MavlinkOptions& mav, fsmc::hal::linux_can::UdpLink* gcsLink, Controller& ctl) {
    fsmc::hal::linux_can::MonotonicClock clock;
    auto save = [&](const fsmc::node::FcConfig& fc) {
        if (paramsPath.empty()) return false;
        fsmc::sim::SilConfig c = cfg;
        c.fc = fc;
        c.fc.armAtStart = false;  // arming is the command line's, not a parameter
        std::ofstream f(paramsPath);
        f << fsmc::sim::toJson(c).dump(2) << "\n";
        return static_cast<bool>(f);
    };
    auto erase = [&] {
        std::error_code ec;
        return !paramsPath.empty() && (std::filesystem::remove(paramsPath, ec) || !ec);
    };
    fsmc::sim::SilParamHooks silHooks(cfg, save, erase);
    FcParamHooks hooks(silHooks, defaults, nodeTable);
    auto node = Profile::makeFcNode(cfg.fc, link.bus(), clock, ctl, hooks);
    std::vector<double> latencyUs;
    latencyUs.reserve(1 << 16);
    const std::uint64_t periodNs = fsmc::node::fcNodeConfig(cfg.fc).periodNs;
    GcsBeside<decltype(node)> gcs(mav, gcsLink, node, clock, periodNs);
    const fsmc::hal::linux_can::JitterStats jit =
        driveNode(ro, periodNs, link, node, gcs, [&] { noteFreshSample(node, latencyUs); });

    const fsmc::hal::linux_can::JitterStats lat = fsmc::hal::linux_can::summariseLateness(latencyUs, 1e9);
    const auto& ls = node.loop().status();
    const auto target = ctl.target();
    nlohmann::json j;
    j["protocol"] = Profile::kName;
    j["mode"] = ro.mode;
    j["ticks"] = ls.ticks;
    j["samples"] = node.samples();
    j["sensor_misses"] = ls.sensorMisses;
    j["setpoints_accepted"] = node.counters().setpointsAccepted;
    j["setpoints_rejected"] = node.counters().setpointsRejected;
    j["arm_commands"] = node.counters().armCommands;
    j["armed"] = node.mode() == fsmc::node::FcMode::Armed;
    j["target"] = {static_cast<double>(target(0)), static_cast<double>(target(1)), static_cast<double>(target(2))};
    nodeJson(j, node, cfg, lat, link);
    timingJson(j, ro, jit, link);
    if (gcsLink != nullptr) {
        const auto c = gcsLink->counters();
        j["mavlink"] = {{"address", mav.address},
                        {"local_port", gcsLink->localPort()},
                        {"system_id", mav.systemId},
                        {"link", {{"tx_bytes", c.txBytes},
                                  {"tx_dropped", c.txDropped},
                                  {"rx_bytes", c.rxBytes},
                                  {"rx_dropped", c.rxDropped},
                                  {"errors", c.errors},
                                  {"refusals", gcsLink->refusals()}}}};
    }
    if (!ro.statsPath.empty()) {
        std::ofstream f(ro.statsPath);
        f << j.dump(2) << "\n";
        if (!f) return fail("cannot write " + ro.statsPath);
    }
    if (!ro.quiet) {
        printNode(node, ro, cfg, jit, lat, target);
        if (gcsLink != nullptr) {
            const auto c = gcsLink->counters();
            std::printf("  mavlink: sent %llu bytes, %llu not sent, received %llu bytes, %llu link errors (%llu refused: nobody listening)\n",
                        static_cast<unsigned long long>(c.txBytes), static_cast<unsigned long long>(c.txDropped),
                        static_cast<unsigned long long>(c.rxBytes), static_cast<unsigned long long>(c.errors),
                        static_cast<unsigned long long>(gcsLink->refusals()));
        }
    }
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{"fsmc-fc: the fuzzy sliding-mode attitude loop as a CAN node"};
    std::string configPath, controller, numeric, sensors;
    fsmc::sim::NodeLinkOptions linkOpts;
    RunOptions ro;
    bool arm = false;
    double telemetryHz = 100.0, statusHz = 10.0;
    fsmc::sim::addNodeLinkOptions(app, linkOpts);
    app.add_option("--config", configPath, "JSON configuration (as fsmc-sil's): gains, dt, target")
        ->check(CLI::ExistingFile);
    app.add_option("--controller", controller, "fsmc or smc")->check(fsmc::sim::isChoice("controller"));
    app.add_option("--numeric", numeric, "float or q16")->check(fsmc::sim::isChoice("numeric"));
    app.add_option("--sensors", sensors,
                   "state (fly ATTITUDE + RATES or ahrs.Solution, the default) or imu (IMU_GYRO + IMU_ACCEL and MAG, "
                   "or ahrs.RawIMU and MagneticFieldStrength2, into the FC's attitude estimator)")
        ->check(fsmc::sim::isChoice("sensors"));
    app.add_option("--mode", ro.mode, "lockstep: one tick per sensor sample; realtime: paced by the clock")
        ->check(CLI::IsMember({"lockstep", "realtime"}));
    auto* tickOn = app.add_option("--tick-on", ro.tickOn,
                                  "Realtime: clock (every period on the clock) or arrival (as soon as the sensor "
                                  "sample is complete, at the latest a period plus --deadline-margin-us after the last tick)")
                       ->check(CLI::IsMember({"clock", "arrival"}));
    app.add_option("--deadline-margin-us", ro.deadlineMarginUs,
                   "--tick-on arrival: how long past the period to wait for a sample before ticking without one [us]")
        ->check(fsmc::sim::numberIn(0.0, 1e6))
        ->needs(tickOn);
    fsmc::sim::addRealtimeOptions(app, ro.rt);
    app.add_option("--duration", ro.durationS, "Stop after this many seconds (0: until SIGINT/SIGTERM or idle)")
        ->check(fsmc::sim::numberIn(0.0, 86400.0));
    app.add_option("--idle-exit-ms", ro.idleExitMs, "Lock-step: stop when no sample came for this long")
        ->check(fsmc::sim::integerIn(1, 3600000));
    app.add_flag("--arm", arm, "Start armed (a flight controller starts disarmed)");
    app.add_option("--telemetry-hz", telemetryHz, "TELEM_S/TELEM_SDOT/TELEM_ETA rate (0: off)")->check(fsmc::sim::numberIn(0.0, 100000.0));
    app.add_option("--status-hz", statusHz, "FC_STATUS, FC_E2E, FC_HEALTH, FC_CAN and FC_TARGET rate")->check(fsmc::sim::numberIn(0.1, 100000.0));
    app.add_option("--stats", ro.statsPath, "Write the run's counters and timing as JSON here");
    std::string protocol, paramsPath, nodeTablePath;
    app.add_option("--protocol", protocol, "fsmc (the project's frames) or dronecan (DroneCAN node, 500 Hz)")
        ->check(fsmc::sim::isChoice("protocol"));
    app.add_option("--params", paramsPath,
                   "DroneCAN: parameters saved by param.ExecuteOpcode SAVE are written here and read at start");
    app.add_option("--node-table", nodeTablePath,
                   "DroneCAN: the node ID allocator's table, kept in this file (default: --params's file with "
                   "\".nodes\" appended; without either, in memory)");
    fsmc::sim::MavlinkOptions mav;
    fsmc::sim::addMavlinkOptions(app, mav);
    app.add_flag("-q,--quiet", ro.quiet, "Print nothing on success");
    if (const auto rc = fsmc::sim::parseCommandLine(app, argc, argv, "fsmc-fc")) return *rc;
    if (ro.tickOn != "clock" && ro.mode != "realtime") return fail("--tick-on " + ro.tickOn + " needs --mode realtime", 2);
    try {
        nlohmann::json patch = nlohmann::json::object();
        if (!protocol.empty()) patch["protocol"] = protocol;
        if (!controller.empty()) patch["controller"] = controller;
        if (!numeric.empty()) patch["numeric"] = numeric;
        if (!sensors.empty()) patch["sensors"] = sensors;
        patch["telemetry_hz"] = telemetryHz;
        fsmc::sim::ConfigLayers layers;
        if (!configPath.empty()) layers.addFile(configPath);
        // The defaults: the same layers without the saved parameters (ERASE's and GetSet's).
        fsmc::sim::ConfigLayers defaultLayers = layers;
        fsmc::sim::SilConfig defaults = defaultLayers.add(patch).resolve();
        if (!paramsPath.empty() && std::filesystem::exists(paramsPath)) layers.addFile(paramsPath);
        // The keys no layer set take the protocol profile's defaults (DroneCAN: dt 2 ms ...).
        fsmc::sim::SilConfig cfg = layers.add(patch).resolve();
        const std::string profileNote = fsmc::sim::profileDefaultsLine(cfg.protocol, layers.profileDefaults());
        if (!ro.statsPath.empty()) {  // fail now, not after the run, when the stats cannot be written
            std::error_code ec;
            const bool existed = std::filesystem::exists(ro.statsPath, ec);
            if (std::filesystem::is_directory(ro.statsPath, ec)) return fail("--stats " + ro.statsPath + " is a directory");
            std::ofstream probe(ro.statsPath, std::ios::app);
            if (!probe) return fail("cannot write " + ro.statsPath + ": " + std::strerror(errno));
            probe.close();
            if (!existed) std::filesystem::remove(ro.statsPath, ec);
        }
        // The node as fsmc-sil's (fail-safes from the configuration), with this program's status
        // rate and arming.
        cfg.fc.statusHz = statusHz;
        cfg.fc.armAtStart = arm;
        defaults.fc.statusHz = statusHz;
        defaults.fc.armAtStart = arm;
        // The allocator's table where the parameters are kept: read now (a broken file is one error line).
        if (nodeTablePath.empty() && !paramsPath.empty()) nodeTablePath = paramsPath + ".nodes";
        std::optional<fsmc::sim::NodeTableFile> nodeTable;
        if (!nodeTablePath.empty() && cfg.protocol == fsmc::sim::Protocol::Dronecan) nodeTable.emplace(nodeTablePath);
        fsmc::sim::applyRealtimeOptions(ro.rt);  // before the bus: a refusal is said at once
        // The ground station's link before the bus: a refusal is said at once.
        std::unique_ptr<fsmc::hal::linux_can::UdpLink> gcsLink;
        if (mav.on()) gcsLink = fsmc::sim::openMavlinkLink(mav);
        return fsmc::sim::withProfile(cfg.protocol, [&]<class Profile>(Profile) {
            fsmc::sim::NodeLink link(linkOpts, Profile::kFcFilters);
            fsmc::sim::installStopHandlers();
            if (!ro.quiet && !profileNote.empty()) std::printf("fsmc-fc: %s\n", profileNote.c_str());
            if (!ro.quiet && gcsLink) std::printf("fsmc-fc: %s\n", fsmc::sim::mavlinkLinkLine(mav, *gcsLink).c_str());
            if (!ro.quiet) (void)std::fflush(stdout);
            return fsmc::sim::withController(cfg, [&](auto& ctl) {
                return runNode<Profile>(ro, cfg, defaults.fc, paramsPath, nodeTable ? &*nodeTable : nullptr, link, mav,
                                        gcsLink.get(), ctl);
            });
        });
    } catch (const std::exception& e) {
        return fail(e.what());
    }
}
