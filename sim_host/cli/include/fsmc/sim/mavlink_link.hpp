// A ground station on the host's command line: --mavlink udp:HOST:PORT (fsmc-sil, fsmc-fc), the
// system ID and local port options, the UDP link they open (hal/linux's UdpLink), and fsmc-sil's
// pacing at real time (--speed X) while a ground station watches.
#pragma once

#include "fsmc/hal/linux/rt_pacer.hpp"
#include "fsmc/hal/linux/udp_link.hpp"

#include <CLI/CLI.hpp>

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

namespace fsmc::sim {

/// A ground station's address as given: "udp:HOST:PORT".
struct UdpAddress {
    std::string host;        ///< an IPv4 dotted quad or a host name
    std::uint16_t port = 0;  ///< 1..65535
};

/// "udp:HOST:PORT" -> {HOST, PORT}. Throws std::invalid_argument with one sentence: another scheme
/// ("tcp:", "serial:": only UDP), no host, a host that is neither a name nor a dotted quad (an
/// IPv6 address: IPv4 only), no port, a port that is not a number, 0 or above 65535.
[[nodiscard]] UdpAddress parseMavlinkAddress(std::string_view text);

/// What the MAVLink options set.
struct MavlinkOptions {
    std::string address;          ///< --mavlink udp:HOST:PORT; empty: no ground station
    unsigned systemId = 1;        ///< --mavlink-sysid: the vehicle's MAVLink system ID (1..255)
    unsigned localPort = 0;       ///< --mavlink-local-port: send from / listen on this port (0: ephemeral)
    [[nodiscard]] bool on() const noexcept { return !address.empty(); }
};

/// --mavlink udp:HOST:PORT, --mavlink-sysid N, --mavlink-local-port P (these two need --mavlink):
/// a bad address or value is one error line and exit 2, as every bad option.
/// CLI11's check of a --mavlink value: parseMavlinkAddress's sentence when it refuses it (fsmc-sil,
/// fsmc-fc and fsmc-pil: one syntax, one set of error lines).
[[nodiscard]] CLI::Validator mavlinkAddressValidator();

void addMavlinkOptions(CLI::App& app, MavlinkOptions& o);

/// The UDP link `o` names (its address resolved: a name that does not resolve, a local port in use
/// is a std::runtime_error with the link's one sentence, prefixed "--mavlink ADDRESS: ").
[[nodiscard]] std::unique_ptr<hal::linux_can::UdpLink> openMavlinkLink(const MavlinkOptions& o);

/// One line for a program's output: "mavlink: udp 127.0.0.1:14550 from local port 40123, system 1".
[[nodiscard]] std::string mavlinkLinkLine(const MavlinkOptions& o, const hal::linux_can::UdpLink& link);

/// Paces a stepped run at `speed` times real time: call with each step's index k (RunTaps::pace);
/// step k starts no earlier than k * dt / speed after step 0 (hal/linux's RtPacer, absolute
/// deadlines). It sleeps at most about once a millisecond: at a short period (a high speed) it
/// waits every few steps, for their sum. A run that falls behind (a slow host, or a speed the host
/// cannot keep) goes on without a burst to catch up; the late wake-ups are counted.
class RealTimePacer {
public:
    RealTimePacer(double dtS, double speed);
    void operator()(std::int64_t k);
    /// Wake-ups a whole wait period or more late (the run was behind real time there).
    [[nodiscard]] std::uint64_t lateWakeups() const { return pacer_.stats().deadlineMisses; }
    [[nodiscard]] std::uint64_t wakeups() const { return pacer_.stats().periods; }
    [[nodiscard]] double speed() const noexcept { return speed_; }
    /// The wall time between two waits [s] (a wake-up this late or later is a late one).
    [[nodiscard]] double waitPeriodS() const noexcept { return static_cast<double>(pacer_.periodNs()) * 1e-9; }

private:
    double speed_;
    std::int64_t every_;
    hal::linux_can::RtPacer pacer_;
};

}  // namespace fsmc::sim
