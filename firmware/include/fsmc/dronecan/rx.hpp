// DroneCAN reception: frames -> transfers (specification 4.1, "Reception"), in fixed slots.
//
// Reassembler<Slots, MaxPayload> takes every received frame through feed() and, for the last
// frame of a transfer that checks out, returns the transfer. Each frame is counted exactly once in
// RxCounters: accepted (taken into a transfer) or one reason for refusal, so
// counters().total() == frames fed, always.
//
// Which frames it takes: extended frames addressed to the local node (service frames whose
// destination is the local node; every message, messages being broadcast). Anonymous messages
// (source 0) are taken as single frames only. A promiscuous reassembler (Reassembler::promiscuous(),
// a bus monitor such as fsmc-log, not a node) also takes the service frames between any two nodes.
//
// State: a slot per (source, destination, data type ID, kind) (for a node the destination is
// always the local node, or broadcast for a message; a promiscuous reassembler keeps the
// transfers of one sender to different nodes apart). A slot is
//   - in progress: a multi-frame transfer is being accumulated into the slot's buffer;
//   - idle: it only remembers the transfer ID expected next, so that a repeated frame of the last
//     transfer is refused (the specification's "not previous transfer ID" rule);
//   - free.
// A slot is forgotten 2 s after the first frame of its last transfer (the transfer-ID timeout;
// an incomplete transfer is dropped then: RxCounters::abandoned), and not before: the
// specification (4.1, "Reception", "State variables") lets a receiver remove a receiver state
// only once it has reached the transfer-ID timeout, since the state is what refuses a repeat of
// the sender's last transfer. So a new multi-frame transfer takes a free slot, and when there is
// none it is refused, never given another sender's slot: noSlot when every slot is in progress,
// tableFull when some are idle (their senders' states kept until their timeout). Size Slots for
// the (sender, type) pairs a node hears within 2 s.
// Single-frame transfers without a slot (none free) are delivered, without a state kept, and
// counted (RxCounters::stateless, transfers): the specification's receiver takes any first frame
// into a state it has just created (uninitialized: "need restart"), so the transfer itself is
// what a fresh state would accept; what is lost is the refusal of its repeat (the next copy of
// the same transfer is delivered again, as from a second interface). Refusing it instead would
// drop a NodeStatus or an ArmingStatus of a new sender for as long as the table is full.
//
// The type table (the lookup) is the caller's: a node may change a row between two feed() calls
// (the FC moves fsmc.AttitudeTarget to the ID its parameter names). A frame is looked up when it
// arrives, so the new ID is taken from the next frame on, and frames of the old ID are refused
// (unknownType). A transfer in progress under the old ID gets no more frames (each is refused):
// its slot stays until the transfer-ID timeout, 2 s after its first frame, and is then dropped
// and counted (abandoned); an idle slot of the old ID is forgotten at its timeout as any other.
//
// Rules, per frame, in this order (the first that applies is the frame's count):
//   malformed       not extended, DLC 0 or > 8, a frame that is not the last of its transfer with
//                   DLC < 8, a service frame with source or destination 0, an anonymous frame that
//                   is not a single-frame transfer
//   notForUs        a service frame for another node (or any service frame when the local node is
//                   0, anonymous); never for a promiscuous reassembler
//   unknownType     the lookup does not know (data type ID, kind)
//   start frame:
//     badToggle       toggle set, or a start frame repeating the transfer in progress
//     wrongTransferId the transfer ID of the sender's previous transfer (a repeat)
//     overlong        the payload exceeds min(the type's max payload, MaxPayload)
//     noSlot          a multi-frame start of a new sender and type while every slot is in progress
//     tableFull       a multi-frame start of a new sender and type while no slot is free but some
//                     are idle (kept until their transfer-ID timeout, never evicted)
//   continuation frame:
//     missingStart    no transfer of this sender and type in progress (its start was lost or
//                     refused, or it was dropped)
//     wrongTransferId not the transfer ID of the one in progress
//     badToggle       not the toggle expected (a duplicated frame); the transfer goes on
//     overlong        the payload would exceed the limit: the transfer is dropped
//     crcMismatch     (last frame) the transfer CRC does not match: the transfer is dropped
//   accepted        otherwise
// A start frame with another transfer ID than the expected one starts a new transfer (and drops
// one in progress: abandoned).
//
// Redundant interfaces (specification 4.1, "Transfer reception" over several interfaces; the rule
// of libuavcan's TransferReceiver): feed() takes the index of the interface the frame came from
// (0 for a node on one bus, which then behaves exactly as without it). A slot listens to one
// interface, the one its first frame came from; a frame of the same sender and type from another
// interface is refused (otherInterface: the copy of a transfer the slot has, or is assembling,
// from its own interface), before any other rule of the frame's slot. The slot switches to the
// other interface on a start frame of a new transfer from it (its transfer ID not the previous
// one's, within half the ID space ahead of the one expected) once its own interface has been
// silent for the switch delay: more than the slot's transfer interval since the start of its
// current (or last) transfer. The transfer interval is the slot's estimate of the time between
// the starts of its sender's transfers (the first measured interval, then each new one weighted
// 1/8, within [1 ms, 2 s]); until the slot has measured one, the delay is the 2 s transfer-ID
// timeout. A slot forgotten after that timeout listens again to whichever interface comes first.
// So ahrs.Solution at 500 Hz switches 2 ms after its interface's last transfer began: the first
// transfer on the other interface more than 2 ms after that one is taken (at exactly 2 ms, the
// next period in lock-step, it is not yet: one transfer is lost). Anonymous frames and single
// frames delivered without a slot (no slot free) have no interface memory: their copies
// from two interfaces are both delivered.
//
// Time: the caller passes nowUs (microseconds, monotonic) with every frame; there is no clock
// inside. The delivered payload view points into the reassembler and is valid until the next call.
#pragma once

