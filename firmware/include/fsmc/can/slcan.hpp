// SLCAN: CAN frames as lines of text on a serial link, the protocol of Lawicel's CAN232/CANUSB
// adapters that Linux's slcan driver (slcand), can-utils' slcanpty and python-can's `slcan`
// interface speak. The flight controller in QEMU exchanges the protocol's frames with the host over
// USART1 this way (docs/can-protocol.md); the host side is hal/linux SlcanBus.
//
// Firmware code: no heap, no exceptions, everything noexcept and constexpr.
//
// Lines (every line ends in '\r'; '\n' is tolerated as a line end, and ignored right after one):
//
//   tIIILDD..      standard (11-bit) data frame: 3 hex digits of ID, DLC '0'..'8', 2 hex digits a byte
//   TIIIIIIIILDD.. extended (29-bit) data frame: 8 hex digits of ID
//   rIIIL          standard remote frame (a DLC, no data)
//   RIIIIIIIIL     extended remote frame
//   any of the four may carry 4 more hex digits, a millisecond time stamp (after the 'Z1' command)
//   X...           any other first character: a command ('O', 'C', 'S8', 'V', 'F', 'Z0', ...) or,
//                  from a device, a reply with a value ('V1013', 'N4242', 'F00', 'z', 'Z')
//   (empty line)   '\r' alone: the OK response of a device
//   '\a' (BEL)     the error response of a device
//
// Output is upper-case hex (as the kernel's slcan driver and python-can write it); input accepts
// either case (as both of them read it). An ID beyond 0x7FF / 0x1FFFFFFF, a DLC beyond 8, a bad
// hex digit, a wrong length for the DLC, a control or non-ASCII character, or a line longer than
// the buffer is an Error; the parser recovers at the next line end.
//
// The compact frame records (fsmc's own, not Lawicel's; off unless the host turns them on with the
// command "Y1", see SlcanDevice): a link optimisation for the processor-in-the-loop, where every
// byte host -> board costs the emulator a trip through its main loop. Once on, a byte >= 0x80 at the
// start of a line begins a binary record of a data frame (SLCAN text never has one: it is ASCII):
//
//   0x80 | DLC << 3 | ID[10:8], ID[7:0], DATA[0..DLC)          standard frame, 2 + DLC bytes
//   0xD0 | DLC, ID[28:24], ID[23:16], ID[15:8], ID[7:0], DATA  extended frame, 5 + DLC bytes
//
// (DLC 0..8: the first byte of a standard record is 0x80..0xC7, of an extended one 0xD0..0xD8.)
// Text lines, commands included, keep working in between. A first byte outside those two ranges
// is an Error (BadCompactHeader) on its own and the parser goes on with the next byte; an extended
// ID beyond 0x1FFFFFFF is BadId. The record has no check of its own: the frames fsmc carries are
// E2E-protected (CRC and alive counter, e2e.hpp), and the links it is for (QEMU's serial socket)
// do not lose bytes. The device answers frames as it does in text. Only the host -> device
// direction uses it; the device still writes text.
//
// Checked against python-can 4.1 can/interfaces/slcan.py (formats "t%03X%d" + "%02X" per byte,
// "T%08X%d", "r%03X%d", "R%08X%d"; OK = '\r', ERROR = '\a'; V reply "Vhhss" of 6 characters with
// '\r'), the kernel's drivers/net/can/slcan (CR or BEL ends a line; DLC '0'..'8'; upper-case hex
// out, hex_to_bin in; RTR frames carry a DLC and no data) and can-utils slcanpty.c / slcand.c
// (device answers: '\r' to O, C, S, Z, M, m; V1013, N4242, F00; '\a' to anything unknown).
#pragma once

#include "fsmc/hal/can.hpp"

#include <cstddef>
#include <cstdint>

