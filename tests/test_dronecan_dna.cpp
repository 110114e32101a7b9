// Dynamic node ID allocation (firmware/include/fsmc/dronecan/dna_client.hpp, dna_server.hpp) and
// the anonymous transfers it needs (tx.hpp, NodeIo::publishAnonymous, NodeIo::setNodeId): frames
// byte for byte, times in µs, counts. The exchange of the specification's example log ("Dynamic
// node ID allocation", "Example": unique ID 44 C0 8B 63 5E 05 F4 BC 10 96 DF 11 A8 BA 54 47, no
// preference, node ID 125 granted) is replayed from both ends.
#include "fsmc/dronecan/dna_client.hpp"
#include "fsmc/dronecan/dna_server.hpp"
#include "fsmc/dronecan/node_io.hpp"
#include "fsmc/dronecan/transport.hpp"
#include "fsmc/dronecan/types.hpp"
#include "fsmc/hal/host/virtual_can_bus.hpp"

#include <gtest/gtest.h>

#include "support/cansend_frames.hpp"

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

using fsmc::test::cansend;
using fsmc::test::hex;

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

// ---- DnaServer --------------------------------------------------------------------------------

constexpr std::array<KnownType, 3> kServerTypes{{messageType<DynamicNodeIdAllocation>(), messageType<NodeStatus>(),
                                                 responseType<GetNodeInfo>()}};

/// An allocator (node 1) on a virtual bus, the test at port `peer`.
template <std::size_t N = 32>
struct ServerRig {
    hal::host::VirtualCanNetwork net{};
    hal::host::VirtualCanPort* node = net.attach();
    hal::host::VirtualCanPort* peer = net.attach();
    NodeIo<4, 400, 16> io{*node, 1, kServerTypes};
    RamDnaStorage<N> storage{};
    DnaServer<N> server;
    explicit ServerRig(std::uint8_t own = 1) : server(own, storage) {}
    std::vector<CanFrame> tick(std::uint64_t nowUs) {
        io.poll(nowUs, [&](const RxTransfer& t) { server.handle(t, nowUs); });
        server.poll(io, nowUs);
        return drain(*peer);
    }
    std::vector<CanFrame> request(std::string_view frame, std::uint64_t nowUs) {
        EXPECT_EQ(peer->send(cansend(frame)), hal::IoResult::Done);
        return tick(nowUs);
    }
};

std::vector<std::string> shown(const std::vector<CanFrame>& fs) {
    std::vector<std::string> out;
    for (const auto& f : fs) out.push_back(show(f));
    return out;
}
std::vector<std::string> strings(const std::vector<std::string_view>& v) { return {v.begin(), v.end()}; }

/// An anonymous request frame (discriminator 0x0123, transfer ID `tid`).
CanFrame requestFrame(const UniqueId& uid, std::size_t offset, std::size_t n, bool first, std::uint8_t preferred,
                      std::uint8_t tid) {
    CanFrame f{};
    f.extended = true;
    f.id = (30u << 24) | (0x0123u << 10) | (1u << 8);
    f.data[0] = static_cast<std::uint8_t>((preferred << 1) | (first ? 1 : 0));
    for (std::size_t i = 0; i < n; ++i) f.data[1 + i] = uid[offset + i];
    f.data[1 + n] = static_cast<std::uint8_t>(0xC0u | tid);
    f.dlc = static_cast<std::uint8_t>(n + 2);
    return f;
}

RxTransfer nodeInfoTransfer(std::uint8_t source, const UniqueId& uid, Payload<GetNodeInfo::Response>& p) {
    GetNodeInfo::Response r{};
    r.hardware_version.unique_id = uid;
    EXPECT_TRUE(assignText(r.name, "org.test.node"));
    EXPECT_TRUE(encode(r, p).ok());
    RxTransfer t{};
    t.kind = TransferKind::Response;
    t.dataTypeId = GetNodeInfo::kDataTypeId;
    t.source = source;
    t.destination = 1;
    t.payload = p.view();
    return t;
}