#include "fsmc/dronecan/frame.hpp"
#include "fsmc/hal/can.hpp"

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <type_traits>

namespace fsmc::dronecan {

/// What the receiver must know of a data type: its signature and the longest payload it takes.
struct TypeInfo {
    std::uint64_t signature = 0;
    std::uint16_t maxPayload = 0;
};

/// One row of a type table.
struct KnownType {
    std::uint16_t dataTypeId = 0;
    TransferKind kind = TransferKind::Message;
    TypeInfo info{};
};

/// A lookup over a fixed table: (data type ID, kind) -> TypeInfo, or nullopt.
class TypeTable {
public:
    constexpr explicit TypeTable(std::span<const KnownType> rows) noexcept : rows_(rows) {}
    [[nodiscard]] constexpr std::optional<TypeInfo> operator()(std::uint16_t dataTypeId,
                                                               TransferKind kind) const noexcept {
        for (const KnownType& r : rows_) {
            if (r.dataTypeId == dataTypeId && r.kind == kind) return r.info;
        }
        return std::nullopt;
    }

private:
    std::span<const KnownType> rows_;
};

/// A transfer as received.
struct RxTransfer {
    TransferKind kind = TransferKind::Message;
    std::uint16_t dataTypeId = 0;
    std::uint8_t source = 0;          ///< 0 for an anonymous message
    std::uint8_t destination = 0;     ///< the local node for a service, kBroadcastNodeId for a message
    std::uint8_t transferId = 0;
    std::uint8_t priority = 0;
    std::uint64_t timestampUs = 0;    ///< nowUs of its first frame
    std::span<const std::uint8_t> payload{};  ///< valid until the next feed()
};

/// What became of one frame.
enum class RxStatus : std::uint8_t {
    InProgress,       ///< accepted; the transfer is not complete yet
    Complete,         ///< accepted; it completed a transfer (RxResult::transfer)
    NotForUs,
    Malformed,
    UnknownType,
    MissingStart,
    BadToggle,
    WrongTransferId,
    CrcMismatch,
    Overlong,
    NoSlot,
    TableFull,        ///< a new multi-frame transfer while no slot is free (some idle, kept to their timeout)
    OtherInterface,   ///< a copy from an interface the slot does not listen to (redundant buses)
};

/// Frame counters (each frame in exactly one) and transfer counters (not frames).
struct RxCounters {
    std::uint64_t accepted = 0;        ///< frames taken into a transfer
    std::uint64_t notForUs = 0;
    std::uint64_t malformed = 0;
    std::uint64_t unknownType = 0;
    std::uint64_t missingStart = 0;
    std::uint64_t badToggle = 0;
    std::uint64_t wrongTransferId = 0;
    std::uint64_t crcMismatch = 0;
    std::uint64_t overlong = 0;
    std::uint64_t noSlot = 0;          ///< a new multi-frame transfer while every slot is in progress
    std::uint64_t tableFull = 0;       ///< a new multi-frame transfer while no slot is free, some idle
    std::uint64_t otherInterface = 0;  ///< copies from the interface the slot does not listen to
    // Transfers, not frames (not in total()):
    std::uint64_t transfers = 0;       ///< transfers delivered
    std::uint64_t abandoned = 0;       ///< transfers in progress dropped: timed out or superseded
    std::uint64_t stateless = 0;       ///< single-frame transfers delivered without a slot (none free)

