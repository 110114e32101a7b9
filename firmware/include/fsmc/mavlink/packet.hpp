// MAVLink framing: a message into a v2 frame (with the v2 trailing-zero truncation), and a
// byte-at-a-time Parser for v2 (0xFD) and v1 (0xFE) frames that checks each frame's checksum
// with its message's CRC_EXTRA (the generated table of fsmc/mavlink/messages.hpp).
//
// v2 frame: 0xFD, len, incompat_flags, compat_flags, seq, sysid, compid, msgid (3 bytes, LE),
//           payload (len bytes), checksum (2 bytes, LE) [, signature (13 bytes) when
//           incompat_flags has MAVLINK_IFLAG_SIGNED (0x01)]
// v1 frame: 0xFE, len, seq, sysid, compid, msgid (1 byte), payload, checksum
// The checksum (fsmc/mavlink/crc.hpp) covers every byte after the start marker up to the payload's
// end, then CRC_EXTRA.
//
// What the Parser does with a candidate frame (a start marker and what follows it):
//   - a known message with a good checksum: delivered (a v2 payload shorter than the message is
//     zero-extended by decode; a longer one, from a newer definition, keeps its known fields);
//   - a message ID not in the table (its checksum cannot be checked): skipped whole, counted
//     (unknownId, its bytes skippedBytes);
//   - a v2 frame with incompat_flags != 0 (a signed frame: signing is not supported, or a flag
//     this version does not know): skipped whole (with its 13 signature bytes when signed),
//     counted (incompatFlags, skippedBytes);
//   - a v1 frame of a known message whose length is outside the message's [minimum, maximum]:
//     counted (badLength);
//   - a bad checksum: counted (badCrc).
// After badLength or badCrc the candidate's start marker is garbage and the bytes after it are
// scanned again, so a truncated frame does not take the next good frame with it. Every byte is
// accounted for: bytes == frameBytes + skippedBytes + garbageBytes + pending().
// noexcept, no heap: the Parser holds one frame's bytes (kMaxFrameLen) and nothing else.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "fsmc/mavlink/crc.hpp"
#include "fsmc/mavlink/messages.hpp"

