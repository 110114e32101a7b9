// fsmc-sil: fly the firmware attitude loop against the simulated mini-UAV in one process.
//
//   fsmc-sil --out out/paper/fsmc                     the paper's scenario, fuzzy SMC, 1 dBW noise
//   fsmc-sil --controller smc --no-noise --out DIR    the constant-bound SMC without noise
//   fsmc-sil --config DIR/config.json --out DIR2      reproduce a run exactly
//   fsmc-sil --transport can --fault-bus-off 2,2.05 --out DIR   a 50 ms bus-off burst
//
// Options on the command line override the --config file, which overrides the defaults.
#include "fsmc/sim/cli_common.hpp"
#include "fsmc/sim/metrics.hpp"
#include "fsmc/sim/sil_config.hpp"
#include "fsmc/sim/sil_runner.hpp"

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <exception>
#include <fstream>
#include <iostream>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace {

/// A whole-string decimal number, or nullopt ("0.05", "1e-3"; not "", "x", "1,", "nan").
std::optional<double> parseNumber(const std::string& text) {
    if (text.empty()) return std::nullopt;
    std::size_t used = 0;
    double v = 0.0;
    try {
        v = std::stod(text, &used);
    } catch (const std::exception&) {
        return std::nullopt;
    }
    if (used != text.size() || !std::isfinite(v)) return std::nullopt;
    return v;
}

/// "NAME=NUMBER" -> (NAME, NUMBER); the name's validity is checked by validate().
std::optional<std::pair<std::string, double>> parseNamed(const std::string& text) {
    const auto eq = text.find('=');
    if (eq == std::string::npos || eq == 0) return std::nullopt;
    const auto v = parseNumber(text.substr(eq + 1));
    if (!v) return std::nullopt;
    return std::make_pair(text.substr(0, eq), *v);
}

