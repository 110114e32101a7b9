// fsmc-sil: fly the firmware attitude loop against the simulated mini-UAV in one process.
//
//   fsmc-sil --out out/paper/fsmc                     the paper's scenario, fuzzy SMC, 1 dBW noise
//   fsmc-sil --controller smc --no-noise --out DIR    the constant-bound SMC without noise
//   fsmc-sil --controller pid --out DIR               the cascaded PX4-style PID (PX4 defaults carried over)
//   fsmc-sil --sensors imu --out DIR                  flown on the FC's estimate from the IMU and magnetometer models
//   fsmc-sil --config DIR/config.json --out DIR2      reproduce a run exactly
//   fsmc-sil --transport can --fault-bus-off 2,2.05 --out DIR   a 50 ms bus-off burst
//   fsmc-sil --mavlink udp:127.0.0.1:14550 --duration 600 --out DIR   QGroundControl watches, at real time
//
// Options on the command line override the --config file, which overrides the defaults.
#include "fsmc/sim/bus_runner.hpp"
#include "fsmc/sim/cli_common.hpp"
#include "fsmc/sim/config_fields.hpp"
#include "fsmc/sim/config_json.hpp"
#include "fsmc/sim/bus_load.hpp"
#include "fsmc/sim/mavlink_link.hpp"
#include "fsmc/sim/metrics.hpp"
#include "fsmc/sim/number_parse.hpp"
#include "fsmc/sim/protocol_profile.hpp"
#include "fsmc/sim/run_outputs.hpp"
#include "fsmc/sim/run_record.hpp"
#include "fsmc/sim/schedule.hpp"
#include "fsmc/sim/sil_config.hpp"
#include "fsmc/sim/sil_runner.hpp"

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <memory>
#include <exception>
#include <iostream>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace {

using nlohmann::json;

/// "NAME=NUMBER" -> (NAME, NUMBER); the name's validity is checked with the configuration.
std::optional<std::pair<std::string, double>> parseNamed(const std::string& text) {
    const auto eq = text.find('=');
    if (eq == std::string::npos || eq == 0) return std::nullopt;
    const auto v = fsmc::sim::parseFiniteNumber(std::string_view(text).substr(eq + 1));
    if (!v) return std::nullopt;
    return std::make_pair(text.substr(0, eq), *v);
}

/// "A,B" -> [A, B]; the window's validity (0 <= t0 < t1) is checked with the configuration.
std::optional<std::pair<double, double>> parsePair(const std::string& text) {
    const auto comma = text.find(',');
    if (comma == std::string::npos) return std::nullopt;
    const auto a = fsmc::sim::parseFiniteNumber(std::string_view(text).substr(0, comma));
    const auto b = fsmc::sim::parseFiniteNumber(std::string_view(text).substr(comma + 1));
    if (!a || !b) return std::nullopt;
    return std::make_pair(*a, *b);
}