    /// Frames refused, for any reason.
    [[nodiscard]] constexpr std::uint64_t refused() const noexcept {
        return notForUs + malformed + unknownType + missingStart + badToggle + wrongTransferId + crcMismatch +
               overlong + noSlot + tableFull + otherInterface;
    }
    /// Every frame fed.
    [[nodiscard]] constexpr std::uint64_t total() const noexcept { return accepted + refused(); }
    friend constexpr bool operator==(const RxCounters&, const RxCounters&) noexcept = default;
};

struct RxResult {
    RxStatus status = RxStatus::Malformed;
    RxTransfer transfer{};  ///< when status == Complete
    [[nodiscard]] constexpr bool complete() const noexcept { return status == RxStatus::Complete; }
    [[nodiscard]] constexpr bool accepted() const noexcept {
        return status == RxStatus::Complete || status == RxStatus::InProgress;
    }
};

template <std::size_t Slots, std::size_t MaxPayload = 400>
class Reassembler {
    static_assert(Slots > 0, "at least one slot");
    static_assert(MaxPayload >= kFramePayload && MaxPayload <= 0xFFFF, "MaxPayload in [7, 65535]");

public:
    static constexpr std::size_t kSlots = Slots;
    static constexpr std::size_t kMaxPayload = MaxPayload;
    /// The bounds of a slot's estimated transfer interval, which is its interface-switch delay.
    static constexpr std::uint64_t kMinTransferIntervalUs = 1'000;
    static constexpr std::uint64_t kMaxTransferIntervalUs = kTransferIdTimeoutUs;

    /// `localNode` 1..127 takes messages and the service frames addressed to it; 0 (a node
    /// without an ID) takes messages only.
    constexpr explicit Reassembler(std::uint8_t localNode) noexcept : local_(localNode) {}

    /// A bus monitor's reassembler: it takes the service frames between any two nodes as well as
    /// every message (localNode() is 0; it never refuses a frame as NotForUs).
    [[nodiscard]] static constexpr Reassembler promiscuous() noexcept {
        Reassembler r(0);
        r.promiscuous_ = true;
        return r;
    }

    /// One received frame. `lookup(std::uint16_t dataTypeId, TransferKind kind)` returns
    /// std::optional<TypeInfo> (TypeTable is one).
    /// `iface`: the index of the interface the frame came from (0 on one bus).
    template <class Lookup>
    RxResult feed(const hal::CanFrame& f, std::uint64_t nowUs, Lookup&& lookup, std::uint8_t iface = 0) noexcept {
        static_assert(std::is_convertible_v<std::invoke_result_t<Lookup&, std::uint16_t, TransferKind>,
                                            std::optional<TypeInfo>>,
                      "lookup(dataTypeId, kind) -> std::optional<TypeInfo>");
        expire(nowUs);
        RxResult r = classify(f, nowUs, lookup, iface);
        count(r.status);
        return r;
    }

