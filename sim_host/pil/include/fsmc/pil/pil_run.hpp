// One processor-in-the-loop run: the firmware image in QEMU, its USART1 an SLCAN line to the
// simulated vehicle (the same VehicleNode and lock-step routine as fsmc-plant), the run's files
// written once (config.json, trajectory.csv, summary.json with the firmware's FSMC-STATS under
// "pil", qemu.log). fsmc-pil is the command line over runPil().
//
// The handshake on the serial line (SLCAN, Lawicel command set; slcan_link.hpp):
//   host: "V\r" every 50 ms until the firmware answers "Vhhss\r" (QEMU drops bytes that arrive
//         before the firmware enables its USART, so the first ones are lost);
//   host: "S8\r" (1 Mbit/s), firmware: "\r";  host: "O\r" (open), firmware: "\r";
//   host: "Y1\r", firmware: "Y1\r" (fsmc's images; not with --text-frames): the host's frames are
//         compact binary records from then on (can/slcan.hpp); any other answer keeps them text;
//   frames both ways ("tIIILDD..\r"; the firmware may answer each with "z\r"); each step's
//         sensor frames leave in one write (one datagram on the UDP link);
//   host: "C\r" (close), firmware: "\r", prints "FSMC-STATS key=value ..." and exits through
//         semihosting with status 0.
#pragma once

#include "fsmc/sim/config_json.hpp"

#include <cstdint>
#include <functional>
#include <optional>
#include <string>

namespace fsmc::pil {

struct PilOptions {
    std::string image;                    ///< firmware ELF
    std::string configPath;               ///< JSON configuration of the vehicle and scenario ("" none)
    std::string outDir = "out/pil";
    std::string qemu = "qemu-system-arm";
    std::string machine;                  ///< QEMU -M; "" = the one the image names (machineOfImage)
    sim::ScenarioOverrides scenario;      ///< duration, seed, noise
    /// config.json's `sensors` ("state", "imu"; "" as configured): it must be the image's
    /// (FSMC-SENSORS= in the image, firmware/board/main.cpp), else runPil refuses the run.
    std::string sensors;
    std::optional<int> icount;            ///< QEMU -icount shift=K
    double timeoutS = 600.0;              ///< the whole run [s]
    double readyTimeoutS = 30.0;          ///< the firmware's first answer [s]
    int replyTimeoutMs = 5000;            ///< a step's command [ms]
    bool udpLink = true;                  ///< USART1 over UDP (qemu.hpp), else a UNIX-domain socket
    bool compactFrames = true;            ///< ask the image for compact frame records ("Y1")
    /// The image's MAVLink telemetry line (USART2) to a ground station: "udp:HOST:PORT" (QEMU sends
    /// to HOST:PORT from a local port and takes what comes back there); "" = -serial null.
    std::string mavlink;
    /// Called before each lock-step with the steps done and the run's total (progress display).
    std::function<void(std::int64_t done, std::int64_t total)> progress;
};

/// What the run did, for the program's one line.
struct PilReport {
    std::string imageName;
    std::int64_t steps = 0;
    double loopWallS = 0.0;
    double dt = 0.0;
    std::uint64_t commandsApplied = 0, commandsRejected = 0;
    std::string statsText;                ///< the firmware's FSMC-STATS pairs, " key=value ..."
    /// The protocol profile's defaults the run took (config_json.hpp's profileDefaultsLine), or "".
    std::string profileNote;
    /// With --mavlink: QEMU's end of USART2 and the ground station's, "127.0.0.1:PORT -> HOST:PORT".
    std::string mavlinkLine;
};

/// Run it. Throws PilError (one sentence, with the exit status) when the run fails; the outputs
/// are written before a failure of the firmware's own ending is reported.
[[nodiscard]] PilReport runPil(const PilOptions& o);

}  // namespace fsmc::pil