namespace fsmc::mavlink {

inline constexpr std::uint8_t kStxV2 = 0xFD;
inline constexpr std::uint8_t kStxV1 = 0xFE;
inline constexpr std::size_t kHeaderLenV2 = 10;  ///< with the start marker
inline constexpr std::size_t kHeaderLenV1 = 6;
inline constexpr std::size_t kChecksumLen = 2;
inline constexpr std::size_t kSignatureLen = 13;
inline constexpr std::size_t kMaxPayloadLen = 255;
inline constexpr std::uint8_t kIncompatFlagSigned = 0x01;  ///< MAVLINK_IFLAG_SIGNED
/// The longest v2 frame (signed); encodeFrame writes at most kHeaderLenV2 + 255 + 2 = 267 bytes.
inline constexpr std::size_t kMaxFrameLen = kHeaderLenV2 + kMaxPayloadLen + kChecksumLen + kSignatureLen;

struct FrameHeader {
    std::uint8_t seq = 0;
    std::uint8_t sysid = 0;
    std::uint8_t compid = 0;
    std::uint32_t msgid = 0;  ///< 24 bits in v2, 8 in v1
    bool v2 = true;
};

/// A checked frame: its header and its payload as received (len bytes, possibly truncated).
struct Frame {
    FrameHeader h;
    std::uint8_t len = 0;
    std::array<std::uint8_t, kMaxPayloadLen> payload{};
};

/// The length a v2 payload travels with: trailing zero bytes removed, never below 1 byte.
[[nodiscard]] constexpr std::size_t truncatedLength(const std::uint8_t* payload, std::size_t len) noexcept {
    while (len > 1 && payload[len - 1] == 0) --len;
    return len;
}

/// One v2 frame of an encoded payload into `out` (>= kHeaderLenV2 + len + 2 bytes); the payload
/// is truncated (truncatedLength). Returns the frame's length; 0 when len > 255 or msgid > 24 bits.
inline std::size_t encodeFrameBytes(std::uint32_t msgid, std::uint8_t crcExtra, const std::uint8_t* payload,
                             std::size_t len, std::uint8_t seq, std::uint8_t sysid, std::uint8_t compid,
                             std::uint8_t* out) noexcept;

/// One v1 frame (no truncation: v1 has none) into `out` (>= kHeaderLenV1 + len + 2 bytes).
/// Returns the frame's length; 0 when len > 255 or msgid > 255.
inline std::size_t encodeFrameBytesV1(std::uint32_t msgid, std::uint8_t crcExtra, const std::uint8_t* payload,
                               std::size_t len, std::uint8_t seq, std::uint8_t sysid, std::uint8_t compid,
                               std::uint8_t* out) noexcept;

/// A message as one whole v2 frame into `out` (>= kMaxFrameLen bytes); returns its length.
template <class M>
std::size_t encodeFrame(const M& m, std::uint8_t seq, std::uint8_t sysid, std::uint8_t compid,
                        std::uint8_t* out) noexcept {
    std::array<std::uint8_t, M::kMaxLen> p{};
    const std::size_t n = m.encode(p.data());
    return encodeFrameBytes(M::kId, M::kCrcExtra, p.data(), n, seq, sysid, compid, out);
}

/// A message as a v1 frame (its fields without the extensions, kMinLen bytes); messages with an
/// ID below 256 only. For tests and for peers that speak only v1.
template <class M>
std::size_t encodeFrameV1(const M& m, std::uint8_t seq, std::uint8_t sysid, std::uint8_t compid,
                          std::uint8_t* out) noexcept {
    static_assert(M::kId < 256, "MAVLink 1 carries message IDs 0..255 only");
    std::array<std::uint8_t, M::kMaxLen> p{};
    m.encode(p.data());
    return encodeFrameBytesV1(M::kId, M::kCrcExtra, p.data(), M::kMinLen, seq, sysid, compid, out);
}

/// The frame's message as M: false when the frame holds another message.
template <class M>
[[nodiscard]] bool decodeFrame(const Frame& f, M& out) noexcept {
    return f.h.msgid == M::kId && M::decode(f.payload.data(), f.len, out);
}

struct ParserCounters {
    std::uint64_t bytes = 0;          ///< every byte pushed
    std::uint64_t frames = 0;         ///< frames delivered (good checksum, known message), v1 and v2
    std::uint64_t v1Frames = 0;       ///< of which v1
    std::uint64_t frameBytes = 0;     ///< the bytes of the delivered frames
    std::uint64_t badCrc = 0;         ///< candidates of a known message with a wrong checksum
    std::uint64_t unknownId = 0;      ///< frames of a message ID not in the table, skipped whole
    std::uint64_t incompatFlags = 0;  ///< v2 frames with incompat_flags != 0 (signed), skipped whole
    std::uint64_t badLength = 0;      ///< v1 frames longer than their message (or shorter than its minimum)
    std::uint64_t skippedBytes = 0;   ///< the bytes of the frames skipped whole (unknownId, incompatFlags)
    std::uint64_t garbageBytes = 0;   ///< bytes in no frame: between frames, a failed candidate's start marker, dropped by reset()
};

/// Byte-at-a-time MAVLink parser (v2 and v1).
class Parser {
public:
    /// One more byte; true when `out` holds a complete, checked frame. After a true, frames the
    /// re-scan of a failed candidate found may wait: call drain() until it returns false (feed
    /// does it).
    bool push(std::uint8_t byte, Frame& out) noexcept;
    /// A frame found in bytes already pushed, without a new byte; false when there is none yet.
    bool drain(Frame& out) noexcept;
    /// Pushes `n` bytes and drains, calling onFrame(const Frame&) for every frame, in order.
    template <class F>
    void feed(const std::uint8_t* data, std::size_t n, F&& onFrame) noexcept {
        for (std::size_t i = 0; i < n; ++i) {
            if (push(data[i], frame_)) {
                onFrame(static_cast<const Frame&>(frame_));
                while (drain(frame_)) onFrame(static_cast<const Frame&>(frame_));
            }
        }
    }
    /// Drops a partial frame and whatever waits to be scanned (counted as garbage), e.g. when a
    /// link has been silent past a frame's time.
    void reset() noexcept;
    /// Bytes pushed and not yet accounted for (a partial frame, or bytes waiting to be re-scanned).
    [[nodiscard]] std::size_t pending() const noexcept { return len_ - start_; }
    [[nodiscard]] const ParserCounters& counters() const noexcept { return counters_; }

private:
    bool step(Frame& out) noexcept;  // one byte of buf_[pos_]
    void failCandidate() noexcept;
    void compact() noexcept;

