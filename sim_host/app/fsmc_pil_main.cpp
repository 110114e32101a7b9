// fsmc-pil: processor-in-the-loop. The flight-controller firmware image runs on an emulated
// Cortex-M4 (QEMU's netduinoplus2, an STM32F405); its USART1 carries the protocol's CAN frames as
// SLCAN lines to this process, which is the vehicle: the same VehicleNode as fsmc-plant and
// fsmc-sil --transport can, in lock-step (sensors of step k out, step k's MOMENT_CMD in, then the
// plant's step). Writes config.json, trajectory.csv, summary.json (with the firmware's FSMC-STATS
// under "pil") and qemu.log (QEMU's and the firmware's console: semihosting output).
//
//   fsmc-pil --image build/stm32f4/fsmc-fw-q16.elf --no-noise --out out/pil/q16
//   fsmc-pil --image build/stm32f4/fsmc-fw-float.elf --icount 3 --out out/pil/float
//
// The handshake on the serial line (SLCAN, Lawicel command set; set up and closed by
// fsmc/pil/slcan_link.hpp, the QEMU process and the console parts in sim_host/pil):
//   host: "V\r" every 50 ms until the firmware answers "Vhhss\r" (QEMU drops bytes that arrive
//         before the firmware enables its USART, so the first ones are lost);
//   host: "S8\r" (1 Mbit/s), firmware: "\r";  host: "O\r" (open), firmware: "\r";
//   frames both ways ("tIIILDD..\r"; the firmware may answer each with "z\r");
//   host: "C\r" (close), firmware: "\r", prints "FSMC-STATS key=value ..." and exits through
//         semihosting with status 0.
#include "fsmc/hal/linux/slcan_bus.hpp"
#include "fsmc/pil/console.hpp"
#include "fsmc/pil/error.hpp"
#include "fsmc/pil/process.hpp"
#include "fsmc/pil/qemu.hpp"
#include "fsmc/pil/slcan_link.hpp"
#include "fsmc/sim/cli_common.hpp"
#include "fsmc/sim/config_fields.hpp"
#include "fsmc/sim/config_json.hpp"
#include "fsmc/sim/lockstep.hpp"
#include "fsmc/sim/run_outputs.hpp"
#include "fsmc/sim/sha256.hpp"
#include "fsmc/sim/sil_runner.hpp"
#include "fsmc/sim/vehicle_node.hpp"

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <exception>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using fsmc::hal::linux_can::SlcanBus;
using fsmc::pil::checkStop;
using fsmc::pil::closedLine;
using fsmc::pil::consoleHint;
using fsmc::pil::findMarker;
using fsmc::pil::PilError;
using fsmc::pil::readFile;
using fsmc::pil::reportedNumeric;

constexpr const char* kProg = "fsmc-pil";
/// What ChildProcess adds to "cannot run 'PROG': No such file or directory".
constexpr const char* kQemuMissingHint = "install it: apt-get install qemu-system-arm, or pass --qemu PATH";

int fail(const std::string& msg, int code = 1) { return fsmc::sim::reportError(kProg, msg, code); }

