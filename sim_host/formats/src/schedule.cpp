#include "fsmc/sim/schedule.hpp"

#include "fsmc/can/protocol.hpp"
#include "fsmc/sim/number_parse.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <system_error>

namespace fsmc::sim {

static_assert(kMaxSetpointAngle == 32767 * can::kSetpointLsb, "the SETPOINT frame's range");

std::string checkSetpointTarget(const Eigen::Vector3d& v) {
    for (int i = 0; i < 3; ++i) {
        if (!std::isfinite(v(i))) return "target angles must be finite numbers";
        if (std::abs(v(i)) > kMaxSetpointAngle) return "target angles must lie within +-3.2767 rad (the frame's range)";
    }
    if (std::abs(v(1)) >= M_PI / 2) return "the pitch target must lie strictly inside +-pi/2";
    return {};
}

namespace {

bool isSeparator(char c) {
    return c == ' ' || c == '\t' || c == ',' || c == ';' || c == '\r' || c == '\n' || c == '\v' || c == '\f';
}

/// A field as it may appear in a one-line message: printable ASCII only, at most 24 characters.
std::string shown(std::string_view s) {
    std::string out;
    for (char c : s.substr(0, 24)) out += (c >= 0x20 && c < 0x7F) ? c : '?';
    if (s.size() > 24) out += "...";
    return out;
}

}  // namespace

std::vector<Setpoint> parseSchedule(std::istream& in, std::string_view source) {
    const std::string src(source);
    std::vector<Setpoint> out;
    std::string line;
    long long n = 0;
    auto bad = [&](const std::string& what) {
        return std::invalid_argument(src + ":" + std::to_string(n) + ": " + what);
    };
    static constexpr const char* kNames[4] = {"time", "phi", "theta", "psi"};
    while (std::getline(in, line)) {
        ++n;
        std::string_view rest(line);
        if (const auto hash = rest.find('#'); hash != std::string_view::npos) rest = rest.substr(0, hash);
        std::vector<std::string_view> fields;
        std::size_t i = 0;
        while (i < rest.size()) {
            while (i < rest.size() && isSeparator(rest[i])) ++i;
            const std::size_t b = i;
            while (i < rest.size() && !isSeparator(rest[i])) ++i;
            if (i > b) fields.push_back(rest.substr(b, i - b));
        }
        if (fields.empty()) continue;  // blank or comment
        if (fields.size() != 4) {
            throw bad("expected 't phi theta psi' (seconds, radians), found " + std::to_string(fields.size()) +
                      (fields.size() == 1 ? " field" : " fields"));
        }
        double v[4];
        for (int k = 0; k < 4; ++k) {
            switch (parseNumber(fields[static_cast<std::size_t>(k)], v[k])) {
                case NumberStatus::Ok: break;
                case NumberStatus::NotANumber:
                    throw bad(std::string(kNames[k]) + " '" + shown(fields[static_cast<std::size_t>(k)]) +
                              "' is not a number");
                case NumberStatus::OutOfRange:
                    throw bad(std::string(kNames[k]) + " '" + shown(fields[static_cast<std::size_t>(k)]) +
                              "' is out of range");
            }
        }
        Setpoint s{v[0], Eigen::Vector3d(v[1], v[2], v[3])};
        if (!std::isfinite(s.t) || s.t < 0 || s.t > kMaxScheduleTime) {
            throw bad("time must be a finite number of seconds in [0, 1e7]");
        }
        if (!out.empty() && s.t < out.back().t) throw bad("times must not decrease");
        if (const std::string e = checkSetpointTarget(s.target); !e.empty()) throw bad(e);
        out.push_back(s);
    }
    if (in.bad()) throw std::invalid_argument("cannot read schedule '" + src + "'");
    if (out.empty()) throw std::invalid_argument("schedule '" + src + "' has no setpoints");
    return out;
}

std::vector<Setpoint> readScheduleFile(const std::string& path) {
    std::error_code ec;
    if (std::filesystem::is_directory(path, ec)) throw std::invalid_argument("schedule '" + path + "' is a directory");
    std::ifstream f(path);
    if (!f) throw std::invalid_argument("cannot open schedule '" + path + "'");
    return parseSchedule(f, path);
}

}  // namespace fsmc::sim
