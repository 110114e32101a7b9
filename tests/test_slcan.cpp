// SLCAN: the firmware codec (exact lines, every malformed class, random round trips, a random
// byte stream), the device-side command set, and the host SlcanBus over socketpair(), a UNIX
// socket server and a pty.
#include "fsmc/can/slcan.hpp"
#include "fsmc/hal/linux/slcan_bus.hpp"

#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <random>
#include <string>
#include <thread>
#include <vector>

namespace {

using fsmc::can::formatSlcanFrame;
using fsmc::can::formatSlcanRemote;
using fsmc::can::SlcanDevice;
using fsmc::can::SlcanParser;
using fsmc::hal::CanFrame;
using fsmc::hal::IoResult;
using fsmc::hal::linux_can::SlcanBus;
using fsmc::hal::linux_can::SlcanReplyLine;
using Event = SlcanParser::Event;
using ErrorKind = SlcanParser::ErrorKind;

CanFrame makeFrame(std::uint32_t id, bool ext, std::vector<std::uint8_t> bytes) {
    CanFrame f{};
    f.id = id;
    f.extended = ext;
    f.dlc = static_cast<std::uint8_t>(bytes.size());
    for (std::size_t i = 0; i < bytes.size(); ++i) f.data[i] = bytes[i];
    return f;
}

std::string format(const CanFrame& f) {
    char buf[64];
    std::memset(buf, 'x', sizeof buf);
    const std::size_t n = formatSlcanFrame(f, buf, sizeof buf);
    EXPECT_EQ(buf[n], '\0') << "NUL after the line";
    return std::string(buf, n);
}

/// Feed a whole string; return the events that were not None, in order.
std::vector<Event> feedAll(SlcanParser& p, const std::string& s) {
    std::vector<Event> ev;
    for (char c : s) {
        const Event e = p.feed(c);
        if (e != Event::None) ev.push_back(e);
    }
    return ev;
}

/// The one event a single line gives.
Event feedLine(SlcanParser& p, const std::string& s) {
    const auto ev = feedAll(p, s);
    EXPECT_EQ(ev.size(), 1u) << "line '" << s << "'";
    return ev.empty() ? Event::None : ev.back();
}

// ---------------------------------------------------------------------------------------------
// Formatting

TEST(SlcanFormat, ExactLines) {
    // The protocol's MOMENT_CMD example (docs/can-protocol.md: 100#D204FFFF10270592).
    EXPECT_EQ(format(makeFrame(0x100, false, {0xD2, 0x04, 0xFF, 0xFF, 0x10, 0x27, 0x05, 0x92})),
              "t1008D204FFFF10270592\r");
    // Lawicel / kernel documentation examples.
    EXPECT_EQ(format(makeFrame(0x0A7, false, {})), "t0A70\r");
    EXPECT_EQ(format(makeFrame(0x123, false, {})), "t1230\r");
    EXPECT_EQ(format(makeFrame(0x456, false, {0x11, 0x22, 0x33})), "t4563112233\r");
    EXPECT_EQ(format(makeFrame(0x7FF, false, {0x11, 0x22, 0x33, 0x44, 0x55, 0x66, 0x77, 0x88})),
              "t7FF81122334455667788\r");
    EXPECT_EQ(format(makeFrame(0x12ABCDEF, true, {0xAA, 0x55})), "T12ABCDEF2AA55\r");
    EXPECT_EQ(format(makeFrame(0x0C34567F, true, {0x01, 0x02})), "T0C34567F20102\r");
    EXPECT_EQ(format(makeFrame(0x0, true, {})), "T000000000\r");
    EXPECT_EQ(format(makeFrame(0x1FFFFFFF, true, {0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF})),
              "T1FFFFFFF8FFFFFFFFFFFFFFFF\r");
    // An extended frame with a small ID keeps 8 digits.
    EXPECT_EQ(format(makeFrame(0x7, true, {0xab})), "T000000071AB\r");
    EXPECT_EQ(format(makeFrame(0x1FFFFFFF, true, {0, 0, 0, 0, 0, 0, 0, 0})).size(), fsmc::can::kSlcanMaxFrameLine);
}

TEST(SlcanFormat, RemoteLines) {
    char buf[16];
    ASSERT_EQ(formatSlcanRemote(0x123, false, 0, buf, sizeof buf), 6u);
    EXPECT_STREQ(buf, "r1230\r");
    ASSERT_EQ(formatSlcanRemote(0x12ABCDEF, true, 2, buf, sizeof buf), 11u);
    EXPECT_STREQ(buf, "R12ABCDEF2\r");
    EXPECT_EQ(formatSlcanRemote(0x800, false, 0, buf, sizeof buf), 0u);
    EXPECT_EQ(formatSlcanRemote(0x123, false, 9, buf, sizeof buf), 0u);
    EXPECT_EQ(formatSlcanRemote(0x123, false, 0, buf, 5), 0u);
}

TEST(SlcanFormat, RefusesInvalidFramesAndShortBuffers) {
    char buf[32];
    std::memset(buf, 'x', sizeof buf);
    CanFrame f = makeFrame(0x800, false, {1});  // 12 bits in a standard ID
    EXPECT_EQ(formatSlcanFrame(f, buf, sizeof buf), 0u);
    f = makeFrame(0x20000000, true, {});
    EXPECT_EQ(formatSlcanFrame(f, buf, sizeof buf), 0u);
    f = makeFrame(0x100, false, {});
    f.dlc = 9;
    EXPECT_EQ(formatSlcanFrame(f, buf, sizeof buf), 0u);
    f = makeFrame(0x100, false, {1, 2});
    EXPECT_EQ(formatSlcanFrame(f, buf, 9), 0u);   // needs 10
    EXPECT_EQ(buf[0], 'x') << "nothing written";
    EXPECT_EQ(formatSlcanFrame(f, buf, 10), 10u);  // exactly fits: no NUL
    EXPECT_EQ(std::string(buf, 10), "t10020102\r");
    EXPECT_EQ(buf[10], 'x');
    EXPECT_EQ(formatSlcanFrame(f, nullptr, 100), 0u);
    EXPECT_EQ(fsmc::can::slcanFrameLineLength(f), 10u);
}

constexpr bool constexprRoundTrip() {
    CanFrame f{};
    f.id = 0x111;
    f.dlc = 8;
    f.data = {0xDC, 0x05, 0x30, 0xF8, 0xFF, 0x7F, 0x0F, 0x5A};
    char buf[32]{};
    const std::size_t n = formatSlcanFrame(f, buf, sizeof buf);
    SlcanParser p;
    Event last = Event::None;
    for (std::size_t i = 0; i < n; ++i) last = p.feed(buf[i]);
    return n == 22 && last == Event::Frame && p.frame() == f;
}
static_assert(constexprRoundTrip(), "format and parse work at compile time");

// ---------------------------------------------------------------------------------------------
// Parsing hand-written lines

TEST(SlcanParse, DataFrames) {
    SlcanParser p;
    ASSERT_EQ(feedLine(p, "t1008D204FFFF10270592\r"), Event::Frame);
    EXPECT_EQ(p.frame(), makeFrame(0x100, false, {0xD2, 0x04, 0xFF, 0xFF, 0x10, 0x27, 0x05, 0x92}));
    EXPECT_FALSE(p.frameHasTimestamp());
    ASSERT_EQ(feedLine(p, "t0A70\r"), Event::Frame);
    EXPECT_EQ(p.frame(), makeFrame(0x0A7, false, {}));
    ASSERT_EQ(feedLine(p, "T12ABCDEF2AA55\r"), Event::Frame);
    EXPECT_EQ(p.frame(), makeFrame(0x12ABCDEF, true, {0xAA, 0x55}));
    // Lower-case hex is read (the kernel and python-can read it too).
    ASSERT_EQ(feedLine(p, "t7ff8deadbeef0badcafe\r"), Event::Frame);
    EXPECT_EQ(p.frame(), makeFrame(0x7FF, false, {0xDE, 0xAD, 0xBE, 0xEF, 0x0B, 0xAD, 0xCA, 0xFE}));
    ASSERT_EQ(feedLine(p, "T1fffffff0\r"), Event::Frame);
    EXPECT_EQ(p.frame(), makeFrame(0x1FFFFFFF, true, {}));
    EXPECT_EQ(p.counters().frames, 5u);
    EXPECT_EQ(p.counters().errors, 0u);
}

TEST(SlcanParse, TimeStamps) {
    SlcanParser p;
    ASSERT_EQ(feedLine(p, "t10021133A902\r"), Event::Frame);  // Lawicel example: 0xA902 = 43266 ms
    EXPECT_EQ(p.frame(), makeFrame(0x100, false, {0x11, 0x33}));
    EXPECT_TRUE(p.frameHasTimestamp());
    EXPECT_EQ(p.frameTimestampMs(), 0xA902);
    ASSERT_EQ(feedLine(p, "T1111222281122334455667788EA5F\r"), Event::Frame);  // the longest line
    EXPECT_EQ(p.frameTimestampMs(), 0xEA5F);
    EXPECT_EQ(p.frame().dlc, 8);
    ASSERT_EQ(feedLine(p, "r1230002A\r"), Event::Remote);
    EXPECT_TRUE(p.frameHasTimestamp());
    EXPECT_EQ(p.frameTimestampMs(), 0x002A);
    ASSERT_EQ(feedLine(p, "t1230\r"), Event::Frame);
    EXPECT_FALSE(p.frameHasTimestamp());
}

TEST(SlcanParse, RemoteFrames) {
    SlcanParser p;
    ASSERT_EQ(feedLine(p, "r1230\r"), Event::Remote);
    EXPECT_EQ(p.frame().id, 0x123u);
    EXPECT_FALSE(p.frame().extended);
    EXPECT_EQ(p.frame().dlc, 0);
    ASSERT_EQ(feedLine(p, "R12ABCDEF8\r"), Event::Remote);
    EXPECT_EQ(p.frame().id, 0x12ABCDEFu);
    EXPECT_TRUE(p.frame().extended);
    EXPECT_EQ(p.frame().dlc, 8);
    EXPECT_EQ(p.frame().data, (std::array<std::uint8_t, 8>{}));
    // A remote frame has no data bytes, whatever its DLC.
    EXPECT_EQ(feedLine(p, "r123211\r"), Event::Error);
    EXPECT_EQ(p.lastError(), ErrorKind::BadLength);
    EXPECT_EQ(p.counters().remoteFrames, 2u);
}

TEST(SlcanParse, CommandsAndResponses) {
    SlcanParser p;
    ASSERT_EQ(feedLine(p, "O\r"), Event::Command);
    EXPECT_EQ(p.command(), 'O');
    EXPECT_STREQ(p.commandArgs(), "");
    EXPECT_EQ(p.commandArgsLength(), 0u);
    ASSERT_EQ(feedLine(p, "S8\r"), Event::Command);
    EXPECT_EQ(p.command(), 'S');
    EXPECT_STREQ(p.commandArgs(), "8");
    ASSERT_EQ(feedLine(p, "V1013\r"), Event::Command);
    EXPECT_EQ(p.command(), 'V');
    EXPECT_STREQ(p.commandArgs(), "1013");
    ASSERT_EQ(feedLine(p, "z\r"), Event::Command);
    EXPECT_EQ(p.command(), 'z');
    ASSERT_EQ(feedLine(p, "M00000000\r"), Event::Command);
    EXPECT_STREQ(p.commandArgs(), "00000000");
    EXPECT_EQ(feedLine(p, "\r"), Event::Ack);
    EXPECT_EQ(feedLine(p, "\a"), Event::Nack);
    EXPECT_EQ(p.counters().commands, 5u);
    EXPECT_EQ(p.counters().acks, 1u);
    EXPECT_EQ(p.counters().nacks, 1u);
}

TEST(SlcanParse, LineFeedIsToleratedAsALineEnd) {
    SlcanParser p;
    // CR LF: the LF after the CR is ignored (no empty line, no Ack).
    EXPECT_EQ(feedAll(p, "t1230\r\nO\r\n"), (std::vector<Event>{Event::Frame, Event::Command}));
    // LF alone ends a line too.
    EXPECT_EQ(feedAll(p, "t4563112233\nC\n"), (std::vector<Event>{Event::Frame, Event::Command}));
    EXPECT_EQ(p.frame(), makeFrame(0x456, false, {0x11, 0x22, 0x33}));
    // Blank LF lines are nothing.
    EXPECT_EQ(feedAll(p, "\n\n\n"), (std::vector<Event>{}));
    EXPECT_EQ(p.counters().acks, 0u);
}

struct BadLine {
    const char* text;
    ErrorKind kind;
};

TEST(SlcanParse, EveryMalformedClassIsAnErrorAndTheNextLineParses) {
    const std::string overlong = "t1008" + std::string(40, '0') + "\r";
    const std::string justOverlong = "t" + std::string(SlcanParser::kMaxLine, '0') + "\r";
    const std::vector<std::pair<std::string, ErrorKind>> bad = {
        {"t12G0\r", ErrorKind::BadHex},              // ID digit
        {"T1234567X0\r", ErrorKind::BadHex},         // ID digit (extended)
        {"t1002ZZ00\r", ErrorKind::BadHex},          // data digit
        {"t1001 1\r", ErrorKind::BadHex},            // space in the data
        {"t10021122GGGG\r", ErrorKind::BadHex},      // time stamp digit
        {"t8000\r", ErrorKind::BadId},               // 0x800 > 0x7FF
        {"tFFF0\r", ErrorKind::BadId},
        {"T200000000\r", ErrorKind::BadId},          // > 0x1FFFFFFF
        {"t1009112233445566778899\r", ErrorKind::BadDlc},  // DLC 9 (CAN FD length code)
        {"t100A\r", ErrorKind::BadDlc},
        {"t100-\r", ErrorKind::BadDlc},
        {"r100F\r", ErrorKind::BadDlc},
        {"t\r", ErrorKind::BadLength},
        {"t10\r", ErrorKind::BadLength},             // no DLC
        {"T1234\r", ErrorKind::BadLength},
        {"t1002AB\r", ErrorKind::BadLength},         // one data byte short
        {"t1001ABC\r", ErrorKind::BadLength},        // half a byte too many
        {"t1001ABCDE\r", ErrorKind::BadLength},      // 3 extra digits (a time stamp is 4)
        {"t1000AB\r", ErrorKind::BadLength},
        {overlong, ErrorKind::Overlong},
        {justOverlong, ErrorKind::Overlong},
        {"t10\x01" "0\r", ErrorKind::BadCharacter},  // control character
        {"V10\xC3\xA9" "13\r", ErrorKind::BadCharacter},  // non-ASCII
        {"t1230\a", ErrorKind::BelInLine},
    };
    SlcanParser p;
    std::uint64_t errors = 0;
    for (const auto& [line, kind] : bad) {
        ASSERT_EQ(feedLine(p, line), Event::Error) << "line '" << line << "'";
        EXPECT_EQ(p.lastError(), kind) << "line '" << line << "'";
        ++errors;
        EXPECT_EQ(p.counters().errors, errors);
        // Recovery: the next good line parses.
        ASSERT_EQ(feedLine(p, "t1112DEAD\r"), Event::Frame) << "after '" << line << "'";
        EXPECT_EQ(p.frame(), makeFrame(0x111, false, {0xDE, 0xAD}));
        EXPECT_FALSE(p.inLine());
    }
    EXPECT_EQ(p.counters().overlongLines, 2u);
    EXPECT_EQ(p.counters().frames, bad.size());
}

TEST(SlcanParse, LongestLinesFitTheBuffer) {
    SlcanParser p;
    const std::string longestCommand(SlcanParser::kMaxLine, 'W');  // exactly kMaxLine: accepted
    ASSERT_EQ(feedLine(p, longestCommand + "\r"), Event::Command);
    EXPECT_EQ(p.commandArgsLength(), SlcanParser::kMaxLine - 1);
    EXPECT_EQ(std::string(p.commandArgs()), std::string(SlcanParser::kMaxLine - 1, 'W'));
}

TEST(SlcanParse, EventDataStaysUntilTheNextEvent) {
    SlcanParser p;
    ASSERT_EQ(feedLine(p, "V1013\r"), Event::Command);
    for (char c : std::string("t1008")) EXPECT_EQ(p.feed(c), Event::None);
    EXPECT_STREQ(p.commandArgs(), "1013");  // a partial line does not touch the last command
    EXPECT_TRUE(p.inLine());
    p.reset();
    EXPECT_FALSE(p.inLine());
    ASSERT_EQ(feedLine(p, "t1230\r"), Event::Frame);
}

// ---------------------------------------------------------------------------------------------
// Random round trips and a random byte stream

CanFrame randomFrame(std::mt19937_64& rng) {
    CanFrame f{};
    f.extended = (rng() & 1u) != 0;
    f.id = static_cast<std::uint32_t>(rng() & (f.extended ? 0x1FFFFFFFu : 0x7FFu));
    f.dlc = static_cast<std::uint8_t>(rng() % 9u);
    for (std::size_t i = 0; i < f.dlc; ++i) f.data[i] = static_cast<std::uint8_t>(rng());
    return f;
}

TEST(SlcanRoundTrip, TenThousandRandomFrames) {
    std::mt19937_64 rng(20240613);
    SlcanParser p;
    char buf[fsmc::can::kSlcanMaxFrameLine + 1];
    for (int k = 0; k < 10000; ++k) {
        const CanFrame f = randomFrame(rng);
        const std::size_t n = formatSlcanFrame(f, buf, sizeof buf);
        ASSERT_EQ(n, fsmc::can::slcanFrameLineLength(f));
        ASSERT_EQ(buf[n - 1], '\r');
        // Upper-case hex only, every character printable.
        for (std::size_t i = 1; i + 1 < n; ++i) {
            ASSERT_TRUE((buf[i] >= '0' && buf[i] <= '9') || (buf[i] >= 'A' && buf[i] <= 'F')) << buf;
        }
        // Half the lines are fed back in lower case: the parser must read both.
        if ((k & 1) != 0) {
            for (std::size_t i = 1; i + 1 < n; ++i) {
                if (buf[i] >= 'A' && buf[i] <= 'F') buf[i] = static_cast<char>(buf[i] - 'A' + 'a');
            }
        }
        for (std::size_t i = 0; i + 1 < n; ++i) ASSERT_EQ(p.feed(buf[i]), Event::None);
        ASSERT_EQ(p.feed(buf[n - 1]), Event::Frame) << std::string(buf, n);
        ASSERT_EQ(p.frame(), f) << std::string(buf, n);
        ASSERT_TRUE(fsmc::hal::isValid(p.frame()));
    }
    EXPECT_EQ(p.counters().frames, 10000u);
    EXPECT_EQ(p.counters().errors, 0u);
}

TEST(SlcanRoundTrip, RandomByteStreamNeverBreaksTheParser) {
    std::mt19937_64 rng(7);
    SlcanParser p;
    const std::string alphabet = "tTrRVOCSZz0123456789ABCDEFabcdefG\r\r\r\n\a \x01\xff";
    char buf[fsmc::can::kSlcanMaxFrameLine + 1];
    std::uint64_t events[8] = {};
    for (int round = 0; round < 2000; ++round) {
        // Garbage of random length, biased to the protocol's own characters.
        const std::size_t len = static_cast<std::size_t>(rng() % 200u);
        for (std::size_t i = 0; i < len; ++i) {
            const char c = (rng() % 4u) == 0 ? static_cast<char>(rng() & 0xFFu)
                                             : alphabet[static_cast<std::size_t>(rng() % alphabet.size())];
            const Event e = p.feed(c);
            ++events[static_cast<int>(e)];
            if (e == Event::Frame || e == Event::Remote) {
                ASSERT_TRUE(fsmc::hal::isValid(p.frame()));
            }
            if (e == Event::Command) {
                ASSERT_LT(p.commandArgsLength(), SlcanParser::kMaxLine);
                ASSERT_EQ(std::strlen(p.commandArgs()), p.commandArgsLength());
            }
        }
        // Then a line end and a good frame: it must come through intact.
        ++events[static_cast<int>(p.feed('\r'))];
        const CanFrame f = randomFrame(rng);
        const std::size_t n = formatSlcanFrame(f, buf, sizeof buf);
        for (std::size_t i = 0; i + 1 < n; ++i) ASSERT_EQ(p.feed(buf[i]), Event::None);
        ASSERT_EQ(p.feed('\r'), Event::Frame) << "round " << round;
        ASSERT_EQ(p.frame(), f);
        ++events[static_cast<int>(Event::Frame)];
    }
    const auto& c = p.counters();
    EXPECT_EQ(c.frames, events[static_cast<int>(Event::Frame)]);
    EXPECT_EQ(c.remoteFrames, events[static_cast<int>(Event::Remote)]);
    EXPECT_EQ(c.commands, events[static_cast<int>(Event::Command)]);
    EXPECT_EQ(c.errors, events[static_cast<int>(Event::Error)]);
    EXPECT_EQ(c.acks, events[static_cast<int>(Event::Ack)]);
    EXPECT_EQ(c.nacks, events[static_cast<int>(Event::Nack)]);
    EXPECT_GT(c.errors, 100u) << "the stream exercised the error paths";
    EXPECT_GT(c.overlongLines, 0u);
}

// ---------------------------------------------------------------------------------------------
// The device side of the command set

std::string replyText(const fsmc::can::SlcanReply& r) { return std::string(r.text, r.length); }

std::string commandReply(SlcanDevice& d, const std::string& line) {
    SlcanParser p;
    const Event e = feedLine(p, line + "\r");
    if (e != Event::Command) return "<not a command>";
    return replyText(d.onCommand(p.command(), p.commandArgs(), p.commandArgsLength()));
}

// ---------------------------------------------------------------------------------------------
// Compact frame records (the PIL link's host -> device encoding)

std::string compact(const CanFrame& f) {
    std::uint8_t buf[32];
    const std::size_t n = fsmc::can::formatSlcanCompact(f, buf, sizeof buf);
    return std::string(reinterpret_cast<const char*>(buf), n);
}

TEST(SlcanCompact, ExactRecords) {
    EXPECT_EQ(compact(makeFrame(0x123, false, {0xDE, 0xAD, 0xBE, 0xEF, 0x00, 0x01, 0x0D, 0xFF})),
              std::string("\xC1\x23\xDE\xAD\xBE\xEF\x00\x01\x0D\xFF", 10));
    EXPECT_EQ(compact(makeFrame(0x7FF, false, {})), std::string("\x87\xFF", 2));
    EXPECT_EQ(compact(makeFrame(0x000, false, {0x55})), std::string("\x88\x00\x55", 3));
    EXPECT_EQ(compact(makeFrame(0x1ABCDEF0, true, {1, 2})), std::string("\xD2\x1A\xBC\xDE\xF0\x01\x02", 7));
    EXPECT_EQ(compact(makeFrame(0x1FFFFFFF, true, {1, 2, 3, 4, 5, 6, 7, 8})).size(), fsmc::can::kSlcanMaxCompactRecord);
    // Invalid frames and short buffers: nothing.
    EXPECT_EQ(compact(makeFrame(0x800, false, {1})), "");
    EXPECT_EQ(compact(makeFrame(0x20000000, true, {1})), "");
    CanFrame nine = makeFrame(0x10, false, {1});
    nine.dlc = 9;
    EXPECT_EQ(compact(nine), "");
    std::uint8_t small[9];
    EXPECT_EQ(fsmc::can::formatSlcanCompact(makeFrame(0x10, false, {1, 2, 3, 4, 5, 6, 7, 8}), small, sizeof small), 0u);
    EXPECT_EQ(fsmc::can::slcanCompactLength(makeFrame(0x10, false, {1, 2, 3})), 5u);
}

TEST(SlcanCompact, OffByDefault) {
    // Plain SLCAN: a byte >= 0x80 is a bad character and the line ends as an error.
    SlcanParser p;
    EXPECT_FALSE(p.compact());
    const std::string rec = compact(makeFrame(0x123, false, {1, 2}));
    EXPECT_EQ(feedAll(p, rec + "\r"), (std::vector<Event>{Event::Error}));
    EXPECT_EQ(p.lastError(), ErrorKind::BadCharacter);
    EXPECT_EQ(feedLine(p, "t1231AA\r"), Event::Frame);
}

TEST(SlcanCompact, RecordsAndTextLinesMix) {
    SlcanParser p;
    p.setCompact(true);
    std::mt19937_64 rng(5);
    for (int k = 0; k < 5000; ++k) {
        const CanFrame f = randomFrame(rng);
        const bool text = k % 3 == 0;
        ASSERT_EQ(feedLine(p, text ? format(f) : compact(f)), Event::Frame) << k;
        EXPECT_EQ(p.frame(), f) << k;
        if (k % 7 == 0) {
            ASSERT_EQ(feedLine(p, "C\r"), Event::Command);  // commands stay text
            EXPECT_EQ(p.command(), 'C');
        }
    }
    EXPECT_EQ(p.counters().errors, 0u);
    // A record's data may hold any byte: '\r', BEL, '\n', 0x01 (QEMU's mux escape), 0x80.
    const CanFrame odd = makeFrame(0x0D, false, {'\r', '\a', '\n', 0x01, 0x80, 0xFF, 'x', 0});
    ASSERT_EQ(feedLine(p, compact(odd)), Event::Frame);
    EXPECT_EQ(p.frame(), odd);
}

TEST(SlcanCompact, ABadHeaderIsOneErrorAndTheNextRecordParses) {
    SlcanParser p;
    p.setCompact(true);
    const std::string good = compact(makeFrame(0x321, false, {9, 8, 7}));
    for (const unsigned char bad : {0xC8, 0xCF, 0xD9, 0xE0, 0xFF}) {
        EXPECT_EQ(feedAll(p, std::string(1, static_cast<char>(bad)) + good), (std::vector<Event>{Event::Error, Event::Frame}))
            << static_cast<int>(bad);
        EXPECT_EQ(p.frame().id, 0x321u);
    }
    EXPECT_EQ(p.lastError(), ErrorKind::BadCompactHeader);
    EXPECT_EQ(p.counters().errors, 5u);
    // An extended ID beyond 29 bits: BadId, and the stream goes on.
    EXPECT_EQ(feedAll(p, std::string("\xD1\xFF\xFF\xFF\xFF\x00", 6) + good), (std::vector<Event>{Event::Error, Event::Frame}));
    // (lastError is of the error event; the frame after it does not clear it.)
    // A byte >= 0x80 inside a text line is still a bad character of that line.
    EXPECT_EQ(feedAll(p, "t12\x80" "1AA\r"), (std::vector<Event>{Event::Error}));
    EXPECT_EQ(p.lastError(), ErrorKind::BadCharacter);
    // Turning compact records off forgets a partial one; the next line is text.
    EXPECT_EQ(feedAll(p, good.substr(0, 3)), std::vector<Event>{});
    p.setCompact(false);
    EXPECT_EQ(feedLine(p, "t1231AA\r"), Event::Frame);
    EXPECT_EQ(p.frame().id, 0x123u);
}

TEST(SlcanCompact, TheDeviceTurnsThemOnAndOff) {
    SlcanDevice d;
    EXPECT_FALSE(d.compact());
    EXPECT_EQ(commandReply(d, "Y1"), "Y1\r");
    EXPECT_TRUE(d.compact());
    EXPECT_EQ(commandReply(d, "Y0"), "Y0\r");
    EXPECT_FALSE(d.compact());
    EXPECT_EQ(commandReply(d, "Y2"), "\a");
    EXPECT_EQ(commandReply(d, "Y"), "\a");
    EXPECT_EQ(commandReply(d, "Y11"), "\a");
    EXPECT_FALSE(d.compact());
}

TEST(SlcanDevice, AnswersTheHandshakeAsALawicelAdapter) {
    SlcanDevice d;
    EXPECT_EQ(commandReply(d, "V"), "V1013\r");
    EXPECT_EQ(commandReply(d, "N"), "NFSMC\r");
    EXPECT_EQ(commandReply(d, "F"), "F00\r");
    EXPECT_EQ(commandReply(d, "C"), "\r");  // slcand sends "C\rS8\r" to a closed channel
    EXPECT_FALSE(d.isOpen());
    EXPECT_EQ(replyText(d.onFrame(false)), "\a") << "closed: frames refused";
    EXPECT_FALSE(d.onFrame(false).accepted);
    EXPECT_EQ(commandReply(d, "S8"), "\r");
    EXPECT_EQ(d.bitrateCode(), '8');
    EXPECT_EQ(commandReply(d, "S6"), "\r");
    EXPECT_EQ(d.bitrateCode(), '6');
    EXPECT_EQ(commandReply(d, "SA"), "\a");
    EXPECT_EQ(commandReply(d, "S"), "\a");
    EXPECT_EQ(commandReply(d, "s031C"), "\r");
    EXPECT_EQ(commandReply(d, "Z1"), "\r");
    EXPECT_TRUE(d.timestamps());
    EXPECT_EQ(commandReply(d, "Z0"), "\r");
    EXPECT_EQ(commandReply(d, "Z2"), "\a");
    EXPECT_EQ(commandReply(d, "M00000000"), "\r");
    EXPECT_EQ(commandReply(d, "mFFFFFFFF"), "\r");
    EXPECT_EQ(commandReply(d, "O"), "\r");
    EXPECT_TRUE(d.isOpen());
    EXPECT_EQ(d.opens(), 1u);
    EXPECT_EQ(commandReply(d, "O"), "\a") << "already open";
    EXPECT_EQ(commandReply(d, "S8"), "\a") << "bit rate only while closed";
    EXPECT_EQ(replyText(d.onFrame(false)), "z\r");
    EXPECT_EQ(replyText(d.onFrame(true)), "Z\r");
    EXPECT_TRUE(d.onFrame(false).accepted);
    EXPECT_EQ(commandReply(d, "X"), "\a");
    EXPECT_EQ(commandReply(d, "V1"), "\a");
    EXPECT_EQ(replyText(SlcanDevice::onError()), "\a");
    EXPECT_EQ(commandReply(d, "C"), "\r");
    EXPECT_FALSE(d.isOpen());
    EXPECT_EQ(d.closes(), 1u);

    SlcanDevice quiet("0203", "AB", false);
    EXPECT_EQ(commandReply(quiet, "V"), "V0203\r");
    EXPECT_EQ(commandReply(quiet, "N"), "NAB00\r");
    EXPECT_EQ(commandReply(quiet, "O"), "\r");
    EXPECT_EQ(replyText(quiet.onFrame(false)), "");
    EXPECT_TRUE(quiet.onFrame(false).accepted);
}

// ---------------------------------------------------------------------------------------------
// SlcanBus

struct BusPair {
    std::unique_ptr<SlcanBus> a, b;
};

BusPair socketPair() {
    int sv[2];
    EXPECT_EQ(::socketpair(AF_UNIX, SOCK_STREAM, 0, sv), 0);
    return {SlcanBus::adopt(sv[0], "a"), SlcanBus::adopt(sv[1], "b")};
}

/// Receive one frame, waiting up to `ms`.
bool receiveWithin(SlcanBus& bus, CanFrame& f, int ms) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(ms);
    for (;;) {
        const IoResult r = bus.receive(f);
        if (r == IoResult::Done) return true;
        if (r == IoResult::Error) return false;
        const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now()).count();
        if (left <= 0) return false;
        (void)bus.waitReadable(static_cast<int>(left));
    }
}