RxTransfer nodeStatusTransfer(std::uint8_t source, Payload<NodeStatus>& p, std::uint32_t uptime = 1) {
    NodeStatus s{};
    s.uptime_sec = uptime;
    EXPECT_TRUE(encode(s, p).ok());
    RxTransfer t{};
    t.dataTypeId = NodeStatus::kDataTypeId;
    t.source = source;
    t.payload = p.view();
    return t;
}

TEST(DnaServer, AnswersTheSpecificationsExampleFrameForFrame) {
    ServerRig<> r;
    EXPECT_EQ(shown(r.request("1EEE8100#0144C08B635E05C0", 1'117'000)), strings(kSpecAnswer1));
    EXPECT_EQ(r.server.receivedBytes(), 6u);
    EXPECT_EQ(shown(r.request("1EEBE500#00F4BC1096DF11C1", 1'406'000)), strings(kSpecAnswer2));
    EXPECT_EQ(r.server.receivedBytes(), 12u);
    EXPECT_EQ(shown(r.request("1E41E100#00A8BA5447C2", 1'485'000)), strings(kSpecAnswer3));
    EXPECT_EQ(r.server.receivedBytes(), 0u);
    ASSERT_EQ(r.server.entries().size(), 1u);
    EXPECT_EQ(r.server.entries()[0], (DnaEntry{kSpecUid, 125}));
    EXPECT_EQ(r.storage.saves(), 1u);
    ASSERT_EQ(r.storage.entries().size(), 1u);
    EXPECT_EQ(r.storage.entries()[0].nodeId, 125);
    const DnaServerCounters& c = r.server.counters();
    EXPECT_EQ(c.requests, 3u);
    EXPECT_EQ(c.accepted, 3u);
    EXPECT_EQ(c.allocations, 1u);
    EXPECT_EQ(c.newEntries, 1u);
    EXPECT_EQ(c.answersSent, 3u);
    EXPECT_EQ(c.malformed + c.stageMismatch + c.timeouts + c.answersRefused, 0u);
    // The same node asking again (after a restart) gets the same ID; the table does not grow.
    r.request("1EEE8100#0144C08B635E05C3", 9'000'000);
    r.request("1EEBE500#00F4BC1096DF11C4", 9'100'000);
    const auto f = r.request("1E41E100#00A8BA5447C5", 9'200'000);
    ASSERT_EQ(f.size(), 3u);
    EXPECT_EQ(dataHex(f[0]).substr(4, 2), "FA");  // node_id 125 << 1
    EXPECT_EQ(r.server.entries().size(), 1u);
    EXPECT_EQ(r.storage.saves(), 1u);
}

TEST(DnaServer, ForgetsAnExchangeWhoseNextStageIsLaterThan500Ms) {
    ServerRig<> r;
    const UniqueId uid{1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16};
    ASSERT_EQ(r.peer->send(requestFrame(uid, 0, 6, true, 0, 0)), hal::IoResult::Done);
    EXPECT_EQ(r.tick(1'000'000).size(), 1u);
    // Exactly 500 ms later: still taken.
    ASSERT_EQ(r.peer->send(requestFrame(uid, 6, 6, false, 0, 1)), hal::IoResult::Done);
    EXPECT_EQ(r.tick(1'500'000).size(), 3u);  // 12 bytes: a multi-frame answer
    // 500.001 ms after that: the state is reset, stage 3 is not the stage 1 expected.
    ASSERT_EQ(r.peer->send(requestFrame(uid, 12, 4, false, 0, 2)), hal::IoResult::Done);
    EXPECT_TRUE(r.tick(2'000'001).empty());
    const DnaServerCounters& c = r.server.counters();
    EXPECT_EQ(c.timeouts, 1u);
    EXPECT_EQ(c.stageMismatch, 1u);
    EXPECT_EQ(c.accepted, 2u);
    EXPECT_EQ(r.server.entries().size(), 0u);
}

