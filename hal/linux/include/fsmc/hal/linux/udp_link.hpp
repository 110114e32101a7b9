// A ground station's byte link on the host: hal::ByteLink on one UDP socket (IPv4).
//
// Each write() goes out as one datagram to the peer HOST:PORT from this socket's local port (an
// ephemeral one the kernel picks, or UdpLinkOptions::localPort); read() hands out the bytes of the
// datagrams that come back to that port from the peer, oldest first (a datagram larger than
// read()'s `max` is handed out over several calls, nothing of it lost). This is how a
// ground station's default UDP link works: QGroundControl listens on UDP 14550 and answers the
// address and port the vehicle's packets come from.
//
// The socket is connect()ed to the peer: the kernel takes datagrams only from it, and a peer that
// does not listen (ICMP port unreachable) is reported on a later send or receive as ECONNREFUSED.
// Nothing here ever blocks or stops the caller: a peer that is not there, a full send buffer, a
// network that is down are counted (ByteLinkCounters::txDropped for the bytes not sent, `errors`
// for each failure the kernel reported; refusals() for the peer's "port unreachable" alone) and
// the next write() tries again. Nothing is allocated per datagram.
#pragma once

#include "fsmc/hal/byte_link.hpp"

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

namespace fsmc::hal::linux_can {

struct UdpLinkOptions {
    std::string host;              ///< the peer: an IPv4 dotted quad ("127.0.0.1") or a name ("localhost")
    std::uint16_t port = 0;        ///< the peer's UDP port, 1..65535
    std::uint16_t localPort = 0;   ///< the local port to send from and receive on; 0: an ephemeral one
    int rcvbufBytes = 0;           ///< SO_RCVBUF request; 0 keeps the kernel default
};

class UdpLink final : public ByteLink {
public:
    /// The largest datagram received whole [bytes] (IPv4's largest UDP payload is 65,507); a
    /// larger one is cut to this and the rest counted in rxDropped.
    static constexpr std::size_t kMaxDatagram = 65536;

    /// Resolve `o.host` (IPv4: getaddrinfo), open a non-blocking UDP socket, bind it to
    /// `o.localPort` (0: ephemeral) and connect it to the peer. On failure returns nullptr and puts
    /// one sentence in `error` (port 0, a name that does not resolve, a local port in use, ...).
    [[nodiscard]] static std::unique_ptr<UdpLink> open(const UdpLinkOptions& o, std::string& error);

    ~UdpLink() override;
    UdpLink(const UdpLink&) = delete;
    UdpLink& operator=(const UdpLink&) = delete;

    /// Non-blocking: up to `max` bytes of the datagrams waiting from the peer; 0 when none is.
    std::size_t read(std::uint8_t* dst, std::size_t max) noexcept override;
    /// Non-blocking: one datagram of `size` bytes to the peer. Returns `size` when the kernel took
    /// it, 0 when it did not (counted in txDropped; the peer refusing, the buffer full, no route).
    std::size_t write(const std::uint8_t* src, std::size_t size) noexcept override;
    [[nodiscard]] ByteLinkCounters counters() const noexcept override { return counters_; }

    /// Times the kernel reported the peer's port unreachable (ECONNREFUSED: nobody listens there).
    [[nodiscard]] std::uint64_t refusals() const noexcept { return refusals_; }
    /// Datagrams sent and received whole.
    [[nodiscard]] std::uint64_t datagramsSent() const noexcept { return datagramsSent_; }
    [[nodiscard]] std::uint64_t datagramsReceived() const noexcept { return datagramsReceived_; }
    /// errno of the last failure (0 if none).
    [[nodiscard]] int lastErrno() const noexcept { return lastErrno_; }

    /// Wait until a datagram is there or `timeoutMs` passes (-1: forever). True if readable.
    [[nodiscard]] bool waitReadable(int timeoutMs) const noexcept;
    [[nodiscard]] int fd() const noexcept { return fd_; }
    /// The local port this link sends from and receives on (the ephemeral one when none was asked).
    [[nodiscard]] std::uint16_t localPort() const noexcept { return localPort_; }
    /// "127.0.0.1:14550": the peer as resolved.
    [[nodiscard]] const std::string& peer() const noexcept { return peer_; }

private:
    UdpLink(int fd, std::uint16_t localPort, const std::string& peer) noexcept;
    void noteError(int e) noexcept;

    int fd_ = -1;
    std::uint16_t localPort_ = 0;
    std::string peer_;
    ByteLinkCounters counters_{};
    std::uint64_t refusals_ = 0, datagramsSent_ = 0, datagramsReceived_ = 0;
    int lastErrno_ = 0;
    // The datagram being handed out: rx_[rxPos_, rxLen_).
    std::size_t rxPos_ = 0, rxLen_ = 0;
    std::array<std::uint8_t, kMaxDatagram> rx_{};
};

}  // namespace fsmc::hal::linux_can
