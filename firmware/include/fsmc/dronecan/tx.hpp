// DroneCAN transmission: one transfer -> its CAN frames (specification 4.1, "Payload
// decomposition"), and the local node's transfer-ID map ("Transfer ID computation").
//
//   payload <= 7 bytes: one frame, payload + tail 0xC0 | transfer ID, no CRC
//   payload  > 7 bytes: CRC (little-endian) + payload cut into 7-byte pieces, every frame but the
//                       last full (DLC 8); tail: start on the first, end on the last, toggle 0, 1, ...
//   anonymous message:  (TxTransfer::anonymous, source 0) one frame only, its ID carrying the
//                       discriminator (bits 23..10) and the data type ID's low 2 bits (9..8): the
//                       specification's "Anonymous message transfers" (4.1), used by a node without
//                       a node ID for dynamic_node_id.Allocation requests
//
// Nothing is allocated: frames go one by one to a caller's sink (a callable taking
// `const hal::CanFrame&`, returning void, bool or hal::IoResult), or into a caller's span.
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

/// One outgoing transfer. For a response, `transferId` is the request's and `destination` the
/// requester (see responseTo() in transport.hpp).
struct TxTransfer {
    TransferKind kind = TransferKind::Message;
    std::uint16_t dataTypeId = 0;         ///< message: 0..65535; service: 0..255
    std::uint64_t signature = 0;          ///< data type signature (for the multi-frame CRC)
    std::uint8_t priority = kPriorityMedium;
    std::uint8_t source = 0;              ///< the local node, 1..127
    std::uint8_t destination = 0;         ///< services: 1..127; ignored for messages
    std::uint8_t transferId = 0;          ///< 0..31
    std::span<const std::uint8_t> payload{};
    /// An anonymous message (source 0): single frame only, a data type ID of 0..3 (the ID holds its
    /// 2 low bits), `discriminator` 0..0x3FFF in the ID's bits 23..10.
    bool anonymous = false;
    std::uint16_t discriminator = 0;
};

/// Anonymous messages: the data type IDs their identifier can carry (2 bits) and the discriminator's range.
inline constexpr std::uint16_t kMaxAnonymousDataTypeId = 3;
inline constexpr std::uint16_t kMaxDiscriminator = 0x3FFF;

enum class TxError : std::uint8_t {
    None = 0,
    BadPriority,      ///< priority > 31
    BadDataTypeId,    ///< service type ID > 255
    BadNodeId,        ///< source or (service) destination outside 1..127
    BadTransferId,    ///< transfer ID > 31
    BufferTooSmall,   ///< encodeTransfer: the span has fewer than frameCount() frames
    SinkRefused,      ///< the sink refused a frame: the frames before it were sent
    NotSingleFrame,   ///< an anonymous transfer whose payload exceeds one frame (7 bytes)
    BadDiscriminator, ///< an anonymous transfer's discriminator above 14 bits
};

struct TxResult {
    TxError error = TxError::None;
    std::size_t frames = 0;  ///< frames handed to the sink (and accepted by it)
    [[nodiscard]] constexpr bool ok() const noexcept { return error == TxError::None; }
};

/// Why `t` cannot be sent, or TxError::None.
[[nodiscard]] constexpr TxError validate(const TxTransfer& t) noexcept {
    if (t.priority > kMaxPriority) return TxError::BadPriority;
    if (t.transferId > kTransferIdMask) return TxError::BadTransferId;
    if (t.anonymous) {
        if (t.kind != TransferKind::Message || t.source != kAnonymousNodeId) return TxError::BadNodeId;
        if (t.dataTypeId > kMaxAnonymousDataTypeId) return TxError::BadDataTypeId;
        if (t.discriminator > kMaxDiscriminator) return TxError::BadDiscriminator;
        if (t.payload.size() > kFramePayload) return TxError::NotSingleFrame;
        return TxError::None;
    }
    if (t.source < kMinNodeId || t.source > kMaxNodeId) return TxError::BadNodeId;
    if (t.kind != TransferKind::Message) {
        if (t.dataTypeId > kMaxServiceTypeId) return TxError::BadDataTypeId;
        if (t.destination < kMinNodeId || t.destination > kMaxNodeId) return TxError::BadNodeId;
    }
    return TxError::None;
}