/// CLI11 validators: the syntax of the fault options (exit 2 with one line, like any bad option).
CLI::Validator namedNumber(const char* what) {
    return CLI::Validator(
        [what](std::string& s) -> std::string {
            return parseNamed(s) ? std::string() : "'" + s + "' is not NAME=" + what + " (e.g. MOMENT_CMD=" +
                                                       (std::string(what) == "TICKS" ? "1" : "0.05") + ")";
        },
        "");
}
CLI::Validator numberPair(const char* a, const char* b) {
    return CLI::Validator(
        [a, b](std::string& s) -> std::string {
            return parsePair(s) ? std::string() : "'" + s + "' is not " + a + "," + b + " (two numbers)";
        },
        "");
}
/// "NODE,T0,T1" with T0 < T1 (the node's name is checked with the configuration: ahrs, esc).
CLI::Validator silentNode() {
    return CLI::Validator(
        [](std::string& s) -> std::string {
            const auto comma = s.find(',');
            const auto w = comma == std::string::npos || comma == 0 ? std::nullopt : parsePair(s.substr(comma + 1));
            if (w && w->first < w->second) return {};
            return "'" + s + "' is not NODE,T0,T1 with T0 < T1 (e.g. ahrs,2,2.5)";
        },
        "");
}
CLI::Validator wholeTicks() {
    return CLI::Validator(
        [](std::string& s) -> std::string {
            const auto p = parseNamed(s);
            if (p && p->second == std::floor(p->second) && std::abs(p->second) < 1e15) return {};
            return "'" + s + "' is not NAME=TICKS with a whole number of ticks (e.g. MOMENT_CMD=1)";
        },
        "");
}

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{"fsmc-sil: the fuzzy sliding-mode attitude loop against the simulated mini-UAV"};
    app.set_version_flag("--version", "fsmc-sil 0.1.0");

    std::string schedulePath;
    std::string configPath, outDir, controller, switching, numeric, transport, sensors, busIf, logIf = "vcan0";
    std::vector<double> target;
    bool printConfig = false, quiet = false;
    std::vector<std::string> faultLoss, faultDelay, faultDuplicate, faultCorrupt, faultBusOff;
    std::string faultBlackout, faultStuck, faultNoise, faultNoiseWindow, faultSilentNode, faultSilence;
    std::optional<std::uint64_t> faultSeed;

    app.add_option("--config", configPath, "JSON file with any parameters (see docs/sil.md)")
        ->check(CLI::ExistingFile);
    app.add_option("--out", outDir, "Output folder: config.json, trajectory.csv, summary.json");
    app.add_option("--controller", controller, "fsmc (fuzzy bound), smc (constant bound) or pid (cascaded PX4-style attitude/rate PID)")
        ->check(fsmc::sim::isChoice("controller"));
    app.add_option("--switching", switching, "tanh (boundary layer) or sign")
        ->check(fsmc::sim::isChoice("switching"));
    app.add_option("--numeric", numeric, "Control arithmetic: float or q16 (Q16.16 fixed point)")
        ->check(fsmc::sim::isChoice("numeric"));
    fsmc::sim::ScenarioOverrides scenario;
    fsmc::sim::addScenarioOptions(app, scenario);
    auto* targetOpt = app.add_option("--target", target, "Target attitude PHI THETA PSI [rad]")->expected(3);
    app.add_option("--schedule", schedulePath,
                   "Setpoint schedule: lines 't phi theta psi' [s, rad] as for fsmc-send; a line at t = 0 is the "
                   "start target, the others config.json's 'setpoints'")
        ->excludes(targetOpt);
    app.add_option("--transport", transport,
                   "hal: sensor through the host HAL, commands as frames; can: everything as CAN frames")
        ->check(fsmc::sim::isChoice("transport"));
    app.add_option("--sensors", sensors,
                   "state: the FC flies on the plant's attitude and rates (the paper); imu: on its estimator, from "
                   "the vehicle's gyro, accelerometer and magnetometer models (imu.*, mag.*; docs/sensors.md)")
        ->check(fsmc::sim::isChoice("sensors"));
    app.add_option("--bus", busIf, "Run over this real SocketCAN interface (e.g. vcan0) instead of the "
                                   "in-process bus; implies --transport can");
    app.add_option("--log-interface", logIf, "Interface name written into bus.log (canplayer replays onto it)");
    // Fault injection (transport can; docs/sil.md): added to / overriding the config's "faults".
    app.add_option("--fault-loss", faultLoss, "Drop frames of message NAME with probability P (repeatable)")
        ->check(namedNumber("P"))->type_name("NAME=P");
    app.add_option("--fault-delay", faultDelay, "Delay every frame of NAME by TICKS control ticks (repeatable)")
        ->check(wholeTicks())->type_name("NAME=TICKS");
    app.add_option("--fault-duplicate", faultDuplicate, "Send a frame of NAME twice with probability P (repeatable)")
        ->check(namedNumber("P"))->type_name("NAME=P");
    app.add_option("--fault-corrupt", faultCorrupt, "Flip one payload bit of a frame of NAME with probability P (repeatable)")
        ->check(namedNumber("P"))->type_name("NAME=P");
    app.add_option("--fault-blackout", faultBlackout, "No ATTITUDE/RATES frames in [T0, T1) s")
        ->check(numberPair("T0", "T1"))->type_name("T0,T1");
    app.add_option("--fault-bus-off", faultBusOff, "Bus-off in [T0, T1) s: every send refused (repeatable)")
        ->check(numberPair("T0", "T1"))->type_name("T0,T1");
    app.add_option("--fault-stuck", faultStuck, "ATTITUDE/RATES values frozen in [T0, T1) s")
        ->check(numberPair("T0", "T1"))->type_name("T0,T1");
    app.add_option("--fault-sensor-noise", faultNoise, "Extra sensor noise: std. dev. on attitude [rad], rates [rad/s]")
        ->check(numberPair("ATT_RAD", "RATES_RAD_S"))->type_name("ATT_RAD,RATES_RAD_S");
    app.add_option("--fault-sensor-noise-window", faultNoiseWindow, "The extra sensor noise only in [T0, T1) s")
        ->check(numberPair("T0", "T1"))->type_name("T0,T1");
    app.add_option("--fault-node-silence", faultSilence,
                   "DroneCAN: the simulated node NODE (ahrs or esc) sends nothing in [T0, T1) s")
        ->check(silentNode())->type_name("NODE,T0,T1");
    app.add_option("--fault-seed", faultSeed, "Seed of the fault decisions and the sensor noise");
    app.add_flag("--print-config", printConfig, "Print the configuration that would run, and exit");
    bool printKeys = false, printParams = false, printBusLoad = false;
    app.add_flag("--print-bus-load", printBusLoad,
                 "Print the worst-case bus load of the configuration in its protocol (docs/dronecan.md), and exit");
    app.add_flag("--print-keys", printKeys, "Print the table of configuration keys (docs/sil.md), and exit");
    app.add_flag("--print-params", printParams,
                 "Print the table of the parameters the flight controller serves live (docs/dronecan.md), and exit");
    fsmc::sim::MavlinkOptions mav;
    fsmc::sim::addMavlinkOptions(app, mav);
    std::optional<double> speed;
    app.add_option("--speed", speed,
                   "Pace the run at X times real time (0.001..1000000; default with --mavlink 1, without it as fast "
                   "as the host runs)")
        ->check(fsmc::sim::numberIn(0.001, 1e6));
    app.add_flag("-q,--quiet", quiet, "Print nothing on success");

    if (const auto rc = fsmc::sim::parseCommandLine(app, argc, argv, "fsmc-sil")) return *rc;

    if (printKeys) {
        std::cout << fsmc::sim::configKeyTableMarkdown();
        return 0;
    }
    if (printParams) {
        std::cout << fsmc::sim::liveParamTableMarkdown();
        return 0;
    }
    try {
        fsmc::sim::ConfigLayers layers;
        if (!configPath.empty()) layers.addFile(configPath);
        // The command line as a patch on top of it, read and checked by the same code as the file.
        // Fault tables and bus-off windows extend the file's (an entry of the same message replaces
        // the file's); the rest replace its values.
        const json current = fsmc::sim::toJson(layers.current());
        json patch = scenario.patch();
        if (!controller.empty()) patch["controller"] = controller;
        if (!switching.empty()) patch["switching"] = switching;
        if (!numeric.empty()) patch["numeric"] = numeric;
        if (!target.empty()) patch["target"] = target;
        if (!schedulePath.empty()) {
            json list = json::array();
            for (const fsmc::sim::Setpoint& sp : fsmc::sim::readScheduleFile(schedulePath)) {
                const json t = json::array({sp.target(0), sp.target(1), sp.target(2)});
                if (sp.t == 0.0) {
                    patch["target"] = t;
                } else {
                    list.push_back(json::array({sp.t, t[0], t[1], t[2]}));
                }
            }
            patch["setpoints"] = list;
        }
        if (!transport.empty()) patch["transport"] = transport;
        if (!sensors.empty()) patch["sensors"] = sensors;
        if (!busIf.empty()) patch["transport"] = "can";
        // A ground station talks to the FC node: --mavlink implies transport can where no layer set
        // the transport (one that set "hal" is refused below, never rewritten).
        const bool mavlinkImpliesCan = mav.on() && transport.empty() && busIf.empty() && !layers.sets("transport");
        if (mavlinkImpliesCan) patch["transport"] = "can";
        auto table = [&](const char* key, const std::vector<std::string>& entries, bool ticks) {
            if (entries.empty()) return;
            json t = current["faults"][key];
            for (const auto& e : entries) {
                const auto p = *parseNamed(e);  // the syntax was checked by the option's validator
                if (ticks) {
                    t[p.first] = static_cast<std::int64_t>(p.second);
                } else {
                    t[p.first] = p.second;
                }
            }
            patch["faults"][key] = t;
        };
        table("loss", faultLoss, false);
        table("delay_ticks", faultDelay, true);
        table("duplicate", faultDuplicate, false);
        table("corrupt", faultCorrupt, false);
        auto window = [](const std::string& s) {
            const auto p = *parsePair(s);
            return json::array({p.first, p.second});
        };
        if (!faultBlackout.empty()) patch["faults"]["sensor_blackout"] = window(faultBlackout);
        if (!faultBusOff.empty()) {
            json list = current["faults"]["bus_off"];
            for (const auto& w : faultBusOff) list.push_back(window(w));
            patch["faults"]["bus_off"] = list;
        }
        if (!faultStuck.empty()) patch["faults"]["sensor_stuck"] = window(faultStuck);
        if (!faultNoise.empty()) {
            const auto p = *parsePair(faultNoise);
            patch["faults"]["sensor_noise"]["attitude_rad"] = p.first;
            patch["faults"]["sensor_noise"]["rates_rad_s"] = p.second;
        }
        if (!faultNoiseWindow.empty()) patch["faults"]["sensor_noise"]["window"] = window(faultNoiseWindow);
        if (!faultSilence.empty()) {
            const auto comma = faultSilence.find(',');
            const auto w = *parsePair(faultSilence.substr(comma + 1));  // checked by silentNode()
            patch["faults"]["node_silence"] = {
                {"node", faultSilence.substr(0, comma)}, {"start", w.first}, {"duration", w.second - w.first}};
        }
        if (faultSeed) patch["faults"]["seed"] = *faultSeed;
        layers.add(patch);
        // The keys neither the file nor the command line set take the protocol profile's defaults
        // (DroneCAN: transport can, dt 2 ms, 2 substeps), said on the run's first line.
        const fsmc::sim::SilConfig cfg = layers.resolve();
        const std::string profileNote = fsmc::sim::profileDefaultsLine(cfg.protocol, layers.profileDefaults());

        if (printConfig) {
            if (!profileNote.empty()) std::cerr << "fsmc-sil: " << profileNote << "\n";  // stdout stays config.json
            std::cout << fsmc::sim::toJsonWithInForce(cfg).dump(2) << "\n";
            return 0;
        }
        if (printBusLoad) {
            fsmc::sim::withProfile(cfg.protocol, [&]<class Profile>(Profile) {
                std::cout << fsmc::sim::busLoadMarkdown(Profile::busLoad(cfg), Profile::kBusLoadUnit);
            });
            return 0;
        }
        if (outDir.empty()) {
            return fsmc::sim::reportError("fsmc-sil", "--out DIR is required (where the run is written)", 2);
        }
        // The ground station's link, before the output folder: a refusal leaves nothing behind.
        std::unique_ptr<fsmc::hal::linux_can::UdpLink> gcsLink;
        if (mav.on()) {
            fsmc::sim::requireFcNodeForGcs(cfg);
            gcsLink = fsmc::sim::openMavlinkLink(mav);
        }
        std::optional<fsmc::sim::RealTimePacer> pacer;
        if (speed || mav.on()) pacer.emplace(cfg.dt(), speed.value_or(1.0));
        std::error_code ec;
        const bool outExisted = std::filesystem::exists(outDir, ec);
        std::filesystem::create_directories(outDir, ec);
        if (ec) throw std::runtime_error("cannot create " + outDir + ": " + ec.message());
        if (!quiet && !profileNote.empty()) std::printf("fsmc-sil: %s\n", profileNote.c_str());
        if (!quiet && gcsLink) {
            std::printf("fsmc-sil: %s%s, paced at %gx real time (%g s of flight)\n",
                        fsmc::sim::mavlinkLinkLine(mav, *gcsLink).c_str(),
                        mavlinkImpliesCan ? ", transport can (the ground station talks to the FC node)" : "",
                        pacer->speed(), cfg.duration);
        } else if (!quiet && pacer) {
            std::printf("fsmc-sil: paced at %gx real time (%g s of flight)\n", pacer->speed(), cfg.duration);
        }
        if (!quiet) (void)std::fflush(stdout);
        fsmc::sim::RecordOptions rec;
        rec.busLogPath = (std::filesystem::path(outDir) / "bus.log").string();
        rec.logInterface = logIf;
        fsmc::sim::SilResult r;
        try {
            fsmc::sim::RunRecorder recorder(rec);
            fsmc::sim::RunTaps taps = recorder.taps();
            if (gcsLink) {
                taps.gcs = gcsLink.get();
                taps.gcsConfig.systemId = static_cast<std::uint8_t>(mav.systemId);
            }
            if (pacer) taps.pace = std::ref(*pacer);
            r = busIf.empty() ? fsmc::sim::runSil(cfg, true, taps)
                              : fsmc::sim::runSilOnInterface(cfg, busIf, true, taps);
            recorder.finish(r);
        } catch (...) {
            // A run that could not start (e.g. no such interface) leaves no folder it created.
            if (!outExisted) std::filesystem::remove_all(outDir, ec);
            throw;
        }
        fsmc::sim::writeRunOutputs(outDir, cfg, r);
        if (!quiet) {
            const fsmc::sim::RunMetrics m = fsmc::sim::computeMetrics(r.rows);
            static constexpr const char* kAxis[3] = {"phi", "theta", "psi"};
            std::printf("fsmc-sil: %s, %lld ticks of %g s, noise %s, seed %llu -> %s\n",
                        std::string(fsmc::sim::nameOf(cfg.controller().kind)).c_str(),
                        static_cast<long long>(r.rows.size()), cfg.dt(),
                        cfg.noiseDbw ? (std::to_string(*cfg.noiseDbw) + " dBW").c_str() : "off",
                        static_cast<unsigned long long>(cfg.seed), outDir.c_str());
            for (std::size_t a = 0; a < 3; ++a) {
                const auto& ax = m.axes[a];
                std::printf("  %-5s target %+.4f  settled %s  final error %+.2e  peak |u| %.4f N m\n",
                            kAxis[a], ax.target,
                            ax.settlingTime ? (std::to_string(*ax.settlingTime) + " s").c_str() : "never",
                            ax.finalError, ax.peakMoment);
            }
            const auto segments = fsmc::sim::segmentMetrics(r.rows);
            for (std::size_t i = 1; i < segments.size(); ++i) {
                std::printf("  step at %.3f s:", segments[i].t0);
                for (std::size_t a = 0; a < 3; ++a) {
                    const auto& st = segments[i].axes[a].settlingTime;
                    std::printf("  %s %s", kAxis[a], st ? (std::to_string(*st) + " s").c_str() : "never");
                }
                std::printf(" (settling after the step)\n");
            }
            std::printf("  wall %.4f s, %.0fx real time\n", r.wallSeconds,
                        r.wallSeconds > 0 ? cfg.duration / r.wallSeconds : 0.0);
            if (pacer && pacer->lateWakeups() > 0) {
                std::printf("  behind real time x%g at %llu of %llu waits (the host could not keep the speed)\n",
                            pacer->speed(), static_cast<unsigned long long>(pacer->lateWakeups()),
                            static_cast<unsigned long long>(pacer->wakeups()));
            }
            if (r.gcs) {
                const auto& g = *r.gcs;
                std::printf("  mavlink: sent %llu bytes (%.0f B/s), %llu not sent, received %llu bytes, %llu link errors (%llu refused: nobody listening)\n",
                            static_cast<unsigned long long>(g.link.txBytes),
                            g.flightS > 0 ? static_cast<double>(g.link.txBytes) / g.flightS : 0.0,
                            static_cast<unsigned long long>(g.link.txDropped),
                            static_cast<unsigned long long>(g.link.rxBytes),
                            static_cast<unsigned long long>(g.link.errors),
                            static_cast<unsigned long long>(gcsLink->refusals()));
            }
        }
        return 0;
    } catch (const std::exception& e) {
        return fsmc::sim::reportError("fsmc-sil", e.what());
    }
}
