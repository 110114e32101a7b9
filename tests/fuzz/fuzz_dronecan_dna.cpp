// libFuzzer harness: arbitrary transfers -> the dynamic node ID allocator, the node monitor, the
// ESC monitor and an allocatee (firmware/include/fsmc/dronecan/dna_server.hpp, node_monitor.hpp,
// esc_monitor.hpp, dna_client.hpp), every transfer reassembled from its frames by the node's
// reassembler (as on the bus), and what they send looped back onto the same bus.
//
// Input layout: byte 0 = the allocator's own node ID (bits 0-6; 0 -> 10), then records of 14 bytes
// (a short last record is zero-padded):
//   r0  bits 0-3: advance the clock by that many 50 ms steps first (0..750 ms)
//       bits 4-5: 0 a raw extended frame (r1..r4 big-endian ID, masked to 29 bits; r5 DLC, bits
//                 0-3, 9..15 kept; r6..r13 data), 1 a built transfer (below), 2 nothing,
//                 3 a command noted to the ESC monitor (index r1, raw int16 r2 r3)
//       bit 6: then every component polls; their frames go onto the bus at the next record
//   built transfer, r1 % 6:
//     0 an anonymous Allocation request: first_part_of_unique_id r2 bit 0, node_id r4, r3 % 7
//       bytes of unique ID r5 % 4 from offset r6 % 17 (the known unique IDs: an exchange can complete)
//     1 an allocator's Allocation from node r2: node_id r4, the first r3 % 17 bytes of unique ID r5 % 4
//     2 NodeStatus from node r2: uptime r3..r6 (little-endian), health r7, mode r8, vendor code r9 r10
//     3 GetNodeInfo response from node r2 to the allocator: unique ID r5 % 4 (bit 7: r6..r13 twice),
//       name of r3 % 81 bytes
//     4 esc.Status from node r2: esc_index r3, rpm r4..r6, voltage r7, current r8, temperature
//       r9, power r10, error count r11
//     5 r3 bytes (r6 + 7k) as the payload of type r2 % 4 (Allocation from r4, NodeStatus,
//       GetNodeInfo response, esc.Status): the decoders' refusals
// Checks (abort on failure): the reassembler's counters().total() == frames fed; each component's
// counters add up to the transfers it was handed; the allocator's table has distinct node IDs in
// 1..127 and distinct unique IDs, every allocation it sends is in its table, 1..125, never its own
// ID, a partial answer carries 6 or 12 bytes; the allocatee's requests are single frames of 1..6
// bytes, its allocation 1..127; the monitor's records are distinct; the ESC faults name watched ESCs only.
#include "fsmc/dronecan/dna_client.hpp"
#include "fsmc/dronecan/dna_server.hpp"
#include "fsmc/dronecan/esc_monitor.hpp"
#include "fsmc/dronecan/node_monitor.hpp"
#include "fsmc/dronecan/transport.hpp"
#include "fsmc/dronecan/types.hpp"

#include <array>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <type_traits>
#include <vector>

namespace {

using namespace fsmc;
using namespace fsmc::dronecan;

[[noreturn]] void die(const char* what) {
    std::fprintf(stderr, "fuzz_dronecan_dna: %s\n", what);
    std::abort();
}

constexpr std::array<KnownType, 4> kTypes{{messageType<DynamicNodeIdAllocation>(), messageType<NodeStatus>(),
                                           responseType<GetNodeInfo>(), messageType<EscStatus>()}};
constexpr TypeTable kTable{kTypes};

constexpr std::array<UniqueId, 4> kUids{{
    {0x44, 0xC0, 0x8B, 0x63, 0x5E, 0x05, 0xF4, 0xBC, 0x10, 0x96, 0xDF, 0x11, 0xA8, 0xBA, 0x54, 0x47},
    {0x44, 0xC0, 0x8B, 0x63, 0x5E, 0x05, 0x00, 0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0x07, 0x08, 0x09},
    {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16},
    {},
}};

/// The bus: frames waiting to be fed (what the components sent, looped back).
struct Bus {
    std::vector<hal::CanFrame> pending;
    template <class V>
    bool emit(const V& v, TxTransfer t) {
        Payload<V> p;
        if (!encode(v, p).ok()) die("a component sent a value its codec refuses");
        t.payload = p.view();
        return emitTransfer(t, [&](const hal::CanFrame& f) { pending.push_back(f); }).ok();
    }
};

/// The Io every component is given: checks what it sends, puts it on the bus.
template <std::size_t N>
struct CheckingIo {
    Bus* bus;
    const DnaServer<N>* server;
    std::uint8_t own;
    std::uint8_t tid = 0;

