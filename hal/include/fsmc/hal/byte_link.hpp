// A byte stream to and from a ground station or another serial peer (MAVLink telemetry): a
// telemetry radio on a USART on the board, a UDP socket on the host. Datagram or stream, the
// reader sees bytes; a parser above it finds the packets.
#pragma once

#include <cstddef>
#include <cstdint>

namespace fsmc::hal {

/// What a link counts (a backend fills what it can; nothing is dropped uncounted).
struct ByteLinkCounters {
    std::uint64_t rxBytes = 0;       ///< bytes handed to the caller by read()
    std::uint64_t txBytes = 0;       ///< bytes accepted by write()
    std::uint64_t txDropped = 0;     ///< bytes write() could not take (buffer full, peer unreachable)
    std::uint64_t rxDropped = 0;     ///< bytes the link lost before read() (overrun, ring full, truncated datagram)
    std::uint64_t errors = 0;        ///< other failures (a socket error, a framing error)
};

class ByteLink {
public:
    virtual ~ByteLink() = default;
    /// Non-blocking: up to `max` waiting bytes into `dst`; 0 when nothing is waiting.
    virtual std::size_t read(std::uint8_t* dst, std::size_t max) noexcept = 0;
    /// Non-blocking: the bytes of one packet (a datagram backend sends them as one datagram).
    /// Returns how many were taken; fewer than `size` are counted as txDropped, never retried.
    virtual std::size_t write(const std::uint8_t* src, std::size_t size) noexcept = 0;
    [[nodiscard]] virtual ByteLinkCounters counters() const noexcept = 0;

protected:
    ByteLink() = default;
    ByteLink(const ByteLink&) = default;
    ByteLink& operator=(const ByteLink&) = default;
};

}  // namespace fsmc::hal