TEST(DnaServer, IgnoresMalformedAndOutOfOrderStagesWithoutLosingTheExchange) {
    ServerRig<> r;
    const UniqueId uid{1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16};
    ASSERT_EQ(r.peer->send(requestFrame(uid, 0, 6, true, 0, 0)), hal::IoResult::Done);
    EXPECT_EQ(r.tick(100).size(), 1u);
    ASSERT_EQ(r.peer->send(requestFrame(uid, 6, 5, false, 0, 1)), hal::IoResult::Done);  // 5 bytes: no stage
    ASSERT_EQ(r.peer->send(requestFrame(uid, 12, 4, false, 0, 2)), hal::IoResult::Done);  // stage 3 before 2
    EXPECT_TRUE(r.tick(200).empty());
    EXPECT_EQ(r.server.receivedBytes(), 6u);
    ASSERT_EQ(r.peer->send(requestFrame(uid, 6, 6, false, 0, 3)), hal::IoResult::Done);
    EXPECT_EQ(r.tick(300).size(), 3u);
    ASSERT_EQ(r.peer->send(requestFrame(uid, 12, 4, false, 0, 4)), hal::IoResult::Done);
    EXPECT_EQ(r.tick(400).size(), 3u);
    EXPECT_EQ(r.server.nodeIdOf(uid), std::optional<std::uint8_t>(125));
    const DnaServerCounters& c = r.server.counters();
    EXPECT_EQ(c.malformed, 1u);
    EXPECT_EQ(c.stageMismatch, 1u);
    EXPECT_EQ(c.accepted, 3u);
    EXPECT_EQ(c.requests, 5u);
}

/// The allocation of `uid` with `preferred` through the three stages, on a server of `r`.
template <std::size_t N>
std::optional<std::uint8_t> allocateThrough(ServerRig<N>& r, const UniqueId& uid, std::uint8_t preferred,
                                            std::uint64_t& t) {
    static std::uint8_t tid = 0;
    std::vector<CanFrame> last;
    for (int s = 0; s < 3; ++s) {
        const std::size_t offset = 6u * static_cast<std::size_t>(s);
        EXPECT_EQ(r.peer->send(requestFrame(uid, offset, s == 2 ? 4 : 6, s == 0, preferred, tid)), hal::IoResult::Done);
        tid = static_cast<std::uint8_t>((tid + 1) & 31);
        t += 10'000;
        last = r.tick(t);
    }
    if (last.size() != 3) return std::nullopt;
    return static_cast<std::uint8_t>(last[0].data[2] >> 1);  // after the 2 CRC bytes: node_id << 1
}

UniqueId uidOf(std::uint8_t k) {
    UniqueId u{};
    for (std::size_t i = 0; i < u.size(); ++i) u[i] = static_cast<std::uint8_t>(k * 17 + i);
    return u;
}

TEST(DnaServer, SearchesFromThePreferenceUpThenDownSkippingOccupiedIds) {
    ServerRig<> r(10);  // the server is node 10
    std::uint64_t t = 0;
    Payload<NodeStatus> ns;
    r.server.handle(nodeStatusTransfer(125, ns), t);  // a static node 125 on the bus
    r.server.handle(nodeStatusTransfer(43, ns), t);
    EXPECT_EQ(allocateThrough(r, uidOf(1), 0, t), std::optional<std::uint8_t>(124));  // 125 seen: down
    EXPECT_EQ(allocateThrough(r, uidOf(2), 42, t), std::optional<std::uint8_t>(42));
    EXPECT_EQ(allocateThrough(r, uidOf(3), 42, t), std::optional<std::uint8_t>(44));   // 42 taken, 43 seen: up
    EXPECT_EQ(allocateThrough(r, uidOf(4), 10, t), std::optional<std::uint8_t>(11));   // its own ID: up
    EXPECT_EQ(allocateThrough(r, uidOf(5), 127, t), std::optional<std::uint8_t>(123)); // tools' IDs: from 125 down
    EXPECT_EQ(allocateThrough(r, uidOf(6), 124, t), std::optional<std::uint8_t>(122)); // 124, 125 taken: down
    EXPECT_EQ(allocateThrough(r, uidOf(2), 0, t), std::optional<std::uint8_t>(42));    // known: its ID again
    EXPECT_EQ(r.server.entries().size(), 6u);
    EXPECT_EQ(r.server.counters().allocations, 7u);
    EXPECT_EQ(r.server.counters().nodeStatus, 2u);
}

