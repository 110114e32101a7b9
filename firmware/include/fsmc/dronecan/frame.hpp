// DroneCAN (UAVCAN v0) CAN frame level: the 29-bit identifier, the tail byte, the transfer CRC
// and transfer-ID arithmetic. Written from the specification, dronecan/dronecan.github.io
// Specification/4.1_CAN_bus_transport_layer.md ("CAN frame format", "Transfer CRC", "Transfer ID
// comparison"); the independent implementation's test vectors are in docs/dronecan.md ("Test
// vectors").
//
//   29-bit ID, message:   28..24 priority | 23..8 data type ID (16 bits)          | 7: 0 | 6..0 source
//   29-bit ID, anonymous: 28..24 priority | 23..10 discriminator | 9..8 type ID   | 7: 0 | 6..0 = 0
//   29-bit ID, service:   28..24 priority | 23..16 service type ID | 15 request(1) | 14..8 destination
//                                                                               | 7: 1 | 6..0 source
//   tail byte (last data byte of every frame): 7 start | 6 end | 5 toggle | 4..0 transfer ID
//
// CRC-16-CCITT-FALSE: initial 0xFFFF, polynomial 0x1021, not reflected, no final XOR, check 0x29B1
// for "123456789". The transfer CRC of a multi-frame transfer runs over the data type signature
// (8 bytes, least significant first) and then the payload; it travels little-endian in the first two
// payload bytes of the first frame.
//
// Firmware rules: constexpr, noexcept, no heap; the CRC table is constexpr (512 B of flash).
#pragma once

#include "fsmc/hal/can.hpp"

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

