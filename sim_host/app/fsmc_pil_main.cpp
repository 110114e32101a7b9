// fsmc-pil: processor-in-the-loop. The flight-controller firmware image runs on an emulated board
// (QEMU's netduinoplus2, an STM32F405 Cortex-M4F, or netduino2, an STM32F205 Cortex-M3: the one
// the image names, or --machine); its USART1 carries the protocol's CAN frames as
// SLCAN lines to this process, which is the vehicle: the same VehicleNode as fsmc-plant and
// fsmc-sil --transport can, in lock-step. Writes config.json, trajectory.csv, summary.json (with
// the firmware's FSMC-STATS under "pil") and qemu.log. The run itself is fsmc::pil::runPil
// (sim_host/pil/include/fsmc/pil/pil_run.hpp); this is its command line.
//
//   fsmc-pil --image build/stm32f4/fsmc-fw-q16.elf --no-noise --out out/pil/q16
//   fsmc-pil --image build/stm32f4/fsmc-fw-float.elf --icount 3 --out out/pil/float
//   fsmc-pil --image build/stm32f2/bin/fsmc-fw-q16.elf --no-noise --out out/pil/m3-q16
//   fsmc-pil --image build/stm32f4/bin/fsmc-fw-dronecan-q16-imu.elf --protocol dronecan --sensors imu --out out/pil/imu
//   fsmc-pil --image build/stm32f4/bin/fsmc-fw-q16.elf --mavlink udp:127.0.0.1:14550 --out out/pil/gcs
#include "fsmc/pil/error.hpp"
#include "fsmc/pil/pil_run.hpp"
#include "fsmc/pil/qemu.hpp"
#include "fsmc/sim/cli_common.hpp"
#include "fsmc/sim/mavlink_link.hpp"

#include <CLI/CLI.hpp>

#include <cstdio>
#include <exception>
#include <iterator>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace {

constexpr const char* kProg = "fsmc-pil";

int fail(const std::string& msg, int code = 1) { return fsmc::sim::reportError(kProg, msg, code); }

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{"fsmc-pil: processor-in-the-loop: the firmware image in QEMU (netduinoplus2: Cortex-M4F, "
                 "netduino2: Cortex-M3) "
                 "against the simulated mini-UAV, CAN frames over USART1 as SLCAN"};
    fsmc::pil::PilOptions o;
    bool quiet = false;
    app.add_option("--image", o.image, "Firmware ELF, e.g. build/stm32f4/fsmc-fw-q16.elf")->required();
    app.add_option("--config", o.configPath, "JSON configuration of the vehicle and scenario (as fsmc-sil's); "
                                             "the transport is always can")
        ->check(CLI::ExistingFile);
    app.add_option("--out", o.outDir, "Output folder: config.json, trajectory.csv, summary.json, qemu.log")
        ->capture_default_str();
    fsmc::sim::addScenarioOptions(app, o.scenario);
    // (The scenario's options may come to have it too: then theirs sets the same key.)
    if (app.get_option_no_throw("--sensors") == nullptr) {
        app.add_option("--sensors", o.sensors,
                       "What the FC flies on: state (a ready attitude) or imu (raw samples, the FC's estimator); "
                       "must be the image's (the -imu images fly imu), as the configuration's `sensors`")
            ->check(fsmc::sim::isChoice("sensors"));
    }
    app.add_option("--icount", o.icount, "QEMU -icount shift=K: each instruction advances virtual time by 2^K ns")
        ->check(fsmc::sim::integerIn(0, 10));
    app.add_option("--qemu", o.qemu, "QEMU program")->capture_default_str();
    app.add_option("--machine", o.machine, "QEMU machine (default: the one the image names)")
        ->check(CLI::IsMember(std::vector<std::string>(std::begin(fsmc::pil::kMachines), std::end(fsmc::pil::kMachines))));
    app.add_option("--timeout", o.timeoutS, "Longest wall time of the whole run [s]; QEMU is killed after it")
        ->check(fsmc::sim::numberIn(1.0, 86400.0))
        ->capture_default_str();
    app.add_option("--ready-timeout", o.readyTimeoutS, "Longest wait for the firmware's first answer [s]")
        ->check(fsmc::sim::numberIn(0.1, 3600.0))
        ->capture_default_str();
    app.add_option("--reply-timeout-ms", o.replyTimeoutMs, "Lock-step: longest wait for a step's command [ms]")
        ->check(fsmc::sim::integerIn(1, 600000))
        ->capture_default_str();
    std::string link = "udp";
    app.add_option("--serial-link", link,
                   "How QEMU's USART1 reaches fsmc-pil: udp (a datagram per step, the fast one) or unix "
                   "(a UNIX-domain stream socket, one byte per QEMU main-loop pass)")
        ->check(CLI::IsMember({"udp", "unix"}))
        ->capture_default_str();
    app.add_option("--mavlink", o.mavlink,
                   "The image's MAVLink telemetry line (USART2) to a ground station: udp:HOST:PORT (e.g. "
                   "udp:127.0.0.1:14550, QGroundControl's); QEMU sends from a local port and takes the answers "
                   "there. Without it USART2 goes nowhere")
        ->check(fsmc::sim::mavlinkAddressValidator())  // fsmc-sil's and fsmc-fc's syntax and sentences
        ->type_name("udp:HOST:PORT");
    bool textFrames = false;
    app.add_flag("--text-frames", textFrames,
                 "Send the sensor frames as SLCAN text (do not ask the image for compact binary records)");
    app.add_flag("-q,--quiet", quiet, "Print nothing on success");
    fsmc::sim::ProgressMode progress = fsmc::sim::ProgressMode::Auto;
    fsmc::sim::addProgressOption(app, progress);
    if (const auto rc = fsmc::sim::parseCommandLine(app, argc, argv, kProg)) return *rc;
    std::optional<fsmc::sim::ProgressLine> line;  // made at the first step, when the total is known
    o.progress = [&](std::int64_t done, std::int64_t total) {
        if (!line) line.emplace("fsmc-pil", "steps", static_cast<std::size_t>(total), progress);
        line->update(static_cast<std::size_t>(done));
    };
    o.udpLink = link == "udp";
    o.compactFrames = !textFrames;

    try {
        const fsmc::pil::PilReport r = fsmc::pil::runPil(o);
        if (line) {
            line->update(static_cast<std::size_t>(r.steps));
            line->finish();
        }
        if (!quiet) {
            if (!r.profileNote.empty()) std::printf("fsmc-pil: %s\n", r.profileNote.c_str());
            if (!r.mavlinkLine.empty()) std::printf("fsmc-pil: MAVLink on USART2: udp %s\n", r.mavlinkLine.c_str());
            std::printf("fsmc-pil: %s in QEMU%s, %lld steps in %.2f s wall (%.2f simulated s per wall s), "
                        "commands applied %llu, rejected %llu; firmware%s -> %s\n",
                        r.imageName.c_str(), o.icount ? (" -icount shift=" + std::to_string(*o.icount)).c_str() : "",
                        static_cast<long long>(r.steps), r.loopWallS,
                        r.loopWallS > 0 ? static_cast<double>(r.steps) * r.dt / r.loopWallS : 0.0,
                        static_cast<unsigned long long>(r.commandsApplied),
                        static_cast<unsigned long long>(r.commandsRejected), r.statsText.c_str(), o.outDir.c_str());
        }
        return 0;
    } catch (const fsmc::pil::PilError& e) {
        return fail(e.what(), e.code);
    } catch (const std::exception& e) {
        return fail(e.what());
    }
}
