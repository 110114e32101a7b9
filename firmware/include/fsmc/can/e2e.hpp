// End-to-end protection of the fsmc CAN frames: CRC-8 SAE J1850 and AUTOSAR E2E profile 1 in the
// project's layout. The frame-level contract is docs/can-protocol.md ("End-to-end protection").
//
//   every protected frame: standard 11-bit ID, DLC 8
//   byte 6  bits 0-3  alive counter, +1 per frame of that ID, modulo 16 (0..15, 15 -> 0)
//           bits 4-7  frame-specific flags (covered by the CRC)
//   byte 7            CRC-8 SAE J1850 over Data ID low byte, Data ID high byte, bytes 0..6
//   Data ID = the frame's 11-bit CAN ID (0x0100 for MOMENT_CMD): low byte 0x00, high byte 0x01
//
// What was followed (AUTOSAR):
//  - CRC: "Specification of CRC Routines" (AUTOSAR_SWS_CRCLibrary), Crc_CalculateCRC8: 8-bit SAE
//    J1850, polynomial 0x1D, initial value 0xFF, no reflection, XOR value 0xFF, check 0x4B, magic
//    check 0xC4. With IsFirstCall = FALSE the start value is "the return value of the previous
//    call": the library undoes the final XOR (register = start ^ 0xFF) and goes on, so a CRC over a
//    block equals the chained CRCs over its pieces. crc8SaeJ1850() below is that function.
//  - E2E profile 1, DataIDMode E2E_P01_DATAID_BOTH (AUTOSAR_PRS_E2EProtocol / SWS_E2ELibrary,
//    E2E_P01Protect): Crc = Crc_CalculateCRC8(&DataID_low, 1, 0xFF, FALSE);
//    Crc = Crc_CalculateCRC8(&DataID_high, 1, Crc, FALSE); Crc = Crc_CalculateCRC8(data without the
//    CRC byte, ..., Crc, FALSE); CRC = Crc ^ 0xFF. Start 0xFF with IsFirstCall FALSE means a
//    register of 0x00, and the last XOR cancels the library's: profile 1's CRC is the J1850
//    polynomial with start 0x00 and final XOR 0x00 (not the plain J1850 CRC). Checked against the
//    PRS's profile 1 examples (Data ID 0x123, 8 zero bytes, CRC in byte 0, counter in byte 1):
//    counter 0 -> CRC 0xCC, counter 1 -> 0x91 (tests/test_e2e.cpp), and against the sequencing of
//    open implementations of E2E_P01Protect (e.g. the MIT `e2e` Python package's compute_p01_crc).
//  - E2E_P01Check's classification (Ok / Repeated / OkSomeLost / WrongSequence / WrongCrc /
//    Initial), with DeltaCounter = (received - last valid) modulo the counter range.
//
// Where fsmc deviates from profile 1, on purpose: the counter uses all 16 values (profile 1 counts
// 0..14 and reserves 15); the CRC sits at the end (byte 7), the counter in byte 6; the receiver has
// no MaxNoNewOrRepeatedData / SyncCounter state: after a WrongSequence the next valid frame is taken
// as a new start (Initial), and MaxDeltaCounter is fixed (profile 1 widens it after a repetition).
//
// Firmware rules: constexpr, noexcept, no heap; the 256-byte CRC table is constexpr (flash).
#pragma once

#include "fsmc/hal/can.hpp"

#include <array>
#include <cstddef>
#include <cstdint>
#include <limits>