/// The 29-bit identifier every frame of `t` carries.
[[nodiscard]] constexpr std::uint32_t canIdOf(const TxTransfer& t) noexcept {
    if (t.anonymous) {
        CanId id{};
        id.priority = t.priority;
        id.source = kAnonymousNodeId;
        id.dataTypeId = t.dataTypeId;
        id.discriminator = t.discriminator;
        return composeId(id);
    }
    if (t.kind == TransferKind::Message) return composeMessageId(t.priority, t.dataTypeId, t.source);
    return composeServiceId(t.priority, static_cast<std::uint8_t>(t.dataTypeId), t.kind == TransferKind::Request,
                            t.destination, t.source);
}

namespace detail {
template <class Sink>
[[nodiscard]] constexpr bool sinkAccepts(Sink& sink, const hal::CanFrame& f) noexcept {
    using R = std::invoke_result_t<Sink&, const hal::CanFrame&>;
    if constexpr (std::is_void_v<R>) {
        sink(f);
        return true;
    } else if constexpr (std::is_same_v<R, hal::IoResult>) {
        return sink(f) == hal::IoResult::Done;
    } else {
        static_assert(std::is_convertible_v<R, bool>, "a frame sink returns void, bool or hal::IoResult");
        return static_cast<bool>(sink(f));
    }
}
}  // namespace detail

/// Split `t` into frames, in order, each handed to `sink`. Checks `t` first (nothing is sent when
/// it is invalid). A sink that refuses a frame stops the transfer there (SinkRefused, `frames`
/// says how many went): check the TX queue has frameCount(t.payload.size()) free places first
/// when a partial transfer matters.
template <class Sink>
constexpr TxResult emitTransfer(const TxTransfer& t, Sink&& sink) noexcept {
    static_assert(std::is_invocable_v<Sink&, const hal::CanFrame&>, "sink(const hal::CanFrame&)");
    TxResult r{};
    r.error = validate(t);
    if (!r.ok()) return r;

    hal::CanFrame f{};
    f.extended = true;
    f.id = canIdOf(t);
    const std::span<const std::uint8_t> p = t.payload;

    if (p.size() <= kFramePayload) {
        for (std::size_t i = 0; i < p.size(); ++i) f.data[i] = p[i];
        f.data[p.size()] = composeTail(Tail{true, true, false, t.transferId});
        f.dlc = static_cast<std::uint8_t>(p.size() + 1);
        if (!detail::sinkAccepts(sink, f)) {
            r.error = TxError::SinkRefused;
            return r;
        }
        r.frames = 1;
        return r;
    }

    const std::uint16_t crc = transferCrc(t.signature, p);
    // The byte stream is CRC low, CRC high, payload; `at` indexes it.
    const std::size_t streamSize = p.size() + kCrcBytes;
    std::size_t at = 0;
    bool toggle = false;
    while (at < streamSize) {
        const std::size_t n = (streamSize - at) < kFramePayload ? (streamSize - at) : kFramePayload;
        f.data = {};  // bytes past the DLC are zero, not the previous frame's
        for (std::size_t i = 0; i < n; ++i) {
            const std::size_t k = at + i;
            f.data[i] = k == 0 ? static_cast<std::uint8_t>(crc & 0xFFu)
                      : k == 1 ? static_cast<std::uint8_t>(crc >> 8)
                               : p[k - kCrcBytes];
        }
        const bool start = at == 0;
        const bool end = at + n == streamSize;
        f.data[n] = composeTail(Tail{start, end, toggle, t.transferId});
        f.dlc = static_cast<std::uint8_t>(n + 1);
        if (!detail::sinkAccepts(sink, f)) {
            r.error = TxError::SinkRefused;
            return r;
        }
        ++r.frames;
        at += n;
        toggle = !toggle;
    }
    return r;
}

