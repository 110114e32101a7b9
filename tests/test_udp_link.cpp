// hal/linux's UdpLink: a ground station's link as one UDP socket, tried against a second socket on
// 127.0.0.1 that plays the ground station (it listens on a port and answers where the packets
// came from, as QGroundControl does on 14550).
#include "fsmc/hal/linux/udp_link.hpp"

#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <array>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

namespace {

using fsmc::hal::linux_can::UdpLink;
using fsmc::hal::linux_can::UdpLinkOptions;

/// The ground station's end: a UDP socket bound to 127.0.0.1 on an ephemeral port.
class Station {
public:
    Station() {
        fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
        sockaddr_in a{};
        a.sin_family = AF_INET;
        a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
        a.sin_port = 0;
        EXPECT_EQ(::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
        socklen_t len = sizeof a;
        EXPECT_EQ(::getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len), 0);
        port_ = ntohs(a.sin_port);
    }
    ~Station() { ::close(fd_); }
    Station(const Station&) = delete;
    Station& operator=(const Station&) = delete;
    [[nodiscard]] std::uint16_t port() const { return port_; }
    /// One datagram (waits up to 1 s); records where it came from. Empty on timeout.
    std::vector<std::uint8_t> receive() {
        pollfd p{fd_, POLLIN, 0};
        if (::poll(&p, 1, 1000) <= 0) return {};
        std::vector<std::uint8_t> buf(70000);
        socklen_t len = sizeof from_;
        const ssize_t n = ::recvfrom(fd_, buf.data(), buf.size(), 0, reinterpret_cast<sockaddr*>(&from_), &len);
        if (n < 0) return {};
        buf.resize(static_cast<std::size_t>(n));
        return buf;
    }
    [[nodiscard]] std::uint16_t lastSourcePort() const { return ntohs(from_.sin_port); }
    /// Answer the address the last datagram came from.
    void reply(const std::vector<std::uint8_t>& bytes) {
        ASSERT_EQ(::sendto(fd_, bytes.data(), bytes.size(), 0, reinterpret_cast<const sockaddr*>(&from_), sizeof from_),
                  static_cast<ssize_t>(bytes.size()));
    }

private:
    int fd_ = -1;
    std::uint16_t port_ = 0;
    sockaddr_in from_{};
};

/// A port on 127.0.0.1 nobody listens on: bound, read, closed (the kernel does not hand it out
/// again at once: ephemeral ports are taken in turn).
std::uint16_t closedPort() {
    const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    EXPECT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
    socklen_t len = sizeof a;
    EXPECT_EQ(::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len), 0);
    ::close(fd);
    return ntohs(a.sin_port);
}

std::unique_ptr<UdpLink> openTo(const std::string& host, std::uint16_t port, std::string* errorOut = nullptr) {
    UdpLinkOptions o;
    o.host = host;
    o.port = port;
    std::string error;
    auto link = UdpLink::open(o, error);
    if (errorOut != nullptr) *errorOut = error;
    return link;
}

/// Read until `want` bytes came or 1 s passed.
std::vector<std::uint8_t> readAll(UdpLink& link, std::size_t want, std::size_t chunk = 4096) {
    std::vector<std::uint8_t> got;
    std::vector<std::uint8_t> buf(chunk);
    for (int i = 0; i < 100 && got.size() < want; ++i) {
        (void)link.waitReadable(10);
        const std::size_t n = link.read(buf.data(), buf.size());
        got.insert(got.end(), buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(n));
    }
    return got;
}

