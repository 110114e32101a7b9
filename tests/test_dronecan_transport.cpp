// The DroneCAN transport layer (firmware/include/fsmc/dronecan/transport.hpp): identifiers, tail
// byte, CRC, transmit and reassembly, against the vectors of an independent implementation
// (docs/dronecan.md, "Test vectors").
#include "fsmc/dronecan/node_io.hpp"
#include "fsmc/dronecan/transport.hpp"
#include "fsmc/dronecan/types.hpp"

#include <gtest/gtest.h>

#include "support/cansend_frames.hpp"

#include <array>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <deque>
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

std::string show(const CanFrame& f) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%08X%s#", f.id, f.extended ? "" : "(std)");
    std::string s = buf;
    for (std::size_t i = 0; i < f.dlc && i < 8; ++i) {
        std::snprintf(buf, sizeof buf, "%02X", f.data[i]);
        s += buf;
    }
    return s;
}

// Signatures and limits from the design note's table.
constexpr std::uint64_t kSigNodeStatus = 0x0F0868D0C1A7C6F1ull;
constexpr std::uint64_t kSigGetNodeInfo = 0xEE468A8121C46A9Eull;
constexpr std::uint64_t kSigGetSet = 0xA7B622F939D1A4D5ull;
constexpr std::uint64_t kSigAhrsSolution = 0x72A63A3C6F41FA9Bull;
constexpr std::uint64_t kSigArrayCommand = 0xD8A7486238EC3AF3ull;
constexpr std::uint64_t kSigRawCommand = 0x217F5C87D7EC951Dull;
constexpr std::uint64_t kSigArmingStatus = 0x8700F375556A8003ull;

constexpr std::array<KnownType, 9> kTypes{{
    {341, TransferKind::Message, {kSigNodeStatus, 7}},
    {1, TransferKind::Request, {kSigGetNodeInfo, 0}},
    {1, TransferKind::Response, {kSigGetNodeInfo, 377}},
    {11, TransferKind::Request, {kSigGetSet, 224}},
    {11, TransferKind::Response, {kSigGetSet, 371}},
    {1000, TransferKind::Message, {kSigAhrsSolution, 84}},
    {1010, TransferKind::Message, {kSigArrayCommand, 61}},
    {1030, TransferKind::Message, {kSigRawCommand, 36}},
    {1100, TransferKind::Message, {kSigArmingStatus, 1}},
}};
constexpr TypeTable kTable{kTypes};

struct Vector {
    const char* name;
    std::vector<const char*> frames;
    const char* payload;  // extracted by hand: each frame's data minus the tail, minus the CRC
    TransferKind kind;
    std::uint16_t dataTypeId;
    std::uint64_t signature;
    std::uint8_t priority, source, destination, transferId;
};

const std::vector<Vector>& vectors() {
    static const std::vector<Vector> v{
        {"NodeStatus_12s", {"0801550A#0C000000003412C3"}, "0C000000003412", TransferKind::Message, 341, kSigNodeStatus,
         8, 10, 0, 3},
        {"NodeStatus_70000s", {"1001550A#70110100550000DF"}, "70110100550000", TransferKind::Message, 341,
         kSigNodeStatus, 16, 10, 0, 31},
        {"ArrayCommand",
         {"0803F20A#D3C60002742A0185", "0803F20A#02512F02027EB065"},
         "0002742A01" "02512F02027EB0",
         TransferKind::Message, 1010, kSigArrayCommand, 8, 10, 0, 5},
        {"RawCommand", {"0804060A#E80F407D4FBFDFC7"}, "E80F407D4FBFDF", TransferKind::Message, 1030, kSigRawCommand, 8,
         10, 0, 7},
        {"AhrsSolution",
         {"0803E814#4A74E80300000081", "0803E814#0000662E6632CD21", "0803E814#346A3B0000380001",
          "0803E814#B4003C0000000021", "0803E814#00E8C841"},
         "E803000000" "0000662E6632CD" "346A3B00003800" "B4003C00000000" "00E8C8",
         TransferKind::Message, 1000, kSigAhrsSolution, 8, 20, 0, 1},
        {"ArmingStatus", {"10044C1E#FFC0"}, "FF", TransferKind::Message, 1100, kSigArmingStatus, 16, 30, 0, 0},
        {"GetSetRequest",
         {"180B8AFF#F79600020000A082", "180B8AFF#4066736D632E6C22", "180B8AFF#616D6264615F7842"},
         "00020000A0" "4066736D632E6C" "616D6264615F78",
         TransferKind::Request, 11, kSigGetSet, 24, 127, 10, 2},
        {"GetNodeInfoRequest", {"18018AFF#C9"}, "", TransferKind::Request, 1, kSigGetNodeInfo, 24, 127, 10, 9},
    };
    return v;
}

TxTransfer txOf(const Vector& v, const std::vector<std::uint8_t>& payload) {
    TxTransfer t{};
    t.kind = v.kind;
    t.dataTypeId = v.dataTypeId;
    t.signature = v.signature;
    t.priority = v.priority;
    t.source = v.source;
    t.destination = v.destination;
    t.transferId = v.transferId;
    t.payload = payload;
    return t;
}

std::vector<CanFrame> framesOf(const Vector& v) {
    std::vector<CanFrame> out;
    for (const char* s : v.frames) out.push_back(cansend(s));
    return out;
}

std::vector<CanFrame> emit(const TxTransfer& t) {
    std::vector<CanFrame> out;
    const TxResult r = emitTransfer(t, [&](const CanFrame& f) { out.push_back(f); });
    EXPECT_TRUE(r.ok()) << static_cast<int>(r.error);
    EXPECT_EQ(r.frames, out.size());
    return out;
}

std::vector<std::uint8_t> bytesOf(std::span<const std::uint8_t> s) { return {s.begin(), s.end()}; }

std::vector<std::uint8_t> pattern(std::size_t n, std::uint32_t seed) {
    std::vector<std::uint8_t> p(n);
    for (auto& b : p) {
        seed = seed * 1664525u + 1013904223u;
        b = static_cast<std::uint8_t>(seed >> 24);
    }
    return p;
}

using Rx = Reassembler<4, 400>;

/// Feed `frames` at `nowUs`; the transfers completed, in order.
struct Fed {
    std::vector<RxStatus> status;
    std::vector<RxTransfer> done;
    std::vector<std::vector<std::uint8_t>> payloads;
};
template <class R, class Lookup = TypeTable>
Fed feedAll(R& rx, const std::vector<CanFrame>& frames, std::uint64_t nowUs = 1000, const Lookup& lookup = kTable) {
    Fed out;
    for (const CanFrame& f : frames) {
        const RxResult r = rx.feed(f, nowUs, lookup);
        out.status.push_back(r.status);
        if (r.complete()) {
            out.done.push_back(r.transfer);
            out.payloads.push_back(bytesOf(r.transfer.payload));
        }
    }
    return out;
}

// ---- CRC ---------------------------------------------------------------------------------------

constexpr std::array<std::uint8_t, 9> kCheckInput{'1', '2', '3', '4', '5', '6', '7', '8', '9'};
static_assert(crc16CcittFalse(kCheckInput) == 0x29B1, "CRC-16-CCITT-FALSE check value");

TEST(DronecanCrc, CheckValue) {
    EXPECT_EQ(crc16CcittFalse(kCheckInput), 0x29B1);
    EXPECT_EQ(crc16CcittFalse({}), 0xFFFF);
    // Byte by byte, chained, equals the whole.
    Crc16 c;
    for (const auto b : kCheckInput) c.add(b);
    EXPECT_EQ(c.value(), 0x29B1);
}

TEST(DronecanCrc, TransferCrcIsSignatureLittleEndianThenPayload) {
    const auto payload = hex("0002742A0102512F02027EB0");
    std::vector<std::uint8_t> stream;
    for (int i = 0; i < 8; ++i) stream.push_back(static_cast<std::uint8_t>(kSigArrayCommand >> (8 * i)));
    stream.insert(stream.end(), payload.begin(), payload.end());
    EXPECT_EQ(transferCrc(kSigArrayCommand, payload), crc16CcittFalse(stream));
    // The vector's CRC bytes D3 C6, little-endian.
    EXPECT_EQ(transferCrc(kSigArrayCommand, payload), 0xC6D3);
    EXPECT_NE(transferCrc(kSigArrayCommand ^ 1u, payload), 0xC6D3);
}

// ---- identifiers and tail ----------------------------------------------------------------------

TEST(DronecanId, VectorsComposeAndParse) {
    for (const Vector& v : vectors()) {
        SCOPED_TRACE(v.name);
        const CanFrame f = cansend(v.frames.front());
        const std::uint32_t id =
            v.kind == TransferKind::Message
                ? composeMessageId(v.priority, v.dataTypeId, v.source)
                : composeServiceId(v.priority, static_cast<std::uint8_t>(v.dataTypeId), v.kind == TransferKind::Request,
                                   v.destination, v.source);
        EXPECT_EQ(id, f.id);
        const CanId p = parseId(f.id);
        EXPECT_EQ(p.priority, v.priority);
        EXPECT_EQ(p.kind, v.kind);
        EXPECT_EQ(p.dataTypeId, v.dataTypeId);
        EXPECT_EQ(p.source, v.source);
        EXPECT_EQ(p.destination, v.destination);
        EXPECT_FALSE(p.anonymous());
        EXPECT_EQ(composeId(p), f.id);
    }
}