namespace fsmc::can {

/// Longest data-frame line formatFrame() writes, including the final '\r' ("T" + 8 + 1 + 16 + 1).
inline constexpr std::size_t kSlcanMaxFrameLine = 27;
/// Longest line, including '\r', any sender may produce for a frame (with a 4-digit time stamp).
inline constexpr std::size_t kSlcanMaxFrameLineWithTimestamp = kSlcanMaxFrameLine + 4;
inline constexpr char kSlcanOk = '\r';    ///< device response: OK
inline constexpr char kSlcanError = '\a'; ///< device response: error (BEL, 0x07)

namespace slcan_detail {

inline constexpr char kHexUpper[] = "0123456789ABCDEF";

/// Value of one hex digit (either case), or -1.
[[nodiscard]] constexpr int hexValue(char c) noexcept {
    const auto u = static_cast<unsigned char>(c);
    if (u >= '0' && u <= '9') return static_cast<int>(u) - '0';
    if (u >= 'A' && u <= 'F') return static_cast<int>(u) - 'A' + 10;
    if (u >= 'a' && u <= 'f') return static_cast<int>(u) - 'a' + 10;
    return -1;
}

[[nodiscard]] constexpr char hexDigit(std::uint32_t nibble) noexcept { return kHexUpper[nibble & 0xFu]; }

/// Write `id` as `digits` upper-case hex digits at out[0..digits).
constexpr void putHex(std::uint32_t id, std::size_t digits, char* out) noexcept {
    for (std::size_t i = digits; i > 0; --i) {
        out[i - 1] = hexDigit(id);
        id >>= 4;
    }
}

}  // namespace slcan_detail

/// Characters of the line formatSlcanFrame() writes for `f`, '\r' included (0 if `f` is invalid).
[[nodiscard]] constexpr std::size_t slcanFrameLineLength(const hal::CanFrame& f) noexcept {
    if (!hal::isValid(f)) return 0;
    return 1 + (f.extended ? 8u : 3u) + 1 + 2u * f.dlc + 1;
}

/// Format a data frame as an SLCAN line ("tIIILDD..\r" or "TIIIIIIIILDD..\r", upper-case hex).
/// Returns the number of characters written, '\r' included; a NUL follows when `cap` leaves room
/// (it is not counted). Returns 0 and writes nothing when the frame is invalid (DLC > 8, ID out of
/// range) or `cap` is too small.
constexpr std::size_t formatSlcanFrame(const hal::CanFrame& f, char* out, std::size_t cap) noexcept {
    const std::size_t n = slcanFrameLineLength(f);
    if (n == 0 || out == nullptr || cap < n) return 0;
    const std::size_t idDigits = f.extended ? 8 : 3;
    out[0] = f.extended ? 'T' : 't';
    slcan_detail::putHex(f.id, idDigits, out + 1);
    std::size_t p = 1 + idDigits;
    out[p++] = static_cast<char>('0' + f.dlc);
    for (std::size_t i = 0; i < f.dlc; ++i) {
        out[p++] = slcan_detail::hexDigit(static_cast<std::uint32_t>(f.data[i] >> 4));
        out[p++] = slcan_detail::hexDigit(f.data[i]);
    }
    out[p++] = '\r';
    if (cap > p) out[p] = '\0';
    return p;
}

/// First byte of a compact standard record (0x80..0xC7) and of a compact extended one (0xD0..0xD8).
inline constexpr std::uint8_t kSlcanCompactStandard = 0x80;
inline constexpr std::uint8_t kSlcanCompactExtended = 0xD0;
/// Longest compact record (an extended frame with 8 data bytes).
inline constexpr std::size_t kSlcanMaxCompactRecord = 5 + hal::CanFrame::kMaxData;

/// Bytes of the compact record formatSlcanCompact() writes for `f` (0 if `f` is invalid).
[[nodiscard]] constexpr std::size_t slcanCompactLength(const hal::CanFrame& f) noexcept {
    if (!hal::isValid(f)) return 0;
    return (f.extended ? 5u : 2u) + f.dlc;
}

/// Format a data frame as a compact record (see the header). Returns the bytes written, or 0 (and
/// nothing written) when the frame is invalid or `cap` is too small.
constexpr std::size_t formatSlcanCompact(const hal::CanFrame& f, std::uint8_t* out, std::size_t cap) noexcept {
    const std::size_t n = slcanCompactLength(f);
    if (n == 0 || out == nullptr || cap < n) return 0;
    std::size_t p = 0;
    if (f.extended) {
        out[p++] = static_cast<std::uint8_t>(kSlcanCompactExtended | f.dlc);
        out[p++] = static_cast<std::uint8_t>(f.id >> 24);
        out[p++] = static_cast<std::uint8_t>(f.id >> 16);
        out[p++] = static_cast<std::uint8_t>(f.id >> 8);
    } else {
        out[p++] = static_cast<std::uint8_t>(kSlcanCompactStandard | (f.dlc << 3) | (f.id >> 8));
    }
    out[p++] = static_cast<std::uint8_t>(f.id);
    for (std::size_t i = 0; i < f.dlc; ++i) out[p++] = f.data[i];
    return p;
}

/// Format a remote (RTR) frame: "rIIIL\r" or "RIIIIIIIIL\r". Returns the characters written, or 0
/// (ID out of range, DLC > 8, `cap` too small).
constexpr std::size_t formatSlcanRemote(std::uint32_t id, bool extended, std::uint8_t dlc, char* out,
                                        std::size_t cap) noexcept {
    if (dlc > hal::CanFrame::kMaxData || id > (extended ? 0x1FFFFFFFu : 0x7FFu) || out == nullptr) return 0;
    const std::size_t idDigits = extended ? 8 : 3;
    const std::size_t n = 1 + idDigits + 1 + 1;
    if (cap < n) return 0;
    out[0] = extended ? 'R' : 'r';
    slcan_detail::putHex(id, idDigits, out + 1);
    out[1 + idDigits] = static_cast<char>('0' + dlc);
    out[n - 1] = '\r';
    if (cap > n) out[n] = '\0';
    return n;
}

/// Incremental SLCAN line parser: feed it one received character at a time. Bounded (one line
/// buffer of kMaxLine characters), allocation-free, usable from an interrupt handler or a host
/// read loop alike. The frame, command and error of an event stay valid until the next event.
class SlcanParser {
public:
    /// Characters a line may hold before its terminator; a longer line is an Error (Overlong).
    /// Enough for the longest frame with a time stamp (30) and every Lawicel command.
    static constexpr std::size_t kMaxLine = 32;