void writeRaw(int fd, const std::string& s) {
    std::size_t off = 0;
    while (off < s.size()) {
        const ssize_t w = ::write(fd, s.data() + off, s.size() - off);
        if (w < 0 && (errno == EAGAIN || errno == EINTR)) {
            pollfd p{fd, POLLOUT, 0};
            (void)::poll(&p, 1, 100);
            continue;
        }
        ASSERT_GT(w, 0);
        off += static_cast<std::size_t>(w);
    }
}

std::string readRaw(int fd, std::size_t n, int ms = 2000) {
    std::string out;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(ms);
    while (out.size() < n && std::chrono::steady_clock::now() < deadline) {
        pollfd p{fd, POLLIN, 0};
        if (::poll(&p, 1, 50) <= 0) continue;
        char buf[256];
        const ssize_t r = ::read(fd, buf, std::min(sizeof buf, n - out.size()));
        if (r <= 0) break;
        out.append(buf, static_cast<std::size_t>(r));
    }
    return out;
}

TEST(SlcanBus, FramesCrossASocketPairInOrder) {
    auto [a, b] = socketPair();
    ASSERT_TRUE(a && b);
    std::mt19937_64 rng(11);
    std::vector<CanFrame> sent;
    std::size_t got = 0;
    for (int k = 0; k < 20000; ++k) {
        const CanFrame f = randomFrame(rng);
        IoResult r = a->send(f);
        while (r == IoResult::WouldBlock) {  // reader too slow: drain, then retry
            CanFrame in{};
            while (b->receive(in) == IoResult::Done) {
                ASSERT_EQ(in, sent[got]) << "frame " << got;
                ++got;
            }
            r = a->send(f);
        }
        ASSERT_EQ(r, IoResult::Done);
        sent.push_back(f);
        if (k % 7 == 0) {
            CanFrame in{};
            while (b->receive(in) == IoResult::Done) {
                ASSERT_EQ(in, sent[got]) << "frame " << got;
                EXPECT_GT(in.timestampUs, 0u);
                ++got;
            }
        }
    }
    ASSERT_TRUE(a->flush(2000));
    CanFrame in{};
    while (got < sent.size() && receiveWithin(*b, in, 2000)) {
        ASSERT_EQ(in, sent[got]) << "frame " << got;
        ++got;
    }
    EXPECT_EQ(got, sent.size());
    EXPECT_EQ(a->counters().txFrames, sent.size());
    EXPECT_EQ(b->counters().rxFrames, sent.size());
    EXPECT_EQ(b->counters().rxErrors, 0u);
    EXPECT_EQ(b->slcanCounters().bytesRead, a->slcanCounters().bytesWritten);
}