TEST(DronecanId, FieldsRoundTrip) {
    for (std::uint8_t prio : {0, 1, 16, 31}) {
        for (std::uint16_t type : {0, 1, 341, 20999, 65535}) {
            for (std::uint8_t src : {1, 64, 127}) {
                const CanId m{prio, TransferKind::Message, type, src, 0, 0};
                EXPECT_EQ(parseId(composeId(m)), m);
                EXPECT_LE(composeId(m), kMaxExtendedId);
                for (TransferKind k : {TransferKind::Request, TransferKind::Response}) {
                    const CanId s{prio, k, static_cast<std::uint16_t>(type & 0xFF), src, 99, 0};
                    EXPECT_EQ(parseId(composeId(s)), s);
                }
            }
        }
    }
    // Response: bit 15 clear, service bit set.
    EXPECT_EQ(composeServiceId(24, 1, false, 127, 10), 0x18017F8Au);
}

TEST(DronecanId, AnonymousParse) {
    // priority 30, discriminator 0x2ABC, type ID low bits 1, source 0.
    const std::uint32_t raw = (30u << 24) | (0x2ABCu << 10) | (1u << 8);
    const CanId p = parseId(raw);
    EXPECT_TRUE(p.anonymous());
    EXPECT_EQ(p.priority, 30);
    EXPECT_EQ(p.discriminator, 0x2ABC);
    EXPECT_EQ(p.dataTypeId, 1);
    EXPECT_EQ(p.source, 0);
    EXPECT_EQ(composeId(p), raw);
}

TEST(DronecanTail, ComposeParseEveryByte) {
    for (unsigned b = 0; b < 256; ++b) {
        const Tail t = parseTail(static_cast<std::uint8_t>(b));
        EXPECT_EQ(composeTail(t), b);
    }
    EXPECT_EQ(composeTail(Tail{true, true, false, 3}), 0xC3);
    EXPECT_EQ(composeTail(Tail{false, true, true, 5}), 0x65);
    EXPECT_EQ(parseTail(0x85), (Tail{true, false, false, 5}));
    EXPECT_EQ(forwardDistance(31, 0), 1);
    EXPECT_EQ(forwardDistance(31, 30), 31);
    EXPECT_EQ(forwardDistance(0, 7), 7);
    EXPECT_EQ(nextTransferId(31), 0);
}

TEST(DronecanTx, FrameCount) {
    EXPECT_EQ(frameCount(0), 1u);
    EXPECT_EQ(frameCount(7), 1u);
    EXPECT_EQ(frameCount(8), 2u);   // 10 bytes with the CRC
    EXPECT_EQ(frameCount(12), 2u);  // 14
    EXPECT_EQ(frameCount(13), 3u);
    EXPECT_EQ(frameCount(29), 5u);
    EXPECT_EQ(frameCount(377), 55u);
}

// ---- the vectors, both ways --------------------------------------------------------------------

TEST(DronecanVectors, TransmitBitForBit) {
    for (const Vector& v : vectors()) {
        SCOPED_TRACE(v.name);
        const auto payload = hex(v.payload);
        const auto got = emit(txOf(v, payload));
        const auto want = framesOf(v);
        ASSERT_EQ(got.size(), want.size());
        EXPECT_EQ(frameCount(payload.size()), want.size());
        for (std::size_t i = 0; i < want.size(); ++i) {
            EXPECT_EQ(got[i], want[i]) << "frame " << i << ": got " << show(got[i]) << ", want " << show(want[i]);
        }
        // The same into a fixed array.
        std::array<CanFrame, 8> arr{};
        const TxResult r = encodeTransfer(txOf(v, payload), arr);
        ASSERT_TRUE(r.ok());
        ASSERT_EQ(r.frames, want.size());
        for (std::size_t i = 0; i < want.size(); ++i) EXPECT_EQ(arr[i], want[i]);
    }
}

TEST(DronecanVectors, ReassembleWithCrcAccepted) {
    for (const Vector& v : vectors()) {
        SCOPED_TRACE(v.name);
        Rx rx{v.kind == TransferKind::Message ? std::uint8_t{42} : v.destination};
        const auto frames = framesOf(v);
        const Fed fed = feedAll(rx, frames, 5000);
        ASSERT_EQ(fed.done.size(), 1u);
        for (std::size_t i = 0; i + 1 < frames.size(); ++i) EXPECT_EQ(fed.status[i], RxStatus::InProgress);
        EXPECT_EQ(fed.status.back(), RxStatus::Complete);
        const RxTransfer& t = fed.done[0];
        EXPECT_EQ(fed.payloads[0], hex(v.payload));
        EXPECT_EQ(t.kind, v.kind);
        EXPECT_EQ(t.dataTypeId, v.dataTypeId);
        EXPECT_EQ(t.source, v.source);
        EXPECT_EQ(t.destination, v.destination);
        EXPECT_EQ(t.transferId, v.transferId);
        EXPECT_EQ(t.priority, v.priority);
        EXPECT_EQ(t.timestampUs, 5000u);
        EXPECT_EQ(rx.counters().accepted, frames.size());
        EXPECT_EQ(rx.counters().transfers, 1u);
        EXPECT_EQ(rx.counters().total(), frames.size());
        EXPECT_EQ(rx.busySlots(), 0u);
    }
}

TEST(DronecanVectors, AllThroughOneReceiver) {
    // The vectors are 7 (sender, type, kind) pairs within 2 s: a slot each, none evicted.
    Reassembler<7, 400> rx{10};
    std::size_t frames = 0;
    for (const Vector& v : vectors()) {
        const Fed fed = feedAll(rx, framesOf(v));
        frames += v.frames.size();
        ASSERT_EQ(fed.done.size(), 1u) << v.name;
        EXPECT_EQ(fed.payloads[0], hex(v.payload)) << v.name;
    }
    EXPECT_EQ(rx.counters().transfers, vectors().size());
    EXPECT_EQ(rx.counters().refused(), 0u);
    EXPECT_EQ(rx.counters().total(), frames);
}

TEST(DronecanVectors, FirstFrameTimestampIsDelivered) {
    const Vector& v = vectors()[4];  // AhrsSolution, five frames
    Rx rx{42};
    const auto frames = framesOf(v);
    std::uint64_t now = 1'000'000;
    RxResult last{};
    for (const CanFrame& f : frames) {
        last = rx.feed(f, now, kTable);
        now += 100;
    }
    ASSERT_TRUE(last.complete());
    EXPECT_EQ(last.transfer.timestampUs, 1'000'000u);
}

// ---- long transfers and responses --------------------------------------------------------------

TEST(DronecanTransport, GetNodeInfoResponse377Bytes) {
    // A request from 127 to 10, answered with the largest response.
    Rx server{10};
    const Fed req = feedAll(server, framesOf(vectors()[7]));
    ASSERT_EQ(req.done.size(), 1u);
    const auto payload = pattern(377, 7);
    const TxTransfer resp = responseTo(req.done[0], 10, kSigGetNodeInfo, payload);
    EXPECT_EQ(resp.transferId, 9);
    EXPECT_EQ(resp.destination, 127);
    EXPECT_EQ(resp.priority, 24);
    const auto frames = emit(resp);
    ASSERT_EQ(frames.size(), 55u);
    for (std::size_t i = 0; i < frames.size(); ++i) {
        EXPECT_TRUE(frames[i].extended);
        EXPECT_EQ(frames[i].id, 0x18017F8Au);
        const Tail t = parseTail(frames[i].data[frames[i].dlc - 1u]);
        EXPECT_EQ(t.start, i == 0);
        EXPECT_EQ(t.end, i + 1 == frames.size());
        EXPECT_EQ(t.toggle, (i % 2) == 1);
        EXPECT_EQ(t.transferId, 9);
        if (i + 1 < frames.size()) {
            EXPECT_EQ(frames[i].dlc, 8);
        }
    }
    EXPECT_EQ(frames.back().dlc, (377 + 2) - 54 * 7 + 1);

    Rx client{127};
    const Fed got = feedAll(client, frames);
    ASSERT_EQ(got.done.size(), 1u);
    EXPECT_EQ(got.payloads[0], payload);
    EXPECT_EQ(got.done[0].kind, TransferKind::Response);
    EXPECT_EQ(got.done[0].source, 10);
    EXPECT_EQ(got.done[0].destination, 127);
    EXPECT_EQ(got.done[0].transferId, 9);
    EXPECT_EQ(client.counters().accepted, 55u);
}

TEST(DronecanTransport, VendorAttitudeTargetRoundTrip) {
    // fsmc.AttitudeTarget: 12 bytes, two frames, with the signature generated from its DSDL file.
    using T = AttitudeTarget;
    constexpr std::array<KnownType, 1> table{{{T::kDataTypeId, TransferKind::Message,
                                               {T::kSignature, static_cast<std::uint16_t>(T::kMaxBytes)}}}};
    const auto payload = pattern(T::kMaxBytes, 20720);
    const TxTransfer t{TransferKind::Message, T::kDataTypeId, T::kSignature, 16, 10, 0, 0, payload};
    const auto frames = emit(t);
    ASSERT_EQ(frames.size(), 2u);
    EXPECT_EQ(frames[0].id, composeMessageId(16, 20720, 10));  // the default ID, clear of dsdl/public_ids.txt
    Rx rx{42};
    const Fed fed = feedAll(rx, frames, 1000, TypeTable{table});
    ASSERT_EQ(fed.done.size(), 1u);
    EXPECT_EQ(fed.payloads[0], payload);
}

