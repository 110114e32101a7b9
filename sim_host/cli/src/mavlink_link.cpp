#include "fsmc/sim/mavlink_link.hpp"

#include "fsmc/sim/cli_common.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <stdexcept>

namespace fsmc::sim {

namespace {

constexpr std::string_view kExample = "e.g. udp:127.0.0.1:14550";

std::invalid_argument bad(std::string_view text, const std::string& why) {
    return std::invalid_argument("'" + std::string(text) + "' is not udp:HOST:PORT: " + why + " (" +
                                 std::string(kExample) + ")");
}

bool isDigits(std::string_view s) {
    return !s.empty() && std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; });
}

/// A dotted quad: four decimal numbers 0..255.
bool isDottedQuad(std::string_view s) {
    int parts = 0;
    while (true) {
        const auto dot = s.find('.');
        const std::string_view part = s.substr(0, dot);
        if (!isDigits(part) || part.size() > 3 || std::stoi(std::string(part)) > 255) return false;
        ++parts;
        if (dot == std::string_view::npos) break;
        s.remove_prefix(dot + 1);
    }
    return parts == 4;
}

/// A host name (RFC 1123 labels: letters, digits, '-', not at a label's ends).
bool isHostName(std::string_view s) {
    if (s.empty() || s.size() > 253) return false;
    while (true) {
        const auto dot = s.find('.');
        const std::string_view label = s.substr(0, dot);
        if (label.empty() || label.size() > 63 || label.front() == '-' || label.back() == '-') return false;
        for (const char c : label) {
            if (std::isalnum(static_cast<unsigned char>(c)) == 0 && c != '-') return false;
        }
        if (dot == std::string_view::npos) break;
        s.remove_prefix(dot + 1);
    }
    return true;
}

}  // namespace

UdpAddress parseMavlinkAddress(std::string_view text) {
    constexpr std::string_view kScheme = "udp:";
    const auto colon = text.find(':');
    if (colon == std::string_view::npos) throw bad(text, "no scheme");
    if (text.substr(0, colon + 1) != kScheme) {
        throw bad(text, "scheme '" + std::string(text.substr(0, colon)) + "' is not udp (the host's ground station link is UDP)");
    }
    const std::string_view rest = text.substr(kScheme.size());
    if (rest.empty()) throw bad(text, "no host and no port");
    if (rest.front() == '[' || std::count(rest.begin(), rest.end(), ':') > 1) {
        throw bad(text, "an IPv6 address; the link is IPv4 only");
    }
    const auto sep = rest.rfind(':');
    if (sep == std::string_view::npos) throw bad(text, "no port");
    const std::string_view host = rest.substr(0, sep);
    const std::string_view port = rest.substr(sep + 1);
    if (host.empty()) throw bad(text, "no host");
    const bool numeric = host.find_first_not_of("0123456789.") == std::string_view::npos;
    if (numeric ? !isDottedQuad(host) : !isHostName(host)) {
        throw bad(text, "host '" + std::string(host) + "' is neither an IPv4 address (four numbers 0..255) nor a host name");
    }
    if (port.empty()) throw bad(text, "no port");
    if (!isDigits(port)) throw bad(text, "port '" + std::string(port) + "' is not a number");
    const unsigned long long p = port.size() > 6 ? 999999 : std::stoull(std::string(port));
    if (p == 0 || p > 65535) throw bad(text, "port " + std::string(port) + " is outside 1..65535");
    return {std::string(host), static_cast<std::uint16_t>(p)};
}

CLI::Validator mavlinkAddressValidator() {
    return CLI::Validator(
        [](std::string& s) -> std::string {
            try {
                (void)parseMavlinkAddress(s);
                return {};
            } catch (const std::invalid_argument& e) {
                return e.what();
            }
        },
        "");  // no name: --help shows the option's type name alone
}

void addMavlinkOptions(CLI::App& app, MavlinkOptions& o) {
    auto* addr = app.add_option("--mavlink", o.address,
                                "A MAVLink 2 ground station at udp:HOST:PORT (QGroundControl listens on "
                                "udp:127.0.0.1:14550): telemetry, commands and parameters (docs/mavlink.md)")
                     ->check(mavlinkAddressValidator())
                     ->type_name("udp:HOST:PORT");
    app.add_option("--mavlink-sysid", o.systemId, "The vehicle's MAVLink system ID (1..255, default 1)")
        ->check(integerIn(1, 255))
        ->needs(addr);
    app.add_option("--mavlink-local-port", o.localPort,
                   "Send from and listen on this UDP port (1..65535; default: one the system picks), for a ground "
                   "station that sends to a fixed port")
        ->check(integerIn(1, 65535))
        ->needs(addr);
}

std::unique_ptr<hal::linux_can::UdpLink> openMavlinkLink(const MavlinkOptions& o) {
    const UdpAddress a = parseMavlinkAddress(o.address);
    hal::linux_can::UdpLinkOptions lo;
    lo.host = a.host;
    lo.port = a.port;
    lo.localPort = static_cast<std::uint16_t>(o.localPort);
    std::string err;
    auto link = hal::linux_can::UdpLink::open(lo, err);
    if (!link) throw std::runtime_error("--mavlink " + o.address + ": " + err);
    return link;
}

std::string mavlinkLinkLine(const MavlinkOptions& o, const hal::linux_can::UdpLink& link) {
    return "mavlink: udp " + link.peer() + " from local port " + std::to_string(link.localPort()) + ", system " +
           std::to_string(o.systemId);
}

namespace {
/// Steps per wait: at least one, and about a millisecond of wall time.
std::int64_t stepsPerWait(double periodS) {
    return std::max<std::int64_t>(1, static_cast<std::int64_t>(std::ceil(1e-3 / periodS - 1e-9)));
}
}  // namespace

RealTimePacer::RealTimePacer(double dtS, double speed)
    : speed_(speed),
      every_(stepsPerWait(dtS / speed)),
      pacer_(static_cast<std::uint64_t>(std::llround(dtS / speed * static_cast<double>(stepsPerWait(dtS / speed)) * 1e9))) {
    if (!(dtS > 0.0) || !(speed > 0.0)) throw std::invalid_argument("pacing needs dt > 0 and a speed > 0");
}

void RealTimePacer::operator()(std::int64_t k) {
    if (k <= 0) {
        pacer_.start();
        return;
    }
    if (k % every_ == 0) (void)pacer_.waitNext();
}

}  // namespace fsmc::sim
