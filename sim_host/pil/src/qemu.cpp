// qemuArgv (fsmc/pil/qemu.hpp).
#include "fsmc/pil/qemu.hpp"

#include <fstream>
#include <iterator>
#include <string_view>

namespace fsmc::pil {

std::vector<std::string> qemuArgv(const QemuOptions& o) {
    std::vector<std::string> argv = {o.program,
                                     "-M", o.machine,
                                     "-nographic",
                                     "-monitor", "none",
                                     "-no-reboot",
                                     "-kernel", o.image.string(),
                                     "-semihosting-config", "enable=on,target=native",
                                     "-echr", "256",  // no mux escape character: binary passes
                                     "-chardev",
                                     o.link == SerialLink::Udp
                                         ? "udp,id=slcan,host=127.0.0.1,port=" + std::to_string(o.udpHostPort) +
                                               ",localaddr=127.0.0.1,localport=" + std::to_string(o.udpQemuPort) +
                                               ",mux=on"
                                         : "socket,id=slcan,path=" + o.socketPath.string() + ",server=on,wait=off,mux=on",
                                     "-serial", "chardev:slcan"};
    if (o.icountShift) {
        argv.emplace_back("-icount");
        argv.emplace_back("shift=" + std::to_string(*o.icountShift));
    }
    return argv;
}

std::optional<std::string> imageTag(std::string_view bytes, std::string_view key) {
    const std::string tag = std::string(key) + "=";
    const auto at = bytes.find(tag);
    if (at == std::string_view::npos) return std::nullopt;
    const auto begin = at + tag.size();
    const auto end = bytes.find('\0', begin);
    if (end == std::string_view::npos || end == begin || end - begin > 64) return std::nullopt;
    return std::string(bytes.substr(begin, end - begin));
}

namespace {

std::optional<std::string> tagOfImage(const std::filesystem::path& image, std::string_view key) {
    std::ifstream f(image, std::ios::binary);
    if (!f) return std::nullopt;
    const std::string bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    return imageTag(bytes, key);
}

}  // namespace

std::optional<std::string> machineOfImage(const std::filesystem::path& image) {
    return tagOfImage(image, "FSMC-QEMU-MACHINE");
}

std::optional<std::string> sensorsOfImage(const std::filesystem::path& image) {
    return tagOfImage(image, "FSMC-SENSORS");
}

}  // namespace fsmc::pil