    enum class Event : std::uint8_t {
        None,     ///< nothing complete yet (or a '\n' that was ignored)
        Frame,    ///< a data frame: frame()
        Command,  ///< a command or a reply with a value: command(), commandArgs()
        Error,    ///< a malformed line: lastError(); a device answers kSlcanError
        Remote,   ///< a remote (RTR) frame: frame() has its ID and DLC, no data
        Ack,      ///< an empty line ('\r' alone): a device's OK response; a device ignores it
        Nack,     ///< a BEL on its own: a device's error response
    };

    enum class ErrorKind : std::uint8_t {
        None,
        BadCharacter,  ///< a control or non-ASCII character inside the line
        BadHex,        ///< a non-hex character where the ID, data or time stamp must be
        BadId,         ///< standard ID > 0x7FF or extended ID > 0x1FFFFFFF
        BadDlc,        ///< DLC character not '0'..'8'
        BadLength,     ///< too short for the header, or the length does not match the DLC
        Overlong,      ///< more than kMaxLine characters before the line end
        BelInLine,     ///< a BEL ended a non-empty line
        BadCompactHeader,  ///< compact records on: a first byte >= 0x80 that begins no record
    };

    struct Counters {
        std::uint64_t frames = 0;         ///< data frames decoded
        std::uint64_t remoteFrames = 0;   ///< remote frames decoded
        std::uint64_t commands = 0;       ///< command / reply lines
        std::uint64_t acks = 0;           ///< empty lines
        std::uint64_t nacks = 0;          ///< lone BELs
        std::uint64_t errors = 0;         ///< malformed lines of every kind, overlong ones included
        std::uint64_t overlongLines = 0;  ///< lines longer than kMaxLine
    };