TEST(DronecanTx, RefusesInvalidTransfers) {
    const auto payload = pattern(20, 1);
    TxTransfer ok{TransferKind::Message, 1000, kSigAhrsSolution, 8, 10, 0, 1, payload};
    int calls = 0;
    auto count = [&](const CanFrame&) { ++calls; };
    auto bad = ok;
    bad.priority = 32;
    EXPECT_EQ(emitTransfer(bad, count).error, TxError::BadPriority);
    bad = ok;
    bad.transferId = 32;
    EXPECT_EQ(emitTransfer(bad, count).error, TxError::BadTransferId);
    bad = ok;
    bad.source = 0;
    EXPECT_EQ(emitTransfer(bad, count).error, TxError::BadNodeId);
    bad.source = 128;
    EXPECT_EQ(emitTransfer(bad, count).error, TxError::BadNodeId);
    bad = ok;
    bad.kind = TransferKind::Request;
    bad.dataTypeId = 256;
    bad.destination = 5;
    EXPECT_EQ(emitTransfer(bad, count).error, TxError::BadDataTypeId);
    bad.dataTypeId = 11;
    bad.destination = 0;
    EXPECT_EQ(emitTransfer(bad, count).error, TxError::BadNodeId);
    EXPECT_EQ(calls, 0);
    std::array<CanFrame, 3> small{};
    EXPECT_EQ(encodeTransfer(ok, small).error, TxError::BufferTooSmall);  // 22 bytes -> 4 frames
    EXPECT_TRUE(emitTransfer(ok, count).ok());
    EXPECT_EQ(calls, 4);
}

TEST(DronecanTx, SinkRefusalStopsTheTransfer) {
    const auto payload = pattern(40, 2);
    const TxTransfer t{TransferKind::Message, 1000, kSigAhrsSolution, 8, 10, 0, 1, payload};
    int sent = 0;
    const TxResult r = emitTransfer(t, [&](const CanFrame&) { return ++sent <= 2; });
    EXPECT_EQ(r.error, TxError::SinkRefused);
    EXPECT_EQ(r.frames, 2u);
    EXPECT_EQ(sent, 3);
    // A CanBus-style sink.
    int io = 0;
    const TxResult r2 = emitTransfer(t, [&](const CanFrame&) {
        return ++io == 1 ? hal::IoResult::Done : hal::IoResult::WouldBlock;
    });
    EXPECT_EQ(r2.error, TxError::SinkRefused);
    EXPECT_EQ(r2.frames, 1u);
    const TxResult r3 = emitTransfer(t, [](const CanFrame&) { return hal::IoResult::Done; });
    EXPECT_TRUE(r3.ok());
    EXPECT_EQ(r3.frames, frameCount(40));
}

// ---- refusals, one reason each ------------------------------------------------------------------

TEST(DronecanRx, FlippedToggleIsRefused) {
    auto frames = framesOf(vectors()[2]);  // ArrayCommand, 2 frames
    frames[1].data[7] ^= 0x20;
    Rx rx{42};
    const Fed fed = feedAll(rx, frames);
    EXPECT_TRUE(fed.done.empty());
    EXPECT_EQ(fed.status[1], RxStatus::BadToggle);
    EXPECT_EQ(rx.counters().badToggle, 1u);
    EXPECT_EQ(rx.counters().accepted, 1u);
    // A start frame with the toggle set.
    auto single = framesOf(vectors()[0]);
    single[0].data[7] ^= 0x20;
    EXPECT_EQ(rx.feed(single[0], 1000, kTable).status, RxStatus::BadToggle);
    EXPECT_EQ(rx.counters().badToggle, 2u);
    EXPECT_EQ(rx.counters().total(), 3u);
}

// The reassembler keeps the transfer it builds between frames (no zeroed result per frame): a
// result must still carry nothing of an earlier frame's transfer. A refusal before the type is
// known carries an empty transfer, a frame in progress its identifiers with no stamp and no
// payload, a complete transfer all of it.
void expectEmpty(const RxTransfer& t) {
    EXPECT_EQ(t.kind, TransferKind::Message);
    EXPECT_EQ(t.dataTypeId, 0u);
    EXPECT_EQ(t.source, 0u);
    EXPECT_EQ(t.destination, 0u);
    EXPECT_EQ(t.transferId, 0u);
    EXPECT_EQ(t.priority, 0u);
    EXPECT_EQ(t.timestampUs, 0u);
    EXPECT_TRUE(t.payload.empty());
}

TEST(DronecanRx, EachResultCarriesOnlyItsOwnFrame) {
    Rx rx{42};
    const auto single = framesOf(vectors()[0]);
    ASSERT_EQ(single.size(), 1u);
    const RxResult a = rx.feed(single[0], 1000, kTable);
    ASSERT_EQ(a.status, RxStatus::Complete);
    EXPECT_EQ(a.transfer.timestampUs, 1000u);
    EXPECT_EQ(std::vector<std::uint8_t>(a.transfer.payload.begin(), a.transfer.payload.end()), hex(vectors()[0].payload));
    CanFrame bad = single[0];
    bad.dlc = 0;
    const RxResult m = rx.feed(bad, 1100, kTable);
    EXPECT_EQ(m.status, RxStatus::Malformed);
    expectEmpty(m.transfer);
    auto none = [](std::uint16_t, TransferKind) -> std::optional<TypeInfo> { return std::nullopt; };
    const RxResult u = rx.feed(single[0], 1200, none);
    EXPECT_EQ(u.status, RxStatus::UnknownType);
    expectEmpty(u.transfer);
    // The multi-frame transfer: its first frame's result has the identifiers, no stamp, no payload.
    const auto multi = framesOf(vectors()[4]);
    ASSERT_GT(multi.size(), 2u);
    const RxResult first = rx.feed(multi[0], 2000, kTable);
    ASSERT_EQ(first.status, RxStatus::InProgress);
    EXPECT_EQ(first.transfer.timestampUs, 0u);
    EXPECT_TRUE(first.transfer.payload.empty());
    // A refusal after the type is known (the start frame again: BadToggle) likewise.
    const RxResult again = rx.feed(multi[0], 2050, kTable);
    EXPECT_EQ(again.status, RxStatus::BadToggle);
    EXPECT_EQ(again.transfer.timestampUs, 0u);
    EXPECT_TRUE(again.transfer.payload.empty());
    RxResult last{};
    for (std::size_t i = 1; i < multi.size(); ++i) {
        last = rx.feed(multi[i], 2100 + i, kTable);
        if (i + 1 < multi.size()) {
            EXPECT_EQ(last.status, RxStatus::InProgress);
            EXPECT_EQ(last.transfer.timestampUs, 0u);
            EXPECT_TRUE(last.transfer.payload.empty());
        }
    }
    ASSERT_EQ(last.status, RxStatus::Complete);
    EXPECT_EQ(last.transfer.timestampUs, 2000u);  // its first frame's
    EXPECT_EQ(std::vector<std::uint8_t>(last.transfer.payload.begin(), last.transfer.payload.end()), hex(vectors()[4].payload));
    EXPECT_EQ(first.transfer.kind, last.transfer.kind);
    EXPECT_EQ(first.transfer.dataTypeId, last.transfer.dataTypeId);
    EXPECT_EQ(first.transfer.source, last.transfer.source);
    EXPECT_EQ(first.transfer.destination, last.transfer.destination);
    EXPECT_EQ(first.transfer.transferId, last.transfer.transferId);
    EXPECT_EQ(first.transfer.priority, last.transfer.priority);
    EXPECT_NE(first.transfer.dataTypeId, a.transfer.dataTypeId);
}

TEST(DronecanRx, DuplicatedFrameIsRefusedAndTheTransferCompletes) {
    auto frames = framesOf(vectors()[4]);  // AhrsSolution
    frames.insert(frames.begin() + 2, frames[1]);  // frame 1 twice (a CAN retransmission)
    frames.insert(frames.begin() + 1, frames[0]);  // and the start frame twice
    Rx rx{42};
    const Fed fed = feedAll(rx, frames);
    ASSERT_EQ(fed.done.size(), 1u);
    EXPECT_EQ(fed.payloads[0], hex(vectors()[4].payload));
    EXPECT_EQ(rx.counters().badToggle, 2u);
    EXPECT_EQ(rx.counters().accepted, 5u);
    EXPECT_EQ(rx.counters().total(), 7u);
}

TEST(DronecanRx, MissingStartIsRefused) {
    auto frames = framesOf(vectors()[4]);
    frames.erase(frames.begin());
    Rx rx{42};
    const Fed fed = feedAll(rx, frames);
    EXPECT_TRUE(fed.done.empty());
    EXPECT_EQ(rx.counters().missingStart, 4u);
    EXPECT_EQ(rx.counters().total(), 4u);
}

TEST(DronecanRx, CorruptByteIsCrcMismatch) {
    auto frames = framesOf(vectors()[4]);
    frames[2].data[3] ^= 0x01;
    Rx rx{42};
    const Fed fed = feedAll(rx, frames);
    EXPECT_TRUE(fed.done.empty());
    EXPECT_EQ(fed.status.back(), RxStatus::CrcMismatch);
    EXPECT_EQ(rx.counters().crcMismatch, 1u);
    EXPECT_EQ(rx.counters().accepted, 4u);
    EXPECT_EQ(rx.counters().transfers, 0u);
    // A CRC byte itself.
    auto frames2 = framesOf(vectors()[6]);
    frames2[0].data[1] ^= 0x80;
    Rx rx2{10};
    EXPECT_TRUE(feedAll(rx2, frames2).done.empty());
    EXPECT_EQ(rx2.counters().crcMismatch, 1u);
    // The wrong signature (the lookup's) fails the same way.
    constexpr std::array<KnownType, 1> wrongSig{{{1000, TransferKind::Message, {kSigAhrsSolution ^ 0x100, 84}}}};
    Rx rx3{42};
    EXPECT_TRUE(feedAll(rx3, framesOf(vectors()[4]), 1000, TypeTable{wrongSig}).done.empty());
    EXPECT_EQ(rx3.counters().crcMismatch, 1u);
}

