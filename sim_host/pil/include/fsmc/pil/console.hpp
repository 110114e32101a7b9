// The firmware's console (QEMU's log: its own messages and the firmware's semihosting output):
// the marker lines "FSMC-READY ..." and "FSMC-STATS key=value ...", the arithmetic the image
// reports, and its last line for error messages.
#pragma once

#include <nlohmann/json.hpp>

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace fsmc::pil {

/// What follows a marker ("FSMC-READY", "FSMC-STATS") on the console: key=value pairs and bare
/// words (a word with no '=' or starting with '=').
struct MarkerLine {
    nlohmann::json pairs = nlohmann::json::object();
    std::vector<std::string> words;
};

/// The whole file at `path` as text ("" when it cannot be read).
[[nodiscard]] std::string readFile(const std::filesystem::path& path);

/// A value of the firmware's key=value pairs as JSON, read with the host's number parser
/// (fsmc/sim/number_parse.hpp): an integer when it is one that fits int64 ("42"), else a number
/// when it is one with a finite value ("1.5"), else the text ("abc", "1e999", "nan", "").
[[nodiscard]] nlohmann::json consoleValue(std::string_view v);

/// The last line of `console` on which `marker` is followed by a blank or the end of the line
/// (so "FSMC-READYX" is not "FSMC-READY"); nullopt if there is none.
[[nodiscard]] std::optional<MarkerLine> findMarker(const std::string& console, const std::string& marker);

/// The arithmetic the firmware reports ("float" or "q16"): FSMC-READY's bare word or numeric=,
/// or FSMC-STATS' numeric= / image=. Empty when it says nothing recognisable.
[[nodiscard]] std::string reportedNumeric(const std::optional<MarkerLine>& ready,
                                          const std::optional<MarkerLine>& stats);

/// The last non-empty line of the console log at `log` (trailing '\r' and blanks removed, cut to
/// 200 characters + "..."); "" if none.
[[nodiscard]] std::string lastLogLine(const std::filesystem::path& log);

/// For the end of an error sentence: " (last console line: \"LINE\")", or
/// " (QEMU printed nothing; see LOG)" when the log has no line.
[[nodiscard]] std::string consoleHint(const std::filesystem::path& log);

}  // namespace fsmc::pil