    /// Forget every slot whose last transfer started more than 2 s before `nowUs` (feed() does
    /// this itself; call it to drop stale transfers when no frame arrives).
    /// The table is scanned only when some slot may have timed out: every used slot's
    /// timestampUs lies in [quietFromUs_, quietUntilUs_ - timeout] (bounds kept as the stamps
    /// move, exact after each scan), so a nowUs in [quietFromUs_, quietUntilUs_] expires none.
    void expire(std::uint64_t nowUs) noexcept {
        if (nowUs >= quietFromUs_ && nowUs <= quietUntilUs_) return;
        quietFromUs_ = 0;
        quietUntilUs_ = kNever;
        for (Slot& s : slots_) {
            if (s.state == SlotState::Free) continue;
            if (nowUs - s.timestampUs > kTransferIdTimeoutUs) {
                if (s.state == SlotState::InProgress) ++counters_.abandoned;
                s.state = SlotState::Free;
            } else {
                noteStamp(s.timestampUs);
            }
        }
    }

    [[nodiscard]] constexpr const RxCounters& counters() const noexcept { return counters_; }
    [[nodiscard]] constexpr std::uint8_t localNode() const noexcept { return local_; }
    /// The local node from now on (a node whose ID was allocated dynamically: 0 until then, taking
    /// messages only; then the service frames addressed to `localNode` too). Slots are kept.
    constexpr void setLocalNode(std::uint8_t localNode) noexcept { local_ = localNode; }
    [[nodiscard]] constexpr bool isPromiscuous() const noexcept { return promiscuous_; }
    /// The interface-switch delay [µs] of the slot of (source, broadcast, data type ID, message),
    /// or nullopt when there is no such slot (a bus monitor's or a test's question).
    [[nodiscard]] std::optional<std::uint64_t> switchDelayUs(std::uint8_t source, std::uint16_t dataTypeId,
                                                             TransferKind kind = TransferKind::Message,
                                                             std::uint8_t destination = kBroadcastNodeId) noexcept {
        const Slot* s = find(source, destination, dataTypeId, kind);
        if (s == nullptr) return std::nullopt;
        return switchDelay(*s);
    }
    /// The interface the slot listens to, or nullopt when there is no such slot.
    [[nodiscard]] std::optional<std::uint8_t> listensTo(std::uint8_t source, std::uint16_t dataTypeId,
                                                        TransferKind kind = TransferKind::Message,
                                                        std::uint8_t destination = kBroadcastNodeId) noexcept {
        const Slot* s = find(source, destination, dataTypeId, kind);
        if (s == nullptr) return std::nullopt;
        return s->iface;
    }
    /// Slots holding a transfer in progress.
    [[nodiscard]] constexpr std::size_t busySlots() const noexcept {
        std::size_t n = 0;
        for (const Slot& s : slots_) n += s.state == SlotState::InProgress ? 1u : 0u;
        return n;
    }
    /// Slots holding a sender's state (in progress or idle): the table's occupancy.
    [[nodiscard]] constexpr std::size_t usedSlots() const noexcept {
        std::size_t n = 0;
        for (const Slot& s : slots_) n += s.state != SlotState::Free ? 1u : 0u;
        return n;
    }

private:
    enum class SlotState : std::uint8_t { Free, Idle, InProgress };
    struct Slot {
        SlotState state = SlotState::Free;
        TransferKind kind = TransferKind::Message;
        std::uint8_t source = 0;
        std::uint8_t destination = 0;  ///< kBroadcastNodeId for a message
        std::uint16_t dataTypeId = 0;
        std::uint8_t transferId = 0;  ///< in progress: its ID; idle: the ID expected next
        bool toggle = false;          ///< the toggle expected next
        std::uint8_t priority = 0;
        std::uint16_t crc = 0;      ///< the transfer CRC its first frame carries
        std::uint16_t running = 0;  ///< the CRC so far: the seed, then the payload bytes taken
        std::uint16_t seed = 0;     ///< the CRC of `signature`, the transfer CRC's start
        bool seeded = false;        ///< seed is signature's (claim() clears it)
        std::uint16_t limit = 0;
        std::uint16_t size = 0;
        std::uint64_t signature = 0;
        std::uint64_t timestampUs = 0;  ///< first frame of the current (or last) transfer
        std::uint64_t intervalUs = 0;   ///< estimated time between its transfers' starts; 0: not measured yet
        std::uint8_t iface = 0;         ///< the interface it listens to
        std::array<std::uint8_t, MaxPayload> buf{};
    };