TEST(SlcanBus, WouldBlockWhenTheLineIsFullAndNothingIsTorn) {
    auto [a, b] = socketPair();
    const CanFrame f = makeFrame(0x100, false, {1, 2, 3, 4, 5, 6, 7, 8});
    std::size_t accepted = 0;
    IoResult r = IoResult::Done;
    for (int k = 0; k < 1000000 && r == IoResult::Done; ++k) {
        r = a->send(f);
        if (r == IoResult::Done) ++accepted;
    }
    ASSERT_EQ(r, IoResult::WouldBlock) << "the socket and the transmit buffer filled up";
    EXPECT_EQ(a->counters().txWouldBlock, 1u);
    EXPECT_GT(a->pendingTxBytes(), 0u);
    // Drain: every accepted frame arrives whole, none extra.
    std::size_t got = 0;
    CanFrame in{};
    while (receiveWithin(*b, in, 300)) {
        ASSERT_EQ(in, f);
        ++got;
        (void)a->flush(0);
    }
    EXPECT_EQ(got, accepted);
    EXPECT_EQ(b->counters().rxErrors, 0u);
    EXPECT_EQ(a->pendingTxBytes(), 0u);
}

TEST(SlcanBus, CompactAndCorkedFramesLeaveInOneWrite) {
    int sv[2];
    ASSERT_EQ(::socketpair(AF_UNIX, SOCK_SEQPACKET, 0, sv), 0);  // keeps write boundaries
    auto a = SlcanBus::adopt(sv[0], "a");
    const int b = sv[1];
    a->setCompactFrames(true);
    a->setCorked(true);
    const CanFrame f1 = makeFrame(0x110, false, {1, 2, 3, 4, 5, 6, 7, 8});
    const CanFrame f2 = makeFrame(0x111, false, {9, 10, 11, 12, 13, 14, 15, 16});
    ASSERT_EQ(a->send(f1), IoResult::Done);
    ASSERT_EQ(a->send(f2), IoResult::Done);
    EXPECT_EQ(a->pendingTxBytes(), 20u) << "corked: queued, not written";
    pollfd p{b, POLLIN, 0};
    EXPECT_EQ(::poll(&p, 1, 0), 0);
    ASSERT_TRUE(a->flush(500));
    char buf[64];
    ASSERT_EQ(::recv(b, buf, sizeof buf, 0), 20) << "one write of both records";
    EXPECT_EQ(std::string(buf, 20), compact(f1) + compact(f2));
    // Uncorked, text again: each frame goes at once.
    a->setCorked(false);
    a->setCompactFrames(false);
    ASSERT_EQ(a->send(f1), IoResult::Done);
    ASSERT_EQ(::recv(b, buf, sizeof buf, 0), 22);
    EXPECT_EQ(std::string(buf, 22), format(f1));
    ::close(b);
}