TEST(DronecanRx, TooLongIsOverlong) {
    // The type's maximum: 20 bytes for a 29-byte transfer; refused at frame 4 (5+7+7+7 > 20), the
    // last frame then has no transfer in progress.
    constexpr std::array<KnownType, 1> short20{{{1000, TransferKind::Message, {kSigAhrsSolution, 20}}}};
    Rx rx{42};
    const Fed fed = feedAll(rx, framesOf(vectors()[4]), 1000, TypeTable{short20});
    EXPECT_TRUE(fed.done.empty());
    EXPECT_EQ(fed.status[3], RxStatus::Overlong);
    EXPECT_EQ(fed.status[4], RxStatus::MissingStart);
    EXPECT_EQ(rx.counters().overlong, 1u);
    EXPECT_EQ(rx.counters().abandoned, 1u);
    EXPECT_EQ(rx.busySlots(), 0u);

    // The reassembler's buffer: 16 bytes, though the type takes 84.
    Reassembler<2, 16> tiny{42};
    const Fed fed2 = feedAll(tiny, framesOf(vectors()[4]));
    EXPECT_TRUE(fed2.done.empty());
    EXPECT_EQ(tiny.counters().overlong, 1u);
    EXPECT_EQ(fed2.status[2], RxStatus::Overlong);  // 5 + 7 + 7 > 16

    // A single frame longer than its type: ArmingStatus takes 1 byte.
    Rx rx3{42};
    EXPECT_EQ(rx3.feed(cansend("10044C1E#FFFFC0"), 1000, kTable).status, RxStatus::Overlong);
    // A GetNodeInfo request takes nothing.
    Rx rx4{10};
    EXPECT_EQ(rx4.feed(cansend("18018AFF#00C9"), 1000, kTable).status, RxStatus::Overlong);
    EXPECT_EQ(rx4.feed(cansend("18018AFF#C9"), 1000, kTable).status, RxStatus::Complete);
}

TEST(DronecanRx, UnknownTypeIsRefused) {
    constexpr std::array<KnownType, 1> onlyNodeStatus{{{341, TransferKind::Message, {kSigNodeStatus, 7}}}};
    Rx rx{42};
    const Fed fed = feedAll(rx, framesOf(vectors()[4]), 1000, TypeTable{onlyNodeStatus});
    EXPECT_TRUE(fed.done.empty());
    EXPECT_EQ(rx.counters().unknownType, 5u);
    // The kind matters: a GetSet response is not a request.
    constexpr std::array<KnownType, 1> getSetResponse{{{11, TransferKind::Response, {kSigGetSet, 371}}}};
    Rx rx2{10};
    EXPECT_TRUE(feedAll(rx2, framesOf(vectors()[6]), 1000, TypeTable{getSetResponse}).done.empty());
    EXPECT_EQ(rx2.counters().unknownType, 3u);
    // A lambda as the lookup.
    Rx rx3{42};
    auto none = [](std::uint16_t, TransferKind) -> std::optional<TypeInfo> { return std::nullopt; };
    EXPECT_EQ(rx3.feed(cansend(vectors()[0].frames[0]), 1000, none).status, RxStatus::UnknownType);
}

TEST(DronecanRx, AllSlotsBusyIsNoSlot) {
    Reassembler<2, 400> rx{42};
    // Three senders start an AhrsSolution; the third finds no slot.
    std::vector<std::vector<CanFrame>> senders;
    for (std::uint8_t src : {20, 21, 22}) {
        const auto payload = hex(vectors()[4].payload);
        TxTransfer t = txOf(vectors()[4], payload);
        t.source = src;
        senders.push_back(emit(t));
    }
    EXPECT_EQ(rx.feed(senders[0][0], 1000, kTable).status, RxStatus::InProgress);
    EXPECT_EQ(rx.feed(senders[1][0], 1000, kTable).status, RxStatus::InProgress);
    EXPECT_EQ(rx.busySlots(), 2u);
    EXPECT_EQ(rx.feed(senders[2][0], 1000, kTable).status, RxStatus::NoSlot);
    EXPECT_EQ(rx.counters().noSlot, 1u);
    // A single-frame transfer needs no slot.
    EXPECT_EQ(rx.feed(cansend(vectors()[0].frames[0]), 1000, kTable).status, RxStatus::Complete);
    // The two in progress still complete; the third's other frames have no start.
    int done = 0;
    for (std::size_t i = 1; i < senders[0].size(); ++i) {
        done += rx.feed(senders[0][i], 1000, kTable).complete() ? 1 : 0;
        done += rx.feed(senders[1][i], 1000, kTable).complete() ? 1 : 0;
        EXPECT_EQ(rx.feed(senders[2][i], 1000, kTable).status, RxStatus::MissingStart);
    }
    EXPECT_EQ(done, 2);
    EXPECT_EQ(rx.busySlots(), 0u);
    EXPECT_EQ(rx.counters().total(), 1u + 1u + 1u + 1u + 3u * 4u);
}

// The specification keeps a receiver state until its transfer-ID timeout: a full table refuses a
// new sender's multi-frame transfer (tableFull) instead of evicting an idle state, and delivers
// its single frames without a state (stateless).
TEST(DronecanRx, FullTableRefusesNewTransfersUntilTheTimeout) {
    Reassembler<2, 400> rx{42};
    std::vector<std::vector<CanFrame>> senders;
    for (std::uint8_t src : {20, 21, 22}) {
        const auto payload = hex(vectors()[4].payload);
        TxTransfer t = txOf(vectors()[4], payload);
        t.source = src;
        senders.push_back(emit(t));
    }
    ASSERT_EQ(senders[0].size(), 5u);
    EXPECT_EQ(feedAll(rx, senders[0], 1000).done.size(), 1u);
    EXPECT_EQ(feedAll(rx, senders[1], 1500).done.size(), 1u);
    EXPECT_EQ(rx.busySlots(), 0u);
    EXPECT_EQ(rx.usedSlots(), 2u);  // both idle, each keeping its sender's next transfer ID
    // Sender 22 at 1 s: no free slot, and the idle ones are not evicted.
    const Fed third = feedAll(rx, senders[2], 1'000'000);
    EXPECT_TRUE(third.done.empty());
    EXPECT_EQ(third.status[0], RxStatus::TableFull);
    for (std::size_t i = 1; i < 5; ++i) EXPECT_EQ(third.status[i], RxStatus::MissingStart);
    EXPECT_EQ(rx.counters().tableFull, 1u);
    EXPECT_EQ(rx.counters().noSlot, 0u);
    EXPECT_EQ(rx.counters().missingStart, 4u);
    // The kept state still refuses sender 20's repeat (the reason it is kept).
    EXPECT_EQ(rx.feed(senders[0][0], 1'000'000, kTable).status, RxStatus::WrongTransferId);
    // A single frame of a new sender (NodeStatus, node 10) is delivered without a state: its
    // repeat is delivered again, and both are counted.
    const CanFrame ns = cansend(vectors()[0].frames[0]);
    EXPECT_EQ(rx.feed(ns, 1'000'000, kTable).status, RxStatus::Complete);
    EXPECT_EQ(rx.feed(ns, 1'000'001, kTable).status, RxStatus::Complete);
    EXPECT_EQ(rx.counters().stateless, 2u);
    EXPECT_EQ(rx.counters().transfers, 4u);
    // At exactly 2 s after sender 20's transfer began its state is still kept; 1 µs later it is
    // forgotten (the timeout is "more than 2 s") and sender 22 takes its slot.
    EXPECT_EQ(rx.feed(senders[2][0], 1000 + kTransferIdTimeoutUs, kTable).status, RxStatus::TableFull);
    const Fed later = feedAll(rx, senders[2], 1001 + kTransferIdTimeoutUs);
    EXPECT_EQ(later.done.size(), 1u);
    EXPECT_EQ(later.done[0].source, 22u);
    EXPECT_EQ(rx.counters().tableFull, 2u);
    EXPECT_EQ(rx.counters().abandoned, 0u);  // nothing was in progress when it was refused
    EXPECT_EQ(rx.usedSlots(), 2u);           // sender 21's (1500 µs) and now 22's
    EXPECT_EQ(rx.counters().total(), 5u + 5u + 5u + 1u + 2u + 1u + 5u);
}

// The node's type table is a span over rows it owns: it may move a type to another ID between two
// frames (the FC when its parameter is written). Frames are looked up on arrival: the new ID is
// taken from the next frame on, frames of the old one are unknownType, and a transfer in progress
// under the old ID is dropped at its timeout and counted (abandoned).
TEST(DronecanRx, TableRowChangedBetweenPolls) {
    std::array<KnownType, 1> rows{{{1000, TransferKind::Message, {kSigAhrsSolution, 84}}}};
    const TypeTable table{rows};
    Reassembler<2, 400> rx{42};
    const auto payload = hex(vectors()[4].payload);
    const auto oldFrames = emit(txOf(vectors()[4], payload));  // ID 1000
    TxTransfer moved = txOf(vectors()[4], payload);
    moved.dataTypeId = 20720;
    const auto newFrames = emit(moved);
    // Two frames under the old ID, then the row moves.
    EXPECT_EQ(rx.feed(oldFrames[0], 1000, table).status, RxStatus::InProgress);
    EXPECT_EQ(rx.feed(oldFrames[1], 1000, table).status, RxStatus::InProgress);
    rows[0].dataTypeId = 20720;
    for (std::size_t i = 2; i < 5; ++i) EXPECT_EQ(rx.feed(oldFrames[i], 2000, table).status, RxStatus::UnknownType);
    const Fed got = feedAll(rx, newFrames, 3000, table);
    ASSERT_EQ(got.done.size(), 1u);
    EXPECT_EQ(got.done[0].dataTypeId, 20720u);
    EXPECT_EQ(got.payloads[0], payload);
    EXPECT_TRUE(isMessageId(got.done[0], 20720));
    EXPECT_FALSE(isMessageId(got.done[0], 1000));
    EXPECT_EQ(rx.busySlots(), 1u);  // the old ID's transfer, waiting for frames that are refused
    rx.expire(1000 + kTransferIdTimeoutUs);
    EXPECT_EQ(rx.counters().abandoned, 0u);
    rx.expire(1001 + kTransferIdTimeoutUs);
    EXPECT_EQ(rx.counters().abandoned, 1u);
    EXPECT_EQ(rx.busySlots(), 0u);
    EXPECT_EQ(rx.counters().unknownType, 3u);
    EXPECT_EQ(rx.counters().accepted, 2u + 5u);
    EXPECT_EQ(rx.counters().total(), 10u);
}

