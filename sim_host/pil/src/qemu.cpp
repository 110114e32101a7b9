// qemuArgv (fsmc/pil/qemu.hpp).
#include "fsmc/pil/qemu.hpp"

#include "fsmc/pil/error.hpp"
#include "fsmc/sim/mavlink_link.hpp"

#include <arpa/inet.h>
#include <netdb.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <iterator>
#include <stdexcept>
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
    // USART2, the image's MAVLink telemetry line: the second -serial.
    if (o.mavlink) {
        argv.insert(argv.end(), {"-chardev",
                                 "udp,id=mavlink,host=" + o.mavlink->host + ",port=" + std::to_string(o.mavlink->port) +
                                     ",localaddr=" + o.mavlink->localAddr +
                                     ",localport=" + std::to_string(o.mavlink->localPort),
                                 "-serial", "chardev:mavlink"});
    } else {
        argv.insert(argv.end(), {"-serial", "null"});
    }
    if (o.icountShift) {
        argv.emplace_back("-icount");
        argv.emplace_back("shift=" + std::to_string(*o.icountShift));
    }
    return argv;
}

MavlinkUdp mavlinkUdpFromSpec(const std::string& spec) {
    // The syntax is the host programs' (--mavlink of fsmc-sil and fsmc-fc: fsmc/sim/mavlink_link.hpp).
    fsmc::sim::UdpAddress parsed;
    try {
        parsed = fsmc::sim::parseMavlinkAddress(spec);
    } catch (const std::invalid_argument& e) {
        throw PilError(std::string("--mavlink ") + e.what());
    }
    const std::string& host = parsed.host;
    const auto bad = [&](const std::string& why) { return PilError("--mavlink " + spec + ": " + why); };
    addrinfo hints{};
    hints.ai_family = AF_INET;
    hints.ai_socktype = SOCK_DGRAM;
    addrinfo* found = nullptr;
    if (const int rc = ::getaddrinfo(host.c_str(), nullptr, &hints, &found); rc != 0 || found == nullptr) {
        throw bad("the host '" + host + "' does not resolve to an IPv4 address (" + ::gai_strerror(rc) + ")");
    }
    const in_addr address = reinterpret_cast<const sockaddr_in*>(found->ai_addr)->sin_addr;
    ::freeaddrinfo(found);
    char text[INET_ADDRSTRLEN] = {};
    (void)::inet_ntop(AF_INET, &address, text, sizeof text);

    MavlinkUdp m;
    m.host = text;
    m.port = parsed.port;
    const bool loopback = (ntohl(address.s_addr) >> 24) == 127u;
    m.localAddr = loopback ? "127.0.0.1" : "0.0.0.0";
    // A free local port there (bound, read, released for QEMU to bind).
    const int s = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    if (s < 0) throw PilError(std::string("cannot set up the MAVLink UDP link: socket: ") + std::strerror(errno));
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(loopback ? INADDR_LOOPBACK : INADDR_ANY);
    socklen_t len = sizeof a;
    if (::bind(s, reinterpret_cast<const sockaddr*>(&a), sizeof a) != 0 ||
        ::getsockname(s, reinterpret_cast<sockaddr*>(&a), &len) != 0) {
        const int e = errno;
        ::close(s);
        throw PilError("cannot set up the MAVLink UDP link: bind " + m.localAddr + ": " + std::strerror(e));
    }
    ::close(s);
    m.localPort = ntohs(a.sin_port);
    return m;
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