    constexpr SlcanParser() noexcept = default;

    /// Take one character. Returns the event the character completed, if any.
    constexpr Event feed(char c) noexcept {
        const auto u = static_cast<unsigned char>(c);
        if (recordLeft_ != 0 || (compact_ && u >= 0x80 && len_ == 0 && !overlong_ && !badChar_)) {
            return feedCompact(u);
        }
        if (u == '\r' || u == '\a' || u == '\n') {
            if (u == '\n' && len_ == 0 && !overlong_ && !badChar_) return Event::None;
            return endLine(u == '\a');
        }
        if (overlong_) return Event::None;
        if (len_ == kMaxLine) {
            overlong_ = true;
            return Event::None;
        }
        if (u < 0x20 || u > 0x7E) badChar_ = true;
        line_[len_++] = c;
        return Event::None;
    }

    /// Forget a partial line or record (counters are kept).
    constexpr void reset() noexcept {
        len_ = 0;
        overlong_ = false;
        badChar_ = false;
        recordLeft_ = 0;
    }

    /// Accept compact frame records (see the header) besides text; off by default (plain SLCAN,
    /// where a byte >= 0x80 is a BadCharacter). Turning it off forgets a partial record.
    constexpr void setCompact(bool on) noexcept {
        if (!on && recordLeft_ != 0) reset();
        compact_ = on;
    }
    [[nodiscard]] constexpr bool compact() const noexcept { return compact_; }

    /// The frame of the last Frame or Remote event (timestampUs is 0: the parser has no clock).
    [[nodiscard]] constexpr const hal::CanFrame& frame() const noexcept { return frame_; }
    /// Whether the last frame line carried a 4-digit time stamp, and its value [ms].
    [[nodiscard]] constexpr bool frameHasTimestamp() const noexcept { return hasTimestamp_; }
    [[nodiscard]] constexpr std::uint16_t frameTimestampMs() const noexcept { return timestampMs_; }

    /// The first character of the last Command line ('O', 'C', 'S', 'V', 'F', 'Z', 'z', ...).
    [[nodiscard]] constexpr char command() const noexcept { return command_; }
    /// The rest of that line, NUL-terminated ("8" for "S8", "1013" for "V1013", "" for "O").
    [[nodiscard]] constexpr const char* commandArgs() const noexcept { return args_; }
    [[nodiscard]] constexpr std::size_t commandArgsLength() const noexcept { return argsLen_; }

