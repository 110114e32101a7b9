// A DroneCAN node's I/O on one bus or two redundant ones: the reassembler with its type table, the transfer-ID map, and
// typed publish / request / respond over the DSDL codecs (types.hpp). The flight controller
// (node/dronecan_fc_node.hpp), the simulated vehicle's AHRS and ESC nodes and the host tools all
// talk DroneCAN through this one class. Firmware rules: no heap, no exceptions; every frame is
// counted (RxCounters on receive, TxCounters on send, InterfaceCounters per interface).
//
// Redundant interfaces (docs/dronecan.md, "Redundant interfaces"): every transfer goes out on every
// interface not marked failed (on all of them when every one is), each frame by CanBus::sendBy
// with the deadline the caller gives (now + its timeout; none: CanBus::send); poll() takes the
// frames of every interface and tells the reassembler which one each came from, which keeps one
// copy of each transfer (Reassembler: the interface rule). Which interface is failed is the
// node's decision (markFailed / restore: the FC node watches their health).
//
// Deadlines: a transfer handed over with a deadline that has already passed (deadlineUs <= nowUs:
// publishBy with a deadline the caller computed earlier, e.g. from its tick's start) is not sent at
// all and counted (TxCounters::deadlineMissed); its transfer ID is used up, which receivers take as
// any forward step. A transfer of which a bus refused a frame (send/sendBy not Done: a full queue,
// a bus-off controller) is aborted on that interface, its remaining frames not sent, and counted
// (TxCounters::busRefused when no interface took it whole). A frame a bus accepted and then dropped
// unsent at its deadline is the bus's count (BusCounters::txTimedOut), not the node's.
//
// Data type IDs at run time: publishAs sends a message at the ID the node is configured with
// (publish uses Msg::kDataTypeId, the default of its DSDL file); isMessageId tells a received
// message's ID. The receive table is a span of KnownType the node owns: it may change a row's
// dataTypeId between two polls (rx.hpp, "The type table": frames of the old ID are then refused
// as unknownType, a transfer in progress under it is dropped at its timeout, counted abandoned).
#pragma once

#include "fsmc/dronecan/transport.hpp"
#include "fsmc/dronecan/types.hpp"
#include "fsmc/hal/can.hpp"

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>

