// The host's one parser of numbers written as text: schedule files, command-line values
// (NAME=P, T0,T1, the range checks of every option), the firmware's console lines. No locale, no
// allocation, no exceptions.
//
// A number is the WHOLE text: an optional sign ('+' or '-'), then a decimal floating-point
// literal as std::from_chars (chars_format::general) reads it: digits with an optional fraction
// and exponent (".5", "2e0", "-2E-1"), or "inf", "infinity", "nan" in any case (non-finite: a
// caller that needs a finite value refuses them with its own sentence). Refused: empty text,
// blanks anywhere, a second sign ("++1", "+-1"), hexadecimal ("0x10"), trailing characters
// ("1rad", "1,"). A magnitude beyond double's range is OutOfRange; one below its smallest
// subnormal reads as zero (as strtod reads it).
#pragma once

#include <cstdint>
#include <optional>
#include <string_view>

namespace fsmc::sim {

enum class NumberStatus : std::uint8_t { Ok, NotANumber, OutOfRange };

/// Parse all of `text` into `out` (set only when Ok).
[[nodiscard]] NumberStatus parseNumber(std::string_view text, double& out) noexcept;

/// The value of `text` when it is a number with a finite value, else nullopt.
[[nodiscard]] std::optional<double> parseFiniteNumber(std::string_view text) noexcept;

/// A whole-text decimal integer (optional sign, digits only) that fits int64_t, else nullopt.
[[nodiscard]] std::optional<std::int64_t> parseInteger(std::string_view text) noexcept;

/// A whole number as its sign and magnitude (parseWhole).
struct WholeNumber {
    bool negative = false;       ///< written with '-' and not zero
    std::uint64_t magnitude = 0;
};

/// Parse all of `text`, an optional sign then decimal digits only ("007" is 7, never octal; "-0"
/// is 0), into `out` (set only when Ok). NotANumber: anything else ("0x10", "1.0", "1e3", "");
/// OutOfRange: the magnitude exceeds uint64_t.
[[nodiscard]] NumberStatus parseWhole(std::string_view text, WholeNumber& out) noexcept;

}  // namespace fsmc::sim