    [[nodiscard]] static bool holds(const Slot& s, std::uint8_t source, std::uint8_t destination,
                                    std::uint16_t dataTypeId, TransferKind kind) noexcept {
        return s.state != SlotState::Free && s.source == source && s.destination == destination &&
               s.dataTypeId == dataTypeId && s.kind == kind;
    }

    /// The slot of (source, destination, type, kind). A key has at most one slot (a slot is claimed
    /// only when find() has none), so the slot the last frame used is tried first: the frames of a
    /// multi-frame transfer come in a row.
    [[nodiscard]] Slot* find(std::uint8_t source, std::uint8_t destination, std::uint16_t dataTypeId,
                             TransferKind kind) noexcept {
        if (holds(slots_[last_], source, destination, dataTypeId, kind)) return &slots_[last_];
        for (std::size_t i = 0; i < Slots; ++i) {
            if (holds(slots_[i], source, destination, dataTypeId, kind)) {
                last_ = i;
                return &slots_[i];
            }
        }
        return nullptr;
    }

    /// A used slot's stamp `t`: widen the quiet interval's bounds to cover it (expire()).
    void noteStamp(std::uint64_t t) noexcept {
        if (t > quietFromUs_) quietFromUs_ = t;
        const std::uint64_t until = t <= kNever - kTransferIdTimeoutUs ? t + kTransferIdTimeoutUs : kNever;
        if (until < quietUntilUs_) quietUntilUs_ = until;
    }
    /// Set a used slot's stamp.
    void stamp(Slot& s, std::uint64_t nowUs) noexcept {
        s.timestampUs = nowUs;
        noteStamp(nowUs);
    }

    /// A free slot; nullptr when none is (a slot is freed only at its transfer-ID timeout).
    [[nodiscard]] Slot* allocate() noexcept {
        for (Slot& s : slots_) {
            if (s.state == SlotState::Free) return &s;
        }
        return nullptr;
    }

    /// Leave `s` idle after transfer `transferId` (expecting the next ID), dropping one in progress.
    void finish(Slot& s, std::uint8_t transferId) noexcept {
        s.state = SlotState::Idle;
        s.transferId = nextTransferId(transferId);
        s.toggle = false;
    }

    [[nodiscard]] static std::uint64_t switchDelay(const Slot& s) noexcept {
        return s.intervalUs != 0 ? s.intervalUs : kTransferIdTimeoutUs;
    }

    /// A new transfer begins in `s` at `nowUs`: the interval estimate learns the time since the last one began.
    static void noteStart(Slot& s, std::uint64_t nowUs, bool fresh) noexcept {
        if (fresh) return;  // a slot just claimed has no previous transfer
        std::uint64_t d = nowUs - s.timestampUs;
        if (d < kMinTransferIntervalUs) d = kMinTransferIntervalUs;
        if (d > kMaxTransferIntervalUs) d = kMaxTransferIntervalUs;
        s.intervalUs = s.intervalUs == 0 ? d : (7u * s.intervalUs + d) / 8u;
    }

