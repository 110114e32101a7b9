#include "fsmc/sim/number_parse.hpp"

#include <charconv>
#include <cmath>
#include <cstdlib>
#include <system_error>

namespace fsmc::sim {

namespace {

/// The text without one leading '+' (from_chars takes '-' itself but not '+'); false when what is
/// left is empty or starts with another sign.
bool dropPlus(std::string_view& s) noexcept {
    if (s.empty() || s.front() != '+') return true;
    s.remove_prefix(1);
    return !s.empty() && s.front() != '+' && s.front() != '-';
}

/// True when the digits of `s` (sign already handled by from_chars) are all zero: an underflow to
/// zero, which from_chars reports as out of range.
bool mantissaIsNonZero(std::string_view s) noexcept {
    for (const char c : s) {
        if (c == 'e' || c == 'E') break;
        if (c >= '1' && c <= '9') return true;
    }
    return false;
}

}  // namespace

NumberStatus parseNumber(std::string_view text, double& out) noexcept {
    std::string_view s = text;
    if (!dropPlus(s)) return NumberStatus::NotANumber;
    if (s.empty()) return NumberStatus::NotANumber;
    const char* end = s.data() + s.size();
    double v = 0.0;
    const auto r = std::from_chars(s.data(), end, v, std::chars_format::general);
    if (r.ptr != end) return NumberStatus::NotANumber;
    if (r.ec == std::errc::result_out_of_range) {
        // Overflow or underflow. Tell them apart by the exponent's sign: an underflow has a
        // negative exponent (with a non-zero mantissa), and reads as a zero of the number's sign.
        const auto e = s.find_first_of("eE");
        const bool negativeExponent = e != std::string_view::npos && e + 1 < s.size() && s[e + 1] == '-';
        if (negativeExponent && mantissaIsNonZero(s)) {
            // strtod gives the nearest subnormal, or a signed zero below it (C locale: '.').
            char buf[128];
            if (s.size() >= sizeof buf) {
                out = s.front() == '-' ? -0.0 : 0.0;
                return NumberStatus::Ok;
            }
            s.copy(buf, s.size());
            buf[s.size()] = '\0';
            out = std::strtod(buf, nullptr);
            return NumberStatus::Ok;
        }
        return NumberStatus::OutOfRange;
    }
    if (r.ec != std::errc()) return NumberStatus::NotANumber;
    out = v;
    return NumberStatus::Ok;
}

std::optional<double> parseFiniteNumber(std::string_view text) noexcept {
    double v = 0.0;
    if (parseNumber(text, v) != NumberStatus::Ok || !std::isfinite(v)) return std::nullopt;
    return v;
}

std::optional<std::int64_t> parseInteger(std::string_view text) noexcept {
    std::string_view s = text;
    if (!dropPlus(s) || s.empty()) return std::nullopt;
    std::int64_t v = 0;
    const char* end = s.data() + s.size();
    const auto r = std::from_chars(s.data(), end, v, 10);
    if (r.ec != std::errc() || r.ptr != end) return std::nullopt;
    return v;
}

NumberStatus parseWhole(std::string_view text, WholeNumber& out) noexcept {
    std::string_view s = text;
    bool negative = false;
    if (!s.empty() && s.front() == '-') {
        negative = true;
        s.remove_prefix(1);
    } else if (!dropPlus(s)) {
        return NumberStatus::NotANumber;
    }
    if (s.empty()) return NumberStatus::NotANumber;
    for (const char c : s) {
        if (c < '0' || c > '9') return NumberStatus::NotANumber;
    }
    std::uint64_t v = 0;
    const auto r = std::from_chars(s.data(), s.data() + s.size(), v, 10);
    if (r.ec == std::errc::result_out_of_range) return NumberStatus::OutOfRange;
    if (r.ec != std::errc()) return NumberStatus::NotANumber;
    out.negative = negative && v != 0;
    out.magnitude = v;
    return NumberStatus::Ok;
}

}  // namespace fsmc::sim
