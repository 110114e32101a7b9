#include "fsmc/sim/run_outputs.hpp"

#include "fsmc/sim/config_fields.hpp"
#include "fsmc/sim/config_json.hpp"
#include "fsmc/sim/metrics.hpp"

#include <array>
#include <charconv>
#include <cstdio>
#include <fstream>
#include <stdexcept>
#include <string>
#include <utility>

namespace fsmc::sim {

namespace {
using nlohmann::json;
/// The MAVLink endpoint's counters (node::GcsCounters) as summary.json's mavlink.endpoint.
json gcsEndpointJson(const node::GcsCounters& c) {
    using node::GcsMessage;
    return {{"frames_in", c.framesIn},
            {"bytes_in", c.bytesIn},
            {"bad_crc", c.badCrc},
            {"unknown_messages", c.unknownMessages},
            {"ignored", c.ignored},
            {"gcs_heartbeats", c.gcsHeartbeats},
            {"commands", c.commands},
            {"commands_unsupported", c.commandsUnsupported},
            {"param_lists", c.paramLists},
            {"param_reads", c.paramReads},
            {"param_writes", c.paramWrites},
            {"param_writes_refused", c.paramWritesRefused},
            {"deferred", c.deferred},
            {"bytes_out", c.bytesOut},
            {"link_drops", c.linkDrops},
            {"sent", {{"HEARTBEAT", c.sentOf(GcsMessage::Heartbeat)},
                      {"SYS_STATUS", c.sentOf(GcsMessage::SysStatus)},
                      {"ATTITUDE", c.sentOf(GcsMessage::Attitude)},
                      {"ATTITUDE_QUATERNION", c.sentOf(GcsMessage::AttitudeQuaternion)},
                      {"ATTITUDE_TARGET", c.sentOf(GcsMessage::AttitudeTarget)},
                      {"SERVO_OUTPUT_RAW", c.sentOf(GcsMessage::ServoOutputRaw)},
                      {"STATUSTEXT", c.sentOf(GcsMessage::Statustext)},
                      {"AUTOPILOT_VERSION", c.sentOf(GcsMessage::AutopilotVersion)},
                      {"COMMAND_ACK", c.sentOf(GcsMessage::CommandAck)},
                      {"PARAM_VALUE", c.sentOf(GcsMessage::ParamValue)},
                      {"MESSAGE_INTERVAL", c.sentOf(GcsMessage::MessageInterval)}}}};
}
}  // namespace

namespace {

using nlohmann::json;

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

json optionalJson(const std::optional<double>& v) { return v ? json(*v) : json(nullptr); }

std::string hexId(const std::array<std::uint8_t, 16>& id) {
    char uid[33];
    for (std::size_t i = 0; i < 16; ++i) std::snprintf(uid + 2 * i, 3, "%02x", id[i]);
    return std::string(uid, 32);
}

json faultJson(const FaultCounters& f) {
    return json{{"sent", f.sent},
                {"dropped", f.dropped},
                {"delayed", f.delayed},
                {"duplicated", f.duplicated},
                {"corrupted", f.corrupted},
                {"blacked_out", f.blackedOut},
                {"bus_off_refused", f.busOffRefused},
                {"bus_off_lost", f.busOffLost}};
}

}  // namespace

void writeTextFile(const std::filesystem::path& p, const std::string& text) {
    std::ofstream f(p, std::ios::binary | std::ios::trunc);
    if (!f) throw std::runtime_error("cannot open " + p.string() + " for writing");
    f.write(text.data(), static_cast<std::streamsize>(text.size()));
    f.close();
    if (!f) throw std::runtime_error("cannot write " + p.string());
}


const char* trajectoryCsvHeader() noexcept {
    return "t,phi,theta,psi,p,q,r,phi_ref,theta_ref,psi_ref,s1,s2,s3,sdot1,sdot2,sdot3,eta1,eta2,"
           "eta3,l_cmd,m_cmd,n_cmd,l,m,n,d1,d2,d3";
}

bool hasEstimateColumns(const SilConfig& cfg) noexcept { return cfg.fc.sensors == node::SensorSource::Imu; }

bool hasEscColumns(const SilConfig& cfg) noexcept {
    return cfg.protocol == Protocol::Dronecan && node::drivesMotors(cfg.fc) && cfg.vehicleDronecan.escStatusHz > 0;
}

nlohmann::json fcBusJson(const FcBusReport& b) {
    static constexpr const char* kHealth[] = {"ok", "warning", "error", "critical"};
    static constexpr const char* kMode[] = {"operational", "initialization", "maintenance", "software_update",
                                            "4", "5", "6", "offline"};
    json nodes = json::array();
    for (const FcNodeEntry& n : b.nodes) {
        nodes.push_back({{"node_id", n.nodeId},
                         {"role", n.role},
                         {"required", n.required},
                         {"online", n.online},
                         {"health", kHealth[n.health & 3u]},
                         {"mode", kMode[n.mode & 7u]},
                         {"uptime_s", n.uptimeSec},
                         {"first_seen_s", n.firstSeenS},
                         {"last_seen_s", n.lastSeenS},
                         {"node_status", n.statusCount},
                         {"restarts", n.restarts},
                         {"went_offline", n.offlineCount},
                         {"node_info", n.info},
                         {"name", n.name},
                         {"unique_id", n.info == "known" ? json(hexId(n.uniqueId)) : json(nullptr)},
                         {"allocated", n.allocated}});
    }
    json j = {{"nodes", nodes},
              {"allocator", {{"entries", b.allocatorEntries},
                             {"requests", b.allocationRequests},
                             {"allocations", b.allocations},
                             {"answers_sent", b.answersSent},
                             {"duplicates", b.duplicates}}},
              {"node_bits", b.nodeBits},
              {"log_messages", {{"sent", b.logMessages}, {"suppressed", b.logSuppressed}}}};
    if (!b.escs.empty()) {
        json escs = json::array();
        for (const FcEscEntry& e : b.escs) {
            escs.push_back({{"index", e.index},       {"reported", e.reported},   {"source_node", e.sourceNode},
                            {"rpm", e.rpm},           {"voltage", e.voltage},     {"current", e.current},
                            {"temperature_k", e.temperature}, {"power_rating_pct", e.powerRatingPct},
                            {"error_count", e.errorCount},    {"status_messages", e.statusCount}});
        }
        j["escs"] = escs;
    }
    return j;
}

nlohmann::json summaryJson(const SilConfig& cfg, const SilResult& r) {
    const RunMetrics m = computeMetrics(r.rows);
    json s;
    s["controller"] = nameOf(cfg.controller().kind);
    s["numeric"] = nameOf(cfg.numeric);
    s["seed"] = cfg.seed;
    s["noise_dbw"] = optionalJson(cfg.noiseDbw);
    s["noise_sample_rate_hz"] = 1.0 / cfg.dt();
    s["dt"] = cfg.dt();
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
                               {"rms_error_after_settling", optionalJson(ax.rmsErrorAfterSettling)},
                               {"moment_hf_share_after_settling", optionalJson(ax.momentHfShare)},
                               {"peak_moment", ax.peakMoment},
                               {"moment_total_variation", ax.momentTotalVariation}};
    }
    if (cfg.fc.sensors == node::SensorSource::Imu) {
        const EstimatorMetrics e = estimatorMetrics(r.rows);
        const auto vec = [](const Eigen::Vector3d& v) { return json::array({v(0), v(1), v(2)}); };
        s["estimator"] = {{"rows", e.rows},
                          {"first_estimate_s", optionalJson(e.firstEstimateS)},
                          {"converged_tilt_rad", kEstimateConvergedTilt},
                          {"converged_hold_s", kEstimateConvergedHold},
                          {"converge_s", optionalJson(e.convergeS)},
                          {"converged", e.convergeS.has_value()},
                          {"tilt_rms_after_convergence", optionalJson(e.tiltRmsAfterConvergence)},
                          {"heading_rms_after_convergence", optionalJson(e.headingRmsAfterConvergence)},
                          {"tilt_max_after_convergence", optionalJson(e.tiltMaxAfterConvergence)},
                          {"heading_max_after_convergence", optionalJson(e.headingMaxAfterConvergence)},
                          {"tilt_max", e.tiltMax},
                          {"heading_max", e.headingMax},
                          {"final_bias_estimate", vec(e.finalBiasEstimate)},
                          {"final_true_bias", vec(e.finalTrueBias)},
                          {"final_bias_error", (e.finalBiasEstimate - e.finalTrueBias).norm()}};
        s["sensors"] = {{"imu_samples", r.vehicle.imuSamples}, {"mag_samples", r.vehicle.magSamples}};
    }
    s["all_settled_by_6s"] = m.allSettledBy6s;
    s["settle_hold_s"] = kSettleHold;
    const auto frameFree = [](const ErrorMetrics& e) {
        return json{{"initial", e.initial},
                    {"band_half_width", e.band},
                    {"final_error", e.finalError},
                    {"peak", e.peak},
                    {"settling_time_s", optionalJson(e.settlingTime)},
                    {"settled", e.settlingTime.has_value()},
                    {"rms_error_after_settling", optionalJson(e.rmsAfterSettling)}};
    };
    s["tilt"] = frameFree(m.tilt);
    s["yaw"] = frameFree(m.yaw);
    json segments = json::array();
    for (const SegmentMetrics& seg : segmentMetrics(r.rows)) {
        json j{{"t0", seg.t0}, {"t1", seg.t1}};
        for (std::size_t a = 0; a < 3; ++a) {
            const SegmentAxisMetrics& ax = seg.axes[a];
            j["axes"][kAxis[a]] = {{"target", ax.target},
                                   {"step", ax.step},
                                   {"band_half_width", ax.band},
                                   {"settling_time_s", optionalJson(ax.settlingTime)},
                                   {"overshoot", optionalJson(ax.overshoot)},
                                   {"peak_error", ax.peakError}};
        }
        for (const auto& [name, e] : {std::pair{"tilt", &seg.tilt}, std::pair{"yaw", &seg.yaw}}) {
            j[name] = {{"initial", e->initial},
                       {"band_half_width", e->band},
                       {"settling_time_s", optionalJson(e->settlingTime)},
                       {"peak", e->peak}};
        }
        segments.push_back(std::move(j));
    }
    s["segments"] = std::move(segments);
    s["actuator_limits"] = inForceJson(cfg)["actuator_limits"];
    const loop::LoopStatus& ls = r.loopStatus;
    s["loop"] = {{"ticks", ls.ticks},
                 {"sensor_misses", ls.sensorMisses},
                 {"tx_would_block", ls.txWouldBlock},
                 {"tx_errors", ls.txErrors},
                 {"saturated_frames", ls.saturatedFrames},
                 {"saturated_ticks_per_axis", ls.saturatedAxis},
                 {"non_finite_inputs", ls.nonFiniteInputs},
                 {"non_finite_outputs", ls.nonFiniteOutputs},
                 {"pitch_limited_ticks", ls.pitchLimitedTicks},
                 {"arithmetic_overflow_ticks", ls.arithmeticOverflows}};
    s["command_stream_sha256"] = r.commandStreamSha256;
    s["bus"] = {{"frames_on_wire", r.framesOnWire},
                {"frames_applied", r.vehicle.commandsApplied},
                {"commands_rejected", r.vehicle.commandsRejected},
                {"commands_wrong_crc", r.commandE2e.wrongCrc},
                {"ticks_without_frame", r.vehicle.stepsWithoutCommand}};
    if (cfg.faults.any()) {
        s["faults"] = {{"fc_frames", faultJson(r.fcFaults)},
                       {"vehicle_frames", faultJson(r.vehicleFaults)},
                       {"sensor", {{"stuck_samples", r.vehicle.sensorStuckSamples},
                                   {"noisy_samples", r.vehicle.sensorNoisySamples},
                                   {"send_failures", r.vehicle.sendFailures}}}};
    }
    if (!r.dronecanNodes.empty()) {
        json nodes = json::array();
        for (const SimNodeReport& n : r.dronecanNodes) {
            char uid[33];
            for (std::size_t i = 0; i < 16; ++i) std::snprintf(uid + 2 * i, 3, "%02x", n.uniqueId[i]);
            nodes.push_back({{"name", n.name},
                             {"unique_id", std::string(uid, 32)},
                             {"preferred_id", n.preferredId},
                             {"node_id", n.nodeId},
                             {"dynamic", n.dynamic},
                             {"allocated_at_s", optionalJson(n.allocatedAtS)},
                             {"requests", n.requests},
                             {"transfers", n.transfers},
                             {"node_status", n.nodeStatus},
                             {"node_info", n.nodeInfo},
                             {"silenced", n.silenced}});
        }
        s["dronecan_nodes"] = nodes;
        s["flight_start_s"] = r.flightStartS;
    }
    if (r.fcBus) s["fc_nodes"] = fcBusJson(*r.fcBus);
    if (r.gcs) {
        // The ground station's link (fsmc-sil --mavlink): bytes per second of simulated time.
        const GcsReport& g = *r.gcs;
        const double perS = g.flightS > 0 ? 1.0 / g.flightS : 0.0;
        s["mavlink"] = {{"link", {{"tx_bytes", g.link.txBytes},
                                  {"tx_dropped", g.link.txDropped},
                                  {"rx_bytes", g.link.rxBytes},
                                  {"rx_dropped", g.link.rxDropped},
                                  {"errors", g.link.errors}}},
                        {"endpoint", gcsEndpointJson(g.endpoint)},
                        {"tx_bytes_per_s", static_cast<double>(g.link.txBytes) * perS},
                        {"rx_bytes_per_s", static_cast<double>(g.link.rxBytes) * perS},
                        {"flight_s", g.flightS}};
    }
    if (r.escNode) {
        const EscNodeCounters& e = *r.escNode;
        s["esc_node"] = {{"gated_commands", e.gatedCommands},     {"clamped_values", e.clampedValues},
                         {"ignored_indices", e.ignoredIndices},   {"command_timeouts", e.commandTimeouts},
                         {"safety_states", e.safetyStates},       {"safety_off_seen", e.safetyOffSeen},
                         {"arming_statuses", e.armingStatuses},   {"esc_status_sent", e.escStatusSent},
                         {"unitless_commands", e.unitlessCommands}};
    }
    if (r.redundancy) {
        json ifs = json::array();
        auto opt = [](const std::optional<double>& v) { return v ? json(*v) : json(nullptr); };
        for (const InterfaceReport& i : r.redundancy->interfaces) {
            ifs.push_back({{"bus", i.bus},
                           {"frames_on_wire", i.framesOnWire},
                           {"fc", {{"frames_sent", i.fcSent},
                                   {"frames_refused", i.fcRefused},
                                   {"frames_received", i.fcReceived},
                                   {"duplicates_dropped", i.fcDuplicates},
                                   {"failures", i.fcFailures},
                                   {"failed_at_s", opt(i.fcFailedAtS)},
                                   {"last_failure", i.fcLastFailure},
                                   {"failed_at_end", i.fcFailedAtEnd}}},
                           {"vehicle", {{"frames_sent", i.vehicleSent},
                                        {"frames_received", i.vehicleReceived},
                                        {"duplicates_dropped", i.vehicleDuplicates}}},
                           {"killed_at_s", opt(i.killedAtS)},
                           {"killed_frames_sent", i.killedSent},
                           {"killed_frames_received", i.killedReceived}});
        }
        s["dronecan_interfaces"] = {{"interfaces", ifs},
                                    {"failover_s", opt(r.redundancy->failoverS)},
                                    {"samples_missed", r.redundancy->samplesMissed}};
    }
    s["wall_s"] = r.wallSeconds;
    s["realtime_factor"] = r.wallSeconds > 0.0 ? json(cfg.duration / r.wallSeconds) : json(nullptr);
    return s;
}