namespace fsmc::dronecan {

/// What a transfer is: a broadcast message, a service request or a service response.
enum class TransferKind : std::uint8_t { Message = 0, Request = 1, Response = 2 };

inline constexpr std::uint8_t kMaxPriority = 31;           ///< 0 highest, 31 lowest
inline constexpr std::uint8_t kPriorityMedium = 16;
inline constexpr std::uint8_t kMinNodeId = 1;
inline constexpr std::uint8_t kMaxNodeId = 127;
inline constexpr std::uint8_t kAnonymousNodeId = 0;

/// The time from `thenUs` to `nowUs` [µs], 0 when `thenUs` is later: a receive stamp taken by a
/// poll may be ahead of the time a tick reads (the board's clock is read at different moments), and
/// an unsigned difference would wrap to "a very long time ago".
[[nodiscard]] constexpr std::uint64_t elapsedUs(std::uint64_t nowUs, std::uint64_t thenUs) noexcept {
    return nowUs > thenUs ? nowUs - thenUs : 0;
}        ///< source of an anonymous message
inline constexpr std::uint8_t kBroadcastNodeId = 0;        ///< "destination" of a message
inline constexpr std::uint16_t kMaxServiceTypeId = 255;
inline constexpr std::uint8_t kTransferIdBits = 5;
inline constexpr std::uint8_t kTransferIdModulo = 32;
inline constexpr std::uint8_t kTransferIdMask = kTransferIdModulo - 1;
inline constexpr std::size_t kFramePayload = 7;            ///< payload bytes per frame (8 minus the tail)
inline constexpr std::size_t kCrcBytes = 2;                ///< transfer CRC at the start of a multi-frame transfer
inline constexpr std::uint64_t kTransferIdTimeoutUs = 2'000'000;  ///< state forgotten after 2 s
inline constexpr std::uint32_t kMaxExtendedId = 0x1FFFFFFFu;

/// The fields of a DroneCAN 29-bit identifier.
struct CanId {
    std::uint8_t priority = kPriorityMedium;
    TransferKind kind = TransferKind::Message;
    std::uint16_t dataTypeId = 0;      ///< message: 16 bits; service: 8 bits; anonymous: 2 bits
    std::uint8_t source = 0;           ///< 0 only for an anonymous message
    std::uint8_t destination = 0;      ///< services only; kBroadcastNodeId for messages
    std::uint16_t discriminator = 0;   ///< anonymous messages only (14 bits)
    [[nodiscard]] constexpr bool isService() const noexcept { return kind != TransferKind::Message; }
    [[nodiscard]] constexpr bool anonymous() const noexcept {
        return kind == TransferKind::Message && source == kAnonymousNodeId;
    }
    friend constexpr bool operator==(const CanId&, const CanId&) noexcept = default;
};

/// The identifier of a message frame. Fields are masked to their widths; the caller validates
/// them (emitTransfer does).
[[nodiscard]] constexpr std::uint32_t composeMessageId(std::uint8_t priority, std::uint16_t dataTypeId,
                                                       std::uint8_t source) noexcept {
    return (static_cast<std::uint32_t>(priority & kMaxPriority) << 24) |
           (static_cast<std::uint32_t>(dataTypeId) << 8) | (static_cast<std::uint32_t>(source) & 0x7Fu);
}

/// The identifier of a service frame (request = true for a request, false for a response).
[[nodiscard]] constexpr std::uint32_t composeServiceId(std::uint8_t priority, std::uint8_t serviceTypeId, bool request,
                                                       std::uint8_t destination, std::uint8_t source) noexcept {
    return (static_cast<std::uint32_t>(priority & kMaxPriority) << 24) |
           (static_cast<std::uint32_t>(serviceTypeId) << 16) | (request ? 0x8000u : 0u) |
           ((static_cast<std::uint32_t>(destination) & 0x7Fu) << 8) | 0x80u |
           (static_cast<std::uint32_t>(source) & 0x7Fu);
}

/// The identifier of `id`'s fields (service type IDs are truncated to 8 bits).
[[nodiscard]] constexpr std::uint32_t composeId(const CanId& id) noexcept {
    if (id.isService()) {
        return composeServiceId(id.priority, static_cast<std::uint8_t>(id.dataTypeId & 0xFFu),
                                id.kind == TransferKind::Request, id.destination, id.source);
    }
    if (id.source == kAnonymousNodeId) {
        return (static_cast<std::uint32_t>(id.priority & kMaxPriority) << 24) |
               (static_cast<std::uint32_t>(id.discriminator & 0x3FFFu) << 10) |
               (static_cast<std::uint32_t>(id.dataTypeId & 0x3u) << 8);
    }
    return composeMessageId(id.priority, id.dataTypeId, id.source);
}

/// The fields of a 29-bit identifier (bits above 28 are ignored).
[[nodiscard]] constexpr CanId parseId(std::uint32_t raw) noexcept {
    CanId id{};
    id.priority = static_cast<std::uint8_t>((raw >> 24) & kMaxPriority);
    id.source = static_cast<std::uint8_t>(raw & 0x7Fu);
    if ((raw & 0x80u) != 0) {
        id.kind = (raw & 0x8000u) != 0 ? TransferKind::Request : TransferKind::Response;
        id.dataTypeId = static_cast<std::uint16_t>((raw >> 16) & 0xFFu);
        id.destination = static_cast<std::uint8_t>((raw >> 8) & 0x7Fu);
    } else if (id.source == kAnonymousNodeId) {
        id.kind = TransferKind::Message;
        id.dataTypeId = static_cast<std::uint16_t>((raw >> 8) & 0x3u);
        id.discriminator = static_cast<std::uint16_t>((raw >> 10) & 0x3FFFu);
    } else {
        id.kind = TransferKind::Message;
        id.dataTypeId = static_cast<std::uint16_t>((raw >> 8) & 0xFFFFu);
    }
    return id;
}

/// The tail byte's fields.
struct Tail {
    bool start = false;
    bool end = false;
    bool toggle = false;
    std::uint8_t transferId = 0;  ///< 0..31
    friend constexpr bool operator==(const Tail&, const Tail&) noexcept = default;
};

[[nodiscard]] constexpr std::uint8_t composeTail(const Tail& t) noexcept {
    return static_cast<std::uint8_t>((t.start ? 0x80u : 0u) | (t.end ? 0x40u : 0u) | (t.toggle ? 0x20u : 0u) |
                                     (t.transferId & kTransferIdMask));
}

[[nodiscard]] constexpr Tail parseTail(std::uint8_t b) noexcept {
    return Tail{(b & 0x80u) != 0, (b & 0x40u) != 0, (b & 0x20u) != 0,
                static_cast<std::uint8_t>(b & kTransferIdMask)};
}

/// Transfer-ID forward distance (specification, "Transfer ID comparison"): how many increments
/// (mod 32) take `a` to `b`; 0..31.
[[nodiscard]] constexpr std::uint8_t forwardDistance(std::uint8_t a, std::uint8_t b) noexcept {
    return static_cast<std::uint8_t>((b - a) & kTransferIdMask);
}

[[nodiscard]] constexpr std::uint8_t nextTransferId(std::uint8_t id) noexcept {
    return static_cast<std::uint8_t>((id + 1u) & kTransferIdMask);
}

// ---- CRC-16-CCITT-FALSE ------------------------------------------------------------------------

inline constexpr std::uint16_t kCrc16Polynomial = 0x1021;
inline constexpr std::uint16_t kCrc16Initial = 0xFFFF;

namespace detail {
[[nodiscard]] constexpr std::array<std::uint16_t, 256> makeCrc16Table() noexcept {
    std::array<std::uint16_t, 256> t{};
    for (std::size_t i = 0; i < t.size(); ++i) {
        auto r = static_cast<std::uint16_t>(i << 8);
        for (int bit = 0; bit < 8; ++bit) {
            r = (r & 0x8000u) != 0 ? static_cast<std::uint16_t>((r << 1) ^ kCrc16Polynomial)
                                   : static_cast<std::uint16_t>(r << 1);
        }
        t[i] = r;
    }
    return t;
}
inline constexpr std::array<std::uint16_t, 256> kCrc16Table = makeCrc16Table();
}  // namespace detail

/// A running CRC-16-CCITT-FALSE.
class Crc16 {
public:
    constexpr Crc16() noexcept = default;
    constexpr explicit Crc16(std::uint16_t start) noexcept : value_(start) {}
    constexpr void add(std::uint8_t b) noexcept {
        const auto index = static_cast<std::uint8_t>((value_ >> 8) ^ b);
        value_ = static_cast<std::uint16_t>((value_ << 8) ^ detail::kCrc16Table[index]);
    }
    constexpr void add(std::span<const std::uint8_t> bytes) noexcept {
        for (const std::uint8_t b : bytes) add(b);
    }
    /// The 8 bytes of a data type signature, least significant first.
    constexpr void addSignature(std::uint64_t signature) noexcept {
        for (int i = 0; i < 8; ++i) add(static_cast<std::uint8_t>((signature >> (8 * i)) & 0xFFu));
    }
    [[nodiscard]] constexpr std::uint16_t value() const noexcept { return value_; }

private:
    std::uint16_t value_ = kCrc16Initial;
};

/// CRC-16-CCITT-FALSE of `bytes`.
[[nodiscard]] constexpr std::uint16_t crc16CcittFalse(std::span<const std::uint8_t> bytes) noexcept {
    Crc16 c;
    c.add(bytes);
    return c.value();
}

/// The transfer CRC: over the signature (little-endian), then the payload.
[[nodiscard]] constexpr std::uint16_t transferCrc(std::uint64_t signature,
                                                  std::span<const std::uint8_t> payload) noexcept {
    Crc16 c;
    c.addSignature(signature);
    c.add(payload);
    return c.value();
}

/// Frames a transfer of `payloadSize` bytes takes: 1 up to 7 bytes, else ceil((size + 2) / 7).
[[nodiscard]] constexpr std::size_t frameCount(std::size_t payloadSize) noexcept {
    if (payloadSize <= kFramePayload) return 1;
    return (payloadSize + kCrcBytes + kFramePayload - 1) / kFramePayload;
}

}  // namespace fsmc::dronecan