TEST(UdpLink, EachWriteIsOneDatagramToThePeerFromTheLinksPort) {
    Station gcs;
    auto link = openTo("127.0.0.1", gcs.port());
    ASSERT_NE(link, nullptr);
    EXPECT_NE(link->localPort(), 0);
    EXPECT_EQ(link->peer(), "127.0.0.1:" + std::to_string(gcs.port()));
    const std::array<std::uint8_t, 5> a{0xFD, 1, 2, 3, 4};
    const std::array<std::uint8_t, 3> b{9, 8, 7};
    EXPECT_EQ(link->write(a.data(), a.size()), 5u);
    EXPECT_EQ(link->write(b.data(), b.size()), 3u);
    const auto d1 = gcs.receive();
    const auto d2 = gcs.receive();
    EXPECT_EQ(d1, std::vector<std::uint8_t>(a.begin(), a.end()));  // two datagrams, not one stream
    EXPECT_EQ(d2, std::vector<std::uint8_t>(b.begin(), b.end()));
    EXPECT_EQ(gcs.lastSourcePort(), link->localPort());
    const auto c = link->counters();
    EXPECT_EQ(c.txBytes, 8u);
    EXPECT_EQ(c.txDropped, 0u);
    EXPECT_EQ(c.errors, 0u);
    EXPECT_EQ(link->datagramsSent(), 2u);
}

TEST(UdpLink, ReadsWhatThePeerAnswersAndNothingWhenItIsQuiet) {
    Station gcs;
    auto link = openTo("127.0.0.1", gcs.port());
    ASSERT_NE(link, nullptr);
    std::array<std::uint8_t, 16> buf{};
    EXPECT_EQ(link->read(buf.data(), buf.size()), 0u);  // non-blocking: nothing waiting
    const std::uint8_t hello = 0x55;
    ASSERT_EQ(link->write(&hello, 1), 1u);
    ASSERT_EQ(gcs.receive().size(), 1u);
    gcs.reply({1, 2, 3});
    gcs.reply({4, 5});
    const auto got = readAll(*link, 5);
    EXPECT_EQ(got, (std::vector<std::uint8_t>{1, 2, 3, 4, 5}));  // both datagrams, in order
    EXPECT_EQ(link->counters().rxBytes, 5u);
    EXPECT_EQ(link->datagramsReceived(), 2u);
    EXPECT_EQ(link->read(buf.data(), buf.size()), 0u);
}

TEST(UdpLink, ADatagramLargerThanTheReadIsHandedOutWholeOverSeveralReads) {
    Station gcs;
    auto link = openTo("127.0.0.1", gcs.port());
    ASSERT_NE(link, nullptr);
    const std::uint8_t hello = 0x55;
    ASSERT_EQ(link->write(&hello, 1), 1u);
    ASSERT_EQ(gcs.receive().size(), 1u);
    std::vector<std::uint8_t> big(1000);
    for (std::size_t i = 0; i < big.size(); ++i) big[i] = static_cast<std::uint8_t>(i * 7);
    gcs.reply(big);
    const auto got = readAll(*link, big.size(), 280);  // a MAVLink frame's worth at a time
    EXPECT_EQ(got, big);
    EXPECT_EQ(link->counters().rxDropped, 0u);
}

TEST(UdpLink, DatagramsFromAnotherSenderAreNotTaken) {
    Station gcs;
    Station stranger;
    auto link = openTo("127.0.0.1", gcs.port());
    ASSERT_NE(link, nullptr);
    // The stranger learns the link's port from a datagram the link did not send it.
    const std::uint8_t probe = 1;
    ASSERT_EQ(link->write(&probe, 1), 1u);
    ASSERT_EQ(gcs.receive().size(), 1u);
    // Send from the stranger to the link's port.
    const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sockaddr_in to{};
    to.sin_family = AF_INET;
    to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    to.sin_port = htons(link->localPort());
    const std::uint8_t junk[3] = {7, 7, 7};
    ASSERT_EQ(::sendto(fd, junk, 3, 0, reinterpret_cast<const sockaddr*>(&to), sizeof to), 3);
    ::close(fd);
    gcs.reply({42});
    EXPECT_EQ(readAll(*link, 1), std::vector<std::uint8_t>{42});
    std::array<std::uint8_t, 8> buf{};
    (void)link->waitReadable(50);
    EXPECT_EQ(link->read(buf.data(), buf.size()), 0u);
}