/// emitTransfer into `out` (frames [0, result.frames) written); BufferTooSmall writes nothing.
constexpr TxResult encodeTransfer(const TxTransfer& t, std::span<hal::CanFrame> out) noexcept {
    if (validate(t) == TxError::None && out.size() < frameCount(t.payload.size())) {
        return TxResult{TxError::BufferTooSmall, 0};
    }
    std::size_t i = 0;
    return emitTransfer(t, [&](const hal::CanFrame& f) noexcept {
        out[i++] = f;
    });
}

/// The local node's transfer-ID map: one counter per (kind, data type ID, destination) of the
/// messages and requests it sends (a response copies its request's ID and needs none). An entry
/// starts at 0; next() returns the current value and increments it (mod 32). When the table is
/// full, an entry unused for more than 2 s is reused (the specification allows forgetting those);
/// if there is none, next() refuses (nullopt, counted in refusals()).
template <std::size_t Capacity = 16>
class TransferIdMap {
    static_assert(Capacity > 0);

public:
    [[nodiscard]] constexpr std::optional<std::uint8_t> next(TransferKind kind, std::uint16_t dataTypeId,
                                                             std::uint8_t destination, std::uint64_t nowUs) noexcept {
        if (kind == TransferKind::Response) {
            ++refusals_;
            return std::nullopt;
        }
        if (kind == TransferKind::Message) destination = kBroadcastNodeId;
        Entry* free = nullptr;
        Entry* stale = nullptr;
        for (Entry& e : entries_) {
            if (!e.used) {
                if (free == nullptr) free = &e;
                continue;
            }
            if (e.kind == kind && e.dataTypeId == dataTypeId && e.destination == destination) {
                return take(e, nowUs);
            }
            if (nowUs - e.lastUsedUs > kTransferIdTimeoutUs &&
                (stale == nullptr || e.lastUsedUs < stale->lastUsedUs)) {
                stale = &e;
            }
        }
        Entry* e = free != nullptr ? free : stale;
        if (e == nullptr) {
            ++refusals_;
            return std::nullopt;
        }
        *e = Entry{true, kind, dataTypeId, destination, 0, nowUs};
        return take(*e, nowUs);
    }

    /// The value next() would return for this descriptor (0 when it has no entry), without taking it.
    [[nodiscard]] constexpr std::uint8_t peek(TransferKind kind, std::uint16_t dataTypeId,
                                              std::uint8_t destination) const noexcept {
        if (kind == TransferKind::Message) destination = kBroadcastNodeId;
        for (const Entry& e : entries_) {
            if (e.used && e.kind == kind && e.dataTypeId == dataTypeId && e.destination == destination) return e.next;
        }
        return 0;
    }

    [[nodiscard]] constexpr std::size_t size() const noexcept {
        std::size_t n = 0;
        for (const Entry& e : entries_) n += e.used ? 1u : 0u;
        return n;
    }
    [[nodiscard]] static constexpr std::size_t capacity() noexcept { return Capacity; }
    [[nodiscard]] constexpr std::uint64_t refusals() const noexcept { return refusals_; }

private:
    struct Entry {
        bool used = false;
        TransferKind kind = TransferKind::Message;
        std::uint16_t dataTypeId = 0;
        std::uint8_t destination = 0;
        std::uint8_t next = 0;
        std::uint64_t lastUsedUs = 0;
    };
    static constexpr std::uint8_t take(Entry& e, std::uint64_t nowUs) noexcept {
        const std::uint8_t id = e.next;
        e.next = nextTransferId(e.next);
        e.lastUsedUs = nowUs;
        return id;
    }

    std::array<Entry, Capacity> entries_{};
    std::uint64_t refusals_ = 0;
};

}  // namespace fsmc::dronecan