namespace fsmc::can {

/// CRC-8 SAE J1850 parameters (AUTOSAR Crc_CalculateCRC8).
inline constexpr std::uint8_t kCrc8Polynomial = 0x1D;
inline constexpr std::uint8_t kCrc8InitialValue = 0xFF;
inline constexpr std::uint8_t kCrc8XorValue = 0xFF;

/// Layout of every protected frame.
inline constexpr std::uint8_t kE2eDlc = 8;
inline constexpr std::size_t kE2eCounterByte = 6;  ///< bits 0-3 counter, bits 4-7 flags
inline constexpr std::size_t kE2eCrcByte = 7;
inline constexpr std::uint8_t kE2eCounterMask = 0x0F;
inline constexpr std::uint8_t kE2eCounterModulo = 16;

namespace detail {
[[nodiscard]] constexpr std::array<std::uint8_t, 256> makeCrc8Table() noexcept {
    std::array<std::uint8_t, 256> t{};
    for (std::size_t i = 0; i < t.size(); ++i) {
        auto r = static_cast<std::uint8_t>(i);
        for (int bit = 0; bit < 8; ++bit) {
            r = (r & 0x80u) != 0 ? static_cast<std::uint8_t>((r << 1) ^ kCrc8Polynomial)
                                 : static_cast<std::uint8_t>(r << 1);
        }
        t[i] = r;
    }
    return t;
}
/// Remainder of each byte value (MSB first, no reflection).
inline constexpr std::array<std::uint8_t, 256> kCrc8Table = makeCrc8Table();

/// Saturating +n (the receiver's counters never wrap).
constexpr void addSaturating(std::uint32_t& c, std::uint32_t n = 1) noexcept {
    c = (c > std::numeric_limits<std::uint32_t>::max() - n) ? std::numeric_limits<std::uint32_t>::max()
                                                            : c + n;
}
}  // namespace detail

/// CRC-8 SAE J1850 over `n` bytes, as AUTOSAR Crc_CalculateCRC8(data, n, start, firstCall):
/// firstCall = true starts from 0xFF and ignores `start`; firstCall = false continues from `start`,
/// the value the previous call returned. The result has the final XOR 0xFF applied.
[[nodiscard]] constexpr std::uint8_t crc8SaeJ1850(const std::uint8_t* data, std::size_t n,
                                                  std::uint8_t start, bool firstCall) noexcept {
    auto crc = firstCall ? kCrc8InitialValue : static_cast<std::uint8_t>(start ^ kCrc8XorValue);
    for (std::size_t i = 0; i < n; ++i) crc = detail::kCrc8Table[static_cast<std::uint8_t>(crc ^ data[i])];
    return static_cast<std::uint8_t>(crc ^ kCrc8XorValue);
}

/// Profile 1 CRC (DataIDMode both) of data bytes `data[0..n)` under a 16-bit Data ID, sequenced
/// as E2E_P01Protect: Data ID low byte, high byte, the data; start 0xFF not-first-call; final ^0xFF.
[[nodiscard]] constexpr std::uint8_t e2eP01Crc(std::uint16_t dataId, const std::uint8_t* data,
                                               std::size_t n) noexcept {
    const std::array<std::uint8_t, 2> id{static_cast<std::uint8_t>(dataId & 0xFFu),  // low byte
                                         static_cast<std::uint8_t>(dataId >> 8)};   // high byte
    std::uint8_t crc = crc8SaeJ1850(id.data(), 1, kCrc8XorValue, false);
    crc = crc8SaeJ1850(id.data() + 1, 1, crc, false);
    crc = crc8SaeJ1850(data, n, crc, false);
    return static_cast<std::uint8_t>(crc ^ kCrc8XorValue);
}

/// The CRC byte 7 of `f` must hold: profile 1 over Data ID = f.id (low 16 bits) and bytes 0..6.
[[nodiscard]] constexpr std::uint8_t e2eCrc(const hal::CanFrame& f) noexcept {
    return e2eP01Crc(static_cast<std::uint16_t>(f.id & 0xFFFFu), f.data.data(), kE2eCrcByte);
}

/// Writes the alive counter (counter & 0xF) into byte 6 bits 0-3, keeping the flag bits 4-7, then
/// the CRC into byte 7. Call it last, after every other byte of the frame is final.
constexpr void e2eProtect(hal::CanFrame& f, std::uint8_t counter) noexcept {
    f.data[kE2eCounterByte] = static_cast<std::uint8_t>((f.data[kE2eCounterByte] & 0xF0u) |
                                                        (counter & kE2eCounterMask));
    f.data[kE2eCrcByte] = e2eCrc(f);
}

/// Alive counter, flags (bits 4-7 of byte 6, shifted down) and CRC byte of a frame, unchecked.
[[nodiscard]] constexpr std::uint8_t e2eCounterOf(const hal::CanFrame& f) noexcept {
    return static_cast<std::uint8_t>(f.data[kE2eCounterByte] & kE2eCounterMask);
}
[[nodiscard]] constexpr std::uint8_t e2eFlagsOf(const hal::CanFrame& f) noexcept {
    return static_cast<std::uint8_t>(f.data[kE2eCounterByte] >> 4);
}
/// True when byte 7 is the CRC of the rest (says nothing about ID, DLC or sequence).
[[nodiscard]] constexpr bool e2eCrcOk(const hal::CanFrame& f) noexcept {
    return f.data[kE2eCrcByte] == e2eCrc(f);
}

/// Classification of one received frame (E2E_P01Check's statuses, see E2eReceiver).
enum class E2eStatus : std::uint8_t {
    Ok,             ///< counter advanced by exactly 1: act on it
    Initial,        ///< first valid frame after start, reset or a wrong sequence: act on it
    Repeated,       ///< counter equal to the last accepted one: ignore
    OkSomeLost,     ///< counter advanced by 2..maxDeltaCounter: act on it, delta-1 frames lost
    WrongSequence,  ///< counter advanced by more than maxDeltaCounter: ignore, resynchronise
    WrongCrc,       ///< CRC mismatch: ignore
    WrongLength,    ///< not this receiver's frame: other ID, DLC != 8 or extended ID: ignore
};

/// Per-class frame counts of one receiver; each saturates at 2^32-1, never wraps.
struct E2eCounters {
    std::uint32_t ok = 0;
    std::uint32_t initial = 0;
    std::uint32_t repeated = 0;
    std::uint32_t okSomeLost = 0;
    std::uint32_t framesLost = 0;  ///< sum of (delta - 1) over OkSomeLost frames
    std::uint32_t wrongSequence = 0;
    std::uint32_t wrongCrc = 0;
    std::uint32_t wrongLength = 0;

