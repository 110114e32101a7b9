// The in-process runner with a ground station (RunTaps::gcs): the FC node's MAVLink endpoint on a
// UDP link (hal/linux's UdpLink, as fsmc-sil --mavlink opens it). A ground station that is not
// there changes nothing in the flight, in either protocol; one that listens gets each packet as
// one datagram, at the rates of the simulated clock; transport hal (no node) is refused; the pacing
// tap is called once per step.
#include "fsmc/hal/linux/udp_link.hpp"
#include "fsmc/sim/sil_runner.hpp"

#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <array>
#include <cstdint>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace {

using namespace fsmc::sim;
using fsmc::hal::linux_can::UdpLink;
using fsmc::hal::linux_can::UdpLinkOptions;

/// A UDP socket on 127.0.0.1 (an ephemeral port): a listening ground station, or, closed at once,
/// a port nobody listens on.
struct Socket {
    int fd = -1;
    std::uint16_t port = 0;
    Socket() {
        fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
        sockaddr_in a{};
        a.sin_family = AF_INET;
        a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
        EXPECT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
        int big = 4 << 20;
        (void)::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &big, sizeof big);
        socklen_t len = sizeof a;
        EXPECT_EQ(::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len), 0);
        port = ntohs(a.sin_port);
    }
    ~Socket() { close(); }
    void close() {
        if (fd >= 0) ::close(fd);
        fd = -1;
    }
    Socket(const Socket&) = delete;
    Socket& operator=(const Socket&) = delete;
};

std::unique_ptr<UdpLink> linkTo(std::uint16_t port) {
    UdpLinkOptions o;
    o.host = "127.0.0.1";
    o.port = port;
    std::string error;
    auto link = UdpLink::open(o, error);
    EXPECT_NE(link, nullptr) << error;
    return link;
}

SilConfig fsmcCan(double duration) {
    SilConfig c = defaultConfig();
    c.transport = Transport::Can;
    c.duration = duration;
    return c;
}

SilConfig dronecanCan(double duration) {
    SilConfig c = defaultConfig();
    c.transport = Transport::Can;
    c.protocol = Protocol::Dronecan;
    c.fc.controller.dt = 0.002;
    c.substeps = 2;
    c.duration = duration;
    return c;
}

void expectSameFlight(const SilResult& a, const SilResult& b) {
    ASSERT_EQ(a.rows.size(), b.rows.size());
    for (std::size_t i = 0; i < a.rows.size(); ++i) {
        const TrajectoryRow& x = a.rows[i];
        const TrajectoryRow& y = b.rows[i];
        ASSERT_EQ(x.t, y.t);
        ASSERT_EQ(x.euler, y.euler) << "row " << i;
        ASSERT_EQ(x.rates, y.rates) << "row " << i;
        ASSERT_EQ(x.applied, y.applied) << "row " << i;  // every command, bit for bit
        ASSERT_EQ(x.ref, y.ref) << "row " << i;
    }
    EXPECT_EQ(a.loopStatus.ticks, b.loopStatus.ticks);
    EXPECT_EQ(a.framesOnWire, b.framesOnWire);
}

TEST(SilMavlink, AGroundStationNobodyListensForChangesNothingInTheFsmcProtocol) {
    const SilConfig cfg = fsmcCan(2.0);
    const SilResult plain = runSil(cfg);
    std::uint16_t port = 0;
    {
        Socket s;
        port = s.port;
    }  // closed: nobody listens there
    auto link = linkTo(port);
    ASSERT_NE(link, nullptr);
    RunTaps taps;
    taps.gcs = link.get();
    const SilResult heard = runSil(cfg, true, taps);
    expectSameFlight(plain, heard);
    ASSERT_TRUE(heard.gcs.has_value());
    EXPECT_FALSE(plain.gcs.has_value());
    EXPECT_GT(heard.gcs->link.txBytes, 1000u);          // the telemetry went out
    EXPECT_GT(heard.gcs->link.errors, 0u);              // and was refused: counted
    EXPECT_EQ(heard.gcs->link.errors, link->refusals());
    EXPECT_NEAR(heard.gcs->flightS, 2.0, 1e-9);
}