TEST(DnaServer, NoFreeIdAndAFullTableGiveNoAnswer) {
    ServerRig<2> r;
    std::uint64_t t = 0;
    EXPECT_EQ(allocateThrough(r, uidOf(1), 0, t), std::optional<std::uint8_t>(125));
    EXPECT_EQ(allocateThrough(r, uidOf(2), 0, t), std::optional<std::uint8_t>(124));
    EXPECT_EQ(allocateThrough(r, uidOf(3), 0, t), std::nullopt);
    EXPECT_EQ(r.server.counters().tableFull, 1u);
    EXPECT_EQ(allocateThrough(r, uidOf(1), 0, t), std::optional<std::uint8_t>(125));  // known ones still served

    ServerRig<> full;
    Payload<NodeStatus> ns;
    for (std::uint8_t id = 2; id <= 125; ++id) full.server.handle(nodeStatusTransfer(id, ns), 0);
    t = 0;
    EXPECT_EQ(allocateThrough(full, uidOf(1), 0, t), std::nullopt);
    EXPECT_EQ(full.server.counters().noFreeId, 1u);
}

TEST(DnaServer, KeepsItsTableThroughTheStorage) {
    RamDnaStorage<8> storage;
    const std::array<DnaEntry, 4> stored{{{uidOf(1), 77}, {uidOf(2), 0}, {uidOf(3), 77}, {uidOf(4), 60}}};
    ASSERT_TRUE(storage.save(stored));
    DnaServer<8> server(1, storage);
    EXPECT_EQ(server.counters().storedRejected, 2u);  // node ID 0; 77 twice
    ASSERT_EQ(server.entries().size(), 2u);
    EXPECT_EQ(server.nodeIdOf(uidOf(1)), std::optional<std::uint8_t>(77));
    EXPECT_EQ(server.nodeIdOf(uidOf(4)), std::optional<std::uint8_t>(60));
    EXPECT_TRUE(server.occupied(60));
    EXPECT_FALSE(server.occupied(61));
}

TEST(DnaServer, ANodeAnsweringWithAnotherUniqueIdThanItsEntryIsADuplicate) {
    RamDnaStorage<8> storage;
    const std::array<DnaEntry, 1> stored{{{uidOf(1), 50}}};
    ASSERT_TRUE(storage.save(stored));
    DnaServer<8> server(1, storage);
    Payload<GetNodeInfo::Response> p;
    server.handle(nodeInfoTransfer(50, uidOf(1), p), 0);  // the right node
    EXPECT_FALSE(server.duplicateDetected());
    server.handle(nodeInfoTransfer(50, uidOf(9), p), 10);  // another node claims 50
    EXPECT_TRUE(server.duplicateDetected());
    EXPECT_EQ(server.duplicateNodeId(), std::optional<std::uint8_t>(50));
    // A static node 60 not in the table is entered with its unique ID; a second unique ID for 60 is a duplicate.
    server.handle(nodeInfoTransfer(60, uidOf(6), p), 20);
    EXPECT_EQ(server.nodeIdOf(uidOf(6)), std::optional<std::uint8_t>(60));
    server.handle(nodeInfoTransfer(60, uidOf(7), p), 30);
    EXPECT_EQ(server.duplicateNodeId(), std::optional<std::uint8_t>(60));
    EXPECT_EQ(server.counters().duplicates, 2u);
    // A node that never answered: a mock entry (zero unique ID), replaced when it answers after all.
    server.noteNodeInfoFailed(70);
    ASSERT_EQ(server.entries().size(), 3u);
    EXPECT_TRUE(server.entries()[2].mock());
    EXPECT_TRUE(server.occupied(70));
    server.handle(nodeInfoTransfer(70, uidOf(8), p), 40);
    EXPECT_EQ(server.nodeIdOf(uidOf(8)), std::optional<std::uint8_t>(70));
    EXPECT_EQ(server.counters().duplicates, 2u);
    EXPECT_EQ(server.counters().nodeInfo, 5u);
    EXPECT_EQ(storage.entries().size(), 3u);
    // Other transfers are not taken, and counted.
    RxTransfer other{};
    other.dataTypeId = 1030;
    other.source = 5;
    EXPECT_FALSE(server.handle(other, 50));
    EXPECT_EQ(server.counters().notTaken, 1u);
}