    friend constexpr bool operator==(const E2eCounters&, const E2eCounters&) noexcept = default;
};

/// Adds `b` into `a` (saturating), e.g. to total several receivers for the FC_E2E frame.
constexpr void accumulate(E2eCounters& a, const E2eCounters& b) noexcept {
    detail::addSaturating(a.ok, b.ok);
    detail::addSaturating(a.initial, b.initial);
    detail::addSaturating(a.repeated, b.repeated);
    detail::addSaturating(a.okSomeLost, b.okSomeLost);
    detail::addSaturating(a.framesLost, b.framesLost);
    detail::addSaturating(a.wrongSequence, b.wrongSequence);
    detail::addSaturating(a.wrongCrc, b.wrongCrc);
    detail::addSaturating(a.wrongLength, b.wrongLength);
}

/// The receiving side of one protected ID. check() classifies each frame in this order:
/// WrongLength (ID, DLC, format), WrongCrc, then the counter against the last accepted one:
/// the first valid frame is Initial; delta = (counter - last) mod 16 is 0 -> Repeated, 1 -> Ok,
/// 2..maxDeltaCounter -> OkSomeLost, larger -> WrongSequence, after which the next valid frame is
/// Initial again. Only accepted frames (Ok, Initial, OkSomeLost) move the last counter.
/// Limitation of a 4-bit counter: losing exactly 16k frames looks like Repeated, 16k+1 like Ok.
class E2eReceiver {
public:
    /// `maxDeltaCounter` is limited to 1..15 (1: any lost frame is a wrong sequence).
    explicit constexpr E2eReceiver(std::uint32_t id, std::uint8_t maxDeltaCounter = 2) noexcept
        : id_{id},
          maxDelta_{maxDeltaCounter < 1 ? std::uint8_t{1}
                                        : (maxDeltaCounter > 15 ? std::uint8_t{15} : maxDeltaCounter)} {}