TEST(DronecanRx, NotForUsAndMalformed) {
    const auto getSet = framesOf(vectors()[6]);  // to node 10
    Rx other{11};
    EXPECT_TRUE(feedAll(other, getSet).done.empty());
    EXPECT_EQ(other.counters().notForUs, 3u);
    Rx anonymousNode{0};
    EXPECT_EQ(anonymousNode.feed(getSet[0], 1000, kTable).status, RxStatus::NotForUs);
    EXPECT_EQ(anonymousNode.feed(cansend(vectors()[0].frames[0]), 1000, kTable).status, RxStatus::Complete);

    Rx rx{10};
    CanFrame std11 = cansend(vectors()[0].frames[0]);
    std11.extended = false;
    std11.id = 0x155;
    EXPECT_EQ(rx.feed(std11, 1000, kTable).status, RxStatus::Malformed);
    CanFrame empty = cansend(vectors()[0].frames[0]);
    empty.dlc = 0;
    EXPECT_EQ(rx.feed(empty, 1000, kTable).status, RxStatus::Malformed);
    CanFrame dlc9 = cansend(vectors()[0].frames[0]);
    dlc9.dlc = 9;
    EXPECT_EQ(rx.feed(dlc9, 1000, kTable).status, RxStatus::Malformed);
    // A first frame that is not full.
    EXPECT_EQ(rx.feed(cansend("0803F20A#D3C6000285"), 1000, kTable).status, RxStatus::Malformed);
    // An anonymous frame that is not a single-frame transfer.
    EXPECT_EQ(rx.feed(cansend("1EAAF100#0102030405060781"), 1000, kTable).status, RxStatus::Malformed);
    // A service frame from node 0.
    EXPECT_EQ(rx.feed(cansend("18018A80#C9"), 1000, kTable).status, RxStatus::Malformed);
    EXPECT_EQ(rx.counters().malformed, 6u);
    EXPECT_EQ(rx.counters().total(), 6u);
}

TEST(DronecanRx, AnonymousSingleFrameIsDelivered) {
    constexpr std::array<KnownType, 1> anon{{{1, TransferKind::Message, {0x0B2A812620A11D40ull, 7}}}};
    Rx rx{42};
    const CanFrame f = cansend("1EAAF100#0102030405C0");  // type ID low bits 1
    RxResult r = rx.feed(f, 1000, TypeTable{anon});
    ASSERT_TRUE(r.complete());
    EXPECT_EQ(r.transfer.source, 0);
    EXPECT_EQ(r.transfer.dataTypeId, 1);
    EXPECT_EQ(bytesOf(r.transfer.payload), hex("0102030405"));
    // No transfer-ID memory for anonymous senders (they share source 0): the same again is taken.
    EXPECT_TRUE(rx.feed(f, 1000, TypeTable{anon}).complete());
}

TEST(DronecanRx, WrongTransferId) {
    // A continuation with another transfer ID than the one in progress.
    auto frames = framesOf(vectors()[4]);  // transfer ID 1
    Rx rx{42};
    EXPECT_EQ(rx.feed(frames[0], 1000, kTable).status, RxStatus::InProgress);
    CanFrame other = frames[1];
    other.data[7] = static_cast<std::uint8_t>((other.data[7] & 0xE0) | 2);
    EXPECT_EQ(rx.feed(other, 1000, kTable).status, RxStatus::WrongTransferId);
    // The transfer goes on.
    for (std::size_t i = 1; i < frames.size(); ++i) (void)rx.feed(frames[i], 1000, kTable);
    EXPECT_EQ(rx.counters().transfers, 1u);
    // The whole transfer again (a repeat of the last transfer ID) is refused at its start.
    const Fed again = feedAll(rx, frames);
    EXPECT_TRUE(again.done.empty());
    EXPECT_EQ(again.status[0], RxStatus::WrongTransferId);
    EXPECT_EQ(rx.counters().wrongTransferId, 2u);
    EXPECT_EQ(rx.counters().missingStart, 4u);
    // A repeated single frame too.
    const CanFrame ns = cansend(vectors()[0].frames[0]);
    EXPECT_EQ(rx.feed(ns, 1000, kTable).status, RxStatus::Complete);
    EXPECT_EQ(rx.feed(ns, 1000, kTable).status, RxStatus::WrongTransferId);
    EXPECT_EQ(rx.counters().total(), 1u + 1u + 4u + 5u + 2u);
}

TEST(DronecanRx, NewStartSupersedesTransferInProgress) {
    const auto payload = hex(vectors()[4].payload);
    TxTransfer t = txOf(vectors()[4], payload);
    const auto first = emit(t);
    t.transferId = 2;
    const auto second = emit(t);
    Rx rx{42};
    (void)rx.feed(first[0], 1000, kTable);
    (void)rx.feed(first[1], 1000, kTable);
    const Fed fed = feedAll(rx, second);
    ASSERT_EQ(fed.done.size(), 1u);
    EXPECT_EQ(fed.done[0].transferId, 2);
    EXPECT_EQ(rx.counters().abandoned, 1u);
    // The rest of the first: wrong transfer ID (its ID is the previous one) / no start.
    EXPECT_EQ(rx.feed(first[2], 1000, kTable).status, RxStatus::MissingStart);
}

// ---- concurrency, time, transfer-ID wrap --------------------------------------------------------

TEST(DronecanRx, InterleavedTransfersFromTwoSources) {
    const auto p20 = pattern(60, 20);
    const auto p21 = pattern(84, 21);
    TxTransfer a{TransferKind::Message, 1000, kSigAhrsSolution, 8, 20, 0, 4, p20};
    TxTransfer b{TransferKind::Message, 1000, kSigAhrsSolution, 8, 21, 0, 4, p21};
    const auto fa = emit(a);
    const auto fb = emit(b);
    // And a third transfer from source 20 of another type, interleaved too.
    const auto p20b = pattern(30, 99);
    TxTransfer c{TransferKind::Message, 1010, kSigArrayCommand, 8, 20, 0, 17, p20b};
    const auto fc = emit(c);
    std::vector<CanFrame> mixed;
    for (std::size_t i = 0; i < fa.size() || i < fb.size() || i < fc.size(); ++i) {
        if (i < fb.size()) mixed.push_back(fb[i]);
        if (i < fa.size()) mixed.push_back(fa[i]);
        if (i < fc.size()) mixed.push_back(fc[i]);
    }
    Rx rx{42};
    const Fed fed = feedAll(rx, mixed);
    ASSERT_EQ(fed.done.size(), 3u);
    for (std::size_t i = 0; i < fed.done.size(); ++i) {
        const RxTransfer& t = fed.done[i];
        if (t.source == 20 && t.dataTypeId == 1000) EXPECT_EQ(fed.payloads[i], p20);
        else if (t.source == 21) EXPECT_EQ(fed.payloads[i], p21);
        else EXPECT_EQ(fed.payloads[i], p20b);
    }
    EXPECT_EQ(rx.counters().accepted, mixed.size());
    EXPECT_EQ(rx.counters().refused(), 0u);
}

TEST(DronecanRx, StateForgottenAfterTwoSeconds) {
    const auto frames = framesOf(vectors()[4]);
    // Frames 2..5 more than 2 s after the first: the transfer is dropped.
    Rx rx{42};
    EXPECT_EQ(rx.feed(frames[0], 0, kTable).status, RxStatus::InProgress);
    EXPECT_EQ(rx.feed(frames[1], 1'000'000, kTable).status, RxStatus::InProgress);
    for (std::size_t i = 2; i < frames.size(); ++i) {
        EXPECT_EQ(rx.feed(frames[i], 2'000'001, kTable).status, RxStatus::MissingStart);
    }
    EXPECT_EQ(rx.counters().abandoned, 1u);
    EXPECT_EQ(rx.busySlots(), 0u);
    // Exactly 2 s is still in time.
    Rx rx2{42};
    (void)rx2.feed(frames[0], 0, kTable);
    RxResult last{};
    for (std::size_t i = 1; i < frames.size(); ++i) last = rx2.feed(frames[i], 2'000'000, kTable);
    EXPECT_TRUE(last.complete());
    // A repeat of the last transfer is refused within 2 s, taken after (the sender is forgotten).
    EXPECT_EQ(rx2.feed(frames[0], 2'000'000, kTable).status, RxStatus::WrongTransferId);
    EXPECT_EQ(rx2.feed(frames[0], 2'000'001, kTable).status, RxStatus::InProgress);
    // expire() without a frame drops the one in progress.
    rx2.expire(4'000'002);
    EXPECT_EQ(rx2.busySlots(), 0u);
    EXPECT_EQ(rx2.counters().abandoned, 1u);
}

