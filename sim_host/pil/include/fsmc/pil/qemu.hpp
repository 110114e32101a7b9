// QEMU's command line for a firmware image on an emulated STM32 board: no display, no monitor,
// semihosting for the firmware's console, and the board's first serial port (USART1) on the SLCAN
// link: a UDP socket pair on 127.0.0.1 (the default, SerialLink::Udp) or a UNIX-domain socket that
// QEMU listens on (SerialLink::Unix), either behind a chardev mux with its escape character off.
// The second serial port (USART2: QEMU's STM32F405 and F205 give the n-th -serial to USARTn) is
// the image's MAVLink telemetry line (firmware/board/telemetry.hpp): to a ground station over UDP
// (fsmc-pil --mavlink udp:HOST:PORT), else `-serial null` (what the image sends there is dropped).
//
// Why UDP: QEMU 7.2's socket, pipe and pty backends read as many bytes per main-loop pass as the
// front end says it takes, and the USART (and the mux in front of it) say 1: one pass, about ten
// system calls, per received byte. The UDP backend reads a whole datagram and hands it on byte by
// byte while the front end takes more: the mux's 32-byte buffer fills in one pass, and the
// firmware's reads of DR drain it without the main loop. The other way each byte the firmware
// writes is a datagram of its own, so fsmc-pil's socket gets a 4 MiB receive buffer (makeUdpLink:
// the default holds about 200 of them). The mux's escape character (Ctrl-A) is
// switched off (-echr 256), so binary records (the compact frames, can/slcan.hpp) pass unchanged.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace fsmc::pil {

/// How USART1 reaches fsmc-pil.
enum class SerialLink { Udp, Unix };

/// USART2 to a ground station over UDP: QEMU sends each byte the firmware writes to host:port from
/// localAddr:localPort and hands what comes back to that port (from host:port only: the socket is
/// connected) to the USART, as a telemetry radio would.
struct MavlinkUdp {
    std::string host;                    ///< the ground station: an IPv4 address (resolved)
    int port = 0;                        ///< its UDP port (QGroundControl listens on 14550)
    std::string localAddr = "127.0.0.1"; ///< where QEMU's socket is bound (0.0.0.0 for a remote host)
    int localPort = 0;                   ///< QEMU's UDP port, the one the ground station answers to
};

struct QemuOptions {
    std::string program = "qemu-system-arm";
    std::string machine = "netduinoplus2";  ///< -M: the board (netduinoplus2: STM32F405, Cortex-M4;
                                             ///< netduino2: STM32F205, Cortex-M3)
    std::filesystem::path image;             ///< the firmware ELF (-kernel)
    SerialLink link = SerialLink::Udp;
    std::filesystem::path socketPath;        ///< Unix: where QEMU listens for the serial line
    int udpHostPort = 0;                     ///< Udp: fsmc-pil's port on 127.0.0.1 (QEMU sends there)
    int udpQemuPort = 0;                     ///< Udp: QEMU's own port on 127.0.0.1
    std::optional<int> icountShift;          ///< -icount shift=K: 2^K ns of virtual time per instruction
    std::optional<MavlinkUdp> mavlink;       ///< USART2 to a ground station; none: -serial null
};

/// The argument list, program first: PROGRAM -M MACHINE -nographic -monitor none -no-reboot
/// -kernel IMAGE -semihosting-config enable=on,target=native -echr 256
/// -chardev udp,id=slcan,host=127.0.0.1,port=H,localaddr=127.0.0.1,localport=Q,mux=on
/// (Unix: -chardev socket,id=slcan,path=SOCKET,server=on,wait=off,mux=on)
/// -serial chardev:slcan, then USART2's: -serial null, or with `mavlink`
/// -chardev udp,id=mavlink,host=H,port=P,localaddr=L,localport=LP -serial chardev:mavlink;
/// [-icount shift=K].
[[nodiscard]] std::vector<std::string> qemuArgv(const QemuOptions& o);

/// `--mavlink`'s value, "udp:HOST:PORT" (the host programs' syntax: fsmc::sim::parseMavlinkAddress),
/// as QEMU's end of the telemetry line: the host resolved to its IPv4 address, QEMU's local address
/// (127.0.0.1 for a loopback host, 0.0.0.0 otherwise) and a free local UDP port there. Throws
/// PilError (one sentence naming the value, status 1) for a bad value or a host that does not resolve.
[[nodiscard]] MavlinkUdp mavlinkUdpFromSpec(const std::string& spec);

/// The QEMU machines fsmc-pil knows, and what they model.
inline constexpr const char* kMachines[] = {"netduinoplus2", "netduino2"};

/// The machine an image was built for: the text "FSMC-QEMU-MACHINE=NAME" the firmware keeps in
/// flash (firmware/board/main.cpp). nullopt when the file has none (an image of another
/// project) or cannot be read.
[[nodiscard]] std::optional<std::string> machineOfImage(const std::filesystem::path& image);

/// The sensor source an image flies on: the text "FSMC-SENSORS=NAME" the firmware keeps in flash
/// (firmware/board/main.cpp; NAME is config.json's `sensors` choice, "state" or "imu"). nullopt
/// when the file has none (an image built before the choice existed, which flies on state) or
/// cannot be read.
[[nodiscard]] std::optional<std::string> sensorsOfImage(const std::filesystem::path& image);

/// The value of the first NUL-terminated text "KEY=VALUE" in `bytes` (a firmware image's tags):
/// nullopt when there is none, the value is empty, longer than 64 characters, or not terminated.
[[nodiscard]] std::optional<std::string> imageTag(std::string_view bytes, std::string_view key);

}  // namespace fsmc::pil
