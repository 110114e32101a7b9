// libFuzzer harness: arbitrary bytes -> CAN frames -> the DroneCAN reassembler
// (firmware/include/fsmc/dronecan/rx.hpp), and whole transfers -> emitTransfer -> a fresh
// reassembler.
//
// Input layout: byte 0 = the local node ID (bits 0-6), then records of 14 bytes (a short last
// record is zero-padded):
//   r0  bits 0-3: advance the clock by that many 250 ms steps before the frame (0..3.75 s)
//       bit 4: standard (11-bit) frame instead of extended
//       bit 5: a whole transfer instead of one frame (below)
//       bit 7: the identifier from the type table (r1 row, r2 source, r3 destination, bit 7 of r3:
//              the local node, r4 priority), else raw: r1..r4 big-endian, masked to 29 bits
//   r5  bits 0-3: DLC (9..15 kept: the reassembler must refuse them)
//   r6..r13 data[0..7]
//   whole transfer (bit 5): type row r1, source r2, destination r3 (bit 7: the local node),
//       priority r4, payload length r5 (0..255) of bytes r6 + 7k, transfer ID r7: its frames go
//       into the shared reassemblers (as any frames) and into a fresh one that must deliver the
//       same payload when the type takes it and it is addressed to the node; and into a one-slot
//       reassembler whose slot another sender's NodeStatus holds (idle, within its transfer-ID
//       timeout), which must refuse a multi-frame transfer (tableFull, never evicting the state) and
//       deliver a single-frame one without a state (stateless).
// Checks (abort on failure): counters().total() == frames fed, after every frame, in every
// reassembler; a delivered payload never exceeds the type's maximum nor the buffer, and its type is
// known; NoSlot only with every slot in progress, TableFull only with no slot free and one idle;
// the fresh round trip delivers exactly what was sent; the full table never evicts.
#include "fsmc/dronecan/transport.hpp"

#include <array>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>

