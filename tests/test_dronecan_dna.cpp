// Dynamic node ID allocation (firmware/include/fsmc/dronecan/dna_client.hpp, dna_server.hpp) and
// the anonymous transfers it needs (tx.hpp, NodeIo::publishAnonymous, NodeIo::setNodeId): frames
// byte for byte, times in µs, counts. The exchange of the specification's example log ("Dynamic
// node ID allocation", "Example": unique ID 44 C0 8B 63 5E 05 F4 BC 10 96 DF 11 A8 BA 54 47, no
// preference, node ID 125 granted) is replayed from both ends.
#include "fsmc/dronecan/dna_client.hpp"
#include "fsmc/dronecan/node_io.hpp"
#include "fsmc/dronecan/transport.hpp"
#include "fsmc/dronecan/types.hpp"
#include "fsmc/hal/host/virtual_can_bus.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>
#include <vector>

namespace {

using namespace fsmc;
using namespace fsmc::dronecan;
using hal::CanFrame;

// ---- helpers -----------------------------------------------------------------------------------

std::vector<std::uint8_t> hex(std::string_view s) {
    std::vector<std::uint8_t> out;
    auto nib = [](char c) -> std::uint8_t {
        if (c >= '0' && c <= '9') return static_cast<std::uint8_t>(c - '0');
        if (c >= 'A' && c <= 'F') return static_cast<std::uint8_t>(c - 'A' + 10);
        if (c >= 'a' && c <= 'f') return static_cast<std::uint8_t>(c - 'a' + 10);
        ADD_FAILURE() << "bad hex digit " << c;
        return 0;
    };
    for (std::size_t i = 0; i + 1 < s.size(); i += 2) {
        out.push_back(static_cast<std::uint8_t>((nib(s[i]) << 4) | nib(s[i + 1])));
    }
    return out;
}

/// A frame in cansend syntax: 8 hex digits of extended ID, '#', data.
CanFrame cansend(std::string_view line) {
    const auto hash = line.find('#');
    CanFrame f{};
    f.extended = true;
    f.id = static_cast<std::uint32_t>(std::stoul(std::string(line.substr(0, hash)), nullptr, 16));
    const auto d = hex(line.substr(hash + 1));
    f.dlc = static_cast<std::uint8_t>(d.size());
    for (std::size_t i = 0; i < d.size(); ++i) f.data[i] = d[i];
    return f;
}

std::string dataHex(const CanFrame& f) {
    std::string s;
    char buf[4];
    for (std::size_t i = 0; i < f.dlc && i < 8; ++i) {
        std::snprintf(buf, sizeof buf, "%02X", f.data[i]);
        s += buf;
    }
    return s;
}

std::string show(const CanFrame& f) {
    char buf[16];
    std::snprintf(buf, sizeof buf, "%08X#", f.id);
    return buf + dataHex(f);
}

std::vector<CanFrame> drain(hal::host::VirtualCanPort& p) {
    std::vector<CanFrame> out;
    CanFrame f{};
    while (p.receive(f) == hal::IoResult::Done) out.push_back(f);
    return out;
}

/// The identifier of an anonymous frame without its discriminator (bits 23..10).
constexpr std::uint32_t kDiscriminatorBits = 0x3FFFu << 10;
std::uint32_t withoutDiscriminator(const CanFrame& f) { return f.id & ~kDiscriminatorBits; }
std::uint16_t discriminatorOf(const CanFrame& f) { return static_cast<std::uint16_t>((f.id >> 10) & 0x3FFFu); }

/// The specification's example: the allocatee's unique ID, and the allocator's (node 1) frames.
constexpr UniqueId kSpecUid{0x44, 0xC0, 0x8B, 0x63, 0x5E, 0x05, 0xF4, 0xBC,
                            0x10, 0x96, 0xDF, 0x11, 0xA8, 0xBA, 0x54, 0x47};
const std::vector<std::string_view> kSpecAnswer1{"1E000101#0044C08B635E05C0"};
const std::vector<std::string_view> kSpecAnswer2{"1E000101#05B00044C08B6381", "1E000101#5E05F4BC1096DF21",
                                                 "1E000101#1141"};
const std::vector<std::string_view> kSpecAnswer3{"1E000101#29BAFA44C08B6382", "1E000101#5E05F4BC1096DF22",
                                                 "1E000101#11A8BA544742"};
// The allocatee's requests, without their identifiers' discriminators (random).
constexpr std::string_view kSpecRequest1 = "0144C08B635E05C0";
constexpr std::string_view kSpecRequest2 = "00F4BC1096DF11C1";
constexpr std::string_view kSpecRequest3 = "00A8BA5447C2";
constexpr std::uint32_t kAnonymousAllocationId = 0x1E000100u;  // priority 30, type ID 1, source 0

constexpr std::array<KnownType, 1> kClientTypes{{messageType<DynamicNodeIdAllocation>()}};

/// An allocatee on a virtual bus: its NodeIo (node ID 0) on port `node`, the test at port `peer`.
struct ClientRig {
    hal::host::VirtualCanNetwork net{};
    hal::host::VirtualCanPort* node = net.attach();
    hal::host::VirtualCanPort* peer = net.attach();
    NodeIo<4, 400, 16> io{*node, 0, kClientTypes};
    DnaClient client;
    explicit ClientRig(const UniqueId& uid = kSpecUid, std::uint8_t preferred = 0, std::uint32_t seed = 7)
        : client(uid, preferred, seed) {}
    /// One tick: the frames received, then what is due.
    std::vector<CanFrame> tick(std::uint64_t nowUs) {
        io.poll(nowUs, [&](const RxTransfer& t) { client.handle(t, nowUs); });
        client.poll(io, nowUs);
        return drain(*peer);
    }
    void inject(const std::vector<std::string_view>& frames) {
        for (auto l : frames) ASSERT_EQ(peer->send(cansend(l)), hal::IoResult::Done);
    }
};

/// What a fake Io records of publishAnonymous.
struct FakeIo {
    struct Sent {
        DynamicNodeIdAllocation msg;
        std::uint8_t priority;
        std::uint16_t discriminator;
        std::uint64_t nowUs;
    };
    std::vector<Sent> sent;
    bool accept = true;
    template <class Msg>
    bool publishAnonymous(const Msg& m, std::uint8_t priority, std::uint16_t discriminator, std::uint64_t nowUs) noexcept {
        sent.push_back({m, priority, discriminator, nowUs});
        return accept;
    }
};

/// An Allocation transfer as a NodeIo delivers it (the payload encoded here; valid while `p` lives).
RxTransfer allocationTransfer(const DynamicNodeIdAllocation& m, std::uint8_t source, Payload<DynamicNodeIdAllocation>& p,
                              std::uint64_t nowUs) {
    EXPECT_TRUE(encode(m, p).ok());
    RxTransfer t{};
    t.kind = TransferKind::Message;
    t.dataTypeId = DynamicNodeIdAllocation::kDataTypeId;
    t.source = source;
    t.priority = kDnaPriority;
    t.timestampUs = nowUs;
    t.payload = p.view();
    return t;
}

DynamicNodeIdAllocation answer(const UniqueId& uid, std::size_t n, std::uint8_t nodeId = 0) {
    DynamicNodeIdAllocation m{};
    m.node_id = nodeId;
    for (std::size_t i = 0; i < n; ++i) m.unique_id.items[i] = uid[i];
    m.unique_id.size = n;
    return m;
}

// ---- the anonymous transfer (tx.hpp, NodeIo) ---------------------------------------------------

TEST(DronecanAnonymous, FrameCarriesTheDiscriminatorAndTheTypeIdsLowBits) {
    const std::array<std::uint8_t, 3> payload{0x01, 0x02, 0x03};
    TxTransfer t{};
    t.kind = TransferKind::Message;
    t.dataTypeId = 1;
    t.priority = 30;
    t.transferId = 5;
    t.anonymous = true;
    t.discriminator = 0x2ABC;
    t.payload = payload;
    std::vector<CanFrame> out;
    const TxResult r = emitTransfer(t, [&](const CanFrame& f) { out.push_back(f); });
    ASSERT_TRUE(r.ok());
    ASSERT_EQ(out.size(), 1u);
    // 30 << 24 | 0x2ABC << 10 | 1 << 8 | source 0
    EXPECT_EQ(out[0].id, 0x1EAAF100u);
    EXPECT_EQ(show(out[0]), "1EAAF100#010203C5");
    const CanId id = parseId(out[0].id);
    EXPECT_TRUE(id.anonymous());
    EXPECT_EQ(id.discriminator, 0x2ABC);
    EXPECT_EQ(id.dataTypeId, 1);
}

TEST(DronecanAnonymous, RefusesWhatAnAnonymousFrameCannotCarry) {
    const std::array<std::uint8_t, 8> eight{};
    TxTransfer ok{};
    ok.dataTypeId = 1;
    ok.priority = 30;
    ok.anonymous = true;
    ok.payload = std::span<const std::uint8_t>(eight.data(), 7);
    int calls = 0;
    auto count = [&](const CanFrame&) { ++calls; };
    EXPECT_TRUE(emitTransfer(ok, count).ok());
    EXPECT_EQ(calls, 1);
    auto bad = ok;
    bad.payload = eight;
    EXPECT_EQ(emitTransfer(bad, count).error, TxError::NotSingleFrame);
    bad = ok;
    bad.discriminator = 0x4000;
    EXPECT_EQ(emitTransfer(bad, count).error, TxError::BadDiscriminator);
    bad = ok;
    bad.dataTypeId = 341;  // NodeStatus: its ID does not fit in 2 bits
    EXPECT_EQ(emitTransfer(bad, count).error, TxError::BadDataTypeId);
    bad = ok;
    bad.source = 10;
    EXPECT_EQ(emitTransfer(bad, count).error, TxError::BadNodeId);
    bad = ok;
    bad.kind = TransferKind::Request;
    EXPECT_EQ(emitTransfer(bad, count).error, TxError::BadNodeId);
    EXPECT_EQ(calls, 1);
    // A non-anonymous message from source 0 is still refused.
    bad = ok;
    bad.anonymous = false;
    EXPECT_EQ(emitTransfer(bad, count).error, TxError::BadNodeId);
}

TEST(DronecanAnonymous, NodeIoPublishesOneFrameAndRefusesALongerPayload) {
    hal::host::VirtualCanNetwork net;
    auto* a = net.attach();
    auto* b = net.attach();
    NodeIo<4, 400, 16> io{*a, 0, kClientTypes};
    DynamicNodeIdAllocation m = answer(kSpecUid, 6);
    m.first_part_of_unique_id = true;
    EXPECT_TRUE(io.publishAnonymous(m, 30, 0x3BA0, 1000));
    EXPECT_TRUE(io.publishAnonymous(m, 30, 0x3BA0, 2000));
    auto frames = drain(*b);
    ASSERT_EQ(frames.size(), 2u);
    // The specification's first request (its discriminator 0x3BA0 too): transfer IDs 0, 1.
    EXPECT_EQ(show(frames[0]), "1EEE8100#0144C08B635E05C0");
    EXPECT_EQ(show(frames[1]), "1EEE8100#0144C08B635E05C1");
    // 7 bytes of unique ID make an 8-byte payload: refused, nothing sent, counted.
    m.unique_id.size = 7;
    EXPECT_FALSE(io.publishAnonymous(m, 30, 1, 3000));
    EXPECT_FALSE(io.publishAnonymous(answer(kSpecUid, 1), 30, 0x4000, 3000));
    EXPECT_TRUE(drain(*b).empty());
    EXPECT_EQ(io.txCounters().encodeErrors, 2u);
    EXPECT_EQ(io.txCounters().transfers, 2u);
}

TEST(DronecanAnonymous, ARequestReachesAnAllocatorAndANodeWithoutIdTakesItsAnswers) {
    hal::host::VirtualCanNetwork net;
    auto* a = net.attach();
    auto* b = net.attach();
    NodeIo<4, 400, 16> allocatee{*a, 0, kClientTypes};
    NodeIo<4, 400, 16> allocator{*b, 1, kClientTypes};
    DynamicNodeIdAllocation req = answer(kSpecUid, 6);
    req.first_part_of_unique_id = true;
    ASSERT_TRUE(allocatee.publishAnonymous(req, 30, 77, 0));
    std::vector<RxTransfer> got;
    std::vector<std::vector<std::uint8_t>> payloads;
    auto keep = [&](const RxTransfer& t) {
        got.push_back(t);
        payloads.emplace_back(t.payload.begin(), t.payload.end());
    };
    EXPECT_EQ(allocator.poll(10, keep), 1u);
    ASSERT_EQ(got.size(), 1u);
    EXPECT_EQ(got[0].source, 0);
    EXPECT_TRUE(isMessage<DynamicNodeIdAllocation>(got[0]));
    EXPECT_EQ(payloads[0], hex("0144C08B635E05"));
    // The allocator's 12-byte answer is a multi-frame message: the node with ID 0 takes it.
    ASSERT_TRUE(allocator.publish(answer(kSpecUid, 12), 30, 20, std::uint8_t{1}));
    got.clear();
    payloads.clear();
    EXPECT_EQ(allocatee.poll(30, keep), 1u);
    ASSERT_EQ(got.size(), 1u);
    EXPECT_EQ(got[0].source, 1);
    EXPECT_EQ(payloads[0], hex("0044C08B635E05F4BC1096DF11"));
    EXPECT_EQ(allocatee.rxCounters().accepted, 3u);
}

TEST(DronecanAnonymous, SetNodeIdMakesTheReassemblerTakeServicesAddressedToIt) {
    hal::host::VirtualCanNetwork net;
    auto* a = net.attach();
    auto* b = net.attach();
    constexpr std::array<KnownType, 1> types{{requestType<GetNodeInfo>()}};
    NodeIo<4, 400, 16> node{*a, 0, types};
    const CanFrame getNodeInfoTo42 = cansend("1801AAFF#C9");  // GetNodeInfo request, node 127 to node 42, transfer ID 9
    ASSERT_EQ(b->send(getNodeInfoTo42), hal::IoResult::Done);
    int n = 0;
    node.poll(0, [&](const RxTransfer&) { ++n; });
    EXPECT_EQ(n, 0);
    EXPECT_EQ(node.rxCounters().notForUs, 1u);
    node.setNodeId(42);
    EXPECT_EQ(node.nodeId(), 42);
    ASSERT_EQ(b->send(cansend("1801AAFF#CA")), hal::IoResult::Done);
    node.poll(10, [&](const RxTransfer& t) {
        ++n;
        EXPECT_EQ(t.destination, 42);
        EXPECT_EQ(t.transferId, 10);
    });
    EXPECT_EQ(n, 1);
}

// ---- DnaClient --------------------------------------------------------------------------------

TEST(DnaClient, ReplaysTheSpecificationsExampleFrameForFrame) {
    ClientRig r;
    EXPECT_TRUE(r.tick(0).empty());  // rule A: the timer starts
    const std::uint64_t due = r.client.requestDueUs();
    EXPECT_EQ(due, 892'579u);  // seed 7's first draw in [600, 1000] ms
    EXPECT_TRUE(r.tick(due - 1).empty());
    auto f = r.tick(due);
    ASSERT_EQ(f.size(), 1u);
    EXPECT_EQ(withoutDiscriminator(f[0]), kAnonymousAllocationId);
    EXPECT_EQ(dataHex(f[0]), kSpecRequest1);
    const std::uint16_t disc1 = discriminatorOf(f[0]);
    EXPECT_EQ(r.client.requestDueUs(), due + 988'080u);

    const std::uint64_t t1 = due + 1'000;  // the allocator answers 1 ms later
    r.inject(kSpecAnswer1);
    EXPECT_TRUE(r.tick(t1).empty());
    ASSERT_TRUE(r.client.followupDueUs().has_value());
    const std::uint64_t f1 = *r.client.followupDueUs();
    EXPECT_GE(f1, t1);
    EXPECT_LE(f1, t1 + kDnaMaxFollowupDelayUs);
    EXPECT_GE(r.client.requestDueUs(), t1 + kDnaMinRequestPeriodUs);  // rule C
    EXPECT_LE(r.client.requestDueUs(), t1 + kDnaMaxRequestPeriodUs);
    EXPECT_TRUE(r.tick(f1 - 1).empty());
    f = r.tick(f1);
    ASSERT_EQ(f.size(), 1u);
    EXPECT_EQ(withoutDiscriminator(f[0]), kAnonymousAllocationId);
    EXPECT_EQ(dataHex(f[0]), kSpecRequest2);
    EXPECT_NE(discriminatorOf(f[0]), disc1);  // drawn anew for every request

    const std::uint64_t t2 = f1 + 1'000;
    r.inject(kSpecAnswer2);
    EXPECT_TRUE(r.tick(t2).empty());
    ASSERT_TRUE(r.client.followupDueUs().has_value());
    const std::uint64_t f2 = *r.client.followupDueUs();
    EXPECT_LE(f2, t2 + kDnaMaxFollowupDelayUs);
    f = r.tick(f2);
    ASSERT_EQ(f.size(), 1u);
    EXPECT_EQ(dataHex(f[0]), kSpecRequest3);

    r.inject(kSpecAnswer3);
    EXPECT_TRUE(r.tick(f2 + 1'000).empty());
    ASSERT_TRUE(r.client.allocated().has_value());
    EXPECT_EQ(*r.client.allocated(), 125);
    const DnaClientCounters& c = r.client.counters();
    EXPECT_EQ(c.requests, 1u);
    EXPECT_EQ(c.followups, 2u);
    EXPECT_EQ(c.responsesSeen, 3u);
    EXPECT_EQ(c.ignored, 0u);
    EXPECT_EQ(c.refused, 0u);
    // Rule E: done; nothing more is sent, and further Allocations are ignored.
    EXPECT_TRUE(r.tick(f2 + 10'000'000).empty());
    r.inject(kSpecAnswer1);
    r.tick(f2 + 10'001'000);
    EXPECT_EQ(r.client.counters().ignored, 1u);
    EXPECT_EQ(r.client.counters().requests, 1u);
}

TEST(DnaClient, RequestPeriodAndFollowupDelayCoverTheirRangesOnly) {
    std::uint64_t minP = ~0ull, maxP = 0, minF = ~0ull, maxF = 0;
    for (std::uint32_t seed = 1; seed <= 400; ++seed) {
        DnaClient c(kSpecUid, 0, seed);
        FakeIo io;
        c.poll(io, 1'000'000);
        const std::uint64_t p = c.requestDueUs() - 1'000'000;
        minP = std::min(minP, p);
        maxP = std::max(maxP, p);
        Payload<DynamicNodeIdAllocation> buf;
        c.handle(allocationTransfer(answer(kSpecUid, 6), 1, buf, 2'000'000), 2'000'000);
        const std::uint64_t f = *c.followupDueUs() - 2'000'000;
        minF = std::min(minF, f);
        maxF = std::max(maxF, f);
    }
    EXPECT_GE(minP, 600'000u);
    EXPECT_LE(maxP, 1'000'000u);
    EXPECT_LT(minP, 610'000u);  // 400 draws spread over the range
    EXPECT_GT(maxP, 990'000u);
    EXPECT_LE(maxF, 400'000u);
    EXPECT_LT(minF, 10'000u);
    EXPECT_GT(maxF, 390'000u);
}

TEST(DnaClient, EveryRequestDrawsANewDiscriminatorAndTheSeedReproducesThem) {
    auto run = [](std::uint32_t seed) {
        DnaClient c(kSpecUid, 0, seed);
        FakeIo io;
        std::uint64_t t = 0;
        c.poll(io, t);
        for (int i = 0; i < 5; ++i) {
            t = c.requestDueUs();
            c.poll(io, t);
        }
        return io.sent;
    };
    const auto a = run(11);
    const auto b = run(11);
    const auto other = run(12);
    ASSERT_EQ(a.size(), 5u);
    for (std::size_t i = 0; i < a.size(); ++i) {
        EXPECT_EQ(a[i].discriminator, b[i].discriminator);
        EXPECT_EQ(a[i].nowUs, b[i].nowUs);
        EXPECT_LE(a[i].discriminator, kMaxDiscriminator);
        EXPECT_EQ(a[i].priority, kDnaPriority);
        EXPECT_TRUE(a[i].msg.first_part_of_unique_id);  // rule B every time: no answer came
        EXPECT_EQ(a[i].msg.unique_id.size, 6u);
        if (i > 0) {
            EXPECT_NE(a[i].discriminator, a[i - 1].discriminator);
            const std::uint64_t period = a[i].nowUs - a[i - 1].nowUs;
            EXPECT_GE(period, 600'000u);
            EXPECT_LE(period, 1'000'000u);
        }
    }
    EXPECT_NE(a[0].nowUs, other[0].nowUs);
    EXPECT_EQ(a[0].discriminator, 0x126Eu);  // seed 11, pinned: a run is reproducible
}

TEST(DnaClient, AnyAllocationRestartsTheTimerAndAnAnonymousOneIsOnlyThat) {
    DnaClient c(kSpecUid, 0, 3);
    FakeIo io;
    c.poll(io, 0);
    const std::uint64_t first = c.requestDueUs();
    // Another allocatee's request (anonymous) 100 ms before ours was due: rule C only.
    Payload<DynamicNodeIdAllocation> buf;
    DynamicNodeIdAllocation other = answer(UniqueId{9, 9, 9, 9, 9, 9}, 6);
    other.first_part_of_unique_id = true;
    const std::uint64_t t = first - 100'000;
    c.handle(allocationTransfer(other, kAnonymousNodeId, buf, t), t);
    EXPECT_GE(c.requestDueUs(), t + 600'000);
    EXPECT_LE(c.requestDueUs(), t + 1'000'000);
    EXPECT_FALSE(c.followupDueUs().has_value());
    c.poll(io, first);  // no longer due
    EXPECT_TRUE(io.sent.empty());
    EXPECT_EQ(c.counters().ignored, 1u);
    EXPECT_EQ(c.counters().responsesSeen, 0u);
    // An allocator's answer to someone else (another prefix): the timer again, no follow-up.
    const std::uint64_t t2 = t + 200'000;
    c.handle(allocationTransfer(answer(UniqueId{9, 9, 9, 9, 9, 9}, 6), 1, buf, t2), t2);
    EXPECT_GE(c.requestDueUs(), t2 + 600'000);
    EXPECT_FALSE(c.followupDueUs().has_value());
    EXPECT_EQ(c.counters().responsesSeen, 1u);
    // Not an Allocation at all: ignored, the timer untouched.
    const std::uint64_t due = c.requestDueUs();
    RxTransfer status{};
    status.dataTypeId = NodeStatus::kDataTypeId;
    status.source = 5;
    c.handle(status, t2 + 1);
    EXPECT_EQ(c.requestDueUs(), due);
    EXPECT_EQ(c.counters().ignored, 2u);
}

TEST(DnaClient, AFollowupWaitEndsWithTheNextAllocationAndTheTimerTakesOver) {
    DnaClient c(kSpecUid, 42, 5);
    FakeIo io;
    c.poll(io, 0);
    c.poll(io, c.requestDueUs());
    ASSERT_EQ(io.sent.size(), 1u);
    EXPECT_EQ(io.sent[0].msg.node_id, 42);  // the preferred ID in every request
    Payload<DynamicNodeIdAllocation> buf;
    const std::uint64_t t = io.sent[0].nowUs + 2'000;
    c.handle(allocationTransfer(answer(kSpecUid, 6), 1, buf, t), t);
    ASSERT_TRUE(c.followupDueUs().has_value());
    const std::uint64_t f = *c.followupDueUs();
    // Rule D.1: an Allocation during the wait ends it (here another node's first stage).
    DynamicNodeIdAllocation other = answer(UniqueId{1, 2, 3, 4, 5, 6}, 6);
    other.first_part_of_unique_id = true;
    c.handle(allocationTransfer(other, kAnonymousNodeId, buf, t + 1), t + 1);
    EXPECT_FALSE(c.followupDueUs().has_value());
    c.poll(io, f);
    EXPECT_EQ(io.sent.size(), 1u);
    EXPECT_EQ(c.counters().followups, 0u);
    // Rule B later: a first stage again (the allocator forgot ours after 500 ms).
    const std::uint64_t due = c.requestDueUs();
    c.poll(io, due);
    ASSERT_EQ(io.sent.size(), 2u);
    EXPECT_TRUE(io.sent[1].msg.first_part_of_unique_id);
    EXPECT_EQ(io.sent[1].msg.node_id, 42);
    EXPECT_EQ(c.counters().requests, 2u);
}

TEST(DnaClient, TheStagesCarryBytes0To5Then6To11Then12To15) {
    DnaClient c(kSpecUid, 42, 9);
    FakeIo io;
    Payload<DynamicNodeIdAllocation> buf;
    c.poll(io, 0);
    c.poll(io, c.requestDueUs());
    std::uint64_t t = io.sent.back().nowUs + 1;
    c.handle(allocationTransfer(answer(kSpecUid, 6), 1, buf, t), t);
    c.poll(io, *c.followupDueUs());
    t = io.sent.back().nowUs + 1;
    c.handle(allocationTransfer(answer(kSpecUid, 12), 1, buf, t), t);
    c.poll(io, *c.followupDueUs());
    ASSERT_EQ(io.sent.size(), 3u);
    const std::array<std::size_t, 3> offsets{0, 6, 12};
    const std::array<std::size_t, 3> sizes{6, 6, 4};
    for (std::size_t s = 0; s < 3; ++s) {
        const auto& m = io.sent[s].msg;
        EXPECT_EQ(m.first_part_of_unique_id, s == 0);
        EXPECT_EQ(m.node_id, 42);
        ASSERT_EQ(m.unique_id.size, sizes[s]);
        for (std::size_t i = 0; i < sizes[s]; ++i) EXPECT_EQ(m.unique_id.items[i], kSpecUid[offsets[s] + i]);
    }
    // 16 bytes with node ID 0 is no allocation; a mismatch in the last byte neither.
    t = io.sent.back().nowUs + 1;
    c.handle(allocationTransfer(answer(kSpecUid, 16, 0), 1, buf, t), t);
    EXPECT_FALSE(c.allocated().has_value());
    UniqueId wrong = kSpecUid;
    wrong[15] ^= 1;
    c.handle(allocationTransfer(answer(wrong, 16, 50), 1, buf, t + 1), t + 1);
    EXPECT_FALSE(c.allocated().has_value());
    c.handle(allocationTransfer(answer(kSpecUid, 16, 50), 1, buf, t + 2), t + 2);
    ASSERT_TRUE(c.allocated().has_value());
    EXPECT_EQ(*c.allocated(), 50);
    EXPECT_EQ(c.counters().responsesSeen, 5u);
}

TEST(DnaClient, ARefusedRequestIsCountedAndTheTimerRetries) {
    DnaClient c(kSpecUid, 0, 2);
    FakeIo io;
    io.accept = false;
    c.poll(io, 0);
    const std::uint64_t due = c.requestDueUs();
    c.poll(io, due);
    EXPECT_EQ(c.counters().refused, 1u);
    EXPECT_EQ(c.counters().requests, 0u);
    EXPECT_GE(c.requestDueUs(), due + 600'000);
    io.accept = true;
    c.poll(io, c.requestDueUs());
    EXPECT_EQ(c.counters().requests, 1u);
    EXPECT_EQ(io.sent.size(), 2u);
}

TEST(DnaClient, APreferenceAbove127IsNoPreference) {
    DnaClient c(kSpecUid, 200, 1);
    EXPECT_EQ(c.preferredNodeId(), 0);
}

}  // namespace