TEST(DronecanTransport, TransferIdWrapsAt32) {
    TransferIdMap<16> ids;
    Rx rx{42};
    const auto payload = hex(vectors()[0].payload);
    std::vector<std::uint8_t> seen;
    std::uint64_t now = 0;
    for (int k = 0; k < 70; ++k) {
        const auto id = ids.next(TransferKind::Message, 341, 0, now);
        ASSERT_TRUE(id.has_value());
        const TxTransfer t{TransferKind::Message, 341, kSigNodeStatus, 16, 10, 0, *id, payload};
        const auto frames = emit(t);
        const RxResult r = rx.feed(frames[0], now, kTable);
        ASSERT_TRUE(r.complete()) << "transfer " << k << " id " << int(*id);
        seen.push_back(r.transfer.transferId);
        now += 100'000;
    }
    for (int k = 0; k < 70; ++k) EXPECT_EQ(seen[static_cast<std::size_t>(k)], k % 32);
    // Multi-frame transfers across the wrap too.
    const auto big = pattern(50, 3);
    for (std::uint8_t id : {30, 31, 0, 1}) {
        const TxTransfer t{TransferKind::Message, 1000, kSigAhrsSolution, 8, 20, 0, id, big};
        const Fed fed = feedAll(rx, emit(t), now);
        ASSERT_EQ(fed.done.size(), 1u) << int(id);
        EXPECT_EQ(fed.done[0].transferId, id);
    }
    EXPECT_EQ(rx.counters().refused(), 0u);
}

TEST(DronecanTx, TransferIdMapPerDescriptor) {
    TransferIdMap<4> ids;
    EXPECT_EQ(ids.next(TransferKind::Message, 341, 0, 0), 0);
    EXPECT_EQ(ids.next(TransferKind::Message, 341, 77, 0), 1);  // a message has no destination
    EXPECT_EQ(ids.next(TransferKind::Request, 11, 10, 0), 0);
    EXPECT_EQ(ids.next(TransferKind::Request, 11, 11, 0), 0);   // another destination
    EXPECT_EQ(ids.next(TransferKind::Request, 11, 10, 0), 1);
    EXPECT_EQ(ids.next(TransferKind::Message, 11, 0, 0), 0);    // another kind
    EXPECT_EQ(ids.peek(TransferKind::Request, 11, 10), 2);
    EXPECT_EQ(ids.size(), 4u);
    // Full: refused while every entry was used within 2 s, then the stalest is reused.
    EXPECT_FALSE(ids.next(TransferKind::Message, 1000, 0, 1'000'000).has_value());
    EXPECT_EQ(ids.refusals(), 1u);
    (void)ids.next(TransferKind::Message, 341, 0, 1'500'000);
    EXPECT_EQ(ids.next(TransferKind::Message, 1000, 0, 2'000'001), 0);
    EXPECT_EQ(ids.size(), 4u);
    EXPECT_EQ(ids.peek(TransferKind::Message, 341, 0), 3);  // the recently used one survived
    // A response takes its request's ID: the map has none.
    EXPECT_FALSE(ids.next(TransferKind::Response, 1, 127, 0).has_value());
}

// ---- the counter invariant over a hostile stream -----------------------------------------------

TEST(DronecanRx, EveryFrameCountedOnce) {
    // The vectors' frames and long transfers, duplicated, dropped, corrupted, reordered.
    std::vector<CanFrame> pool;
    for (const Vector& v : vectors()) {
        for (const CanFrame& f : framesOf(v)) pool.push_back(f);
    }
    for (std::uint8_t src = 1; src < 6; ++src) {
        const auto p = pattern(20u + 60u * src, src);
        TxTransfer t{TransferKind::Message, 1000, kSigAhrsSolution, 8, src, 0, src, p};
        for (const CanFrame& f : emit(t)) pool.push_back(f);
    }
    std::uint32_t seed = 12345;
    auto rnd = [&] {
        seed = seed * 1103515245u + 12345u;
        return seed >> 8;
    };
    Reassembler<3, 128> rx{10};
    std::array<std::uint64_t, 256> byStatus{};  // indexed by RxStatus
    std::uint64_t now = 0;
    std::uint64_t fed = 0;
    std::uint64_t completes = 0;
    for (int k = 0; k < 20000; ++k) {
        CanFrame f = pool[rnd() % pool.size()];
        switch (rnd() % 8) {
            case 0: f.data[rnd() % 8] ^= static_cast<std::uint8_t>(1u << (rnd() % 8)); break;
            case 1: f.dlc = static_cast<std::uint8_t>(rnd() % 10); break;
            case 2: f.id ^= 1u << (rnd() % 29); break;
            case 3: f.extended = (rnd() % 4) != 0; break;
            default: break;
        }
        now += rnd() % 50'000;
        const RxResult r = rx.feed(f, now, kTable);
        ++fed;
        ++byStatus[static_cast<std::size_t>(r.status)];
        if (r.complete()) {
            ++completes;
            const auto info = kTable(r.transfer.dataTypeId, r.transfer.kind);
            ASSERT_TRUE(info.has_value());
            EXPECT_LE(r.transfer.payload.size(), info->maxPayload);
            EXPECT_LE(r.transfer.payload.size(), 128u);
        }
        ASSERT_EQ(rx.counters().total(), fed);
    }
    const RxCounters& c = rx.counters();
    EXPECT_EQ(c.total(), 20000u);
    EXPECT_EQ(c.transfers, completes);
    EXPECT_EQ(c.accepted, byStatus[0] + byStatus[1]);
    EXPECT_EQ(c.notForUs, byStatus[2]);
    EXPECT_EQ(c.malformed, byStatus[3]);
    EXPECT_EQ(c.unknownType, byStatus[4]);
    EXPECT_EQ(c.missingStart, byStatus[5]);
    EXPECT_EQ(c.badToggle, byStatus[6]);
    EXPECT_EQ(c.wrongTransferId, byStatus[7]);
    EXPECT_EQ(c.crcMismatch, byStatus[8]);
    EXPECT_EQ(c.overlong, byStatus[9]);
    EXPECT_EQ(c.noSlot, byStatus[10]);
    EXPECT_EQ(c.tableFull, byStatus[11]);
    EXPECT_EQ(c.otherInterface, byStatus[12]);
    // The stream is hostile enough to reach every outcome but noSlot (3 slots, few senders).
    for (std::size_t s = 0; s < 10; ++s) EXPECT_GT(byStatus[s], 0u) << "status " << s;
    EXPECT_GT(completes, 100u);
}

// ---- promiscuous reception (a bus monitor: fsmc-log --protocol dronecan) ------------------------

TEST(DronecanPromiscuous, TakesServiceFramesBetweenAnyNodes) {
    auto rx = Reassembler<7, 400>::promiscuous();  // a slot per (sender, destination, type, kind)
    EXPECT_TRUE(rx.isPromiscuous());
    EXPECT_EQ(rx.localNode(), 0u);
    std::vector<CanFrame> all;
    for (const Vector& v : vectors()) {
        const auto f = framesOf(v);
        all.insert(all.end(), f.begin(), f.end());
    }
    const Fed fed = feedAll(rx, all);
    ASSERT_EQ(fed.done.size(), vectors().size());
    for (std::size_t i = 0; i < vectors().size(); ++i) {
        const Vector& v = vectors()[i];
        SCOPED_TRACE(v.name);
        EXPECT_EQ(fed.done[i].kind, v.kind);
        EXPECT_EQ(fed.done[i].dataTypeId, v.dataTypeId);
        EXPECT_EQ(fed.done[i].source, v.source);
        EXPECT_EQ(fed.done[i].destination, v.destination);
        EXPECT_EQ(fed.done[i].transferId, v.transferId);
        EXPECT_EQ(fed.payloads[i], hex(v.payload));
    }
    EXPECT_EQ(rx.counters().notForUs, 0u);
    EXPECT_EQ(rx.counters().refused(), 0u);
    EXPECT_EQ(rx.counters().total(), all.size());
}

TEST(DronecanPromiscuous, ARealNodeIsUnchanged) {
    // Node 10 takes the requests addressed to it; node 5 and an anonymous node (0) refuse them.
    for (const std::uint8_t node : {std::uint8_t{0}, std::uint8_t{5}, std::uint8_t{10}}) {
        Rx rx(node);
        EXPECT_FALSE(rx.isPromiscuous());
        const Fed fed = feedAll(rx, framesOf(vectors()[6]));  // GetSet request 127 -> 10
        if (node == 10) {
            EXPECT_EQ(fed.done.size(), 1u);
            EXPECT_EQ(rx.counters().notForUs, 0u);
        } else {
            EXPECT_TRUE(fed.done.empty());
            EXPECT_EQ(rx.counters().notForUs, 3u);
        }
    }
}

TEST(DronecanPromiscuous, KeepsTransfersToDifferentDestinationsApart) {
    // Node 127 sends the same multi-frame request, same transfer ID, to nodes 10 and 11,
    // interleaved frame by frame: a slot per destination, so both complete.
    const Vector& v = vectors()[6];
    const auto payload = hex(v.payload);
    TxTransfer to10 = txOf(v, payload);
    TxTransfer to11 = to10;
    to11.destination = 11;
    const auto a = emit(to10);
    const auto b = emit(to11);
    ASSERT_EQ(a.size(), b.size());
    ASSERT_GT(a.size(), 1u);
    std::vector<CanFrame> mixed;
    for (std::size_t i = 0; i < a.size(); ++i) {
        mixed.push_back(a[i]);
        mixed.push_back(b[i]);
    }
    auto rx = Rx::promiscuous();
    const Fed fed = feedAll(rx, mixed);
    ASSERT_EQ(fed.done.size(), 2u);
    EXPECT_EQ(fed.done[0].destination, 10u);
    EXPECT_EQ(fed.done[1].destination, 11u);
    EXPECT_EQ(fed.payloads[0], payload);
    EXPECT_EQ(fed.payloads[1], payload);
    EXPECT_EQ(rx.counters().refused(), 0u);
    // A repeat of the request to 10 is still refused (its slot remembers the transfer ID).
    EXPECT_EQ(rx.feed(a[0], 1000, kTable).status, RxStatus::WrongTransferId);
}