namespace fsmc::dronecan {

/// The receive-table rows of a message type, and of a service's request or response.
template <class Msg>
[[nodiscard]] constexpr KnownType messageType() noexcept {
    return {Msg::kDataTypeId, TransferKind::Message,
            TypeInfo{Msg::kSignature, static_cast<std::uint16_t>(Msg::kMaxBytes)}};
}
template <class Svc>
[[nodiscard]] constexpr KnownType requestType() noexcept {
    return {Svc::kDataTypeId, TransferKind::Request,
            TypeInfo{Svc::kSignature, static_cast<std::uint16_t>(Svc::Request::kMaxBytes)}};
}
template <class Svc>
[[nodiscard]] constexpr KnownType responseType() noexcept {
    return {Svc::kDataTypeId, TransferKind::Response,
            TypeInfo{Svc::kSignature, static_cast<std::uint16_t>(Svc::Response::kMaxBytes)}};
}

/// The receive filter of a DroneCAN node: every extended frame (the reassembler sorts them; a
/// bus shared with the fsmc protocol keeps its standard frames away).
inline constexpr std::array<hal::IdFilter, 1> kDronecanFilters{{hal::IdFilter{0, 0, true}}};

/// What a node's sending side counts (transfers, not frames; the bus counts frames).
struct TxCounters {
    std::uint64_t transfers = 0;       ///< transfers whose every frame the bus took
    std::uint64_t encodeErrors = 0;    ///< values the codec or the framing refused (an array too long, a bad node ID)
    std::uint64_t busRefused = 0;      ///< transfers cut short because the bus refused a frame (on every interface)
    std::uint64_t noTransferId = 0;    ///< the transfer-ID map was full
    std::uint64_t deadlineMissed = 0;  ///< transfers not sent: their deadline had passed when handed over
};

/// The most interfaces a node has (the board's CAN1 and CAN2).
inline constexpr std::size_t kMaxInterfaces = 2;
/// No deadline: the frame is sent by CanBus::send and waits in a queue as long as it takes.
inline constexpr std::uint64_t kNoTimeout = 0;

/// What one interface saw (frames, not transfers).
struct InterfaceCounters {
    std::uint64_t framesSent = 0;         ///< frames the bus took (send / sendBy Done)
    std::uint64_t framesRefused = 0;      ///< frames the bus refused (Error or WouldBlock)
    std::uint64_t framesReceived = 0;     ///< frames taken from the bus
    std::uint64_t duplicatesDropped = 0;  ///< received frames the reassembler dropped as another interface's copy
    std::uint64_t failures = 0;           ///< times it was marked failed
    std::uint64_t restorations = 0;       ///< times it was taken back into use
    std::uint64_t failedAtUs = 0;         ///< when it was last marked failed [µs, the node's clock]
    std::uint64_t lastRxUs = 0;           ///< the poll that last took a frame from it [µs]
    bool failed = false;                  ///< marked failed now: nothing is sent on it
    bool everReceived = false;            ///< lastRxUs is meaningful
};

/// True when the received transfer is a message of data type ID `dataTypeId` (a type the node
/// takes at a configured ID, not necessarily its default).
[[nodiscard]] constexpr bool isMessageId(const RxTransfer& t, std::uint16_t dataTypeId) noexcept {
    return t.kind == TransferKind::Message && t.dataTypeId == dataTypeId;
}
/// True when the received transfer is `Msg` (a message of its default ID).
template <class Msg>
[[nodiscard]] constexpr bool isMessage(const RxTransfer& t) noexcept {
    return isMessageId(t, Msg::kDataTypeId);
}
template <class Svc>
[[nodiscard]] constexpr bool isRequest(const RxTransfer& t) noexcept {
    return t.kind == TransferKind::Request && t.dataTypeId == Svc::kDataTypeId;
}
template <class Svc>
[[nodiscard]] constexpr bool isResponse(const RxTransfer& t) noexcept {
    return t.kind == TransferKind::Response && t.dataTypeId == Svc::kDataTypeId;
}

template <std::size_t Slots = 4, std::size_t MaxPayload = 400, std::size_t TxIds = 16>
class NodeIo {
public:
    /// `types`: every (type, kind) this node takes (must outlive the node).
    NodeIo(hal::CanBus& bus, std::uint8_t nodeId, std::span<const KnownType> types) noexcept
        : NodeIo(bus, nullptr, nodeId, types) {}
    /// On two redundant buses (interface 0: `bus1`, 1: `bus2`).
    NodeIo(hal::CanBus& bus1, hal::CanBus& bus2, std::uint8_t nodeId, std::span<const KnownType> types) noexcept
        : NodeIo(bus1, &bus2, nodeId, types) {}
    /// On `bus1`, and on `bus2` too when it is not null.
    NodeIo(hal::CanBus& bus1, hal::CanBus* bus2, std::uint8_t nodeId, std::span<const KnownType> types) noexcept
        : buses_{&bus1, bus2}, count_(bus2 != nullptr ? 2 : 1), nodeId_(nodeId), rx_(nodeId), types_(types) {}

    /// Take every waiting frame; `onTransfer(const RxTransfer&)` is called for each completed one
    /// (its payload is valid during the call; its timestampUs is `nowUs` of the poll that took its
    /// first frame). `nowUs`: the node's clock [µs]. Returns the number of transfers delivered.
    template <class F>
    std::uint32_t poll(std::uint64_t nowUs, F&& onTransfer) noexcept {
        return poll(nowUs, onTransfer, [](const hal::CanFrame&, const RxResult&) noexcept {});
    }
    /// As poll(), and `onFrame(const hal::CanFrame&, const RxResult&)` sees every frame with what
    /// became of it (before onTransfer for a frame that completes a transfer).
    template <class F, class G>
    std::uint32_t poll(std::uint64_t nowUs, F&& onTransfer, G&& onFrame) noexcept {
        std::uint32_t n = 0;
        hal::CanFrame f{};
        rx_.expire(nowUs);
        for (std::uint8_t i = 0; i < count_; ++i) {
            InterfaceCounters& c = ifc_[i];
            while (buses_[i]->receive(f) == hal::IoResult::Done) {
                ++c.framesReceived;
                c.lastRxUs = nowUs;
                c.everReceived = true;
                // The node's own clock, not the frame's receive stamp: SocketCAN stamps frames with
                // the wall clock, and the 2 s timeout must compare times of one clock.
                const RxResult r = rx_.feed(f, nowUs, types_, i);
                if (r.status == RxStatus::OtherInterface) ++c.duplicatesDropped;
                onFrame(f, r);
                if (r.complete()) {
                    ++n;
                    onTransfer(r.transfer);
                }
            }
        }
        return n;
    }