// Two findings of fuzz_dronecan_dna, pinned.
TEST(DnaServer, AFirstStageOfFourBytesIsMalformed) {
    ServerRig<> r;
    const UniqueId uid{1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16};
    // 4 bytes with the flag: the pseudocode's stage 1, after which no stage fits: refused.
    ASSERT_EQ(r.peer->send(requestFrame(uid, 0, 4, true, 0, 0)), hal::IoResult::Done);
    EXPECT_TRUE(r.tick(100).empty());
    EXPECT_EQ(r.server.counters().malformed, 1u);
    EXPECT_EQ(r.server.receivedBytes(), 0u);
    ASSERT_EQ(r.peer->send(requestFrame(uid, 0, 6, true, 0, 1)), hal::IoResult::Done);
    EXPECT_EQ(r.tick(200).size(), 1u);
    EXPECT_EQ(r.server.receivedBytes(), 6u);
}

TEST(DnaServer, NeverGrantsItsOwnOrAToolsIdFromTheTable) {
    ServerRig<> r(10);
    Payload<GetNodeInfo::Response> p;
    // A node answering GetNodeInfo as node 10, the server's own ID: a duplicate, not an entry.
    r.server.handle(nodeInfoTransfer(10, uidOf(1), p), 0);
    EXPECT_TRUE(r.server.duplicateDetected());
    EXPECT_EQ(r.server.duplicateNodeId(), std::optional<std::uint8_t>(10));
    EXPECT_EQ(r.server.entries().size(), 0u);
    // A static tool at 126 is entered; asking for a dynamic ID later, it gets none rather than 126.
    r.server.handle(nodeInfoTransfer(126, uidOf(2), p), 0);
    EXPECT_EQ(r.server.nodeIdOf(uidOf(2)), std::optional<std::uint8_t>(126));
    std::uint64_t t = 0;
    EXPECT_EQ(allocateThrough(r, uidOf(2), 0, t), std::nullopt);
    EXPECT_EQ(r.server.counters().noFreeId, 1u);
    EXPECT_EQ(allocateThrough(r, uidOf(1), 0, t), std::optional<std::uint8_t>(125));
}

TEST(DnaServer, TheHostFileFormatIsOneLinePerEntry) {
    std::array<char, kDnaLineChars> buf{};
    const std::size_t n = formatDnaEntry(DnaEntry{kSpecUid, 125}, buf);
    EXPECT_EQ(std::string_view(buf.data(), n), "44c08b635e05f4bc1096df11a8ba5447 125");
    EXPECT_EQ(formatDnaEntry(DnaEntry{UniqueId{}, 7}, buf), 34u);
    EXPECT_EQ(std::string_view(buf.data(), 34), "00000000000000000000000000000000 7");
    std::array<char, 35> shortBuf{};
    EXPECT_EQ(formatDnaEntry(DnaEntry{kSpecUid, 125}, shortBuf), 0u);
    EXPECT_EQ(parseDnaEntry("44C08B635E05F4BC1096DF11A8BA5447 125\r"), (DnaEntry{kSpecUid, 125}));
    EXPECT_EQ(parseDnaEntry("44c08b635e05f4bc1096df11a8ba5447 0"), std::nullopt);
    EXPECT_EQ(parseDnaEntry("44c08b635e05f4bc1096df11a8ba5447 128"), std::nullopt);
    EXPECT_EQ(parseDnaEntry("44c08b635e05f4bc1096df11a8ba544 125"), std::nullopt);
    EXPECT_EQ(parseDnaEntry("44c08b635e05f4bc1096df11a8ba544g 125"), std::nullopt);
    EXPECT_EQ(parseDnaEntry("44c08b635e05f4bc1096df11a8ba5447 12x"), std::nullopt);
    EXPECT_TRUE(dnaLineIsComment("# fsmc allocation table"));
    EXPECT_TRUE(dnaLineIsComment(""));
    EXPECT_FALSE(dnaLineIsComment("44c08b635e05f4bc1096df11a8ba5447 125"));
}