// ---- redundant interfaces ----------------------------------------------------------------------

/// Feed `frames` from interface `iface` at `nowUs` into `rx`; appends to `out`.
void feedFrom(Rx& rx, const std::vector<CanFrame>& frames, std::uint8_t iface, std::uint64_t nowUs, Fed& out) {
    for (const CanFrame& f : frames) {
        const RxResult r = rx.feed(f, nowUs, kTable, iface);
        out.status.push_back(r.status);
        if (r.complete()) {
            out.done.push_back(r.transfer);
            out.payloads.push_back(bytesOf(r.transfer.payload));
        }
    }
}

TEST(DronecanRedundant, DuplicatesFromTwoInterfacesGiveEachTransferOnce) {
    // 40 ahrs.Solution (5 frames) and 40 single-frame RawCommand, every 2 ms, each on both
    // interfaces (the copy from interface 1 a few µs later): every transfer once, through the ID's wrap.
    Rx rx{42};
    Fed fed;
    std::uint64_t copies = 0;
    for (std::uint8_t k = 0; k < 40; ++k) {
        const auto p = pattern(29, k);
        const auto q = pattern(7, 100u + k);
        const TxTransfer a{TransferKind::Message, 1000, kSigAhrsSolution, 8, 20, 0, static_cast<std::uint8_t>(k & 31u), p};
        const TxTransfer b{TransferKind::Message, 1030, kSigRawCommand, 8, 10, 0, static_cast<std::uint8_t>(k & 31u), q};
        const std::uint64_t t = 10'000u + 2'000u * k;
        for (const auto& frames : {emit(a), emit(b)}) {
            feedFrom(rx, frames, 0, t, fed);
            feedFrom(rx, frames, 1, t + 5, fed);
            copies += frames.size();
        }
    }
    ASSERT_EQ(fed.done.size(), 80u);
    EXPECT_EQ(rx.counters().transfers, 80u);
    EXPECT_EQ(rx.counters().otherInterface, copies);  // every copy from interface 1, 40 * (5 + 1)
    EXPECT_EQ(copies, 240u);
    EXPECT_EQ(rx.counters().refused(), copies);
    EXPECT_EQ(rx.counters().total(), 2 * copies);
    EXPECT_EQ(rx.listensTo(20, 1000), 0);
}

TEST(DronecanRedundant, InterleavedMultiFrameCopiesReassemble) {
    // The two copies' frames alternate, the one from interface 1 first: the slot is claimed by
    // interface 1 (the first to come), interface 0's frames are dropped, the payload is whole.
    Rx rx{42};
    Fed fed;
    const auto p = pattern(60, 7);
    const TxTransfer a{TransferKind::Message, 1000, kSigAhrsSolution, 8, 20, 0, 3, p};
    const auto f = emit(a);
    ASSERT_EQ(f.size(), 9u);
    for (std::size_t i = 0; i < f.size(); ++i) {
        feedFrom(rx, {f[i]}, 1, 1000, fed);
        feedFrom(rx, {f[i]}, 0, 1000, fed);
    }
    ASSERT_EQ(fed.done.size(), 1u);
    EXPECT_EQ(fed.payloads[0], p);
    EXPECT_EQ(rx.listensTo(20, 1000), 1);
    EXPECT_EQ(rx.counters().otherInterface, 9u);
    EXPECT_EQ(rx.counters().accepted, 9u);
    // The next transfer comes on interface 0 first, its frames interleaved with interface 1's:
    // still interface 1's (0 µs of silence), the payload whole again.
    const auto p2 = pattern(60, 8);
    const auto f2 = emit(TxTransfer{TransferKind::Message, 1000, kSigAhrsSolution, 8, 20, 0, 4, p2});
    for (std::size_t i = 0; i < f2.size(); ++i) {
        feedFrom(rx, {f2[i]}, 0, 3000, fed);
        feedFrom(rx, {f2[i]}, 1, 3000, fed);
    }
    ASSERT_EQ(fed.done.size(), 2u);
    EXPECT_EQ(fed.payloads[1], p2);
    EXPECT_EQ(rx.counters().otherInterface, 18u);
    EXPECT_EQ(rx.counters().abandoned, 0u);
}