    /// Broadcast `m` at its default data type ID (Msg::kDataTypeId).
    /// `transferId`: this one instead of the map's (a tool that starts afresh each invocation and
    /// keeps its counter elsewhere).
    /// `timeoutUs`: each frame must be on the wire by nowUs + timeoutUs (kNoTimeout: no deadline).
    template <class Msg>
    bool publish(const Msg& m, std::uint8_t priority, std::uint64_t nowUs,
                 std::optional<std::uint8_t> transferId = std::nullopt, std::uint64_t timeoutUs = kNoTimeout) noexcept {
        return publishAs(m, Msg::kDataTypeId, priority, nowUs, transferId, timeoutUs);
    }
    /// Broadcast `m` at data type ID `dataTypeId` (a vendor type's configured ID; Msg's signature
    /// and codec). Its transfer IDs are counted per ID, as the specification keys them.
    template <class Msg>
    bool publishAs(const Msg& m, std::uint16_t dataTypeId, std::uint8_t priority, std::uint64_t nowUs,
                   std::optional<std::uint8_t> transferId = std::nullopt,
                   std::uint64_t timeoutUs = kNoTimeout) noexcept {
        return publishBy(m, dataTypeId, priority, nowUs, deadline(nowUs, timeoutUs), transferId);
    }
    /// As publishAs, with an absolute deadline [µs, the node's clock] (kNoDeadline: none): each frame
    /// on the wire by then; a deadline at or before nowUs sends nothing (deadlineMissed).
    template <class Msg>
    bool publishBy(const Msg& m, std::uint16_t dataTypeId, std::uint8_t priority, std::uint64_t nowUs,
                   std::uint64_t deadlineUs, std::optional<std::uint8_t> transferId = std::nullopt) noexcept {
        const auto tid = transferId ? transferId : ids_.next(TransferKind::Message, dataTypeId, kBroadcastNodeId, nowUs);
        if (!tid || *tid > kTransferIdMask) {
            ++tx_.noTransferId;
            return false;
        }
        TxTransfer t{};
        t.kind = TransferKind::Message;
        t.dataTypeId = dataTypeId;
        t.signature = Msg::kSignature;
        t.priority = priority;
        t.transferId = *tid;
        return send(m, t, nowUs, deadlineUs);
    }

    /// Broadcast `m` as an anonymous message (specification 4.1, "Anonymous message transfers"):
    /// source 0, one frame, the identifier carrying `discriminator` (bits 23..10, 0..0x3FFF) and
    /// the data type ID's 2 low bits (9..8): a node without a node ID requesting one
    /// (dynamic_node_id.Allocation, DnaClient). A payload over 7 bytes, a data type ID above 3 or a
    /// discriminator above 14 bits is refused (TxCounters::encodeErrors) and nothing is sent. The
    /// transfer ID is the map's for (message, Msg); no deadline (kNoTimeout).
    template <class Msg>
    bool publishAnonymous(const Msg& m, std::uint8_t priority, std::uint16_t discriminator, std::uint64_t nowUs) noexcept {
        Payload<Msg> p;
        if (!encode(m, p).ok() || p.size > kFramePayload || Msg::kDataTypeId > kMaxAnonymousDataTypeId ||
            discriminator > kMaxDiscriminator) {
            ++tx_.encodeErrors;
            return false;
        }
        const auto tid = ids_.next(TransferKind::Message, Msg::kDataTypeId, kBroadcastNodeId, nowUs);
        if (!tid) {
            ++tx_.noTransferId;
            return false;
        }
        TxTransfer t{};
        t.kind = TransferKind::Message;
        t.dataTypeId = Msg::kDataTypeId;
        t.signature = Msg::kSignature;
        t.priority = priority;
        t.transferId = *tid;
        t.source = kAnonymousNodeId;
        t.anonymous = true;
        t.discriminator = discriminator;
        t.payload = p.view();
        return emitEverywhere(t, kNoDeadline);
    }

    /// A request of service `Svc` to `destination`.
    template <class Svc>
    bool request(const typename Svc::Request& q, std::uint8_t destination, std::uint8_t priority,
                 std::uint64_t nowUs, std::optional<std::uint8_t> transferId = std::nullopt,
                 std::uint64_t timeoutUs = kNoTimeout) noexcept {
        const auto tid = transferId ? transferId : ids_.next(TransferKind::Request, Svc::kDataTypeId, destination, nowUs);
        if (!tid || *tid > kTransferIdMask) {
            ++tx_.noTransferId;
            return false;
        }
        TxTransfer t{};
        t.kind = TransferKind::Request;
        t.dataTypeId = Svc::kDataTypeId;
        t.signature = Svc::kSignature;
        t.priority = priority;
        t.destination = destination;
        t.transferId = *tid;
        return send(q, t, nowUs, deadline(nowUs, timeoutUs));
    }

    /// The response to the received request `req`.
    template <class Svc>
    bool respond(const RxTransfer& req, const typename Svc::Response& a) noexcept {
        return respond<Svc>(req, a, 0, kNoTimeout);
    }
    /// The response, each frame on the wire by nowUs + timeoutUs.
    template <class Svc>
    bool respond(const RxTransfer& req, const typename Svc::Response& a, std::uint64_t nowUs,
                 std::uint64_t timeoutUs) noexcept {
        TxTransfer t = responseTo(req, nodeId_, Svc::kSignature, {});
        return send(a, t, nowUs, deadline(nowUs, timeoutUs));
    }

