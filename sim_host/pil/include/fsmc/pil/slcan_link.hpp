// The serial link to the firmware in QEMU (SLCAN, Lawicel command set) up to and after the
// lock-step: connecting to QEMU's socket, the version probe, opening the channel (S8, O) and
// closing it (C). Every failure is a PilError with one sentence naming what QEMU or the firmware
// did, ending with the console's last line where it helps; an interruption (gStopRequested) is
// PilError("interrupted", 130).
//
//   host: "V\r" every 50 ms until the firmware answers "Vhhss\r" (QEMU drops bytes that arrive
//         before the firmware enables its USART, so the first ones are lost);
//   host: "S8\r" (1 Mbit/s), firmware: "\r";  host: "O\r" (open), firmware: "\r";
//   host: "Y1\r" (compact frames, fsmc's own), firmware: "Y1\r" (fsmc's images) or '\a' / '\r'
//         (a plain SLCAN device: the host keeps to text);
//   ... frames both ways (host -> firmware as compact records after "Y1") ...
//   host: "C\r" (close), firmware: "\r".
#pragma once

#include "fsmc/hal/linux/slcan_bus.hpp"
#include "fsmc/pil/error.hpp"
#include "fsmc/pil/process.hpp"

#include <chrono>
#include <filesystem>
#include <memory>
#include <string>

namespace fsmc::pil {

using Clock = std::chrono::steady_clock;
using fsmc::hal::linux_can::SlcanBus;

/// Why the serial line closed, as a sentence: "QEMU closed the serial line WHEN[ and exited with
/// status N]" + consoleHint(log). Waits up to 500 ms for `qemu` to end so that its exit is named.
[[nodiscard]] std::string closedLine(ChildProcess& qemu, const std::filesystem::path& log, const std::string& when);

/// Connect to QEMU's serial socket at `socketPath`, retrying every 10 ms (QEMU creates it once it
/// listens) until `deadline`. Throws PilError when `qemu` ends first ("QEMU exited with status N
/// at start-up" + hint), when the deadline passes ("cannot connect to QEMU's serial socket PATH:
/// REASON"), or when interrupted.
[[nodiscard]] std::unique_ptr<SlcanBus> connectSlcan(const std::string& socketPath, ChildProcess& qemu,
                                                     const std::filesystem::path& log, Clock::time_point deadline);

/// The UDP link (SerialLink::Udp): fsmc-pil's datagram socket on 127.0.0.1, connected to the
/// port QEMU will bind (chosen free just before; QEMU is started with both ports). Both ends are
/// connected, so the kernel drops datagrams from any other port. Should another process take
/// QEMU's port in the moment between, QEMU fails to bind and exits at start-up (a PilError naming
/// its exit and console line); run again.
struct UdpLink {
    std::unique_ptr<SlcanBus> bus;
    int hostPort = 0;
    int qemuPort = 0;
};
/// Throws PilError ("cannot set up the UDP serial link: REASON") when a socket call fails.
[[nodiscard]] UdpLink makeUdpLink();

/// Send "V\r" every 50 ms until the firmware answers with its version ("V1013\r"); returns the
/// version text ("1013"; "?" for a bare "V\r"). Data frames that arrive meanwhile are dropped.
/// Throws PilError when the line closes, QEMU ends, or `deadline` passes: "the firmware did not
/// answer 'V' on USART1 within N s (M sent)" + hint, N being `timeoutS` (the --ready-timeout the
/// sentence names, in whole seconds; `deadline` may come earlier), or when interrupted.
[[nodiscard]] std::string probeVersion(SlcanBus& bus, ChildProcess& qemu, const std::filesystem::path& log,
                                       Clock::time_point deadline, double timeoutS);

/// Send the command line `cmd` (ending in '\r', e.g. "S8\r") and wait up to `timeoutMs` [ms] for
/// the firmware's OK ('\r'). Frames that arrive meanwhile are dropped (none are expected while the
/// channel is closed). Throws PilError when it cannot be sent, on an error answer ("the firmware
/// refused 'CMD' (answered BEL)"), on silence ("the firmware did not answer 'CMD' within N ms
/// ..."), when the line closes or QEMU ends, or when interrupted.
void commandWithAck(SlcanBus& bus, ChildProcess& qemu, const char* cmd, int timeoutMs,
                    const std::filesystem::path& log);

/// Ask for compact frame records: send "Y1\r" and wait up to `timeoutMs` [ms]. True when the
/// firmware answers "Y1" (then the bus sends its frames compact: setCompactFrames(true)); false
/// when it answers anything else, OK or BEL (a plain SLCAN device; the bus stays text). Throws
/// PilError as commandWithAck when it cannot be sent, on silence, when the line closes or QEMU
/// ends, or when interrupted.
bool negotiateCompact(SlcanBus& bus, ChildProcess& qemu, const std::filesystem::path& log, int timeoutMs = 2000);

/// Open the CAN channel: "S8\r" (1 Mbit/s) then "O\r", each through commandWithAck.
void openChannel(SlcanBus& bus, ChildProcess& qemu, const std::filesystem::path& log, int timeoutMs = 2000);

/// Close the CAN channel: send "C\r" and wait up to `timeoutMs` [ms] for its OK, stopping early
/// when the line closes or QEMU ends. True when the OK came. Never throws.
bool closeChannel(SlcanBus& bus, ChildProcess& qemu, int timeoutMs = 5000);

}  // namespace fsmc::pil