/// "A,B" -> (A, B); the window's validity (0 <= t0 < t1) is checked by validate().
std::optional<std::pair<double, double>> parsePair(const std::string& text) {
    const auto comma = text.find(',');
    if (comma == std::string::npos) return std::nullopt;
    const auto a = parseNumber(text.substr(0, comma));
    const auto b = parseNumber(text.substr(comma + 1));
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
CLI::Validator wholeTicks() {
    return CLI::Validator(
        [](std::string& s) -> std::string {
            const auto p = parseNamed(s);
            if (p && p->second == std::floor(p->second)) return {};
            return "'" + s + "' is not NAME=TICKS with a whole number of ticks (e.g. MOMENT_CMD=1)";
        },
        "");
}

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{"fsmc-sil: the fuzzy sliding-mode attitude loop against the simulated mini-UAV"};
    app.set_version_flag("--version", "fsmc-sil 0.1.0");

    std::string configPath, outDir, controller, switching, numeric, transport, busIf, logIf = "vcan0";
    std::optional<double> duration, noiseDbw;
    std::optional<std::uint64_t> seed;
    std::vector<double> target;
    bool noNoise = false, printConfig = false, quiet = false;
    std::vector<std::string> faultLoss, faultDelay, faultDuplicate, faultCorrupt, faultBusOff;
    std::string faultBlackout, faultStuck, faultNoise, faultNoiseWindow;
    std::optional<std::uint64_t> faultSeed;

    app.add_option("--config", configPath, "JSON file with any parameters (see docs/sil.md)")
        ->check(CLI::ExistingFile);
    app.add_option("--out", outDir, "Output folder: config.json, trajectory.csv, summary.json");
    app.add_option("--controller", controller, "fsmc (fuzzy bound) or smc (constant bound)")
        ->check(CLI::IsMember({"fsmc", "smc"}));
    app.add_option("--switching", switching, "tanh (boundary layer) or sign")
        ->check(CLI::IsMember({"tanh", "sign"}));
    app.add_option("--numeric", numeric, "Control arithmetic: float or q16 (Q16.16 fixed point)")
        ->check(CLI::IsMember({"float", "q16"}));
    app.add_option("--duration", duration, "Simulated time [s]");
    app.add_option("--seed", seed, "Seed of the disturbance generator");
    auto* noiseOpt = app.add_option("--noise-dbw", noiseDbw, "Disturbance power per axis [dBW]");
    app.add_flag("--no-noise", noNoise, "No disturbance")->excludes(noiseOpt);
    app.add_option("--target", target, "Target attitude PHI THETA PSI [rad]")->expected(3);
    app.add_option("--transport", transport,
                   "hal: sensor through the host HAL, commands as frames; can: everything as CAN frames")
        ->check(CLI::IsMember({"hal", "can"}));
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
    app.add_option("--fault-seed", faultSeed, "Seed of the fault decisions and the sensor noise");
    app.add_flag("--print-config", printConfig, "Print the configuration that would run, and exit");
    app.add_flag("-q,--quiet", quiet, "Print nothing on success");

    if (const auto rc = fsmc::sim::parseCommandLine(app, argc, argv, "fsmc-sil")) return *rc;

    try {
        fsmc::sim::SilConfig cfg = fsmc::sim::defaultConfig();
        if (!configPath.empty()) cfg = fsmc::sim::loadConfigFile(configPath, cfg);
        if (!controller.empty()) cfg.controller = controller;
        if (!switching.empty()) cfg.switching = switching;
        if (!numeric.empty()) cfg.numeric = numeric;
        if (duration) cfg.duration = *duration;
        if (seed) cfg.seed = *seed;
        if (noiseDbw) cfg.noiseDbw = *noiseDbw;
        if (noNoise) cfg.noiseDbw.reset();
        if (!target.empty()) cfg.target = {target[0], target[1], target[2]};
        if (!transport.empty()) cfg.transport = transport;
        if (!busIf.empty()) cfg.transport = "can";
        // Faults: tables and bus-off windows extend the config's, the rest override it. The
        // syntax was checked by the validators above; the values are checked by validate().
        fsmc::sim::FaultConfig& fc = cfg.faults;
        for (const auto& s : faultLoss) fc.loss.insert_or_assign(parseNamed(s)->first, parseNamed(s)->second);
        for (const auto& s : faultDuplicate) fc.duplicate.insert_or_assign(parseNamed(s)->first, parseNamed(s)->second);
        for (const auto& s : faultCorrupt) fc.corrupt.insert_or_assign(parseNamed(s)->first, parseNamed(s)->second);
        for (const auto& s : faultDelay) {
            const auto p = *parseNamed(s);
            if (!(p.second >= -1e6 && p.second <= 1e6)) {
                throw std::invalid_argument("config: 'faults.delay_ticks." + p.first + "' must be in 0..1000 ticks");
            }
            fc.delayTicks.insert_or_assign(p.first, static_cast<int>(p.second));
        }
        if (!faultBlackout.empty()) fc.sensorBlackout = parsePair(faultBlackout);
        for (const auto& s : faultBusOff) fc.busOff.push_back(*parsePair(s));
        if (!faultStuck.empty()) fc.sensorStuck = parsePair(faultStuck);
        if (!faultNoise.empty()) {
            const auto p = *parsePair(faultNoise);
            fc.sensorNoise.attitudeRad = p.first;
            fc.sensorNoise.ratesRadS = p.second;
        }
        if (!faultNoiseWindow.empty()) fc.sensorNoise.window = parsePair(faultNoiseWindow);
        if (faultSeed) fc.seed = *faultSeed;
        fsmc::sim::validate(cfg);

        if (printConfig) {
            std::cout << fsmc::sim::toJson(cfg).dump(2) << "\n";
            return 0;
        }
        if (outDir.empty()) {
            return fsmc::sim::reportError("fsmc-sil", "--out DIR is required (where the run is written)", 2);
        }
        std::error_code ec;
        const bool outExisted = std::filesystem::exists(outDir, ec);
        std::filesystem::create_directories(outDir, ec);
        if (ec) throw std::runtime_error("cannot create " + outDir + ": " + ec.message());
        fsmc::sim::RunIo io;
        io.busLogPath = (std::filesystem::path(outDir) / "bus.log").string();
        io.logInterface = logIf;
        io.canInterface = busIf;
        fsmc::sim::SilResult r;
        try {
            r = fsmc::sim::runSil(cfg, true, io);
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
                        cfg.controller.c_str(), static_cast<long long>(r.rows.size()), cfg.dt,
                        cfg.noiseDbw ? (std::to_string(*cfg.noiseDbw) + " dBW").c_str() : "off",
                        static_cast<unsigned long long>(cfg.seed), outDir.c_str());
            for (std::size_t a = 0; a < 3; ++a) {
                const auto& ax = m.axes[a];
                std::printf("  %-5s target %+.4f  settled %s  final error %+.2e  peak |u| %.4f N m\n",
                            kAxis[a], ax.target,
                            ax.settlingTime ? (std::to_string(*ax.settlingTime) + " s").c_str() : "never",
                            ax.finalError, ax.peakMoment);
            }
            std::printf("  wall %.4f s, %.0fx real time\n", r.wallSeconds,
                        r.wallSeconds > 0 ? cfg.duration / r.wallSeconds : 0.0);
        }
        return 0;
    } catch (const std::exception& e) {
        return fsmc::sim::reportError("fsmc-sil", e.what());
    }
}