TEST(DronecanRedundant, SwitchesWhenItsInterfaceIsSilentForTheTransferInterval) {
    Rx rx{42};
    Fed fed;
    auto solution = [](std::uint8_t tid) {
        return emit(TxTransfer{TransferKind::Message, 1000, kSigAhrsSolution, 8, 20, 0, tid, pattern(29, tid)});
    };
    // Ten transfers every 2 ms on both interfaces: the slot listens to 0, its interval 2 ms.
    std::uint64_t t = 100'000;
    std::uint8_t tid = 0;
    for (; tid < 10; ++tid, t += 2'000) {
        feedFrom(rx, solution(tid), 0, t, fed);
        feedFrom(rx, solution(tid), 1, t, fed);
    }
    ASSERT_EQ(fed.done.size(), 10u);
    EXPECT_EQ(rx.switchDelayUs(20, 1000), 2'000u);
    // Interface 0 goes silent after transfer 9 (started at t - 2 ms). Transfer 10 comes on 1 only,
    // exactly 2 ms after: not more than the delay, dropped.
    feedFrom(rx, solution(tid), 1, t, fed);
    EXPECT_EQ(fed.done.size(), 10u);
    EXPECT_EQ(fed.status.back(), RxStatus::OtherInterface);
    EXPECT_EQ(rx.listensTo(20, 1000), 0);
    ++tid;
    t += 2'000;
    // Transfer 11, 4 ms after its interface's last: the slot switches to interface 1.
    feedFrom(rx, solution(tid), 1, t, fed);
    ASSERT_EQ(fed.done.size(), 11u);
    EXPECT_EQ(fed.done.back().transferId, 11u);
    EXPECT_EQ(rx.listensTo(20, 1000), 1);
    // A late copy of 11 from interface 0, and interface 0 coming back with 12: dropped, the slot
    // stays with 1 (which has not been silent).
    feedFrom(rx, solution(tid), 0, t + 100, fed);
    EXPECT_EQ(fed.status.back(), RxStatus::OtherInterface);
    ++tid;
    t += 2'000;
    feedFrom(rx, solution(tid), 0, t, fed);
    feedFrom(rx, solution(tid), 1, t + 3, fed);
    ASSERT_EQ(fed.done.size(), 12u);
    EXPECT_EQ(rx.listensTo(20, 1000), 1);
    // The delay is the slot's estimate of the transfer interval: 2 ms, the 4 ms gap weighted 1/8
    // (2250), then interface 1's 2003 us: (7 * 2250 + 2003) / 8 = 2219 us.
    EXPECT_EQ(rx.switchDelayUs(20, 1000), 2'219u);
}

TEST(DronecanRedundant, ARepeatedTransferNeverSwitches) {
    // Interface 0 silent for 10 ms, then interface 1 brings the copy of the last transfer again
    // (its ID is the previous one): not a new transfer, dropped; the next ID switches.
    Rx rx{42};
    Fed fed;
    auto single = [](std::uint8_t tid) {
        return emit(TxTransfer{TransferKind::Message, 1030, kSigRawCommand, 8, 10, 0, tid, pattern(7, tid)});
    };
    feedFrom(rx, single(5), 0, 1'000, fed);
    feedFrom(rx, single(6), 0, 3'000, fed);
    feedFrom(rx, single(6), 1, 13'000, fed);
    EXPECT_EQ(fed.done.size(), 2u);
    EXPECT_EQ(fed.status.back(), RxStatus::OtherInterface);
    feedFrom(rx, single(7), 1, 13'100, fed);
    EXPECT_EQ(fed.done.size(), 3u);
    EXPECT_EQ(rx.listensTo(10, 1030), 1);
}

TEST(DronecanRedundant, WithoutAnIntervalTheSwitchWaitsForTheTransferIdTimeout) {
    // One transfer seen: no interval yet, the delay is the 2 s transfer-ID timeout; after it the
    // slot is forgotten and the other interface's transfer is taken.
    Rx rx{42};
    Fed fed;
    auto single = [](std::uint8_t tid) {
        return emit(TxTransfer{TransferKind::Message, 1030, kSigRawCommand, 8, 10, 0, tid, pattern(7, tid)});
    };
    feedFrom(rx, single(0), 0, 1'000, fed);
    EXPECT_EQ(rx.switchDelayUs(10, 1030), kTransferIdTimeoutUs);
    feedFrom(rx, single(1), 1, 1'000'000, fed);
    EXPECT_EQ(fed.status.back(), RxStatus::OtherInterface);
    feedFrom(rx, single(2), 1, 2'001'001, fed);
    EXPECT_EQ(fed.done.size(), 2u);
    EXPECT_EQ(rx.listensTo(10, 1030), 1);
}

}  // namespace

// ---- NodeIo: configured IDs, deadlines, refused frames (a fake bus) -----------------------------

namespace {

/// A bus that records what it is given, refuses the frames it is told to, and hands back frames
/// queued for receive.
class FakeBus : public hal::CanBus {
public:
    hal::IoResult send(const CanFrame& f) noexcept override { return take(f, 0); }
    hal::IoResult sendBy(const CanFrame& f, std::uint64_t deadlineUs) noexcept override { return take(f, deadlineUs); }
    hal::IoResult receive(CanFrame& f) noexcept override {
        if (rx.empty()) return hal::IoResult::WouldBlock;
        f = rx.front();
        rx.pop_front();
        return hal::IoResult::Done;
    }
    [[nodiscard]] const hal::BusCounters& counters() const noexcept override { return c; }

    std::vector<CanFrame> sent;
    std::vector<std::uint64_t> deadlines;  ///< 0: send() (no deadline)
    std::size_t refuseFrom = ~std::size_t{0};  ///< refuse the frame with this index and every later one
    hal::IoResult refusal = hal::IoResult::WouldBlock;
    std::deque<CanFrame> rx;
    hal::BusCounters c{};

private:
    hal::IoResult take(const CanFrame& f, std::uint64_t deadlineUs) noexcept {
        if (offered++ >= refuseFrom) return refusal;
        sent.push_back(f);
        deadlines.push_back(deadlineUs);
        ++c.txFrames;
        return hal::IoResult::Done;
    }
    std::size_t offered = 0;
};

constexpr std::array<KnownType, 1> kAttitudeRow{{messageType<AttitudeTarget>()}};

}  // namespace

TEST(DronecanNodeIo, PublishAsSendsAtTheConfiguredIdAndIsMessageIdTellsIt) {
    FakeBus bus;
    NodeIo<> io(bus, 127, kAttitudeRow);
    const AttitudeTarget m{0.3f, 0.7f, 1.2f};
    ASSERT_TRUE(io.publish(m, 16, 1000));           // 20720, the map's transfer ID 0
    ASSERT_TRUE(io.publishAs(m, 20555, 16, 1000));  // 20555: its own transfer ID 0
    ASSERT_TRUE(io.publishAs(m, 20555, 16, 2000));  // 20555: 1
    ASSERT_TRUE(io.publish(m, 16, 3000));           // 20720: 1
    ASSERT_EQ(bus.sent.size(), 8u);  // 12 bytes + CRC: two frames each
    EXPECT_EQ(bus.sent[0].id, 0x1050F07Fu);  // priority 16, ID 20720 (the default) = 0x50F0, node 127
    EXPECT_EQ(bus.sent[2].id, 0x10504B7Fu);  // ID 20555 = 0x504B
    EXPECT_EQ(show(bus.sent[0]).substr(13, 10), "9A99993E33");  // float32 0.3 after the CRC
    // The same payload and CRC (the signature is the type's, not the ID's): only the ID differs.
    for (std::size_t k = 0; k < 2; ++k) EXPECT_EQ(show(bus.sent[k]).substr(9), show(bus.sent[k + 2]).substr(9));
    // The transfer-ID map counts per data type ID, as the specification keys transfer IDs.
    EXPECT_EQ(bus.sent[1].data[7], 0x60);  // the last frame's tail: end | toggle 1 | transfer ID 0
    EXPECT_EQ(bus.sent[3].data[7] & 0x1F, 0);
    EXPECT_EQ(bus.sent[5].data[7] & 0x1F, 1);
    EXPECT_EQ(bus.sent[7].data[7] & 0x1F, 1);
    EXPECT_EQ(bus.sent[7].id, 0x1050F07Fu);
    EXPECT_EQ(io.txCounters().transfers, 4u);

    // A receiver whose row was moved to 20555 between two polls takes the moved frames only.
    std::array<KnownType, 1> rows{messageType<AttitudeTarget>()};
    FakeBus rxBus;
    NodeIo<> node(rxBus, 10, rows);
    for (std::size_t k = 0; k < 4; ++k) rxBus.rx.push_back(bus.sent[k]);
    std::vector<RxTransfer> got;
    node.poll(5000, [&](const RxTransfer& t) { got.push_back(t); });
    ASSERT_EQ(got.size(), 1u);
    EXPECT_TRUE(isMessageId(got[0], 20720));
    EXPECT_TRUE(isMessage<AttitudeTarget>(got[0]));
    rows[0].dataTypeId = 20555;
    for (std::size_t k = 2; k < 4; ++k) rxBus.rx.push_back(bus.sent[k]);  // 20555 again (its transfer ID 0)
    for (std::size_t k = 4; k < 6; ++k) rxBus.rx.push_back(bus.sent[k]);  // 20555, transfer ID 1
    got.clear();
    node.poll(6000, [&](const RxTransfer& t) { got.push_back(t); });
    ASSERT_EQ(got.size(), 2u);  // transfer IDs 0 and 1 at 20555, first seen now
    EXPECT_TRUE(isMessageId(got[0], 20555));
    EXPECT_FALSE(isMessage<AttitudeTarget>(got[0]));
    EXPECT_EQ(got[1].transferId, 1u);
    EXPECT_EQ(node.rxCounters().unknownType, 2u);  // the 20555 frames of the first poll
    EXPECT_EQ(node.rxCounters().total(), 8u);
}

TEST(DronecanNodeIo, ADeadlineAlreadyPassedSendsNothingAndIsCounted) {
    FakeBus bus;
    NodeIo<> io(bus, 10, kAttitudeRow);
    const AttitudeTarget m{0.1f, 0.2f, 0.3f};
    EXPECT_FALSE(io.publishBy(m, 20720, 8, 5000, 5000));  // due now: cannot be on the wire by then
    EXPECT_FALSE(io.publishBy(m, 20720, 8, 5000, 4000));
    EXPECT_TRUE(bus.sent.empty());
    EXPECT_EQ(io.txCounters().deadlineMissed, 2u);
    EXPECT_EQ(io.txCounters().busRefused, 0u);
    EXPECT_EQ(io.txCounters().transfers, 0u);
    EXPECT_EQ(io.interfaceCounters(0).framesSent, 0u);
    EXPECT_EQ(io.interfaceCounters(0).framesRefused, 0u);
    // 1 µs of slack is enough to hand it over: each frame by CanBus::sendBy with that deadline.
    EXPECT_TRUE(io.publishBy(m, 20720, 8, 5000, 5001));
    ASSERT_EQ(bus.deadlines.size(), 2u);
    EXPECT_EQ(bus.deadlines[0], 5001u);
    EXPECT_EQ(bus.deadlines[1], 5001u);
    // The relative form: now + timeout, never passed; kNoTimeout goes by send().
    EXPECT_TRUE(io.publishAs(m, 20720, 8, 7000, std::nullopt, 2000));
    EXPECT_EQ(bus.deadlines[2], 9000u);
    EXPECT_TRUE(io.publish(m, 8, 7000));
    EXPECT_EQ(bus.deadlines[4], 0u);
    // A timeout that would overflow the clock saturates instead of wrapping into the past.
    EXPECT_TRUE(io.publishAs(m, 20720, 8, ~std::uint64_t{0} - 10, std::nullopt, 100));
    EXPECT_EQ(io.txCounters().deadlineMissed, 2u);
    EXPECT_EQ(io.txCounters().transfers, 4u);
    // The missed transfers used up their IDs (0, 1): the first sent one is 2.
    EXPECT_EQ(bus.sent[0].data[7] & 0x1F, 2);
}

TEST(DronecanNodeIo, ARefusedFrameAbortsTheTransferAndIsCountedApartFromDeadlines) {
    FakeBus bus;
    NodeIo<> io(bus, 20, kAttitudeRow);
    AhrsSolution a{};
    a.timestamp.usec = 1000;
    a.orientation_xyzw = {0.1f, 0.2f, 0.3f, 0.927f};
    a.angular_velocity = {0.5f, -0.25f, 1.0f};
    a.linear_acceleration = {0.0f, 0.0f, -9.81f};
    bus.refuseFrom = 2;  // the third of its five frames
    EXPECT_FALSE(io.publish(a, 8, 1000, std::nullopt, 2000));
    EXPECT_EQ(bus.sent.size(), 2u);  // frames 4 and 5 were not offered
    EXPECT_EQ(io.txCounters().busRefused, 1u);
    EXPECT_EQ(io.txCounters().deadlineMissed, 0u);
    EXPECT_EQ(io.interfaceCounters(0).framesSent, 2u);
    EXPECT_EQ(io.interfaceCounters(0).framesRefused, 1u);
    // An error (not a full queue) is the same abort.
    bus.refusal = hal::IoResult::Error;
    EXPECT_FALSE(io.publish(a, 8, 2000, std::nullopt, 2000));
    EXPECT_EQ(io.txCounters().busRefused, 2u);
    EXPECT_EQ(io.interfaceCounters(0).framesRefused, 2u);
    EXPECT_EQ(io.txCounters().transfers, 0u);
}

TEST(DronecanNodeIo, OnTwoBusesOneRefusingTheOtherCarriesTheTransfer) {
    FakeBus bus1;
    FakeBus bus2;
    NodeIo<> io(bus1, bus2, 10, kAttitudeRow);
    const AttitudeTarget m{0.1f, 0.2f, 0.3f};
    bus1.refuseFrom = 1;  // its second frame
    EXPECT_TRUE(io.publishAs(m, 20720, 8, 1000, std::nullopt, 2000));
    EXPECT_EQ(bus1.sent.size(), 1u);
    EXPECT_EQ(bus2.sent.size(), 2u);
    EXPECT_EQ(io.txCounters().transfers, 1u);
    EXPECT_EQ(io.txCounters().busRefused, 0u);  // one interface took it whole
    EXPECT_EQ(io.interfaceCounters(0).framesRefused, 1u);
    // A passed deadline is refused before either bus sees a frame.
    EXPECT_FALSE(io.publishBy(m, 20720, 8, 3000, 2999));
    EXPECT_EQ(bus1.sent.size() + bus2.sent.size(), 3u);
    EXPECT_EQ(io.txCounters().deadlineMissed, 1u);
}