    /// Classifies `f`, updates the counters and the sequence state.
    constexpr E2eStatus check(const hal::CanFrame& f) noexcept {
        if (f.extended || f.id != id_ || f.dlc != kE2eDlc) {
            detail::addSaturating(counters_.wrongLength);
            return E2eStatus::WrongLength;
        }
        if (!e2eCrcOk(f)) {
            detail::addSaturating(counters_.wrongCrc);
            return E2eStatus::WrongCrc;
        }
        const std::uint8_t c = e2eCounterOf(f);
        if (!synchronised_) {
            synchronised_ = true;
            last_ = c;
            detail::addSaturating(counters_.initial);
            return E2eStatus::Initial;
        }
        const auto delta = static_cast<std::uint8_t>((c - last_) & kE2eCounterMask);
        if (delta == 0) {
            detail::addSaturating(counters_.repeated);
            return E2eStatus::Repeated;
        }
        if (delta == 1) {
            last_ = c;
            detail::addSaturating(counters_.ok);
            return E2eStatus::Ok;
        }
        if (delta <= maxDelta_) {
            last_ = c;
            detail::addSaturating(counters_.okSomeLost);
            detail::addSaturating(counters_.framesLost, static_cast<std::uint32_t>(delta - 1u));
            return E2eStatus::OkSomeLost;
        }
        synchronised_ = false;
        detail::addSaturating(counters_.wrongSequence);
        return E2eStatus::WrongSequence;
    }

    /// True for the statuses whose frame is acted on: Ok, Initial, OkSomeLost.
    [[nodiscard]] static constexpr bool accept(E2eStatus s) noexcept {
        return s == E2eStatus::Ok || s == E2eStatus::Initial || s == E2eStatus::OkSomeLost;
    }

    [[nodiscard]] constexpr const E2eCounters& counters() const noexcept { return counters_; }
    /// Back to the start: the next valid frame is Initial, and the counters are zero.
    constexpr void reset() noexcept {
        synchronised_ = false;
        last_ = 0;
        counters_ = E2eCounters{};
    }
    /// Forget the sequence only (the next valid frame is Initial); the counters stay.
    constexpr void resynchronise() noexcept { synchronised_ = false; }

    [[nodiscard]] constexpr std::uint32_t id() const noexcept { return id_; }
    [[nodiscard]] constexpr std::uint8_t maxDeltaCounter() const noexcept { return maxDelta_; }
    /// Counter of the last accepted frame (meaningful once synchronised()).
    [[nodiscard]] constexpr std::uint8_t lastCounter() const noexcept { return last_; }
    [[nodiscard]] constexpr bool synchronised() const noexcept { return synchronised_; }

private:
    std::uint32_t id_;
    std::uint8_t maxDelta_;
    std::uint8_t last_ = 0;
    bool synchronised_ = false;
    E2eCounters counters_{};
};

/// The sending side: the alive counter of one sender, +1 per frame (or per group of frames sent
/// together, each of a different ID, such as ATTITUDE + RATES of one sample), modulo 16. Every
/// sender of the project steps its counters through this type.
class AliveCounter {
public:
    constexpr AliveCounter() noexcept = default;
    /// Starts at `first` (modulo 16), e.g. a counter restored from a file.
    explicit constexpr AliveCounter(std::uint8_t first) noexcept
        : counter_{static_cast<std::uint8_t>(first & kE2eCounterMask)} {}
    /// The value for this frame or group, and the counter advanced for the next one.
    constexpr std::uint8_t take() noexcept {
        const std::uint8_t v = counter_;
        counter_ = static_cast<std::uint8_t>((counter_ + 1u) & kE2eCounterMask);
        return v;
    }
    /// Protects `f` with the current value (e2eProtect) and advances.
    constexpr void protect(hal::CanFrame& f) noexcept { e2eProtect(f, take()); }
    /// The value the next frame or group will carry.
    [[nodiscard]] constexpr std::uint8_t next() const noexcept { return counter_; }

private:
    std::uint8_t counter_ = 0;
};

}  // namespace fsmc::can