TEST(SilMavlink, AGroundStationNobodyListensForChangesNothingInDronecan) {
    const SilConfig cfg = dronecanCan(1.0);
    const SilResult plain = runSil(cfg);
    std::uint16_t port = 0;
    {
        Socket s;
        port = s.port;
    }
    auto link = linkTo(port);
    ASSERT_NE(link, nullptr);
    RunTaps taps;
    taps.gcs = link.get();
    const SilResult heard = runSil(cfg, true, taps);
    expectSameFlight(plain, heard);
    ASSERT_TRUE(heard.gcs.has_value());
    EXPECT_GT(heard.gcs->link.txBytes, 0u);
}

TEST(SilMavlink, AListeningGroundStationGetsOnePacketPerDatagramAtTheSimulatedRates) {
    Socket gcs;
    auto link = linkTo(gcs.port);
    ASSERT_NE(link, nullptr);
    RunTaps taps;
    taps.gcs = link.get();
    taps.gcsConfig.systemId = 7;
    const SilResult r = runSil(fsmcCan(3.0), false, taps);
    // Every datagram one v2 packet from system 7, component 1; count them by message ID.
    std::map<std::uint32_t, int> count;
    std::uint64_t bytes = 0;
    std::array<std::uint8_t, 2048> buf{};
    for (;;) {
        const ssize_t n = ::recv(gcs.fd, buf.data(), buf.size(), MSG_DONTWAIT);
        if (n <= 0) break;
        bytes += static_cast<std::uint64_t>(n);
        ASSERT_GE(n, 12);
        EXPECT_EQ(buf[0], 0xFD);
        EXPECT_EQ(static_cast<std::size_t>(n), 12u + buf[1]);  // header 10 + payload + CRC 2: one packet
        EXPECT_EQ(buf[5], 7);
        EXPECT_EQ(buf[6], 1);
        ++count[static_cast<std::uint32_t>(buf[7] | (buf[8] << 8) | (buf[9] << 16))];
    }
    ASSERT_TRUE(r.gcs.has_value());
    EXPECT_EQ(bytes, r.gcs->link.txBytes);
    EXPECT_EQ(r.gcs->link.errors, 0u);
    // 3 s of simulated time (the run itself takes far less): HEARTBEAT (0) and SYS_STATUS (1) at
    // 1 Hz, ATTITUDE (30) at 15 Hz, ATTITUDE_QUATERNION (31) at 10 Hz, ATTITUDE_TARGET (83) at 2 Hz.
    EXPECT_EQ(count[0], 3);
    EXPECT_EQ(count[1], 3);
    EXPECT_NEAR(count[30], 45, 1);
    EXPECT_NEAR(count[31], 30, 1);
    EXPECT_NEAR(count[83], 6, 1);
    EXPECT_EQ(count.count(36), 0u);  // no SERVO_OUTPUT_RAW with actuators moments
}

TEST(SilMavlink, TransportHalHasNoNodeAndIsRefused) {
    Socket gcs;
    auto link = linkTo(gcs.port);
    ASSERT_NE(link, nullptr);
    SilConfig cfg = defaultConfig();
    cfg.transport = Transport::Hal;
    cfg.duration = 0.1;
    RunTaps taps;
    taps.gcs = link.get();
    try {
        (void)runSil(cfg, true, taps);
        FAIL() << "transport hal with a ground station ran";
    } catch (const std::invalid_argument& e) {
        EXPECT_NE(std::string(e.what()).find("needs transport \"can\""), std::string::npos) << e.what();
    }
    EXPECT_EQ(link->counters().txBytes, 0u);
}

TEST(SilMavlink, ThePaceTapIsCalledOnceForEveryStepInOrder) {
    for (const SilConfig& cfg : {fsmcCan(0.05), [] {
             SilConfig c = defaultConfig();  // transport hal: paced too
             c.duration = 0.05;
             return c;
         }()}) {
        std::vector<std::int64_t> seen;
        RunTaps taps;
        taps.pace = [&](std::int64_t k) { seen.push_back(k); };
        const SilResult r = runSil(cfg, true, taps);
        ASSERT_EQ(seen.size(), r.rows.size());
        for (std::size_t i = 0; i < seen.size(); ++i) ASSERT_EQ(seen[i], static_cast<std::int64_t>(i));
    }
}

}  // namespace