    template <class Lookup>
    RxResult classify(const hal::CanFrame& f, std::uint64_t nowUs, Lookup& lookup, std::uint8_t iface) noexcept {
        if (!f.extended || f.dlc == 0 || f.dlc > hal::CanFrame::kMaxData || f.id > kMaxExtendedId) {
            return RxResult{RxStatus::Malformed};
        }
        const CanId id = parseId(f.id);
        const Tail tail = parseTail(f.data[f.dlc - 1u]);
        const std::size_t n = f.dlc - 1u;  // payload bytes in this frame
        const bool single = tail.start && tail.end;
        if ((!tail.end && f.dlc != hal::CanFrame::kMaxData) ||
            (id.isService() && (id.source == 0 || id.destination == 0)) || (id.anonymous() && !single)) {
            return RxResult{RxStatus::Malformed};
        }
        if (id.isService() && !promiscuous_ && (local_ == 0 || id.destination != local_)) {
            return RxResult{RxStatus::NotForUs};
        }
        const std::optional<TypeInfo> info = lookup(id.dataTypeId, id.kind);
        if (!info) {
            return RxResult{RxStatus::UnknownType};
        }
        const std::uint16_t limit =
            info->maxPayload < MaxPayload ? info->maxPayload : static_cast<std::uint16_t>(MaxPayload);
        const std::uint8_t destination = id.isService() ? id.destination : kBroadcastNodeId;
        Slot* s = id.anonymous() ? nullptr : find(id.source, destination, id.dataTypeId, id.kind);

        cur_.kind = id.kind;
        cur_.dataTypeId = id.dataTypeId;
        cur_.source = id.source;
        cur_.destination = destination;
        cur_.transferId = tail.transferId;
        cur_.priority = id.priority;
        cur_.timestampUs = 0;
        cur_.payload = {};

        if (s != nullptr && s->iface != iface) {
            // Another interface: switch on a new transfer once the slot's own has been silent for
            // the switch delay, else the frame is a redundant copy (or a stray) and is dropped.
            // "New": from the ID in progress (its restart from the other interface included) or
            // the one expected next, less than half the ID space ahead.
            const bool newTransfer = forwardDistance(s->transferId, tail.transferId) < kTransferIdModulo / 2;
            if (!(tail.start && !tail.toggle && newTransfer && nowUs - s->timestampUs > switchDelay(*s))) {
                return result(RxStatus::OtherInterface);
            }
            s->iface = iface;
            if (s->state == SlotState::InProgress) {
                ++counters_.abandoned;  // its own interface never finished it
                s->state = SlotState::Idle;
                s->transferId = tail.transferId;
            }
        }

        if (tail.start) {
            if (tail.toggle) {
                return result(RxStatus::BadToggle);
            }
            if (s != nullptr) {
                if (s->state == SlotState::InProgress && tail.transferId == s->transferId) {
                    return result(RxStatus::BadToggle);  // the start frame of the transfer in progress again
                }
                // In progress: s->transferId is its ID; idle: the ID expected next. Either way a
                // distance of 1 from the frame's ID to it means the frame repeats the last transfer.
                if (forwardDistance(tail.transferId, s->transferId) == 1) {
                    return result(RxStatus::WrongTransferId);
                }
            }
            const std::size_t payloadHere = single ? n : n - kCrcBytes;
            if (payloadHere > limit) {
                if (s != nullptr) {
                    if (s->state == SlotState::InProgress) ++counters_.abandoned;
                    finish(*s, tail.transferId);
                    stamp(*s, nowUs);
                }
                return result(RxStatus::Overlong);
            }
            if (single) {
                for (std::size_t i = 0; i < n; ++i) single_[i] = f.data[i];
                bool fresh = false;
                if (s == nullptr && !id.anonymous()) {
                    s = allocate();
                    if (s != nullptr) claim(*s, id, iface);
                    fresh = true;
                }
                if (s != nullptr) {
                    if (s->state == SlotState::InProgress) ++counters_.abandoned;
                    finish(*s, tail.transferId);
                    noteStart(*s, nowUs, fresh);
                    stamp(*s, nowUs);
                } else if (!id.anonymous()) {
                    ++counters_.stateless;
                }
                cur_.timestampUs = nowUs;
                cur_.payload = std::span<const std::uint8_t>(single_.data(), n);
                return result(RxStatus::Complete);
            }
            bool fresh = false;
            if (s == nullptr) {
                s = allocate();
                if (s == nullptr) {
                    return result(busySlots() == Slots ? RxStatus::NoSlot : RxStatus::TableFull);
                }
                claim(*s, id, iface);
                fresh = true;
            } else if (s->state == SlotState::InProgress) {
                ++counters_.abandoned;  // superseded by a new transfer of the same sender and type
            }
            s->state = SlotState::InProgress;
            s->transferId = tail.transferId;
            s->toggle = true;
            s->priority = id.priority;
            s->crc = static_cast<std::uint16_t>(f.data[0] | (f.data[1] << 8));
            if (!s->seeded || s->signature != info->signature) {  // the seed once per slot and type
                Crc16 seed;
                seed.addSignature(info->signature);
                s->seed = seed.value();
                s->signature = info->signature;
                s->seeded = true;
            }
            s->limit = limit;
            noteStart(*s, nowUs, fresh);
            stamp(*s, nowUs);
            s->size = static_cast<std::uint16_t>(payloadHere);
            // The CRC runs as the bytes are copied (one pass over each byte).
            Crc16 c(s->seed);
            for (std::size_t i = 0; i < payloadHere; ++i) {
                const std::uint8_t b = f.data[kCrcBytes + i];
                s->buf[i] = b;
                c.add(b);
            }
            s->running = c.value();
            return result(RxStatus::InProgress);
        }

        // A continuation frame.
        if (s == nullptr || s->state != SlotState::InProgress) {
            return result(RxStatus::MissingStart);
        }
        if (tail.transferId != s->transferId) {
            return result(RxStatus::WrongTransferId);
        }
        if (tail.toggle != s->toggle) {
            return result(RxStatus::BadToggle);
        }
        if (s->size + n > s->limit) {
            ++counters_.abandoned;
            finish(*s, tail.transferId);
            return result(RxStatus::Overlong);
        }
        Crc16 c(s->running);
        for (std::size_t i = 0; i < n; ++i) {
            const std::uint8_t b = f.data[i];
            s->buf[s->size + i] = b;
            c.add(b);
        }
        s->running = c.value();
        s->size = static_cast<std::uint16_t>(s->size + n);
        s->toggle = !s->toggle;
        if (!tail.end) {
            return result(RxStatus::InProgress);
        }
        finish(*s, tail.transferId);
        const std::span<const std::uint8_t> payload(s->buf.data(), s->size);
        if (s->running != s->crc) {  // transferCrc(signature, payload), kept as the frames came
            return result(RxStatus::CrcMismatch);
        }
        cur_.priority = s->priority;
        cur_.timestampUs = s->timestampUs;
        cur_.payload = payload;
        return result(RxStatus::Complete);
    }