TEST(SlcanBus, ADatagramSocket) {
    int sv[2];
    ASSERT_EQ(::socketpair(AF_UNIX, SOCK_DGRAM, 0, sv), 0);
    auto a = SlcanBus::adopt(sv[0], "dgram");
    const int b = sv[1];
    ASSERT_TRUE(a->datagram());
    // The device (QEMU) sends a datagram per byte, and an empty one is no end of stream.
    ASSERT_EQ(::send(b, "", 0, 0), 0);
    const std::string line = format(makeFrame(0x123, false, {0xAA, 0xBB})) + "V1013\r";
    for (const char c : line) ASSERT_EQ(::send(b, &c, 1, 0), 1);
    CanFrame in{};
    ASSERT_TRUE(receiveWithin(*a, in, 1000));
    EXPECT_EQ(in, makeFrame(0x123, false, {0xAA, 0xBB}));
    EXPECT_FALSE(a->peerClosed());
    (void)a->pump();
    SlcanReplyLine r{};
    ASSERT_TRUE(a->takeReply(r));
    EXPECT_EQ(r.command, 'V');
    EXPECT_EQ(a->slcanCounters().bytesRead, line.size());
    // A write is one datagram.
    a->setCorked(true);
    ASSERT_EQ(a->send(makeFrame(0x1, false, {1})), IoResult::Done);
    ASSERT_EQ(a->send(makeFrame(0x2, false, {2})), IoResult::Done);
    ASSERT_TRUE(a->flush(500));
    char buf[64];
    EXPECT_EQ(::recv(b, buf, sizeof buf, 0), 2 * 8);
    // The peer goes: "connection refused" after it has spoken is the peer closing.
    ::close(b);
    EXPECT_EQ(a->send(makeFrame(0x3, false, {3})), IoResult::Done);  // queued (corked)
    EXPECT_FALSE(a->flush(200));
    EXPECT_TRUE(a->peerClosed());
    EXPECT_EQ(a->receive(in), IoResult::Error);
}