    [[nodiscard]] constexpr ErrorKind lastError() const noexcept { return error_; }
    [[nodiscard]] constexpr const Counters& counters() const noexcept { return counters_; }
    /// True while a line (or a compact record) is partly received.
    [[nodiscard]] constexpr bool inLine() const noexcept { return len_ != 0 || overlong_; }

private:
    /// A byte of a compact record: its first (the header, which says how many follow) or a later one.
    constexpr Event feedCompact(std::uint8_t u) noexcept {
        if (recordLeft_ == 0) {
            std::size_t follow = 0;
            if (u >= kSlcanCompactStandard && u <= (kSlcanCompactStandard | (8u << 3) | 7u)) {
                follow = 1u + ((u >> 3) & 0xFu);
            } else if (u >= kSlcanCompactExtended && u <= (kSlcanCompactExtended | 8u)) {
                follow = 4u + (u & 0xFu);
            } else {
                return fail(ErrorKind::BadCompactHeader);
            }
            line_[0] = static_cast<char>(u);
            len_ = 1;
            recordLeft_ = follow;
            return Event::None;
        }
        line_[len_++] = static_cast<char>(u);
        if (--recordLeft_ != 0) return Event::None;
        const std::size_t n = len_;
        len_ = 0;
        const auto b = [this](std::size_t i) noexcept { return static_cast<std::uint8_t>(line_[i]); };
        hal::CanFrame f{};
        const std::uint8_t head = b(0);
        std::size_t at = 0;
        if (head >= kSlcanCompactExtended) {
            f.extended = true;
            f.dlc = static_cast<std::uint8_t>(head & 0xFu);
            f.id = (static_cast<std::uint32_t>(b(1)) << 24) | (static_cast<std::uint32_t>(b(2)) << 16) |
                   (static_cast<std::uint32_t>(b(3)) << 8) | b(4);
            if (f.id > 0x1FFFFFFFu) return fail(ErrorKind::BadId);
            at = 5;
        } else {
            f.dlc = static_cast<std::uint8_t>((head >> 3) & 0xFu);
            f.id = (static_cast<std::uint32_t>(head & 7u) << 8) | b(1);
            at = 2;
        }
        for (std::size_t i = 0; i < f.dlc && at + i < n; ++i) f.data[i] = b(at + i);
        frame_ = f;
        hasTimestamp_ = false;
        timestampMs_ = 0;
        ++counters_.frames;
        return Event::Frame;
    }

    constexpr Event fail(ErrorKind k) noexcept {
        error_ = k;
        ++counters_.errors;
        if (k == ErrorKind::Overlong) ++counters_.overlongLines;
        return Event::Error;
    }

    constexpr Event endLine(bool bel) noexcept {
        const std::size_t n = len_;
        const bool overlong = overlong_;
        const bool bad = badChar_;
        reset();
        if (overlong) return fail(ErrorKind::Overlong);
        if (n == 0) {
            if (bel) {
                ++counters_.nacks;
                return Event::Nack;
            }
            ++counters_.acks;
            return Event::Ack;
        }
        if (bel) return fail(ErrorKind::BelInLine);
        if (bad) return fail(ErrorKind::BadCharacter);
        const char type = line_[0];
        if (type == 't' || type == 'T' || type == 'r' || type == 'R') return decodeFrame(n);
        command_ = type;
        argsLen_ = n - 1;
        for (std::size_t i = 0; i < argsLen_; ++i) args_[i] = line_[i + 1];
        args_[argsLen_] = '\0';
        ++counters_.commands;
        return Event::Command;
    }

    /// Parse `digits` hex digits at line_[at]; false on a non-hex character.
    constexpr bool hexField(std::size_t at, std::size_t digits, std::uint32_t& value) const noexcept {
        value = 0;
        for (std::size_t i = 0; i < digits; ++i) {
            const int v = slcan_detail::hexValue(line_[at + i]);
            if (v < 0) return false;
            value = (value << 4) | static_cast<std::uint32_t>(v);
        }
        return true;
    }

    constexpr Event decodeFrame(std::size_t n) noexcept {
        const char type = line_[0];
        const bool extended = type == 'T' || type == 'R';
        const bool remote = type == 'r' || type == 'R';
        const std::size_t idDigits = extended ? 8 : 3;
        const std::size_t header = 1 + idDigits + 1;
        if (n < header) return fail(ErrorKind::BadLength);
        std::uint32_t id = 0;
        if (!hexField(1, idDigits, id)) return fail(ErrorKind::BadHex);
        if (id > (extended ? 0x1FFFFFFFu : 0x7FFu)) return fail(ErrorKind::BadId);
        const auto dlcChar = static_cast<unsigned char>(line_[header - 1]);
        if (dlcChar < '0' || dlcChar > '8') return fail(ErrorKind::BadDlc);
        const auto dlc = static_cast<std::uint8_t>(dlcChar - '0');
        const std::size_t expected = header + (remote ? 0u : 2u * dlc);
        bool stamped = false;
        if (n == expected + 4) {
            stamped = true;
        } else if (n != expected) {
            return fail(ErrorKind::BadLength);
        }
        hal::CanFrame f{};
        f.id = id;
        f.extended = extended;
        f.dlc = dlc;
        if (!remote) {
            for (std::size_t i = 0; i < dlc; ++i) {
                std::uint32_t byte = 0;
                if (!hexField(header + 2 * i, 2, byte)) return fail(ErrorKind::BadHex);
                f.data[i] = static_cast<std::uint8_t>(byte);
            }
        }
        std::uint32_t ts = 0;
        if (stamped && !hexField(expected, 4, ts)) return fail(ErrorKind::BadHex);
        frame_ = f;
        hasTimestamp_ = stamped;
        timestampMs_ = static_cast<std::uint16_t>(ts);
        if (remote) {
            ++counters_.remoteFrames;
            return Event::Remote;
        }
        ++counters_.frames;
        return Event::Frame;
    }