// ---- client and server on one bus --------------------------------------------------------------

TEST(Dna, ThreeAllocateesAndAnAllocatorOnOneBus) {
    hal::host::VirtualCanNetwork net;
    auto* serverPort = net.attach();
    NodeIo<4, 400, 16> serverIo{*serverPort, 1, kServerTypes};
    RamDnaStorage<32> storage;
    DnaServer<32> server(1, storage);
    struct Node {
        NodeIo<4, 400, 16> io;
        DnaClient client;
        std::uint64_t allocatedAtUs = 0;
    };
    std::array<hal::host::VirtualCanPort*, 3> ports{net.attach(), net.attach(), net.attach()};
    std::array<Node, 3> nodes{{{NodeIo<4, 400, 16>{*ports[0], 0, kClientTypes}, DnaClient(uidOf(1), 0, 101), 0},
                               {NodeIo<4, 400, 16>{*ports[1], 0, kClientTypes}, DnaClient(uidOf(2), 42, 102), 0},
                               {NodeIo<4, 400, 16>{*ports[2], 0, kClientTypes}, DnaClient(uidOf(3), 1, 103), 0}}};
    for (std::uint64_t t = 0; t <= 10'000'000; t += 1'000) {
        serverIo.poll(t, [&](const RxTransfer& x) { server.handle(x, t); });
        server.poll(serverIo, t);
        for (Node& n : nodes) {
            n.io.poll(t, [&](const RxTransfer& x) { n.client.handle(x, t); });
            n.client.poll(n.io, t);
            if (n.client.allocated() && n.allocatedAtUs == 0) {
                n.allocatedAtUs = t;
                n.io.setNodeId(*n.client.allocated());
            }
        }
    }
    ASSERT_TRUE(nodes[0].client.allocated() && nodes[1].client.allocated() && nodes[2].client.allocated());
    EXPECT_EQ(*nodes[0].client.allocated(), 125);
    EXPECT_EQ(*nodes[1].client.allocated(), 42);
    EXPECT_EQ(*nodes[2].client.allocated(), 2);  // 1 is the server's
    // Each exchange takes one request and two follow-ups; the others' requests restart a client's
    // timer (rule C), so the three exchanges do not overlap (seeds 101..103: measured).
    const std::array<std::uint64_t, 3> at{3'676'000, 1'002'000, 2'378'000};
    for (std::size_t i = 0; i < nodes.size(); ++i) {
        EXPECT_EQ(nodes[i].allocatedAtUs, at[i]);
        EXPECT_EQ(nodes[i].client.counters().requests, 1u);
        EXPECT_EQ(nodes[i].client.counters().followups, 2u);
        // Every Allocation on the bus reached every client: 9 answers (decoded) + the 6 requests of the others.
        EXPECT_EQ(nodes[i].client.counters().responsesSeen + nodes[i].client.counters().ignored, 15u);
    }
    EXPECT_EQ(server.counters().requests, 9u);
    EXPECT_EQ(server.counters().accepted, 9u);
    EXPECT_EQ(server.counters().answersSent, 9u);
    // The first node restarts (a new client, another seed): it is given 125 again.
    hal::host::VirtualCanPort* again = net.attach();
    NodeIo<4, 400, 16> io{*again, 0, kClientTypes};
    DnaClient restarted(uidOf(1), 0, 999);
    for (std::uint64_t t = 10'001'000; t <= 13'000'000 && !restarted.allocated(); t += 1'000) {
        serverIo.poll(t, [&](const RxTransfer& x) { server.handle(x, t); });
        server.poll(serverIo, t);
        io.poll(t, [&](const RxTransfer& x) { restarted.handle(x, t); });
        restarted.poll(io, t);
    }
    EXPECT_EQ(restarted.allocated(), std::optional<std::uint8_t>(125));
    EXPECT_EQ(server.entries().size(), 3u);
    EXPECT_EQ(server.counters().allocations, 4u);  // the restarted node's too: the same entry
    EXPECT_EQ(server.counters().newEntries, 3u);
}

}  // namespace