    // buf_[start_, pos_): the candidate frame; buf_[pos_, len_): bytes still to be scanned.
    std::array<std::uint8_t, 2 * kMaxFrameLen> buf_{};
    std::size_t start_ = 0;
    std::size_t pos_ = 0;
    std::size_t len_ = 0;
    std::size_t need_ = 0;  // the candidate's whole length once its header is in (0 before)
    std::size_t skip_ = 0;  // bytes left of a frame skipped whole
    std::uint8_t crcExtra_ = 0;
    ParserCounters counters_{};
    Frame frame_{};  // feed's
};

/// The sequence numbers of one sender: 0, 1, ..., 255, 0, ...
class Sequence {
public:
    [[nodiscard]] std::uint8_t next() noexcept { return seq_++; }
    [[nodiscard]] std::uint8_t peek() const noexcept { return seq_; }

private:
    std::uint8_t seq_ = 0;
};

/// Frames lost on the way in, from the gaps in each sender's sequence numbers (the figure
/// SYS_STATUS's drop_rate_comm reports). Tracks up to kSenders (sysid, compid) pairs; a new
/// sender beyond them replaces the one heard least recently (its first frame counts no loss).
class SequenceTracker {
public:
    static constexpr std::size_t kSenders = 4;
    void note(const FrameHeader& h) noexcept;
    [[nodiscard]] std::uint64_t received() const noexcept { return received_; }
    [[nodiscard]] std::uint64_t lost() const noexcept { return lost_; }
    /// lost / (received + lost) in units of 0.01 % (0..10000), SYS_STATUS.drop_rate_comm's unit.
    [[nodiscard]] std::uint16_t dropRateCentiPercent() const noexcept;

private:
    struct Sender {
        std::uint8_t sysid = 0, compid = 0, lastSeq = 0;
        bool used = false;
        std::uint64_t lastHeard = 0;
    };
    std::array<Sender, kSenders> senders_{};
    std::uint64_t received_ = 0;
    std::uint64_t lost_ = 0;
};

// ---- implementation ----------------------------------------------------------------------

inline std::size_t encodeFrameBytes(std::uint32_t msgid, std::uint8_t crcExtra, const std::uint8_t* payload,
                                    std::size_t len, std::uint8_t seq, std::uint8_t sysid,
                                    std::uint8_t compid, std::uint8_t* out) noexcept {
    if (len > kMaxPayloadLen || msgid > 0xFFFFFFu) return 0;
    const std::size_t n = truncatedLength(payload, len);
    out[0] = kStxV2;
    out[1] = static_cast<std::uint8_t>(n);
    out[2] = 0;  // incompat_flags: not signed
    out[3] = 0;  // compat_flags
    out[4] = seq;
    out[5] = sysid;
    out[6] = compid;
    out[7] = static_cast<std::uint8_t>(msgid & 0xFFu);
    out[8] = static_cast<std::uint8_t>((msgid >> 8) & 0xFFu);
    out[9] = static_cast<std::uint8_t>((msgid >> 16) & 0xFFu);
    if (n > 0) std::memcpy(out + kHeaderLenV2, payload, n);
    std::uint16_t crc = crcCalculate(out + 1, kHeaderLenV2 - 1 + n);
    crc = crcAccumulate(crcExtra, crc);
    out[kHeaderLenV2 + n] = static_cast<std::uint8_t>(crc & 0xFFu);
    out[kHeaderLenV2 + n + 1] = static_cast<std::uint8_t>(crc >> 8);
    return kHeaderLenV2 + n + kChecksumLen;
}

inline std::size_t encodeFrameBytesV1(std::uint32_t msgid, std::uint8_t crcExtra, const std::uint8_t* payload,
                                      std::size_t len, std::uint8_t seq, std::uint8_t sysid,
                                      std::uint8_t compid, std::uint8_t* out) noexcept {
    if (len > kMaxPayloadLen || msgid > 0xFFu) return 0;
    out[0] = kStxV1;
    out[1] = static_cast<std::uint8_t>(len);
    out[2] = seq;
    out[3] = sysid;
    out[4] = compid;
    out[5] = static_cast<std::uint8_t>(msgid);
    if (len > 0) std::memcpy(out + kHeaderLenV1, payload, len);
    std::uint16_t crc = crcCalculate(out + 1, kHeaderLenV1 - 1 + len);
    crc = crcAccumulate(crcExtra, crc);
    out[kHeaderLenV1 + len] = static_cast<std::uint8_t>(crc & 0xFFu);
    out[kHeaderLenV1 + len + 1] = static_cast<std::uint8_t>(crc >> 8);
    return kHeaderLenV1 + len + kChecksumLen;
}

inline void Parser::compact() noexcept {
    if (start_ == 0) return;
    const std::size_t n = len_ - start_;
    if (n > 0) std::memmove(buf_.data(), buf_.data() + start_, n);
    pos_ -= start_;
    len_ = n;
    start_ = 0;
}

inline bool Parser::push(std::uint8_t byte, Frame& out) noexcept {
    ++counters_.bytes;
    if (len_ == buf_.size()) compact();  // in flight is at most kMaxFrameLen bytes: room after it
    buf_[len_++] = byte;
    return drain(out);
}

inline bool Parser::drain(Frame& out) noexcept {
    while (pos_ < len_) {
        if (step(out)) return true;
    }
    if (start_ == len_) start_ = pos_ = len_ = 0;  // nothing in flight: back to the front, for free
    return false;
}

inline void Parser::reset() noexcept {
    counters_.garbageBytes += len_ - start_;  // every byte in flight (a skipped frame's earlier bytes are counted already)
    start_ = pos_ = len_ = 0;
    need_ = 0;
    skip_ = 0;
}

inline void Parser::failCandidate() noexcept {
    ++counters_.garbageBytes;  // the start marker; what followed it is scanned again
    ++start_;
    pos_ = start_;
    need_ = 0;
}

inline bool Parser::step(Frame& out) noexcept {
    const std::uint8_t b = buf_[pos_];
    if (skip_ > 0) {  // the rest of a frame skipped whole
        ++counters_.skippedBytes;
        --skip_;
        start_ = ++pos_;
        return false;
    }
    if (pos_ == start_) {  // hunting for a start marker
        ++pos_;
        if (b != kStxV2 && b != kStxV1) {
            ++counters_.garbageBytes;
            start_ = pos_;
        }
        return false;
    }
    ++pos_;
    const std::uint8_t* c = buf_.data() + start_;
    const bool v2 = c[0] == kStxV2;
    const std::size_t hdr = v2 ? kHeaderLenV2 : kHeaderLenV1;
    const std::size_t have = pos_ - start_;
    if (have < hdr) return false;
    if (have == hdr) {  // the header is in: what this candidate is
        const std::size_t len = c[1];
        const std::uint32_t msgid = v2 ? (static_cast<std::uint32_t>(c[7]) | (static_cast<std::uint32_t>(c[8]) << 8) |
                                          (static_cast<std::uint32_t>(c[9]) << 16))
                                       : c[5];
        std::size_t whole = hdr + len + kChecksumLen;
        bool skipWhole = false;
        std::uint8_t minLen = 0, maxLen = 0;
        if (v2 && c[2] != 0) {
            ++counters_.incompatFlags;
            if ((c[2] & kIncompatFlagSigned) != 0) whole += kSignatureLen;
            skipWhole = true;
        } else if (!crcExtraFor(msgid, crcExtra_, minLen, maxLen)) {
            ++counters_.unknownId;
            skipWhole = true;
        } else if (!v2 && (len < minLen || len > maxLen)) {
            ++counters_.badLength;
            failCandidate();
            return false;
        }
        if (skipWhole) {
            counters_.skippedBytes += have;
            skip_ = whole - have;
            start_ = pos_;
            return false;
        }
        need_ = whole;
        return false;
    }
    if (have < need_) return false;
    // the whole frame is in: its checksum
    const std::size_t len = c[1];
    std::uint16_t crc = crcCalculate(c + 1, hdr - 1 + len);
    crc = crcAccumulate(crcExtra_, crc);
    const auto got = static_cast<std::uint16_t>(c[hdr + len] | (c[hdr + len + 1] << 8));
    if (crc != got) {
        ++counters_.badCrc;
        failCandidate();
        return false;
    }
    out.h.v2 = v2;
    out.len = static_cast<std::uint8_t>(len);
    if (v2) {
        out.h.seq = c[4];
        out.h.sysid = c[5];
        out.h.compid = c[6];
        out.h.msgid = static_cast<std::uint32_t>(c[7]) | (static_cast<std::uint32_t>(c[8]) << 8) |
                      (static_cast<std::uint32_t>(c[9]) << 16);
    } else {
        out.h.seq = c[2];
        out.h.sysid = c[3];
        out.h.compid = c[4];
        out.h.msgid = c[5];
        ++counters_.v1Frames;
    }
    if (len > 0) std::memcpy(out.payload.data(), c + hdr, len);
    if (len < out.payload.size()) std::memset(out.payload.data() + len, 0, out.payload.size() - len);
    ++counters_.frames;
    counters_.frameBytes += need_;
    start_ = pos_;
    need_ = 0;
    return true;
}

inline void SequenceTracker::note(const FrameHeader& h) noexcept {
    ++received_;
    const std::uint64_t now = received_;
    Sender* oldest = &senders_[0];
    for (Sender& s : senders_) {
        if (s.used && s.sysid == h.sysid && s.compid == h.compid) {
            lost_ += static_cast<std::uint8_t>(h.seq - s.lastSeq - 1);
            s.lastSeq = h.seq;
            s.lastHeard = now;
            return;
        }
        if (!s.used || (oldest->used && s.lastHeard < oldest->lastHeard)) oldest = &s;
    }
    *oldest = Sender{h.sysid, h.compid, h.seq, true, now};
}

inline std::uint16_t SequenceTracker::dropRateCentiPercent() const noexcept {
    const std::uint64_t all = received_ + lost_;
    if (all == 0) return 0;
    return static_cast<std::uint16_t>((lost_ * 10000u + all / 2) / all);
}

}  // namespace fsmc::mavlink
