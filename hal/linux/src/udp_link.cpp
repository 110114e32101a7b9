#include "fsmc/hal/linux/udp_link.hpp"
#include "fd_guard.hpp"

#include <arpa/inet.h>
#include <netdb.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <utility>

namespace fsmc::hal::linux_can {

namespace {

using detail::errnoText;
using detail::FdGuard;

std::string addressText(const sockaddr_in& a) {
    char buf[INET_ADDRSTRLEN] = {};
    if (::inet_ntop(AF_INET, &a.sin_addr, buf, sizeof buf) == nullptr) return "?";
    return std::string(buf) + ":" + std::to_string(ntohs(a.sin_port));
}

}  // namespace

std::unique_ptr<UdpLink> UdpLink::open(const UdpLinkOptions& o, std::string& error) {
    error.clear();
    if (o.host.empty()) {
        error = "no UDP host given";
        return nullptr;
    }
    if (o.port == 0) {
        error = "UDP port 0 of '" + o.host + "' is not a port a ground station listens on (1..65535)";
        return nullptr;
    }
    if (o.rcvbufBytes < 0) {
        error = "the UDP receive buffer size must be 0 (default) or positive";
        return nullptr;
    }

    addrinfo hints{};
    hints.ai_family = AF_INET;  // IPv4: names and dotted quads
    hints.ai_socktype = SOCK_DGRAM;
    hints.ai_protocol = IPPROTO_UDP;
    hints.ai_flags = AI_NUMERICSERV;
    // Digits and dots are a dotted quad or nothing: never a name to ask a resolver for.
    if (o.host.find_first_not_of("0123456789.") == std::string::npos) hints.ai_flags |= AI_NUMERICHOST;
    addrinfo* found = nullptr;
    const std::string service = std::to_string(o.port);
    const int rc = ::getaddrinfo(o.host.c_str(), service.c_str(), &hints, &found);
    if (rc != 0 || found == nullptr) {
        const std::string why = rc == EAI_SYSTEM ? errnoText(errno) : std::string(::gai_strerror(rc));
        error = "cannot resolve UDP host '" + o.host + "' to an IPv4 address: " + why;
        if (found != nullptr) ::freeaddrinfo(found);
        return nullptr;
    }
    sockaddr_in peer{};
    std::memcpy(&peer, found->ai_addr, std::min<std::size_t>(sizeof peer, found->ai_addrlen));
    ::freeaddrinfo(found);
    const std::string peerText = addressText(peer);

    const int raw = ::socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, IPPROTO_UDP);
    if (raw < 0) {
        error = "cannot open a UDP socket: " + errnoText(errno);
        return nullptr;
    }
    FdGuard guard{raw};
    if (o.rcvbufBytes > 0 &&
        ::setsockopt(raw, SOL_SOCKET, SO_RCVBUF, &o.rcvbufBytes, sizeof o.rcvbufBytes) < 0) {
        error = "cannot set the UDP receive buffer to " + std::to_string(o.rcvbufBytes) + " bytes: " + errnoText(errno);
        return nullptr;
    }
    if (o.localPort != 0) {
        sockaddr_in local{};
        local.sin_family = AF_INET;
        local.sin_addr.s_addr = htonl(INADDR_ANY);
        local.sin_port = htons(o.localPort);
        if (::bind(raw, reinterpret_cast<const sockaddr*>(&local), sizeof local) < 0) {
            const int e = errno;
            error = "cannot bind local UDP port " + std::to_string(o.localPort) + ": " + errnoText(e) +
                    (e == EADDRINUSE ? " (another program has it)" : "");
            return nullptr;
        }
    }
    // connect(): the peer's datagrams only, and its "port unreachable" reported back to us.
    if (::connect(raw, reinterpret_cast<const sockaddr*>(&peer), sizeof peer) < 0) {
        error = "cannot reach UDP peer " + peerText + " ('" + o.host + "'): " + errnoText(errno);
        return nullptr;
    }
    sockaddr_in bound{};
    socklen_t boundLen = sizeof bound;
    if (::getsockname(raw, reinterpret_cast<sockaddr*>(&bound), &boundLen) < 0) {
        error = "cannot read the local UDP port: " + errnoText(errno);
        return nullptr;
    }
    return std::unique_ptr<UdpLink>(new UdpLink(guard.release(), ntohs(bound.sin_port), peerText));
}

UdpLink::UdpLink(int fd, std::uint16_t localPort, const std::string& peer) noexcept
    : fd_(fd), localPort_(localPort), peer_(peer) {}

UdpLink::~UdpLink() {
    if (fd_ >= 0) ::close(fd_);
}

void UdpLink::noteError(int e) noexcept {
    lastErrno_ = e;
    ++counters_.errors;
    if (e == ECONNREFUSED) ++refusals_;
}

std::size_t UdpLink::read(std::uint8_t* dst, std::size_t max) noexcept {
    std::size_t got = 0;
    int failures = 0;
    while (got < max) {
        if (rxPos_ < rxLen_) {
            const std::size_t n = std::min(max - got, rxLen_ - rxPos_);
            std::memcpy(dst + got, rx_.data() + rxPos_, n);
            rxPos_ += n;
            got += n;
            continue;
        }
        // MSG_TRUNC: the datagram's real length, so a cut one is counted.
        const ssize_t n = ::recv(fd_, rx_.data(), rx_.size(), MSG_DONTWAIT | MSG_TRUNC);
        if (n < 0) {
            const int e = errno;
            if (e == EINTR) continue;
            if (e == EAGAIN || e == EWOULDBLOCK) break;
            noteError(e);
            // A pending ICMP error is reported once and cleared: look again for data behind it.
            if ((e == ECONNREFUSED || e == EHOSTUNREACH || e == ENETUNREACH) && ++failures < 4) continue;
            break;
        }
        const auto len = static_cast<std::size_t>(n);
        if (len > rx_.size()) counters_.rxDropped += len - rx_.size();
        rxPos_ = 0;
        rxLen_ = std::min(len, rx_.size());
        ++datagramsReceived_;
    }
    counters_.rxBytes += got;
    return got;
}

std::size_t UdpLink::write(const std::uint8_t* src, std::size_t size) noexcept {
    if (size == 0) return 0;
    // A refusal the kernel reports here is the peer's answer to an earlier datagram (the error is
    // pending on the socket until a call takes it); this datagram was not sent for it: try once more.
    for (int attempt = 0; attempt < 3; ++attempt) {
        const ssize_t n = ::send(fd_, src, size, MSG_DONTWAIT | MSG_NOSIGNAL);
        if (n == static_cast<ssize_t>(size)) {
            counters_.txBytes += size;
            ++datagramsSent_;
            return size;
        }
        if (n >= 0) break;  // a short datagram cannot happen on UDP; count it as not sent
        const int e = errno;
        if (e == EINTR) continue;
        if (e == EAGAIN || e == EWOULDBLOCK || e == ENOBUFS) {
            lastErrno_ = e;  // the send buffer is full: not a failure of the link
            break;
        }
        noteError(e);
        if (e != ECONNREFUSED || attempt > 0) break;
    }
    counters_.txDropped += size;
    return 0;
}

bool UdpLink::waitReadable(int timeoutMs) const noexcept {
    if (rxPos_ < rxLen_) return true;
    pollfd p{fd_, POLLIN, 0};
    return ::poll(&p, 1, timeoutMs) > 0 && (p.revents & POLLIN) != 0;
}

}  // namespace fsmc::hal::linux_can
