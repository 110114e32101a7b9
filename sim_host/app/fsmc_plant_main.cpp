// fsmc-plant: the simulated mini-UAV as a CAN node. It publishes ATTITUDE and RATES (with
// `sensors` `imu` its sensor models' raw samples instead: docs/sensors.md), applies the
// MOMENT_CMD frames a flight controller (fsmc-fc) sends, and writes trajectory.csv, summary.json
// and config.json as fsmc-sil does (with sensors imu the estimate's columns empty: no FC in its
// process).
//
//   fsmc-plant --can vcan0 --out out/vcan/plant                  lock-step (default)
//   fsmc-plant --can vcan0 --mode realtime --out DIR             paced at the loop rate
//   fsmc-plant --slcan pty:/tmp/fsmc-pty --mode realtime --rt-priority 80 --lock-memory --out DIR
//                          over a pseudo-terminal pair (fsmc-fc --slcan /tmp/fsmc-pty), under SCHED_FIFO
#include "fsmc/sim/bus_runner.hpp"
#include "fsmc/sim/cli_common.hpp"
#include "fsmc/sim/config_json.hpp"
#include "fsmc/sim/lockstep.hpp"
#include "fsmc/sim/node_link.hpp"
#include "fsmc/sim/protocol_profile.hpp"
#include "fsmc/sim/run_outputs.hpp"
#include "fsmc/hal/linux/rt_pacer.hpp"
#include "fsmc/sim/run_record.hpp"
#include "fsmc/sim/sil_runner.hpp"
#include "fsmc/sim/vehicle_node.hpp"

#include <nlohmann/json.hpp>

#include <CLI/CLI.hpp>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace {

using fsmc::hal::linux_can::RtPacer;