    char line_[kMaxLine]{};
    std::size_t len_ = 0;
    bool overlong_ = false;
    bool badChar_ = false;
    hal::CanFrame frame_{};
    bool hasTimestamp_ = false;
    std::uint16_t timestampMs_ = 0;
    char command_ = '\0';
    char args_[kMaxLine]{};
    std::size_t argsLen_ = 0;
    ErrorKind error_ = ErrorKind::None;
    Counters counters_{};
    bool compact_ = false;        ///< compact records accepted (setCompact)
    std::size_t recordLeft_ = 0;  ///< bytes still to come of the compact record in line_
};

/// A device's answer to one line: at most 7 characters (e.g. "V1013\r"), and whether a frame line
/// is to be acted on (put on the bus / handed to the application).
struct SlcanReply {
    char text[8]{};
    std::uint8_t length = 0;
    bool accepted = false;
};

/// The device (adapter) side of the Lawicel command set, as the firmware answers the host: state
/// (channel open or closed, bit-rate code, time stamps) and the reply to each parsed line. Feed it
/// the parser's events and write reply().text to the serial line.
///
///   V           -> "V" + version (4 characters) + '\r'     (python-can: get_version)
///   N           -> "N" + serial (4 characters) + '\r'
///   F           -> "F00\r" (no error flags)
///   Sn (n 0-9)  -> '\r' when closed (bit rate noted), '\a' when open
///   sXXYY       -> '\r' when closed (BTR values ignored), '\a' when open
///   O           -> '\r' and the channel opens; '\a' when already open
///   C           -> '\r' and the channel closes (also when already closed: slcand sends "C\rS8\r")
///   Z0 / Z1     -> '\r' (time stamps off / on: timestamps())
///   Mxxxxxxxx / mxxxxxxxx -> '\r' (acceptance filter accepted and ignored, as slcanpty)
///   Y1 / Y0     -> "Y1\r" / "Y0\r": compact frame records from the host on / off (compact(); the
///                  caller sets its parser's setCompact). fsmc's own: a plain device answers '\a'
///                  (or '\r'), and the host keeps to text
///   a frame     -> open: accepted, "z\r" (standard) / "Z\r" (extended) as the CANUSB (ackFrames),
///                  or nothing; closed: not accepted, '\a'
///   an Error    -> '\a'; anything else -> '\a'
class SlcanDevice {
public:
    /// `version` and `serial`: 4 characters each (others are cut or padded with '0').
    constexpr explicit SlcanDevice(const char* version = "1013", const char* serial = "FSMC",
                                   bool ackFrames = true) noexcept
        : ackFrames_(ackFrames) {
        copy4(version, version_);
        copy4(serial, serial_);
    }

