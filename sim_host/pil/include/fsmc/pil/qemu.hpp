// QEMU's command line for a firmware image on an emulated STM32 board: no display, no monitor,
// semihosting for the firmware's console, and the board's first serial port (USART1) on a
// UNIX-domain socket that QEMU listens on (the SLCAN link).
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace fsmc::pil {

struct QemuOptions {
    std::string program = "qemu-system-arm";
    std::string machine = "netduinoplus2";  ///< -M: the board (netduinoplus2: STM32F405, Cortex-M4;
                                             ///< netduino2: STM32F205, Cortex-M3)
    std::filesystem::path image;             ///< the firmware ELF (-kernel)
    std::filesystem::path socketPath;        ///< where QEMU listens for the serial line
    std::optional<int> icountShift;          ///< -icount shift=K: 2^K ns of virtual time per instruction
};

/// The argument list, program first: PROGRAM -M MACHINE -nographic -monitor none -no-reboot
/// -kernel IMAGE -semihosting-config enable=on,target=native
/// -chardev socket,id=slcan,path=SOCKET,server=on,wait=off -serial chardev:slcan [-icount shift=K].
[[nodiscard]] std::vector<std::string> qemuArgv(const QemuOptions& o);

/// The QEMU machines fsmc-pil knows, and what they model.
inline constexpr const char* kMachines[] = {"netduinoplus2", "netduino2"};

/// The machine an image was built for: the text "FSMC-QEMU-MACHINE=NAME" the firmware keeps in
/// flash (firmware/board/main.cpp). nullopt when the file has none (an image of another
/// project) or cannot be read.
[[nodiscard]] std::optional<std::string> machineOfImage(const std::filesystem::path& image);

}  // namespace fsmc::pil