int fail(const std::string& msg, int code = 1) { return fsmc::sim::reportError("fsmc-plant", msg, code); }

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{"fsmc-plant: the simulated mini-UAV as a CAN node (sensors out, moment commands in)"};
    std::string configPath, outDir, statsPath, sensors, mode = "lockstep";
    fsmc::sim::NodeLinkOptions linkOpts;
    fsmc::hal::linux_can::RtSettings rt;
    bool quiet = false;
    int replyTimeoutMs = 2000;
    fsmc::sim::addNodeLinkOptions(app, linkOpts);
    app.add_option("--config", configPath, "JSON configuration (as fsmc-sil's)")->check(CLI::ExistingFile);
    app.add_option("--out", outDir, "Output folder: config.json, trajectory.csv, summary.json")->required();
    app.add_option("--mode", mode,
                   "lockstep: advance when the step's command arrives; realtime: paced by the clock (a command that "
                   "comes before the next period is applied in its step)")
        ->check(CLI::IsMember({"lockstep", "realtime"}));
    app.add_option("--sensors", sensors,
                   "state: publish the plant's attitude and rates; imu: the gyro, accelerometer and magnetometer "
                   "models' raw samples (imu.*, mag.*; the FC estimates the attitude)")
        ->check(fsmc::sim::isChoice("sensors"));
    fsmc::sim::addRealtimeOptions(app, rt);
    app.add_option("--stats", statsPath,
                   "Realtime: write the pacing's jitter and the round trip (sensors out -> command in) as JSON here");
    fsmc::sim::ScenarioOverrides scenario;
    fsmc::sim::addScenarioOptions(app, scenario);
    app.add_option("--reply-timeout-ms", replyTimeoutMs, "Lock-step: longest wait for a command [ms]")
        ->check(fsmc::sim::integerIn(1, 600000));
    app.add_flag("-q,--quiet", quiet, "Print nothing on success");
    if (const auto rc = fsmc::sim::parseCommandLine(app, argc, argv, "fsmc-plant")) return *rc;

    try {
        fsmc::sim::ConfigLayers layers;
        if (!configPath.empty()) layers.addFile(configPath);
        // The keys no layer set take the protocol profile's defaults (DroneCAN: dt 2 ms ...).
        nlohmann::json patch = scenario.patch();
        if (!sensors.empty()) patch["sensors"] = sensors;
        const fsmc::sim::SilConfig cfg = layers.add(patch).resolve();
        fsmc::sim::requireNoSetpoints(cfg, "by fsmc-plant");
        fsmc::sim::createOutputDir(outDir);  // an unwritable --out fails now, not after the run
        if (!statsPath.empty()) {  // fail now, not after the run, when the stats cannot be written
            std::error_code ec;
            const bool existed = std::filesystem::exists(statsPath, ec);
            std::ofstream probe(statsPath, std::ios::app);
            if (!probe) return fail("cannot write " + statsPath + ": " + std::strerror(errno));
            probe.close();
            if (!existed) std::filesystem::remove(statsPath, ec);
        }
        fsmc::sim::applyRealtimeOptions(rt);  // before the bus: a refusal is said at once

        // What the protocol's profile gives the vehicle's link and its messages.
        struct ProfileParts {
            std::span<const fsmc::hal::IdFilter> filters;
            std::string_view command, option;
        };
        const ProfileParts proto = fsmc::sim::withProfile(cfg.protocol, []<class Profile>(Profile) {
            return ProfileParts{Profile::kVehicleFilters, Profile::kCommandName, Profile::kOption};
        });
        fsmc::sim::NodeLink link(linkOpts, proto.filters);
        auto* bus = &link;
        const std::string& iface = link.name();
        fsmc::sim::installStopHandlers();
        if (!quiet) {
            const std::string note = fsmc::sim::profileDefaultsLine(cfg.protocol, layers.profileDefaults());
            if (!note.empty()) std::printf("fsmc-plant: %s\n", note.c_str());
            (void)std::fflush(stdout);
        }

        fsmc::sim::VehicleNode vehicle(cfg, link.bus());
        fsmc::sim::RunRecorder recorder({});  // the command-stream digest
        vehicle.setCommandTap(recorder.taps().command);
        const std::int64_t n = fsmc::sim::tickCount(cfg);
        const auto wall0 = std::chrono::steady_clock::now();
        std::vector<double> roundTripUs;
        std::uint64_t lateCommands = 0, noCommandInTime = 0;
        fsmc::hal::linux_can::JitterStats pacing;
        if (mode == "lockstep") {
            // Wait for each step's command, at most --reply-timeout-ms.
            std::chrono::steady_clock::time_point deadline;
            (void)fsmc::sim::runSteps(
                vehicle, n, fsmc::sim::kNothing,
                [&](std::int64_t) {
                    deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(replyTimeoutMs);
                },
                [&](std::int64_t k) {
                    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
                                          deadline - std::chrono::steady_clock::now())
                                          .count();
                    if (left <= 0) {
                        throw std::runtime_error("no " + std::string(proto.command) + " from a flight controller on " +
                                                 iface + " within " + std::to_string(replyTimeoutMs) + " ms at step " +
                                                 std::to_string(k) + " (is fsmc-fc " + link.peerHint() +
                                                 std::string(proto.option) + " running?)");
                    }
                    if (fsmc::sim::gStopRequested) return false;
                    (void)bus->waitReadable(static_cast<int>(std::min<long long>(left, 100)));
                    return true;
                },
                &fsmc::sim::gStopRequested);
        } else {
            // Paced: the step's sensors out, then until the next period the wait for the FC's
            // command (applied in this step when it comes in time, else the previous is held).
            // The round trip is from the sensors' send to the wake-up on the command.
            RtPacer pacer(static_cast<std::uint64_t>(std::llround(cfg.dt() * 1e9)), std::uint64_t{rt.spinUs} * 1000u);
            std::uint64_t publishedNs = 0, wokeNs = 0, appliedBefore = 0;
            bool waited = false, sawCommand = false;
            auto account = [&] {  // the previous step's outcome, from the FC's first command on
                if (publishedNs == 0) return;
                const bool applied = vehicle.counters().commandsApplied > appliedBefore;
                if (!applied && !sawCommand) return;  // the flight controller has not started yet
                sawCommand = true;
                if (applied && waited) {
                    roundTripUs.push_back(static_cast<double>(wokeNs - publishedNs) / 1000.0);
                } else if (applied) {
                    ++lateCommands;  // taken right after the send: the previous step's
                } else {
                    ++noCommandInTime;
                }
            };
            roundTripUs.reserve(static_cast<std::size_t>(std::max<std::int64_t>(n, 0)) + 1);
            pacer.start();
            (void)fsmc::sim::runSteps(
                vehicle, n,
                [&](std::int64_t) {
                    account();
                    (void)pacer.waitNext();
                },
                [&](std::int64_t) {
                    publishedNs = RtPacer::nowNs();
                    appliedBefore = vehicle.counters().commandsApplied;
                    waited = false;
                },
                [&](std::int64_t) {
                    waited = true;
                    const bool input = link.waitReadableUntil(pacer.nextDeadlineNs());
                    wokeNs = RtPacer::nowNs();
                    return input && !fsmc::sim::gStopRequested && !link.peerClosed();
                },
                &fsmc::sim::gStopRequested);
            account();
            pacing = pacer.stats();
        }
        const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
        link.finish();

        fsmc::sim::SilResult r;
        fsmc::sim::takeVehicleResults(vehicle, r);
        recorder.finish(r);
        r.wallSeconds = wall;
        r.framesOnWire = bus->counters().txFrames + bus->counters().rxFrames;
        fsmc::sim::writeRunOutputs(outDir, cfg, r);
        const fsmc::hal::linux_can::JitterStats rtt = fsmc::hal::linux_can::summariseLateness(roundTripUs, 1e9);
        if (!statsPath.empty()) {
            nlohmann::json j;
            j["mode"] = mode;
            j["link"] = link.name();
            j["realtime"] = {{"fifo_priority", rt.fifoPriority}, {"lock_memory", rt.lockMemory}, {"cpu", rt.cpu}, {"spin_us", rt.spinUs}};
            j["steps"] = vehicle.counters().steps;
            if (mode == "realtime") {
                j["period_jitter"] = {{"periods", pacing.periods}, {"p50_us", pacing.p50Us}, {"p99_us", pacing.p99Us},
                                      {"max_us", pacing.maxUs}, {"deadline_misses", pacing.deadlineMisses},
                                      {"measure", "wake-up lateness after the clock deadline"}};
                j["round_trip"] = {{"commands_in_time", rtt.periods}, {"p50_us", rtt.p50Us}, {"p99_us", rtt.p99Us},
                                   {"max_us", rtt.maxUs}, {"late_commands", lateCommands},
                                   {"steps_without_command", noCommandInTime},
                                   {"measure", "sensors sent -> woken by the step's command, before the next period; from the first command on"}};
            }
            std::ofstream f(statsPath);
            f << j.dump(2) << "\n";
            if (!f) return fail("cannot write " + statsPath);
        }
        if (!quiet) {
            const auto& c = vehicle.counters();
            std::printf("fsmc-plant: %s on %s, %lld steps in %.3f s wall (%.2f simulated s per wall s) -> %s\n",
                        mode.c_str(), iface.c_str(), static_cast<long long>(c.steps), wall,
                        wall > 0 ? static_cast<double>(c.steps) * cfg.dt() / wall : 0.0, outDir.c_str());
            std::printf("  commands applied %llu, rejected by E2E %llu, steps without a new command %llu, "
                        "socket drops %llu\n",
                        static_cast<unsigned long long>(c.commandsApplied),
                        static_cast<unsigned long long>(c.commandsRejected),
                        static_cast<unsigned long long>(c.stepsWithoutCommand),
                        static_cast<unsigned long long>(bus->counters().rxOverflows));
            if (mode == "realtime") {
                std::printf("  period jitter p50 %.1f us, p99 %.1f us, max %.1f us; round trip p50 %.1f us, p99 %.1f us, "
                            "max %.1f us (%llu in time, %llu late, %llu none)\n",
                            pacing.p50Us, pacing.p99Us, pacing.maxUs, rtt.p50Us, rtt.p99Us, rtt.maxUs,
                            static_cast<unsigned long long>(rtt.periods), static_cast<unsigned long long>(lateCommands),
                            static_cast<unsigned long long>(noCommandInTime));
            }
        }
        return fsmc::sim::gStopRequested ? 130 : 0;
    } catch (const std::exception& e) {
        return fail(e.what());
    }
}