    template <class Msg>
    bool publish(const Msg& m, std::uint8_t priority, std::uint64_t) noexcept {
        static_assert(Msg::kDataTypeId == DynamicNodeIdAllocation::kDataTypeId, "only the allocator publishes");
        if (m.node_id == 0) {
            if (m.unique_id.size != 6 && m.unique_id.size != 12) die("a partial answer not of 6 or 12 bytes");
        } else {
            if (m.unique_id.size != kUniqueIdBytes) die("an allocation without the whole unique ID");
            if (m.node_id > kDnaMaxAllocatedNodeId || m.node_id == own) die("allocated a reserved or its own ID");
            UniqueId uid{};
            for (std::size_t i = 0; i < kUniqueIdBytes; ++i) uid[i] = m.unique_id.items[i];
            if (server->nodeIdOf(uid) != m.node_id) die("an allocation that is not in the table");
        }
        TxTransfer t{};
        t.dataTypeId = Msg::kDataTypeId;
        t.signature = Msg::kSignature;
        t.priority = priority;
        t.source = own;
        t.transferId = tid++ & kTransferIdMask;
        return bus->emit(m, t);
    }
    template <class Msg>
    bool publishAnonymous(const Msg& m, std::uint8_t priority, std::uint16_t discriminator, std::uint64_t) noexcept {
        if (m.unique_id.size == 0 || m.unique_id.size > kDnaBytesPerRequest) die("a request of 0 or over 6 bytes");
        TxTransfer t{};
        t.dataTypeId = Msg::kDataTypeId;
        t.signature = Msg::kSignature;
        t.priority = priority;
        t.anonymous = true;
        t.discriminator = discriminator;
        t.transferId = tid++ & kTransferIdMask;
        if (!bus->emit(m, t)) die("a request the anonymous framing refuses");
        return true;
    }
    template <class Svc>
    bool request(const typename Svc::Request&, std::uint8_t destination, std::uint8_t, std::uint64_t) noexcept {
        if (destination < kMinNodeId || destination > kMaxNodeId) die("GetNodeInfo to no node");
        return true;  // nobody answers: the monitor's retries and failures run
    }
};

template <std::size_t N>
void checkServer(const DnaServer<N>& s, std::uint64_t handed) {
    const DnaServerCounters& c = s.counters();
    if (c.requests + c.otherAllocators + c.nodeStatus + c.nodeInfo + c.notTaken != handed) die("server: transfers uncounted");
    if (c.requests != c.malformed + c.stageMismatch + c.accepted) die("server: requests uncounted");
    if (s.receivedBytes() != 0 && s.receivedBytes() != 6 && s.receivedBytes() != 12) die("server: a partial unique ID");
    const auto e = s.entries();
    if (e.size() > N) die("server: table over capacity");
    for (std::size_t i = 0; i < e.size(); ++i) {
        if (e[i].nodeId < kMinNodeId || e[i].nodeId > kMaxNodeId) die("server: an entry's node ID");
        for (std::size_t j = i + 1; j < e.size(); ++j) {
            if (e[i].nodeId == e[j].nodeId) die("server: one node ID twice");
            if (!e[i].mock() && e[i].uniqueId == e[j].uniqueId) die("server: one unique ID twice");
        }
    }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    if (size == 0) return 0;
    std::uint8_t own = static_cast<std::uint8_t>(data[0] & 0x7Fu);
    if (own == 0) own = 10;
    ++data;
    --size;

    Reassembler<4, 400> rx{own};
    std::uint64_t fed = 0;
    RamDnaStorage<8> storage;
    DnaServer<8> server(own, storage);
    NodeMonitor<4> monitor;
    monitor.require(20, NodeRole::Ahrs);
    EscMonitorConfig ec{};
    ec.rpmAtFull = 9000.0f;
    EscMonitor escs(ec);
    DnaClient client(kUids[0], 0, 1);
    Bus bus;
    CheckingIo<8> io{&bus, &server, own};
    std::uint64_t handed = 0;
    std::uint64_t now = 0;

    auto feed = [&](const hal::CanFrame& f) {
        const RxResult r = rx.feed(f, now, kTable);
        ++fed;
        if (rx.counters().total() != fed) die("reassembler: counters().total() != frames fed");
        if (!r.complete()) return;
        ++handed;
        server.handle(r.transfer, now);
        monitor.handle(r.transfer, now);
        escs.handle(r.transfer, now);
        client.handle(r.transfer, now);
    };
    auto sendBuilt = [&](const auto& v, std::uint8_t source, TransferKind kind, bool anonymous, std::uint8_t tid) {
        using V = std::remove_cvref_t<decltype(v)>;
        TxTransfer t{};
        t.kind = kind;
        t.priority = 16;
        t.source = anonymous ? kAnonymousNodeId : source;
        t.destination = own;
        t.transferId = tid & kTransferIdMask;
        t.anonymous = anonymous;
        if constexpr (requires { V::kDataTypeId; }) {
            t.dataTypeId = V::kDataTypeId;
            t.signature = V::kSignature;
        } else {
            t.dataTypeId = GetNodeInfo::kDataTypeId;
            t.signature = GetNodeInfo::kSignature;
        }
        Payload<V> p;
        if (!encode(v, p).ok()) return;
        t.payload = p.view();
        (void)emitTransfer(t, [&](const hal::CanFrame& f) { feed(f); });
    };

    constexpr std::size_t kRecord = 14;
    for (std::size_t at = 0; at < size; at += kRecord) {
        std::array<std::uint8_t, kRecord> r{};
        for (std::size_t i = 0; i < kRecord && at + i < size; ++i) r[i] = data[at + i];
        now += static_cast<std::uint64_t>(r[0] & 0x0Fu) * 50'000u;
        std::vector<hal::CanFrame> looped;
        looped.swap(bus.pending);
        for (const hal::CanFrame& f : looped) feed(f);

        const unsigned kind = (r[0] >> 4) & 0x3u;
        if (kind == 0) {
            hal::CanFrame f{};
            f.extended = true;
            f.id = ((static_cast<std::uint32_t>(r[1]) << 24) | (static_cast<std::uint32_t>(r[2]) << 16) |
                    (static_cast<std::uint32_t>(r[3]) << 8) | r[4]) & kMaxExtendedId;
            f.dlc = static_cast<std::uint8_t>(r[5] & 0x0Fu);
            for (std::size_t i = 0; i < 8; ++i) f.data[i] = r[6 + i];
            feed(f);
        } else if (kind == 1) {
            const std::uint8_t src = static_cast<std::uint8_t>(r[2] & 0x7Fu);
            const UniqueId& base = kUids[r[5] % kUids.size()];
            switch (r[1] % 6) {
                case 0: {
                    DynamicNodeIdAllocation m{};
                    m.first_part_of_unique_id = (r[2] & 1u) != 0;
                    m.node_id = r[4] & 0x7Fu;
                    const std::size_t off = r[6] % 17u;
                    const std::size_t n = r[3] % 7u;
                    for (std::size_t i = 0; i < n && off + i < kUniqueIdBytes; ++i) m.unique_id.push_back(base[off + i]);
                    sendBuilt(m, 0, TransferKind::Message, true, r[7]);
                    break;
                }
                case 1: {
                    DynamicNodeIdAllocation m{};
                    m.node_id = r[4] & 0x7Fu;
                    for (std::size_t i = 0; i < r[3] % 17u; ++i) m.unique_id.push_back(base[i]);
                    sendBuilt(m, src, TransferKind::Message, false, r[7]);
                    break;
                }
                case 2: {
                    NodeStatus s{};
                    s.uptime_sec = static_cast<std::uint32_t>(r[3] | (r[4] << 8) | (r[5] << 16)) |
                                   (static_cast<std::uint32_t>(r[6]) << 24);
                    s.health = r[7] & 3u;
                    s.mode = r[8] & 7u;
                    s.vendor_specific_status_code = static_cast<std::uint16_t>((r[9] << 8) | r[10]);
                    sendBuilt(s, src, TransferKind::Message, false, r[11]);
                    break;
                }
                case 3: {
                    GetNodeInfo::Response a{};
                    if ((r[5] & 0x80u) != 0) {
                        for (std::size_t i = 0; i < kUniqueIdBytes; ++i) a.hardware_version.unique_id[i] = r[6 + i % 8];
                    } else {
                        a.hardware_version.unique_id = base;
                    }
                    for (std::size_t i = 0; i < r[3] % 81u; ++i) a.name.push_back(static_cast<std::uint8_t>('a' + i % 26));
                    sendBuilt(a, src, TransferKind::Response, false, r[4]);
                    break;
                }
                case 4: {
                    EscStatus s{};
                    s.esc_index = r[3] & 31u;
                    const auto raw18 = static_cast<std::int32_t>((r[4] << 16) | (r[5] << 8) | r[6]) & 0x3FFFF;
                    s.rpm = raw18 >= 0x20000 ? raw18 - 0x40000 : raw18;
                    s.voltage = static_cast<float>(r[7]) * 0.25f;
                    s.current = static_cast<float>(static_cast<std::int8_t>(r[8]));
                    s.temperature = 250.0f + static_cast<float>(r[9]);
                    s.power_rating_pct = r[10] & 0x7Fu;
                    s.error_count = r[11];
                    sendBuilt(s, src, TransferKind::Message, false, r[12]);
                    break;
                }
                default: {
                    std::array<std::uint8_t, 255> payload{};
                    for (std::size_t i = 0; i < payload.size(); ++i) payload[i] = static_cast<std::uint8_t>(r[6] + 7u * i);
                    const KnownType& row = kTypes[r[2] % kTypes.size()];
                    TxTransfer t{};
                    t.kind = row.kind;
                    t.dataTypeId = row.dataTypeId;
                    t.signature = row.info.signature;
                    t.priority = 20;
                    t.source = static_cast<std::uint8_t>(r[4] & 0x7Fu);
                    t.destination = own;
                    t.transferId = r[7] & kTransferIdMask;
                    t.payload = std::span<const std::uint8_t>(payload.data(), r[3]);
                    (void)emitTransfer(t, [&](const hal::CanFrame& f) { feed(f); });
                    break;
                }
            }
        } else if (kind == 3) {
            escs.noteCommand(r[1], static_cast<std::int16_t>((r[2] << 8) | r[3]), now);
        }
        if ((r[0] & 0x40u) != 0) {
            server.poll(io, now);
            monitor.poll(io, now, [&](std::uint8_t id) noexcept { server.noteNodeInfoFailed(id); });
            client.poll(io, now);
        }

        checkServer(server, handed);
        const NodeMonitorCounters& m = monitor.counters();
        if (m.statusMessages + m.infoResponses + m.notTaken != handed) die("monitor: transfers uncounted");
        const auto recs = monitor.entries();
        for (std::size_t i = 0; i < recs.size(); ++i) {
            for (std::size_t j = i + 1; j < recs.size(); ++j) {
                if (recs[i].nodeId == recs[j].nodeId) die("monitor: one node twice");
            }
        }
        (void)monitor.faults(now);
        const EscMonitorCounters& e = escs.counters();
        if (e.statusMessages + e.notTaken != handed) die("esc monitor: transfers uncounted");
        const EscFaults ef = escs.faults(now);
        if (((ef.silent | ef.rpm) >> escs.escCount()) != 0) die("esc monitor: a fault of an ESC not watched");
        const DnaClientCounters& c = client.counters();
        if (c.responsesSeen + c.ignored != handed) die("client: transfers uncounted");
        if (client.allocated() && (*client.allocated() < kMinNodeId || *client.allocated() > kMaxNodeId)) {
            die("client: allocated no node ID");
        }
    }
    return 0;
}
