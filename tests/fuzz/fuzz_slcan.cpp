// libFuzzer harness: arbitrary bytes -> SlcanParser::feed, one character at a time. Every parsed
// data frame is re-formatted with formatSlcanFrame and must parse back to the same frame (and a
// remote frame, with formatSlcanRemote, to the same ID and DLC). Event and counter bookkeeping
// must stay consistent. An input whose first byte has its top bit set runs the parser with compact
// records on (slcan.hpp); every data frame must also survive formatSlcanCompact and a compact parse.
#include "fsmc/can/slcan.hpp"

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace {

using fsmc::can::SlcanParser;
using fsmc::hal::CanFrame;

[[noreturn]] void die(const char* what) {
    std::fprintf(stderr, "fuzz_slcan: %s\n", what);
    std::abort();
}

/// Feed a whole line to a fresh parser; returns the final event.
SlcanParser::Event reparse(const char* line, std::size_t n, SlcanParser& p) {
    SlcanParser::Event ev = SlcanParser::Event::None;
    for (std::size_t i = 0; i < n; ++i) {
        const auto e = p.feed(line[i]);
        if (i + 1 < n && e != SlcanParser::Event::None) die("re-formatted line produced an early event");
        ev = e;
    }
    return ev;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    SlcanParser parser;
    parser.setCompact(size > 0 && (data[0] & 0x80u) != 0);
    std::uint64_t frames = 0, remotes = 0, errors = 0, commands = 0, acks = 0, nacks = 0;
    for (std::size_t i = 0; i < size; ++i) {
        const auto ev = parser.feed(static_cast<char>(data[i]));
        switch (ev) {
            case SlcanParser::Event::Frame: {
                ++frames;
                const CanFrame f = parser.frame();
                if (f.dlc > CanFrame::kMaxData) die("parsed frame with DLC > 8");
                if (f.id > (f.extended ? 0x1FFFFFFFu : 0x7FFu)) die("parsed frame with ID out of range");
                char line[64];
                std::memset(line, 0x55, sizeof line);
                const std::size_t n = fsmc::can::formatSlcanFrame(f, line, sizeof line);
                if (n == 0) die("formatSlcanFrame refused a parsed frame");
                if (n != fsmc::can::slcanFrameLineLength(f)) die("formatSlcanFrame length mismatch");
                if (line[n - 1] != '\r') die("formatted line does not end in CR");
                SlcanParser again;
                if (reparse(line, n, again) != SlcanParser::Event::Frame) die("re-formatted frame does not parse");
                if (!(again.frame() == f)) die("re-formatted frame parses to a different frame");
                // A too-small buffer must be refused, not overrun.
                if (fsmc::can::formatSlcanFrame(f, line, n - 1) != 0) die("formatSlcanFrame wrote into a short buffer");
                std::uint8_t rec[fsmc::can::kSlcanMaxCompactRecord];
                const std::size_t m = fsmc::can::formatSlcanCompact(f, rec, sizeof rec);
                if (m == 0 || m != fsmc::can::slcanCompactLength(f)) die("formatSlcanCompact refused a parsed frame");
                if (fsmc::can::formatSlcanCompact(f, rec, m - 1) != 0) die("formatSlcanCompact wrote into a short buffer");
                SlcanParser compact;
                compact.setCompact(true);
                if (reparse(reinterpret_cast<const char*>(rec), m, compact) != SlcanParser::Event::Frame) {
                    die("compact record does not parse");
                }
                if (!(compact.frame() == f)) die("compact record parses to a different frame");
                break;
            }
            case SlcanParser::Event::Remote: {
                ++remotes;
                const CanFrame f = parser.frame();
                char line[32];
                const std::size_t n = fsmc::can::formatSlcanRemote(f.id, f.extended, f.dlc, line, sizeof line);
                if (n == 0) die("formatSlcanRemote refused a parsed remote frame");
                SlcanParser again;
                if (reparse(line, n, again) != SlcanParser::Event::Remote) die("re-formatted remote does not parse");
                if (again.frame().id != f.id || again.frame().extended != f.extended || again.frame().dlc != f.dlc) {
                    die("re-formatted remote frame differs");
                }
                break;
            }
            case SlcanParser::Event::Command: {
                ++commands;
                if (parser.commandArgsLength() >= SlcanParser::kMaxLine) die("command args too long");
                if (std::strlen(parser.commandArgs()) > parser.commandArgsLength()) die("command args not terminated");
                break;
            }
            case SlcanParser::Event::Error:
                ++errors;
                if (parser.lastError() == SlcanParser::ErrorKind::None) die("Error event without an error kind");
                break;
            case SlcanParser::Event::Ack: ++acks; break;
            case SlcanParser::Event::Nack: ++nacks; break;
            case SlcanParser::Event::None: break;
        }
    }
    const auto& c = parser.counters();
    if (c.frames != frames || c.remoteFrames != remotes || c.errors != errors || c.commands != commands ||
        c.acks != acks || c.nacks != nacks) {
        die("counters disagree with the events returned");
    }
    return 0;
}
