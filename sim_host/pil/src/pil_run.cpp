#include "fsmc/pil/pil_run.hpp"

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
#include "fsmc/sim/protocol_profile.hpp"
#include "fsmc/sim/run_outputs.hpp"
#include "fsmc/sim/run_record.hpp"
#include "fsmc/sim/sil_runner.hpp"
#include "fsmc/sim/vehicle_node.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

namespace fsmc::pil {

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using hal::linux_can::SlcanBus;

/// What ChildProcess adds to "cannot run 'PROG': No such file or directory".
constexpr const char* kQemuMissingHint = "install it: apt-get install qemu-system-arm, or pass --qemu PATH";

double secondsSince(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

}  // namespace

PilReport runPil(const PilOptions& o) {
    // ---- configuration
    fsmc::sim::ConfigLayers layers;
    if (!o.configPath.empty()) layers.addFile(o.configPath);
    fsmc::sim::requireNoSetpoints(layers.current(), "by fsmc-pil");
    nlohmann::json patch = o.scenario.patch();
    patch["transport"] = "can";  // in the loop everything crosses the (serial) CAN link
    if (!o.sensors.empty()) patch["sensors"] = o.sensors;
    // The keys no layer set take the protocol profile's defaults (DroneCAN: dt 2 ms ...).
    fsmc::sim::SilConfig cfg = layers.add(patch).resolve();
    const std::string profileNote = fsmc::sim::profileDefaultsLine(cfg.protocol, layers.profileDefaults());
    // What the protocol's profile calls the firmware's command, and the images that speak it.
    const std::string commandName = fsmc::sim::withProfile(cfg.protocol, []<class Profile>(Profile) {
        return std::string(Profile::kCommandName) + " (is the image " + std::string(Profile::kImages) + "?)";
    });

    std::error_code ec;
    const fs::path image = fs::absolute(o.image, ec);
    if (fs::is_directory(image, ec)) throw PilError("firmware image '" + o.image + "' is a directory, not an ELF file");
    if (!fs::is_regular_file(image, ec)) {
        throw PilError("firmware image '" + o.image +
                       "' not found (build it: cmake --preset stm32f4 && cmake --build --preset stm32f4)");
    }
    // The image's sensor source is compiled in (firmware/board/board_config.hpp): a configuration
    // that flies the other one would meet an image that ignores what the vehicle sends.
    const std::string configSensors(fsmc::sim::choiceNames("sensors")[static_cast<std::size_t>(cfg.fc.sensors)]);
    const std::string imageSensors = sensorsOfImage(image).value_or("state");  // images before the tag: state
    if (imageSensors != configSensors) {
        throw PilError("firmware image '" + o.image + "' flies on sensors \"" + imageSensors +
                       "\" but the configuration's sensors is \"" + configSensors + "\" (give --sensors " +
                       imageSensors + ", or the image built for " + configSensors + ": fsmc-fw-*" +
                       (configSensors == "imu" ? "-imu" : "") + ".elf)");
    }
    // USART2 to a ground station (checked before anything is written or started).
    const std::optional<MavlinkUdp> mavlink =
        o.mavlink.empty() ? std::nullopt : std::optional<MavlinkUdp>(mavlinkUdpFromSpec(o.mavlink));
    const fs::path outDir = o.outDir;
    fs::create_directories(outDir, ec);
    if (ec) throw PilError("cannot create " + outDir.string() + ": " + ec.message());
    const fs::path log = outDir / "qemu.log";

    // ---- QEMU
    TempDir tmp;
    const fs::path sock = tmp.path() / "slcan.sock";
    QemuOptions qo;
    qo.program = o.qemu;
    if (!o.machine.empty()) {
        qo.machine = o.machine;
    } else if (const auto m = machineOfImage(image)) {
        qo.machine = *m;
    } else {
        throw PilError("firmware image '" + o.image + "' names no QEMU machine (no FSMC-QEMU-MACHINE text): give --machine");
    }
    qo.image = image;
    qo.socketPath = sock;
    qo.icountShift = o.icount;
    qo.mavlink = mavlink;
    std::unique_ptr<SlcanBus> bus;
    if (o.udpLink) {
        UdpLink link = makeUdpLink();
        qo.link = SerialLink::Udp;
        qo.udpHostPort = link.hostPort;
        qo.udpQemuPort = link.qemuPort;
        bus = std::move(link.bus);
    } else {
        qo.link = SerialLink::Unix;
    }
    fsmc::sim::installStopHandlers();
    const auto wallStart = Clock::now();
    const auto runDeadline = wallStart + std::chrono::milliseconds(static_cast<long long>(o.timeoutS * 1000.0));
    auto checkBudget = [&](const std::string& where) {
        if (Clock::now() >= runDeadline) {
            throw PilError("the run took longer than --timeout " + std::to_string(static_cast<long long>(o.timeoutS)) +
                           " s (" + where + ")");
        }
    };
    ChildProcess qemu;
    qemu.start(qemuArgv(qo), log, kQemuMissingHint);

    // ---- the serial line: connect to QEMU's socket, wait for the firmware's 'V' answer, S8, O
    const auto readyDeadline =
        std::min(runDeadline, wallStart + std::chrono::milliseconds(static_cast<long long>(o.readyTimeoutS * 1000.0)));
    if (!bus) bus = connectSlcan(sock.string(), qemu, log, readyDeadline);
    const std::string version = probeVersion(*bus, qemu, log, readyDeadline, o.readyTimeoutS);
    const double handshakeS = secondsSince(wallStart);
    openChannel(*bus, qemu, log, 2000);
    const bool compact = o.compactFrames && negotiateCompact(*bus, qemu, log, 2000);
    bus->setCorked(true);  // a step's sensor frames in one write: flushed in the controller callback

    // ---- lock-step, as fsmc-plant
    fsmc::sim::VehicleNode vehicle(cfg, *bus);
    fsmc::sim::RunRecorder recorder({});  // the command-stream digest
    vehicle.setCommandTap(recorder.taps().command);
    const std::int64_t n = fsmc::sim::tickCount(cfg);
    const auto loop0 = Clock::now();
    std::uint64_t failuresBefore = 0;
    Clock::time_point deadline;
    (void)fsmc::sim::runSteps(
        vehicle, n,
        [&](std::int64_t k) {
            checkStop();
            checkBudget("at step " + std::to_string(k) + " of " + std::to_string(n));
            if (o.progress) o.progress(k, n);
            failuresBefore = vehicle.counters().sendFailures;
        },
        [&](std::int64_t k) {
            if (vehicle.counters().sendFailures != failuresBefore || !bus->flush(o.replyTimeoutMs)) {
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
                // The vehicle's poll() is true once a command is complete (MOMENT_CMD; DroneCAN's
                // ArrayCommand or, with motors, esc.RawCommand); the image must speak the protocol too.
                throw PilError("no " + commandName + " from the firmware within " + std::to_string(o.replyTimeoutMs) +
                               " ms at step " + std::to_string(k) + consoleHint(log));
            }
            (void)bus->waitReadable(static_cast<int>(std::min<long long>(left, 100)));
            return true;
        });
    const double loopWall = secondsSince(loop0);

    // ---- close: the firmware answers, prints FSMC-STATS and exits through semihosting
    const bool closeAcked = closeChannel(*bus, qemu, 5000);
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
    recorder.finish(r);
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
        {"machine", qo.machine},
        {"sensors", imageSensors},
        {"icount_shift", o.icount ? nlohmann::json(*o.icount) : nlohmann::json(nullptr)},
        {"slcan_version", version},
        {"serial_link", o.udpLink ? "udp" : "unix"},
        {"compact_frames", compact},
        {"mavlink", mavlink ? nlohmann::json{{"peer", mavlink->host + ":" + std::to_string(mavlink->port)},
                                             {"local", mavlink->localAddr + ":" + std::to_string(mavlink->localPort)}}
                            : nlohmann::json(nullptr)},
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

    PilReport rep;
    for (const auto& [key, value] : stats->pairs.items()) {
        rep.statsText += " " + key + "=" + (value.is_string() ? value.get<std::string>() : value.dump());
    }
    rep.imageName = image.filename().string();
    rep.steps = static_cast<std::int64_t>(sc.steps);
    rep.loopWallS = loopWall;
    rep.dt = cfg.dt();
    rep.commandsApplied = sc.commandsApplied;
    rep.commandsRejected = sc.commandsRejected;
    rep.profileNote = profileNote;
    if (mavlink) {
        rep.mavlinkLine = mavlink->localAddr + ":" + std::to_string(mavlink->localPort) + " -> " + mavlink->host + ":" +
                          std::to_string(mavlink->port);
    }
    return rep;
}


}  // namespace fsmc::pil
