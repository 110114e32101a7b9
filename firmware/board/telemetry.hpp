// The MAVLink telemetry line (every image, beside the CAN link): USART2 on PA2 (TX) / PA3 (RX),
// AF7, 8N1 at board::kTelemetryBaud (57600, a telemetry radio's default; 115200 compiled in with
// FSMC_TELEMETRY_BAUD), from PCLK1 (the F405's 42 MHz, the F205's 30 MHz). A hal::ByteLink for the
// ground-station endpoint (node::GcsEndpoint, composed in main.cpp): receive by interrupt into a
// small ring, transmit from a ring the TXE interrupt drains, so nothing the endpoint sends waits
// for the line (at 57600 a 280-byte packet is 49 ms on the wire, 49 control periods). In QEMU the
// line is the machine's second -serial (fsmc-pil --mavlink udp:HOST:PORT; else -serial null).
// Included by main.cpp's one translation unit only.
#pragma once

#include "board_config.hpp"
#include "board_support.hpp"
#include FSMC_BOARD_TRAITS  // boards/<FSMC_BOARD>.hpp: the drivers (hal::drivers)

#include "fsmc/hal/byte_link.hpp"
#include "fsmc/node/gcs_endpoint.hpp"

#include <cstddef>
#include <cstdint>
#include <optional>

namespace fsmc::board::telemetry {
namespace {  // NOLINT(cert-dcl59-cpp,google-build-namespaces): one translation unit (main.cpp)

namespace st = fsmc::hal::drivers;

/// The largest MAVLink 2 packet: 10 header bytes, 255 of payload, 2 of checksum, 13 of signature.
inline constexpr std::size_t kMaxPacketBytes = 280;
static_assert(board::kTelemetryTxRingBytes >= kMaxPacketBytes, "the transmit ring must hold the largest packet");

using Port = st::BasicUsart<board::kTelemetryRxRingBytes, board::kTelemetryTxRingBytes>;
using Link = st::UsartByteLink<board::kTelemetryRxRingBytes, board::kTelemetryTxRingBytes>;

/// The endpoint's settings on the board: node::GcsConfig's (system 1, component 1, PX4's telemetry-radio
/// rates: docs/mavlink.md) within the line's bytes per second (8N1: a byte is 10 bits).
inline constexpr node::GcsConfig kGcsConfig = [] {
    node::GcsConfig c;
    c.linkBytesPerS = board::kTelemetryBaud / 10u;
    return c;
}();

/// USART2, for its interrupt handler (set in TelemetryLine::start, before the NVIC line is on).
Port* gTelemetryPort = nullptr;

/// The line: USART2, its rings, and the ByteLink over them.
class TelemetryLine {
public:
    /// Clock gates, pins, USART2 at kTelemetryBaud from PCLK1 with its receive interrupt (the NVIC
    /// line: enableInterrupts()). False: the baud rate is not reachable from PCLK1 (no such clock
    /// here; the line then stays off, and what the endpoint queues fills the ring and is counted
    /// as dropped).
    bool start(const st::ClockResult& clocks) noexcept {
        port_.emplace(st::usart2(), clocks.pclk1Hz, board::kTelemetryBaud);
        link_.emplace(*port_);
        up_ = st::startUsart2OnPa2Pa3(st::rcc(), st::gpioA(), *port_);
        if (up_) gTelemetryPort = &*port_;
        return up_;
    }
    [[nodiscard]] hal::ByteLink& link() noexcept { return *link_; }
    [[nodiscard]] const Port& port() const noexcept { return *port_; }
    /// USART2's NVIC line (38), at the SLCAN line's priority (the lowest: taken only where the
    /// superloop unmasks, never inside the measured tick).
    void enableInterrupts() noexcept {
        if (up_) st::enableIrq(st::nvic(), st::irqn::kUsart2, 15u);
    }
    /// Nothing to do for the line: no byte waiting, and nothing to send that the TXE interrupt
    /// will not send by itself (checked with interrupts masked, before WFI).
    [[nodiscard]] bool idle() const noexcept {
        return port_->rxPending() == 0 && (port_->txPending() == 0 || port_->txInterruptArmed() || !up_);
    }
    /// From the superloop with interrupts masked: the transmit ring into DR while TXE is set (the
    /// whole ring in QEMU, whose USART raises no TXE interrupt; on the board mostly nothing, the
    /// interrupt being ahead).
    void service() noexcept {
        if (up_) (void)port_->pumpTx();
    }

private:
    std::optional<Port> port_;
    std::optional<Link> link_;
    bool up_ = false;
};

#if FSMC_SEMIHOSTING
/// What the line adds to FSMC-STATS (about 200 characters).
constexpr std::size_t kStatsLineBytes = 256;

/// FSMC-STATS' telemetry pairs: the line's bytes (sent into USART2's DR, the packets it refused
/// whole for want of room, received, lost, with a framing error) and the endpoint's frames.
template <class Gcs>
char* appendStats(char* p, const TelemetryLine& line, const Gcs& gcs) noexcept {
    const st::UsartCounters u = line.port().counters();
    const auto& c = gcs.counters();
    const auto pair = [&](const char* key, std::uint64_t v) noexcept {
        p = appendText(p, key);
        p = appendUint(p, v);
    };
    pair(" mavlink_baud=", board::kTelemetryBaud);
    pair(" mavlink_tx_bytes=", u.txBytes);
    pair(" mavlink_tx_packets=", u.txPackets);
    pair(" mavlink_tx_dropped=", u.txDropped);
    pair(" mavlink_rx_bytes=", u.rxBytes);
    pair(" mavlink_rx_lost=", std::uint64_t{u.rxOverruns} + u.rxRingOverflows);
    pair(" mavlink_rx_errors=", std::uint64_t{u.framingErrors} + u.parityErrors);
    pair(" mavlink_frames_in=", c.framesIn);
    pair(" mavlink_bad_crc=", c.badCrc);
    pair(" mavlink_param_writes=", c.paramWrites);
    pair(" mavlink_deferred=", c.deferred);
    return p;
}
#endif

}  // namespace
}  // namespace fsmc::board::telemetry

/// USART2 (RXNE, and TXE while a packet is queued): the received bytes into the ring, the queued
/// ones into DR; the superloop reads and fills the rings.
extern "C" void USART2_IRQHandler() noexcept {
    if (fsmc::board::telemetry::gTelemetryPort != nullptr) (void)fsmc::board::telemetry::gTelemetryPort->onInterrupt();
}