void writeRunOutputs(const std::filesystem::path& dir, const SilConfig& cfg, const SilResult& r,
                     const nlohmann::json& extra) {
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    if (ec) throw std::runtime_error("cannot create " + dir.string() + ": " + ec.message());

    writeTextFile(dir / "config.json", toJson(cfg).dump(2) + "\n");

    std::string csv;
    const bool esc = hasEscColumns(cfg);
    const bool est = hasEstimateColumns(cfg);
    csv.reserve(r.rows.size() * ((esc ? 44 : 28) + (est ? 6 : 0)) * 24 + 512);
    csv += trajectoryCsvHeader();
    if (est) csv += ",phi_est,theta_est,psi_est,bp_est,bq_est,br_est";
    if (esc) {
        static constexpr std::array<const char*, 4> kWhat{"rpm", "voltage", "current", "temperature"};
        for (int i = 0; i < 4; ++i) {
            for (const char* w : kWhat) csv += ",esc" + std::to_string(i) + "_" + w;
        }
    }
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
        if (est) {
            for (const Eigen::Vector3d* v : {&row.estEuler, &row.estBias}) {
                for (Eigen::Index i = 0; i < 3; ++i) {
                    csv.push_back(',');
                    if (row.hasEstimate) appendDouble(csv, (*v)(i));  // empty where no estimate was seen
                }
            }
        }
        if (esc) {
            for (const auto& e : row.esc) {
                for (const double v : e) {
                    csv.push_back(',');
                    if (row.hasEsc) appendDouble(csv, v);  // empty before the ESC node's first esc.Status
                }
            }
        }
        csv += '\n';
    }
    writeTextFile(dir / "trajectory.csv", csv);

    json s = summaryJson(cfg, r);
    if (!extra.is_object()) throw std::logic_error("writeRunOutputs: the extra summary must be a JSON object");
    for (const auto& [k, v] : extra.items()) s[k] = v;
    writeTextFile(dir / "summary.json", s.dump(2) + "\n");
}

}  // namespace fsmc::sim