    /// The frame's result with the transfer filled so far (the fields written field by field:
    /// a zeroed 32-byte RxResult per frame was a memset call, about 45 instructions a frame).
    [[nodiscard]] RxResult result(RxStatus st) const noexcept { return RxResult{st, cur_}; }

    static void claim(Slot& s, const CanId& id, std::uint8_t iface) noexcept {
        s.state = SlotState::Idle;
        s.iface = iface;
        s.seeded = false;
        s.intervalUs = 0;
        s.source = id.source;
        s.destination = id.isService() ? id.destination : kBroadcastNodeId;
        s.dataTypeId = id.dataTypeId;
        s.kind = id.kind;
    }

    void count(RxStatus st) noexcept {
        switch (st) {
            case RxStatus::InProgress: ++counters_.accepted; break;
            case RxStatus::Complete:
                ++counters_.accepted;
                ++counters_.transfers;
                break;
            case RxStatus::NotForUs: ++counters_.notForUs; break;
            case RxStatus::Malformed: ++counters_.malformed; break;
            case RxStatus::UnknownType: ++counters_.unknownType; break;
            case RxStatus::MissingStart: ++counters_.missingStart; break;
            case RxStatus::BadToggle: ++counters_.badToggle; break;
            case RxStatus::WrongTransferId: ++counters_.wrongTransferId; break;
            case RxStatus::CrcMismatch: ++counters_.crcMismatch; break;
            case RxStatus::Overlong: ++counters_.overlong; break;
            case RxStatus::NoSlot: ++counters_.noSlot; break;
            case RxStatus::TableFull: ++counters_.tableFull; break;
            case RxStatus::OtherInterface: ++counters_.otherInterface; break;
        }
    }

    static constexpr std::uint64_t kNever = ~std::uint64_t{0};

    std::uint8_t local_;
    bool promiscuous_ = false;
    std::array<Slot, Slots> slots_{};
    std::size_t last_ = 0;  ///< the slot find() returned last
    /// expire()'s quiet interval: no slot times out for a nowUs within it (no slot used: all time).
    std::uint64_t quietFromUs_ = 0;
    std::uint64_t quietUntilUs_ = kNever;
    std::array<std::uint8_t, kFramePayload> single_{};
    RxTransfer cur_{};  ///< the transfer classify() builds (its payload valid until the next feed())
    RxCounters counters_{};
};

}  // namespace fsmc::dronecan