TEST(UdpLink, APeerNobodyListensOnIsCountedAndNeverStopsTheSender) {
    auto link = openTo("127.0.0.1", closedPort());
    ASSERT_NE(link, nullptr);
    const std::array<std::uint8_t, 40> packet{};
    std::size_t accepted = 0;
    for (int i = 0; i < 50; ++i) {
        accepted += link->write(packet.data(), packet.size());
        std::array<std::uint8_t, 64> buf{};
        EXPECT_EQ(link->read(buf.data(), buf.size()), 0u);
        ::usleep(200);  // the ICMP "port unreachable" comes back
    }
    const auto c = link->counters();
    // Every write was tried; the kernel reported the peer's refusals, each one counted.
    EXPECT_GT(link->refusals(), 10u);
    EXPECT_EQ(c.errors, link->refusals());
    EXPECT_EQ(c.txBytes + c.txDropped, 50u * packet.size());
    EXPECT_EQ(c.txBytes, accepted);
    EXPECT_EQ(link->lastErrno(), ECONNREFUSED);
}

TEST(UdpLink, AGroundStationThatStartsLaterIsReached) {
    const std::uint16_t port = closedPort();
    auto link = openTo("127.0.0.1", port);
    ASSERT_NE(link, nullptr);
    const std::array<std::uint8_t, 10> packet{1, 2, 3, 4, 5, 6, 7, 8, 9, 10};
    for (int i = 0; i < 5; ++i) {
        (void)link->write(packet.data(), packet.size());
        ::usleep(200);
    }
    // Now it listens on the port the link sends to.
    const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = htons(port);
    ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
    EXPECT_EQ(link->write(packet.data(), packet.size()), packet.size());
    pollfd p{fd, POLLIN, 0};
    ASSERT_EQ(::poll(&p, 1, 1000), 1);
    std::array<std::uint8_t, 64> buf{};
    EXPECT_EQ(::recv(fd, buf.data(), buf.size(), 0), 10);
    ::close(fd);
}

TEST(UdpLink, ANameResolvesAndALocalPortCanBeAsked) {
    Station gcs;
    const std::uint16_t local = closedPort();
    UdpLinkOptions o;
    o.host = "localhost";
    o.port = gcs.port();
    o.localPort = local;
    std::string error;
    auto link = UdpLink::open(o, error);
    ASSERT_NE(link, nullptr) << error;
    EXPECT_EQ(link->localPort(), local);
    const std::uint8_t b = 3;
    ASSERT_EQ(link->write(&b, 1), 1u);
    ASSERT_EQ(gcs.receive().size(), 1u);
    EXPECT_EQ(gcs.lastSourcePort(), local);
    // The same local port twice: the second cannot have it.
    auto second = UdpLink::open(o, error);
    EXPECT_EQ(second, nullptr);
    EXPECT_NE(error.find("cannot bind local UDP port " + std::to_string(local)), std::string::npos) << error;
}

TEST(UdpLink, OpenRefusesWithOneSentence) {
    std::string error;
    EXPECT_EQ(openTo("127.0.0.1", 0, &error), nullptr);
    EXPECT_NE(error.find("port 0"), std::string::npos) << error;
    EXPECT_EQ(openTo("", 14550, &error), nullptr);
    EXPECT_EQ(error, "no UDP host given");
    EXPECT_EQ(openTo("no-such-host.invalid", 14550, &error), nullptr);  // RFC 2606: never resolves
    EXPECT_NE(error.find("cannot resolve UDP host 'no-such-host.invalid'"), std::string::npos) << error;
    EXPECT_EQ(openTo("256.1.1.1", 14550, &error), nullptr);
    EXPECT_NE(error.find("cannot resolve UDP host '256.1.1.1'"), std::string::npos) << error;
    EXPECT_EQ(error.find('\n'), std::string::npos);
}

}  // namespace