TEST(SlcanBus, ADatagramPeerThatIsNotThereYet) {
    // Before the peer has said anything, "connection refused" is a peer still starting: the bytes
    // wait, nothing is closed.
    const int s = ::socket(AF_INET, SOCK_DGRAM, 0);
    ASSERT_GE(s, 0);
    const int t = ::socket(AF_INET, SOCK_DGRAM, 0);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    socklen_t len = sizeof addr;
    ASSERT_EQ(::bind(t, reinterpret_cast<const sockaddr*>(&addr), sizeof addr), 0);
    ASSERT_EQ(::getsockname(t, reinterpret_cast<sockaddr*>(&addr), &len), 0);
    ::close(t);  // nobody at that port now
    ASSERT_EQ(::connect(s, reinterpret_cast<const sockaddr*>(&addr), sizeof addr), 0);
    auto a = SlcanBus::adopt(s, "udp");
    ASSERT_TRUE(a->datagram());
    for (int i = 0; i < 5; ++i) {
        (void)a->sendCommand("V", 20);
        CanFrame in{};
        EXPECT_NE(a->receive(in), IoResult::Error) << i;
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    EXPECT_FALSE(a->peerClosed());
    EXPECT_EQ(a->counters().rxErrors, 0u);
}

TEST(SlcanBus, RepliesAcksAndBadLinesFromTheDevice) {
    int sv[2];
    ASSERT_EQ(::socketpair(AF_UNIX, SOCK_STREAM, 0, sv), 0);
    auto bus = SlcanBus::adopt(sv[0], "dev");
    const int dev = sv[1];
    writeRaw(dev, "V1013\r\r\az\rZ\rt12\rr1230\rF00\rt1230\rN4242\r" + std::string(50, 'x') + "\rt4561AA\r");
    CanFrame in{};
    ASSERT_TRUE(receiveWithin(*bus, in, 1000));
    EXPECT_EQ(in, makeFrame(0x123, false, {}));
    ASSERT_TRUE(receiveWithin(*bus, in, 1000));
    EXPECT_EQ(in, makeFrame(0x456, false, {0xAA}));
    const auto& c = bus->slcanCounters();
    EXPECT_EQ(c.acks, 1u);
    EXPECT_EQ(c.nacks, 1u);
    EXPECT_EQ(c.frameAcks, 2u);
    EXPECT_EQ(c.remoteFrames, 1u);
    EXPECT_EQ(c.malformedLines, 2u);
    EXPECT_EQ(c.overlongLines, 1u);
    EXPECT_EQ(bus->counters().rxErrors, 2u);
    SlcanReplyLine r{};
    ASSERT_TRUE(bus->takeReply(r));
    EXPECT_EQ(r.command, 'V');
    EXPECT_STREQ(r.args.data(), "1013");
    ASSERT_TRUE(bus->takeReply(r));
    EXPECT_EQ(r.command, 'F');
    EXPECT_STREQ(r.args.data(), "00");
    ASSERT_TRUE(bus->takeReply(r));
    EXPECT_EQ(r.command, 'N');
    EXPECT_FALSE(bus->takeReply(r));
    ::close(dev);
}

TEST(SlcanBus, PumpTakesRepliesWithoutLosingFrames) {
    int sv[2];
    ASSERT_EQ(::socketpair(AF_UNIX, SOCK_STREAM, 0, sv), 0);
    auto bus = SlcanBus::adopt(sv[0], "dev");
    writeRaw(sv[1], "V0101\rt1230\rt4560\r");
    ASSERT_TRUE(bus->waitReadable(1000));
    ASSERT_TRUE(bus->pump());
    SlcanReplyLine r{};
    ASSERT_TRUE(bus->takeReply(r));
    EXPECT_EQ(r.command, 'V');
    CanFrame in{};
    ASSERT_EQ(bus->receive(in), IoResult::Done);
    EXPECT_EQ(in.id, 0x123u);
    ASSERT_EQ(bus->receive(in), IoResult::Done);
    EXPECT_EQ(in.id, 0x456u);
    EXPECT_EQ(bus->receive(in), IoResult::WouldBlock);
    ::close(sv[1]);
}

TEST(SlcanBus, CommandsGoOutAsLines) {
    int sv[2];
    ASSERT_EQ(::socketpair(AF_UNIX, SOCK_STREAM, 0, sv), 0);
    auto bus = SlcanBus::adopt(sv[0], "dev");
    ASSERT_TRUE(bus->sendCommand("S8\r"));
    ASSERT_TRUE(bus->sendCommand("O"));
    ASSERT_TRUE(bus->sendCommand("V"));
    EXPECT_FALSE(bus->sendCommand(""));
    EXPECT_EQ(readRaw(sv[1], 7), "S8\rO\rV\r");
    ::close(sv[1]);
}

TEST(SlcanBus, PeerCloseIsAnErrorNotASignal) {
    auto [a, b] = socketPair();
    b.reset();  // the device went away
    CanFrame in{};
    EXPECT_TRUE(a->waitReadable(1000)) << "a hang-up wakes the waiter";
    EXPECT_EQ(a->receive(in), IoResult::Error);
    EXPECT_TRUE(a->peerClosed());
    // Sending to a closed peer must not raise SIGPIPE; it fails.
    IoResult r = IoResult::Done;
    for (int k = 0; k < 4 && r == IoResult::Done; ++k) r = a->send(makeFrame(0x100, false, {1}));
    EXPECT_EQ(r, IoResult::Error);
    EXPECT_FALSE(a->sendCommand("C\r"));
    EXPECT_EQ(a->receive(in), IoResult::Error);
}

TEST(SlcanBus, InvalidFrameIsATxError) {
    auto [a, b] = socketPair();
    CanFrame f = makeFrame(0x100, false, {});
    f.dlc = 12;
    EXPECT_EQ(a->send(f), IoResult::Error);
    EXPECT_EQ(a->counters().txErrors, 1u);
    EXPECT_EQ(a->counters().txFrames, 0u);
}

std::filesystem::path tempDir() {
    char tmpl[] = "/tmp/fsmc-slcan-test-XXXXXX";
    const char* d = ::mkdtemp(tmpl);
    EXPECT_NE(d, nullptr);
    return d != nullptr ? std::filesystem::path(d) : std::filesystem::path("/tmp");
}

TEST(SlcanBusOpen, OneClearSentencePerFailure) {
    std::string err;
    const auto dir = tempDir();
    EXPECT_EQ(SlcanBus::open((dir / "missing.sock").string(), err), nullptr);
    EXPECT_NE(err.find("does not exist"), std::string::npos) << err;

    EXPECT_EQ(SlcanBus::open("", err), nullptr);
    EXPECT_FALSE(err.empty());

    const auto file = dir / "plain.txt";
    std::FILE* fp = std::fopen(file.c_str(), "w");
    ASSERT_NE(fp, nullptr);
    std::fclose(fp);
    EXPECT_EQ(SlcanBus::open(file.string(), err), nullptr);
    EXPECT_NE(err.find("neither a UNIX-domain socket nor a terminal"), std::string::npos) << err;

    EXPECT_EQ(SlcanBus::open("/dev/null", err), nullptr);
    EXPECT_NE(err.find("not a terminal"), std::string::npos) << err;

    // A socket file nobody listens on (bound, then closed: the file stays).
    const auto stale = dir / "stale.sock";
    {
        const int s = ::socket(AF_UNIX, SOCK_STREAM, 0);
        sockaddr_un a{};
        a.sun_family = AF_UNIX;
        std::strcpy(a.sun_path, stale.c_str());
        ASSERT_EQ(::bind(s, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
        ::close(s);
    }
    EXPECT_EQ(SlcanBus::open(stale.string(), err), nullptr);
    EXPECT_NE(err.find("refused"), std::string::npos) << err;

    // Every message is one line.
    EXPECT_EQ(err.find('\n'), std::string::npos);
    std::filesystem::remove_all(dir);
}

/// A fake SLCAN device on a listening UNIX socket, as QEMU's `-chardev socket,server=on` plus a
/// firmware: answers the command set with SlcanDevice and echoes every accepted frame back with
/// its ID + 1.
class FakeDevice {
public:
    explicit FakeDevice(const std::filesystem::path& path) : path_(path) {
        listen_ = ::socket(AF_UNIX, SOCK_STREAM, 0);
        sockaddr_un a{};
        a.sun_family = AF_UNIX;
        std::strcpy(a.sun_path, path.c_str());
        EXPECT_EQ(::bind(listen_, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
        EXPECT_EQ(::listen(listen_, 1), 0);
        thread_ = std::thread([this] { run(); });
    }
    ~FakeDevice() {
        stop_ = true;
        thread_.join();
        ::close(listen_);
    }
    std::atomic<int> framesEchoed{0};

private:
    void run() {
        pollfd lp{listen_, POLLIN, 0};
        while (!stop_ && ::poll(&lp, 1, 20) <= 0) {
        }
        if (stop_) return;
        const int c = ::accept(listen_, nullptr, nullptr);
        ASSERT_GE(c, 0);
        SlcanParser p;
        SlcanDevice dev;
        std::string out;
        char buf[512];
        while (!stop_) {
            pollfd cp{c, POLLIN, 0};
            if (::poll(&cp, 1, 20) <= 0) continue;
            const ssize_t n = ::read(c, buf, sizeof buf);
            if (n <= 0) break;
            out.clear();
            for (ssize_t i = 0; i < n; ++i) {
                fsmc::can::SlcanReply r{};
                switch (p.feed(buf[i])) {
                    case Event::Command:
                        r = dev.onCommand(p.command(), p.commandArgs(), p.commandArgsLength());
                        break;
                    case Event::Frame: {
                        r = dev.onFrame(p.frame().extended);
                        if (r.accepted) {
                            out.append(r.text, r.length);
                            r = {};
                            CanFrame e = p.frame();
                            e.id = (e.id + 1) & (e.extended ? 0x1FFFFFFFu : 0x7FFu);
                            char line[32];
                            out.append(line, formatSlcanFrame(e, line, sizeof line));
                            ++framesEchoed;
                        }
                        break;
                    }
                    case Event::Remote: r = dev.onFrame(p.frame().extended); break;
                    case Event::Error: r = SlcanDevice::onError(); break;
                    default: break;
                }
                out.append(r.text, r.length);
            }
            writeRaw(c, out);
        }
        ::close(c);
    }

    std::filesystem::path path_;
    int listen_ = -1;
    std::atomic<bool> stop_{false};
    std::thread thread_;
};

TEST(SlcanBusOpen, UnixSocketServerHandshakeAndEcho) {
    const auto dir = tempDir();
    const auto path = dir / "dev.sock";
    FakeDevice dev(path);
    std::string err;
    auto bus = SlcanBus::open(path.string(), err);
    ASSERT_TRUE(bus) << err;
    EXPECT_EQ(bus->name(), path.string());

    ASSERT_TRUE(bus->sendCommand("V\r"));
    SlcanReplyLine r{};
    for (int i = 0; i < 100 && !bus->takeReply(r); ++i) {
        (void)bus->waitReadable(20);
        (void)bus->pump();
    }
    EXPECT_EQ(r.command, 'V');
    EXPECT_STREQ(r.args.data(), "1013");
    ASSERT_TRUE(bus->sendCommand("S8\r"));
    ASSERT_TRUE(bus->sendCommand("O\r"));
    for (int i = 0; i < 100 && bus->slcanCounters().acks < 2; ++i) {
        (void)bus->waitReadable(20);
        (void)bus->pump();
    }
    EXPECT_EQ(bus->slcanCounters().acks, 2u);

    std::mt19937_64 rng(3);
    for (int k = 0; k < 2000; ++k) {
        CanFrame f = randomFrame(rng);
        f.id &= f.extended ? 0x1FFFFFFEu : 0x7FEu;  // so that id + 1 stays in range
        ASSERT_EQ(bus->send(f), IoResult::Done);
        CanFrame in{};
        ASSERT_TRUE(receiveWithin(*bus, in, 2000)) << "echo " << k;
        CanFrame want = f;
        want.id += 1;
        ASSERT_EQ(in, want);
    }
    EXPECT_EQ(bus->slcanCounters().frameAcks, 2000u);
    ASSERT_TRUE(bus->sendCommand("C\r"));
    for (int i = 0; i < 100 && bus->slcanCounters().acks < 3; ++i) {
        (void)bus->waitReadable(20);
        (void)bus->pump();
    }
    EXPECT_EQ(bus->slcanCounters().acks, 3u);
    EXPECT_EQ(bus->slcanCounters().nacks, 0u);
    EXPECT_EQ(bus->counters().rxErrors, 0u);
    bus.reset();
    std::filesystem::remove_all(dir);
}

TEST(SlcanBusOpen, PseudoTerminalInRawMode) {
    const int master = ::posix_openpt(O_RDWR | O_NOCTTY);
    ASSERT_GE(master, 0);
    ASSERT_EQ(::grantpt(master), 0);
    ASSERT_EQ(::unlockpt(master), 0);
    const std::string slave = ::ptsname(master);
    std::string err;
    auto bus = SlcanBus::open(slave, err, 115200);
    ASSERT_TRUE(bus) << err;
    // Device -> host: CR must arrive as CR (raw mode: no CR -> LF translation).
    writeRaw(master, "t1008D204FFFF10270592\r");
    CanFrame in{};
    ASSERT_TRUE(receiveWithin(*bus, in, 2000));
    EXPECT_EQ(in, makeFrame(0x100, false, {0xD2, 0x04, 0xFF, 0xFF, 0x10, 0x27, 0x05, 0x92}));
    // Host -> device: exactly the line, no echo, no LF added.
    ASSERT_EQ(bus->send(makeFrame(0x110, false, {1, 2})), IoResult::Done);
    ASSERT_TRUE(bus->flush(1000));
    EXPECT_EQ(readRaw(master, 10), "t11020102\r");
    EXPECT_EQ(bus->receive(in), IoResult::WouldBlock) << "no echo of our own line";
    EXPECT_EQ(SlcanBus::open(slave, err, 12345), nullptr);
    EXPECT_NE(err.find("baud"), std::string::npos) << err;
    bus.reset();
    ::close(master);
}

}  // namespace