namespace {

using namespace fsmc;
using namespace fsmc::dronecan;

[[noreturn]] void die(const char* what) {
    std::fprintf(stderr, "fuzz_dronecan_rx: %s\n", what);
    std::abort();
}

// Small maxima so overlong is reachable; anonymous IDs 0..3 among them.
constexpr std::array<KnownType, 9> kTypes{{
    {341, TransferKind::Message, {0x0F0868D0C1A7C6F1ull, 7}},
    {1000, TransferKind::Message, {0x72A63A3C6F41FA9Bull, 84}},
    {1010, TransferKind::Message, {0xD8A7486238EC3AF3ull, 61}},
    {1, TransferKind::Message, {0x0B2A812620A11D40ull, 7}},
    {2, TransferKind::Message, {0x1111111111111111ull, 200}},
    {1, TransferKind::Request, {0xEE468A8121C46A9Eull, 0}},
    {1, TransferKind::Response, {0xEE468A8121C46A9Eull, 377}},
    {11, TransferKind::Request, {0xA7B622F939D1A4D5ull, 224}},
    {11, TransferKind::Response, {0xA7B622F939D1A4D5ull, 371}},
}};
constexpr TypeTable kTable{kTypes};

template <class R>
struct Checked {
    R rx;
    std::uint64_t fed = 0;
    explicit Checked(std::uint8_t node) : rx(node) {}
    RxResult feed(const hal::CanFrame& f, std::uint64_t now) {
        const RxResult r = rx.feed(f, now, kTable);
        ++fed;
        if (rx.counters().total() != fed) die("counters().total() != frames fed");
        if (rx.counters().accepted < rx.counters().transfers) die("more transfers than accepted frames");
        if (r.status == RxStatus::NoSlot && rx.busySlots() != R::kSlots) die("noSlot with a slot not in progress");
        if (r.status == RxStatus::TableFull && (rx.usedSlots() != R::kSlots || rx.busySlots() == R::kSlots)) {
            die("tableFull with a slot free, or with none idle");
        }
        if (r.complete()) {
            const auto info = kTable(r.transfer.dataTypeId, r.transfer.kind);
            if (!info) die("delivered a transfer of an unknown type");
            if (r.transfer.payload.size() > info->maxPayload) die("payload exceeds the type's maximum");
            if (r.transfer.payload.size() > R::kMaxPayload) die("payload exceeds the buffer");
        }
        return r;
    }
};

std::uint8_t nodeOf(std::uint8_t b, std::uint8_t local) {
    return (b & 0x80u) != 0 ? local : static_cast<std::uint8_t>(b & 0x7Fu);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    if (size == 0) return 0;
    const auto local = static_cast<std::uint8_t>(data[0] & 0x7Fu);
    ++data;
    --size;

    Checked<Reassembler<3, 400>> big{local};
    Checked<Reassembler<1, 16>> tiny{local};
    std::uint64_t now = 0;

    constexpr std::size_t kRecord = 14;
    for (std::size_t at = 0; at < size; at += kRecord) {
        std::array<std::uint8_t, kRecord> r{};
        for (std::size_t i = 0; i < kRecord && at + i < size; ++i) r[i] = data[at + i];
        now += static_cast<std::uint64_t>(r[0] & 0x0Fu) * 250'000u;
        const KnownType& row = kTypes[r[1] % kTypes.size()];

        if ((r[0] & 0x20u) != 0) {
            std::array<std::uint8_t, 255> payload{};
            for (std::size_t i = 0; i < payload.size(); ++i) {
                payload[i] = static_cast<std::uint8_t>(r[6] + 7u * i);
            }
            TxTransfer t{};
            t.kind = row.kind;
            t.dataTypeId = row.dataTypeId;
            t.signature = row.info.signature;
            t.source = r[2] & 0x7Fu;
            t.destination = nodeOf(r[3], local);
            t.priority = r[4] & 0x1Fu;
            t.transferId = r[7] & kTransferIdMask;
            t.payload = std::span<const std::uint8_t>(payload.data(), r[5]);
            Checked<Reassembler<1, 400>> fresh{local};
            // The full table: its one slot holds another sender's NodeStatus state (idle).
            Checked<Reassembler<1, 400>> full{local};
            const std::uint8_t occupant = t.source == 5 ? 6 : 5;
            hal::CanFrame ns{};
            ns.extended = true;
            ns.id = composeMessageId(16, 341, occupant);
            ns.dlc = 8;
            ns.data[7] = 0xC0;  // single frame, transfer ID 0
            if (!full.feed(ns, now).complete() || full.rx.usedSlots() != 1) die("full table: the occupant not taken");
            std::size_t fullDelivered = 0;
            std::size_t frames = 0;
            std::size_t delivered = 0;
            const TxResult tx = emitTransfer(t, [&](const hal::CanFrame& f) {
                if (!f.extended || f.dlc == 0 || f.dlc > 8 || f.id > kMaxExtendedId) die("emitted a bad frame");
                ++frames;
                (void)big.feed(f, now);
                (void)tiny.feed(f, now);
                fullDelivered += full.feed(f, now).complete() ? 1u : 0u;
                const RxResult got = fresh.feed(f, now);
                if (got.complete()) {
                    ++delivered;
                    if (got.transfer.payload.size() != t.payload.size()) die("round trip: length differs");
                    for (std::size_t i = 0; i < t.payload.size(); ++i) {
                        if (got.transfer.payload[i] != t.payload[i]) die("round trip: payload differs");
                    }
                    if (got.transfer.source != t.source || got.transfer.transferId != t.transferId ||
                        got.transfer.priority != t.priority) {
                        die("round trip: fields differ");
                    }
                }
            });
            if (tx.ok()) {
                if (frames != frameCount(t.payload.size())) die("frame count differs from frameCount()");
                const bool addressed = t.kind == TransferKind::Message || (local != 0 && t.destination == local);
                const bool fits = t.payload.size() <= row.info.maxPayload;
                if (addressed && fits && delivered != 1) die("round trip: a valid transfer was not delivered");
                if (!(addressed && fits) && delivered != 0) die("round trip: delivered what it must refuse");
                if (addressed && fits && t.source != 0) {
                    const RxCounters& c = full.rx.counters();
                    if (frames == 1 && (fullDelivered != 1 || c.stateless != 1)) {
                        die("full table: a single frame not delivered without a state");
                    }
                    if (frames > 1 && (fullDelivered != 0 || c.tableFull != 1)) {
                        die("full table: a new multi-frame transfer not refused as tableFull");
                    }
                    // The occupant's state was kept: its repeat is still refused.
                    if (full.feed(ns, now).status != RxStatus::WrongTransferId) die("full table: the idle state was evicted");
                }
            } else if (frames != 0) {
                die("an invalid transfer emitted frames");
            }
            continue;
        }

        hal::CanFrame f{};
        if ((r[0] & 0x80u) != 0) {
            CanId id{};
            id.kind = row.kind;
            id.dataTypeId = row.dataTypeId;
            id.source = r[2] & 0x7Fu;
            id.destination = nodeOf(r[3], local);
            id.priority = r[4] & 0x1Fu;
            id.discriminator = static_cast<std::uint16_t>((r[3] << 8) | r[4]);
            f.id = composeId(id);
        } else {
            f.id = ((static_cast<std::uint32_t>(r[1]) << 24) | (static_cast<std::uint32_t>(r[2]) << 16) |
                    (static_cast<std::uint32_t>(r[3]) << 8) | r[4]) & kMaxExtendedId;
        }
        f.extended = (r[0] & 0x10u) == 0;
        if (!f.extended) f.id &= 0x7FFu;
        f.dlc = static_cast<std::uint8_t>(r[5] & 0x0Fu);
        for (std::size_t i = 0; i < 8; ++i) f.data[i] = r[6 + i];
        f.timestampUs = now;
        (void)big.feed(f, now);
        (void)tiny.feed(f, now);
    }
    return 0;
}
