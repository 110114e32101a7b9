// The SLCAN link's set-up and tear-down (fsmc/pil/slcan_link.hpp).
#include "fsmc/pil/slcan_link.hpp"

#include "fsmc/pil/console.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <thread>

namespace fsmc::pil {

namespace fs = std::filesystem;

namespace {

/// Receive and drop the data frames that are waiting (the replies and acks are counted meanwhile).
void dropFrames(SlcanBus& bus) {
    fsmc::hal::CanFrame f{};
    while (bus.receive(f) == fsmc::hal::IoResult::Done) {
    }
}

}  // namespace

std::string closedLine(ChildProcess& qemu, const fs::path& log, const std::string& when) {
    const bool ended = qemu.waitExit(500);
    return "QEMU closed the serial line " + when + (ended ? " and " + qemu.describeExit() : std::string()) +
           consoleHint(log);
}

std::unique_ptr<SlcanBus> connectSlcan(const std::string& socketPath, ChildProcess& qemu, const fs::path& log,
                                       Clock::time_point deadline) {
    std::string err;
    for (;;) {
        checkStop();
        if (!qemu.running()) throw PilError("QEMU " + qemu.describeExit() + " at start-up" + consoleHint(log));
        if (auto bus = SlcanBus::open(socketPath, err)) return bus;
        if (Clock::now() >= deadline) {
            throw PilError("cannot connect to QEMU's serial socket " + socketPath + ": " + err);
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
}

std::string probeVersion(SlcanBus& bus, ChildProcess& qemu, const fs::path& log, Clock::time_point deadline,
                         double timeoutS) {
    std::string version;
    std::uint64_t vSent = 0;
    auto lastV = Clock::now() - std::chrono::seconds(1);
    while (version.empty()) {
        checkStop();
        if (Clock::now() - lastV >= std::chrono::milliseconds(50)) {
            (void)bus.sendCommand("V\r", 50);
            ++vSent;
            lastV = Clock::now();
        }
        (void)bus.waitReadable(10);
        dropFrames(bus);
        fsmc::hal::linux_can::SlcanReplyLine r{};
        while (version.empty() && bus.takeReply(r)) {
            if (r.command == 'V') version = r.args.data()[0] != '\0' ? r.args.data() : "?";
        }
        if (!version.empty()) break;
        if (bus.peerClosed()) throw PilError(closedLine(qemu, log, "before the firmware answered 'V'"));
        if (!qemu.running()) {
            throw PilError("QEMU " + qemu.describeExit() + " before the firmware answered 'V'" + consoleHint(log));
        }
        if (Clock::now() >= deadline) {
            throw PilError("the firmware did not answer 'V' on USART1 within " +
                           std::to_string(static_cast<long long>(timeoutS)) + " s (" + std::to_string(vSent) +
                           " sent)" + consoleHint(log));
        }
    }
    return version;
}

void commandWithAck(SlcanBus& bus, ChildProcess& qemu, const char* cmd, int timeoutMs, const fs::path& log) {
    const auto acks = bus.slcanCounters().acks;
    const auto nacks = bus.slcanCounters().nacks;
    const std::string shown = std::string(cmd).substr(0, std::strlen(cmd) - 1);
    if (!bus.sendCommand(cmd, timeoutMs)) {
        throw PilError("cannot send '" + shown + "' to the firmware: " +
                       (bus.peerClosed() ? std::string("QEMU closed the serial line") : std::strerror(bus.lastErrno())));
    }
    const auto deadline = Clock::now() + std::chrono::milliseconds(timeoutMs);
    for (;;) {
        dropFrames(bus);
        if (bus.slcanCounters().nacks != nacks) throw PilError("the firmware refused '" + shown + "' (answered BEL)");
        if (bus.slcanCounters().acks != acks) return;
        if (bus.peerClosed()) throw PilError(closedLine(qemu, log, "after '" + shown + "'"));
        if (!qemu.running()) throw PilError("QEMU " + qemu.describeExit() + " after '" + shown + "'" + consoleHint(log));
        checkStop();
        if (Clock::now() >= deadline) {
            throw PilError("the firmware did not answer '" + shown + "' within " + std::to_string(timeoutMs) +
                           " ms (an SLCAN device answers '\\r')");
        }
        (void)bus.waitReadable(10);
    }
}

UdpLink makeUdpLink() {
    const auto fail = [](const std::string& what) -> PilError {
        return PilError("cannot set up the UDP serial link: " + what + ": " + std::strerror(errno));
    };
    const auto loopback = [](int port) {
        sockaddr_in a{};
        a.sin_family = AF_INET;
        a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
        a.sin_port = htons(static_cast<std::uint16_t>(port));
        return a;
    };
    // A free port: bind port 0 and read which one it got.
    const auto bindFree = [&](int& port) {
        const int s = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
        if (s < 0) throw fail("socket");
        sockaddr_in a = loopback(0);
        socklen_t len = sizeof a;
        if (::bind(s, reinterpret_cast<const sockaddr*>(&a), sizeof a) != 0 ||
            ::getsockname(s, reinterpret_cast<sockaddr*>(&a), &len) != 0) {
            const int e = errno;
            ::close(s);
            errno = e;
            throw fail("bind 127.0.0.1");
        }
        port = ntohs(a.sin_port);
        return s;
    };
    UdpLink link;
    const int host = bindFree(link.hostPort);
    // QEMU's UDP backend sends each byte the firmware writes to USART1 as a datagram of its own,
    // and a datagram costs the socket about 1 KB of its receive buffer whatever its size: the
    // default (212,992 B) holds some 200 bytes of the firmware's text, fewer than a DroneCAN -imu
    // image writes in one tick when it logs (an ArrayCommand and two LogMessages: 13 frames, 351
    // characters). Beyond it the kernel drops bytes, a line loses its '\r' and the next frame (the
    // next step's command) is lost with it. 4 MiB (net.core.rmem_max's usual limit) holds
    // thousands; where the kernel allows less, it gives what it allows.
    const int rcvbuf = 4 << 20;
    (void)::setsockopt(host, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof rcvbuf);
    int probe = -1;
    try {
        probe = bindFree(link.qemuPort);  // QEMU's: released for it to bind
    } catch (...) {
        ::close(host);
        throw;
    }
    ::close(probe);
    const sockaddr_in q = loopback(link.qemuPort);
    if (::connect(host, reinterpret_cast<const sockaddr*>(&q), sizeof q) != 0) {
        const int e = errno;
        ::close(host);
        errno = e;
        throw fail("connect to 127.0.0.1:" + std::to_string(link.qemuPort));
    }
    link.bus = SlcanBus::adopt(host, "udp 127.0.0.1:" + std::to_string(link.qemuPort));
    return link;
}

bool negotiateCompact(SlcanBus& bus, ChildProcess& qemu, const fs::path& log, int timeoutMs) {
    const auto acks = bus.slcanCounters().acks;
    const auto nacks = bus.slcanCounters().nacks;
    if (!bus.sendCommand("Y1\r", timeoutMs)) {
        throw PilError(std::string("cannot send 'Y1' to the firmware: ") +
                       (bus.peerClosed() ? std::string("QEMU closed the serial line") : std::strerror(bus.lastErrno())));
    }
    const auto deadline = Clock::now() + std::chrono::milliseconds(timeoutMs);
    for (;;) {
        dropFrames(bus);
        fsmc::hal::linux_can::SlcanReplyLine r{};
        while (bus.takeReply(r)) {
            if (r.command != 'Y') continue;  // a late reply to something else
            const bool on = std::strcmp(r.args.data(), "1") == 0;
            bus.setCompactFrames(on);
            return on;
        }
        if (bus.slcanCounters().nacks != nacks || bus.slcanCounters().acks != acks) return false;  // plain SLCAN
        if (bus.peerClosed()) throw PilError(closedLine(qemu, log, "after 'Y1'"));
        if (!qemu.running()) throw PilError("QEMU " + qemu.describeExit() + " after 'Y1'" + consoleHint(log));
        checkStop();
        if (Clock::now() >= deadline) {
            throw PilError("the firmware did not answer 'Y1' within " + std::to_string(timeoutMs) +
                           " ms (an SLCAN device answers '\\r' or BEL)");
        }
        (void)bus.waitReadable(10);
    }
}

void openChannel(SlcanBus& bus, ChildProcess& qemu, const fs::path& log, int timeoutMs) {
    commandWithAck(bus, qemu, "S8\r", timeoutMs, log);
    commandWithAck(bus, qemu, "O\r", timeoutMs, log);
}

bool closeChannel(SlcanBus& bus, ChildProcess& qemu, int timeoutMs) {
    const auto acksBefore = bus.slcanCounters().acks;
    if (!bus.sendCommand("C\r", 1000)) return false;
    const auto deadline = Clock::now() + std::chrono::milliseconds(timeoutMs);
    while (Clock::now() < deadline && !bus.peerClosed()) {
        dropFrames(bus);
        if (bus.slcanCounters().acks != acksBefore) return true;
        if (!qemu.running()) break;
        (void)bus.waitReadable(10);
    }
    return false;
}

}  // namespace fsmc::pil