double secondsSince(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

struct Options {
    std::string image, configPath, outDir = "out/pil", qemu = "qemu-system-arm";
    std::optional<double> duration, noiseDbw;
    std::optional<std::uint64_t> seed;
    std::optional<int> icount;
    bool noNoise = false, quiet = false;
    double timeoutS = 600.0;
    double readyTimeoutS = 30.0;
    int replyTimeoutMs = 5000;
};

int run(const Options& o) {
    // ---- configuration
    fsmc::sim::SilConfig cfg = fsmc::sim::defaultConfig();
    if (!o.configPath.empty()) cfg = fsmc::sim::loadConfigFile(o.configPath, cfg);
    nlohmann::json patch = nlohmann::json::object();
    if (o.duration) patch["duration"] = *o.duration;
    if (o.seed) patch["seed"] = *o.seed;
    if (o.noiseDbw) patch["noise_dbw"] = *o.noiseDbw;
    if (o.noNoise) patch["noise_dbw"] = nullptr;
    patch["transport"] = "can";  // in the loop everything crosses the (serial) CAN link
    cfg = fsmc::sim::fromJson(patch, cfg);

    std::error_code ec;
    const fs::path image = fs::absolute(o.image, ec);
    if (fs::is_directory(image, ec)) throw PilError("firmware image '" + o.image + "' is a directory, not an ELF file");
    if (!fs::is_regular_file(image, ec)) {
        throw PilError("firmware image '" + o.image +
                       "' not found (build it: cmake --preset stm32f4 && cmake --build --preset stm32f4)");
    }
    const fs::path outDir = o.outDir;
    fs::create_directories(outDir, ec);
    if (ec) throw PilError("cannot create " + outDir.string() + ": " + ec.message());
    const fs::path log = outDir / "qemu.log";

    // ---- QEMU
    fsmc::pil::TempDir tmp;
    const fs::path sock = tmp.path() / "slcan.sock";
    fsmc::pil::QemuOptions qo;
    qo.program = o.qemu;
    qo.image = image;
    qo.socketPath = sock;
    qo.icountShift = o.icount;
    fsmc::sim::installStopHandlers();
    const auto wallStart = Clock::now();
    const auto runDeadline = wallStart + std::chrono::milliseconds(static_cast<long long>(o.timeoutS * 1000.0));
    auto checkBudget = [&](const std::string& where) {
        if (Clock::now() >= runDeadline) {
            throw PilError("the run took longer than --timeout " + std::to_string(static_cast<long long>(o.timeoutS)) +
                           " s (" + where + ")");
        }
    };
    fsmc::pil::ChildProcess qemu;
    qemu.start(fsmc::pil::qemuArgv(qo), log, kQemuMissingHint);

    // ---- the serial line: connect to QEMU's socket, wait for the firmware's 'V' answer, S8, O
    const auto readyDeadline =
        std::min(runDeadline, wallStart + std::chrono::milliseconds(static_cast<long long>(o.readyTimeoutS * 1000.0)));
    std::unique_ptr<SlcanBus> bus = fsmc::pil::connectSlcan(sock.string(), qemu, log, readyDeadline);
    const std::string version = fsmc::pil::probeVersion(*bus, qemu, log, readyDeadline, o.readyTimeoutS);
    const double handshakeS = secondsSince(wallStart);
    fsmc::pil::openChannel(*bus, qemu, log, 2000);

    // ---- lock-step, as fsmc-plant
    fsmc::sim::VehicleNode vehicle(cfg, *bus);
    fsmc::sim::Sha256 digest;
    vehicle.setCommandTap([&](const fsmc::hal::CanFrame& f) { digest.update(f.data.data(), 6); });
    const std::int64_t n = fsmc::sim::tickCount(cfg);
    const auto loop0 = Clock::now();
    std::uint64_t failuresBefore = 0;
    Clock::time_point deadline;
    (void)fsmc::sim::runSteps(
        vehicle, n,
        [&](std::int64_t k) {
            checkStop();
            checkBudget("at step " + std::to_string(k) + " of " + std::to_string(n));
            failuresBefore = vehicle.counters().sendFailures;
        },
        [&](std::int64_t k) {
            if (vehicle.counters().sendFailures != failuresBefore) {
                if (bus->peerClosed()) throw PilError(closedLine(qemu, log, "at step " + std::to_string(k)));
                throw PilError("cannot send the sensor frames of step " + std::to_string(k) + " to the firmware: " +
                               std::strerror(bus->lastErrno()));
            }
            deadline = Clock::now() + std::chrono::milliseconds(o.replyTimeoutMs);
        },
        [&](std::int64_t k) {
            if (bus->peerClosed()) throw PilError(closedLine(qemu, log, "at step " + std::to_string(k)));
            if (!qemu.running()) {
                throw PilError("QEMU " + qemu.describeExit() + " at step " + std::to_string(k) + consoleHint(log));
            }
            checkStop();
            const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
            if (left <= 0) {
                throw PilError("no MOMENT_CMD from the firmware within " + std::to_string(o.replyTimeoutMs) +
                               " ms at step " + std::to_string(k) + consoleHint(log));
            }
            (void)bus->waitReadable(static_cast<int>(std::min<long long>(left, 100)));
            return true;
        });
    const double loopWall = secondsSince(loop0);

    // ---- close: the firmware answers, prints FSMC-STATS and exits through semihosting
    const bool closeAcked = fsmc::pil::closeChannel(*bus, qemu, 5000);
    const int exitWaitMs = static_cast<int>(std::clamp<long long>(
        std::chrono::duration_cast<std::chrono::milliseconds>(runDeadline - Clock::now()).count(), 1000, 10000));
    const bool exitedByItself = qemu.waitExit(exitWaitMs);
    if (!exitedByItself) qemu.kill();
    const auto slc = bus->slcanCounters();
    const auto busCounters = bus->counters();
    bus.reset();

    // ---- outputs
    const std::string console = readFile(log);
    const auto stats = findMarker(console, "FSMC-STATS");
    const auto ready = findMarker(console, "FSMC-READY");
    // The image decides the arithmetic it ran.
    if (const std::string num = reportedNumeric(ready, stats); !num.empty()) cfg.numeric = fsmc::sim::parseNumeric(num);

    fsmc::sim::SilResult r;
    fsmc::sim::takeVehicleResults(vehicle, r);
    r.commandStreamSha256 = digest.hex();
    r.wallSeconds = loopWall;
    r.framesOnWire = busCounters.txFrames + busCounters.rxFrames;

    // summary.json += "pil": the firmware's FSMC-STATS pairs and how the run went.
    nlohmann::json pil = stats ? stats->pairs : nlohmann::json::object();
    if (stats && !stats->words.empty()) pil["words"] = stats->words;
    nlohmann::json readyJson = nullptr;
    if (ready) {
        readyJson = ready->pairs;
        if (!ready->words.empty()) readyJson["words"] = ready->words;
    }
    const auto& sc = vehicle.counters();
    pil["runner"] = {
        {"image", image.string()},
        {"qemu", o.qemu},
        {"icount_shift", o.icount ? nlohmann::json(*o.icount) : nlohmann::json(nullptr)},
        {"slcan_version", version},
        {"ready", readyJson},
        {"stats_line", stats.has_value()},
        {"qemu_exit_status", exitedByItself ? nlohmann::json(qemu.exitStatus()) : nlohmann::json(nullptr)},
        {"close_acknowledged", closeAcked},
        {"handshake_wall_s", handshakeS},
        {"total_wall_s", secondsSince(wallStart)},
        {"vehicle",
         {{"commands_applied", sc.commandsApplied},
          {"commands_rejected", sc.commandsRejected},
          {"steps_without_command", sc.stepsWithoutCommand},
          {"telemetry_frames", sc.telemetryFrames},
          {"target_frames", sc.targetFrames},
          {"other_frames", sc.otherFrames}}},
        {"slcan",
         {{"bytes_read", slc.bytesRead},
          {"bytes_written", slc.bytesWritten},
          {"tx_frames", busCounters.txFrames},
          {"rx_frames", busCounters.rxFrames},
          {"tx_would_block", busCounters.txWouldBlock},
          {"rx_errors", busCounters.rxErrors},
          {"acks", slc.acks},
          {"nacks", slc.nacks},
          {"frame_acks", slc.frameAcks},
          {"replies", slc.replies},
          {"remote_frames", slc.remoteFrames},
          {"malformed_lines", slc.malformedLines},
          {"overlong_lines", slc.overlongLines}}}};
    fsmc::sim::writeRunOutputs(outDir, cfg, r, {{"pil", pil}});

    if (!exitedByItself) {
        throw PilError("QEMU did not exit within " + std::to_string(exitWaitMs / 1000) +
                       " s after 'C' and was killed (the firmware must print FSMC-STATS and exit through semihosting)" +
                       consoleHint(log));
    }
    if (qemu.exitStatus() != 0) {
        throw PilError("the firmware ended with QEMU " + qemu.describeExit() + consoleHint(log));
    }
    if (!stats) throw PilError("the firmware printed no FSMC-STATS line (see " + log.string() + ")");

    if (!o.quiet) {
        std::string statsText;
        for (const auto& [key, value] : stats->pairs.items()) {
            statsText += " " + key + "=" + (value.is_string() ? value.get<std::string>() : value.dump());
        }
        std::printf("fsmc-pil: %s in QEMU%s, %lld steps in %.2f s wall (%.2f simulated s per wall s), "
                    "commands applied %llu, rejected %llu; firmware%s -> %s\n",
                    image.filename().c_str(), o.icount ? (" -icount shift=" + std::to_string(*o.icount)).c_str() : "",
                    static_cast<long long>(sc.steps), loopWall,
                    loopWall > 0 ? static_cast<double>(sc.steps) * cfg.dt() / loopWall : 0.0,
                    static_cast<unsigned long long>(sc.commandsApplied),
                    static_cast<unsigned long long>(sc.commandsRejected), statsText.c_str(), outDir.c_str());
    }
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{"fsmc-pil: processor-in-the-loop: the firmware image in QEMU (netduinoplus2, Cortex-M4) "
                 "against the simulated mini-UAV, CAN frames over USART1 as SLCAN"};
    Options o;
    app.add_option("--image", o.image, "Firmware ELF, e.g. build/stm32f4/fsmc-fw-q16.elf")->required();
    app.add_option("--config", o.configPath, "JSON configuration of the vehicle and scenario (as fsmc-sil's); "
                                             "the transport is always can")
        ->check(CLI::ExistingFile);
    app.add_option("--out", o.outDir, "Output folder: config.json, trajectory.csv, summary.json, qemu.log")
        ->capture_default_str();
    app.add_option("--duration", o.duration, "Simulated time [s]");
    app.add_option("--seed", o.seed, "Seed of the disturbance");
    auto* nOpt = app.add_option("--noise-dbw", o.noiseDbw, "Disturbance power [dBW]");
    app.add_flag("--no-noise", o.noNoise, "No disturbance")->excludes(nOpt);
    app.add_option("--icount", o.icount, "QEMU -icount shift=K: each instruction advances virtual time by 2^K ns")
        ->check(fsmc::sim::integerIn(0, 10));
    app.add_option("--qemu", o.qemu, "QEMU program")->capture_default_str();
    app.add_option("--timeout", o.timeoutS, "Longest wall time of the whole run [s]; QEMU is killed after it")
        ->check(fsmc::sim::numberIn(1.0, 86400.0))
        ->capture_default_str();
    app.add_option("--ready-timeout", o.readyTimeoutS, "Longest wait for the firmware's first answer [s]")
        ->check(fsmc::sim::numberIn(0.1, 3600.0))
        ->capture_default_str();
    app.add_option("--reply-timeout-ms", o.replyTimeoutMs, "Lock-step: longest wait for a step's command [ms]")
        ->check(fsmc::sim::integerIn(1, 600000))
        ->capture_default_str();
    app.add_flag("-q,--quiet", o.quiet, "Print nothing on success");
    if (const auto rc = fsmc::sim::parseCommandLine(app, argc, argv, kProg)) return *rc;

    try {
        return run(o);
    } catch (const PilError& e) {
        return fail(e.what(), e.code);
    } catch (const std::exception& e) {
        return fail(e.what());
    }
}