    /// Interfaces: how many, their buses and counters; mark one failed (nothing is sent on it
    /// while another is not failed; it is still polled) or take it back.
    [[nodiscard]] std::uint8_t interfaceCount() const noexcept { return count_; }
    [[nodiscard]] const hal::CanBus& bus(std::size_t i) const noexcept { return *buses_[i]; }
    [[nodiscard]] const InterfaceCounters& interfaceCounters(std::size_t i) const noexcept { return ifc_[i]; }
    [[nodiscard]] bool failed(std::size_t i) const noexcept { return ifc_[i].failed; }
    void markFailed(std::size_t i, std::uint64_t nowUs) noexcept {
        if (i >= count_ || ifc_[i].failed) return;
        ifc_[i].failed = true;
        ifc_[i].failedAtUs = nowUs;
        ++ifc_[i].failures;
    }
    void restore(std::size_t i) noexcept {
        if (i >= count_ || !ifc_[i].failed) return;
        ifc_[i].failed = false;
        ++ifc_[i].restorations;
    }

    [[nodiscard]] std::uint8_t nodeId() const noexcept { return nodeId_; }
    /// The node ID from now on, the reassembler's local node too (a node that started with 0 and
    /// was allocated one: DnaClient::allocated()). 0 makes it anonymous again: messages only.
    void setNodeId(std::uint8_t id) noexcept {
        nodeId_ = id;
        rx_.setLocalNode(id);
    }
    [[nodiscard]] const RxCounters& rxCounters() const noexcept { return rx_.counters(); }
    [[nodiscard]] const TxCounters& txCounters() const noexcept { return tx_; }

    /// No deadline (publishBy): the frames are sent by CanBus::send.
    static constexpr std::uint64_t kNoDeadline = ~std::uint64_t{0};

private:
    [[nodiscard]] static constexpr std::uint64_t deadline(std::uint64_t nowUs, std::uint64_t timeoutUs) noexcept {
        if (timeoutUs == kNoTimeout) return kNoDeadline;
        return timeoutUs >= kNoDeadline - nowUs ? kNoDeadline - 1 : nowUs + timeoutUs;
    }

    template <class V>
    bool send(const V& v, TxTransfer& t, std::uint64_t nowUs, std::uint64_t deadlineUs) noexcept {
        if (deadlineUs != kNoDeadline && deadlineUs <= nowUs) {
            ++tx_.deadlineMissed;  // it could only be dropped by the bus, after taking its time
            return false;
        }
        Payload<V> p;
        if (!encode(v, p).ok()) {
            ++tx_.encodeErrors;
            return false;
        }
        t.source = nodeId_;
        t.payload = p.view();
        return emitEverywhere(t, deadlineUs);
    }

    /// The encoded transfer on every interface in use: those not failed, or all when every one is.
    /// One function for every payload type (not inlined into each send<V>: flash on the board).
    [[gnu::noinline]] bool emitEverywhere(const TxTransfer& t, std::uint64_t deadlineUs) noexcept {
        bool anyInUse = false;
        for (std::uint8_t i = 0; i < count_; ++i) anyInUse = anyInUse || !ifc_[i].failed;
        bool taken = false;
        bool refused = false;
        for (std::uint8_t i = 0; i < count_; ++i) {
            if (anyInUse && ifc_[i].failed) continue;
            hal::CanBus& bus = *buses_[i];
            InterfaceCounters& c = ifc_[i];
            const TxResult r = emitTransfer(t, [&](const hal::CanFrame& f) noexcept {
                const hal::IoResult x = deadlineUs == kNoDeadline ? bus.send(f) : bus.sendBy(f, deadlineUs);
                ++(x == hal::IoResult::Done ? c.framesSent : c.framesRefused);
                return x;
            });
            if (r.ok()) {
                taken = true;
            } else if (r.error == TxError::SinkRefused) {
                refused = true;
            } else {
                ++tx_.encodeErrors;  // the framing refused it: the same on every interface
                return false;
            }
        }
        if (!taken) {
            if (refused) ++tx_.busRefused;
            return false;
        }
        ++tx_.transfers;
        return true;
    }

    std::array<hal::CanBus*, kMaxInterfaces> buses_;
    std::uint8_t count_;
    std::array<InterfaceCounters, kMaxInterfaces> ifc_{};
    std::uint8_t nodeId_;
    Reassembler<Slots, MaxPayload> rx_;
    TypeTable types_;
    TransferIdMap<TxIds> ids_{};
    TxCounters tx_{};
};

}  // namespace fsmc::dronecan
