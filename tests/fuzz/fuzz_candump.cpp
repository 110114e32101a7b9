// libFuzzer harness: arbitrary bytes, split into text lines at '\n' -> sim::parseCandumpLine.
// A line that parses must re-format (formatCandumpLine and formatCandumpLineTo agree) and parse
// back to an equal record (the optional direction field is not written, so it is not compared).
// A rejected line must come with an error sentence; a skipped line (nullopt) with none.
#include "fsmc/sim/candump_log.hpp"

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>

namespace {

using fsmc::sim::CandumpRecord;

[[noreturn]] void die(const char* what, std::string_view line) {
    std::fprintf(stderr, "fuzz_candump: %s\n  line: '%.*s'\n", what, static_cast<int>(line.size()), line.data());
    std::abort();
}

bool sameRecord(const CandumpRecord& a, const CandumpRecord& b) {
    return a.timestampUs == b.timestampUs && a.interface == b.interface && a.frame == b.frame &&
           a.frame.timestampUs == b.frame.timestampUs && a.remote == b.remote;
}

void oneLine(std::string_view line) {
    std::optional<fsmc::sim::CandumpRecord> rec;
    try {
        rec = fsmc::sim::parseCandumpLine(line);
    } catch (const std::invalid_argument& e) {
        // Rejected: one sentence, no line break.
        if (std::string_view(e.what()).find('\n') != std::string_view::npos) die("a rejection with a line break", line);
        return;
    }
    if (!rec) return;  // blank or comment line
    if (rec->frame.dlc > 8) die("parsed a frame with DLC > 8", line);
    if (rec->frame.timestampUs != rec->timestampUs) die("frame.timestampUs != timestampUs", line);
    if (rec->interface.empty() || !fsmc::sim::isValidCandumpInterface(rec->interface)) {
        die("parsed an interface name formatCandumpLine would refuse", line);
    }
    std::string out;
    try {
        out = fsmc::sim::formatCandumpLine(*rec);
    } catch (const std::invalid_argument& e) {
        std::fprintf(stderr, "formatCandumpLine: %s\n", e.what());
        die("a parsed record does not format", line);
    }
    char buf[fsmc::sim::kCandumpMaxLine + 1];
    const std::size_t n =
        fsmc::sim::formatCandumpLineTo(buf, sizeof buf, rec->frame, rec->interface, rec->timestampUs, rec->remote);
    if (n == 0 || std::string_view(buf, n) != out) die("formatCandumpLineTo disagrees with formatCandumpLine", line);
    if (out.size() > fsmc::sim::kCandumpMaxLine) die("formatted line longer than kCandumpMaxLine", line);
    std::optional<fsmc::sim::CandumpRecord> back;
    try {
        back = fsmc::sim::parseCandumpLine(out);
    } catch (const std::invalid_argument& e) {
        std::fprintf(stderr, "re-parse error: %s\n  formatted: '%s'\n", e.what(), out.c_str());
        die("re-formatted line does not parse", line);
    }
    if (!back) die("re-formatted line is blank", line);
    if (!sameRecord(*rec, *back)) {
        std::fprintf(stderr, "  formatted: '%s'\n", out.c_str());
        die("re-formatted line parses to a different record", line);
    }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string_view text(reinterpret_cast<const char*>(data), size);
    std::size_t start = 0;
    while (start <= text.size()) {
        const std::size_t nl = text.find('\n', start);
        const std::size_t end = nl == std::string_view::npos ? text.size() : nl;
        // With and without the '\n' (the parser accepts both).
        oneLine(text.substr(start, end - start));
        if (nl != std::string_view::npos) oneLine(text.substr(start, end - start + 1));
        if (nl == std::string_view::npos) break;
        start = nl + 1;
    }
    return 0;
}