    /// The reply to a Command event.
    constexpr SlcanReply onCommand(char cmd, const char* args, std::size_t n) noexcept {
        switch (cmd) {
            case 'V': return n == 0 ? value('V', version_) : error();
            case 'N': return n == 0 ? value('N', serial_) : error();
            case 'F': {
                if (n != 0) return error();
                SlcanReply r = text("F00\r");
                return r;
            }
            case 'S':
                if (n != 1 || args[0] < '0' || args[0] > '9' || open_) return error();
                bitrate_ = args[0];
                return ok();
            case 's':
                if (n != 4 || !allHex(args, n) || open_) return error();
                return ok();
            case 'O':
                if (n != 0 || open_) return error();
                open_ = true;
                ++opens_;
                return ok();
            case 'C':
                if (n != 0) return error();
                if (open_) ++closes_;
                open_ = false;
                return ok();
            case 'Z':
                if (n != 1 || (args[0] != '0' && args[0] != '1')) return error();
                timestamps_ = args[0] == '1';
                return ok();
            case 'M':
            case 'm':
                if (n != 8 || !allHex(args, n)) return error();
                return ok();
            case 'Y':
                if (n != 1 || (args[0] != '0' && args[0] != '1')) return error();
                compact_ = args[0] == '1';
                return compact_ ? text("Y1\r") : text("Y0\r");
            default: return error();
        }
    }

    /// The reply to a Frame or Remote event: accepted only while the channel is open.
    constexpr SlcanReply onFrame(bool extended) noexcept {
        if (!open_) return error();
        SlcanReply r{};
        if (ackFrames_) r = extended ? text("Z\r") : text("z\r");
        r.accepted = true;
        return r;
    }

    /// The reply to an Error event.
    [[nodiscard]] static constexpr SlcanReply onError() noexcept { return error(); }

    [[nodiscard]] constexpr bool isOpen() const noexcept { return open_; }
    /// The last 'S' code accepted ('0'..'9'), '8' (1 Mbit/s) until one arrives.
    [[nodiscard]] constexpr char bitrateCode() const noexcept { return bitrate_; }
    [[nodiscard]] constexpr bool timestamps() const noexcept { return timestamps_; }
    /// Whether the host turned compact frame records on ("Y1").
    [[nodiscard]] constexpr bool compact() const noexcept { return compact_; }
    /// Times the channel was opened / closed (a 'C' that closed an open channel).
    [[nodiscard]] constexpr std::uint32_t opens() const noexcept { return opens_; }
    [[nodiscard]] constexpr std::uint32_t closes() const noexcept { return closes_; }

private:
    static constexpr void copy4(const char* s, char* out) noexcept {
        bool end = s == nullptr;
        for (std::size_t i = 0; i < 4; ++i) {
            if (!end && s[i] == '\0') end = true;
            out[i] = end ? '0' : s[i];
        }
    }
    static constexpr bool allHex(const char* s, std::size_t n) noexcept {
        for (std::size_t i = 0; i < n; ++i) {
            if (slcan_detail::hexValue(s[i]) < 0) return false;
        }
        return true;
    }
    /// A reply from a string literal (its length is known, so nothing reads past it).
    template <std::size_t N>
    static constexpr SlcanReply text(const char (&s)[N]) noexcept {
        static_assert(N >= 1 && N - 1 <= 7, "an SLCAN reply holds at most 7 characters");
        SlcanReply r{};
        for (std::size_t i = 0; i + 1 < N; ++i) r.text[i] = s[i];
        r.length = static_cast<std::uint8_t>(N - 1);
        return r;
    }
    static constexpr SlcanReply ok() noexcept { return text("\r"); }
    static constexpr SlcanReply error() noexcept { return text("\a"); }
    static constexpr SlcanReply value(char c, const char* four) noexcept {
        SlcanReply r{};
        r.text[0] = c;
        for (std::size_t i = 0; i < 4; ++i) r.text[1 + i] = four[i];
        r.text[5] = '\r';
        r.length = 6;
        return r;
    }

    char version_[4]{};
    char serial_[4]{};
    bool ackFrames_ = true;
    bool open_ = false;
    bool timestamps_ = false;
    bool compact_ = false;
    char bitrate_ = '8';
    std::uint32_t opens_ = 0;
    std::uint32_t closes_ = 0;
};

}  // namespace fsmc::can
