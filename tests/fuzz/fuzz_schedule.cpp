// libFuzzer harness for fsmc-send's setpoint schedule parser ("t phi theta psi" lines),
// fsmc::sim::parseSchedule (sim_host/formats/src/schedule.cpp).
//
// The documented error path is std::invalid_argument with one line that names the source; any
// other exception, a multi-line message, a crash or a sanitizer report is a failure. An accepted
// schedule must obey every rule the parser documents (non-empty, finite times in
// [0, kMaxScheduleTime] that never decrease, targets checkSetpointTarget accepts) and must survive
// a round trip: printed with %.17g and parsed again, it gives the same setpoints.
#include "fsmc/sim/schedule.hpp"

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace {

[[noreturn]] void die(const char* what) {
    std::fprintf(stderr, "fuzz_schedule: %s\n", what);
    std::abort();
}

std::vector<fsmc::sim::Setpoint> parseOrNull(const std::string& text, bool& rejected) {
    std::istringstream in(text);
    rejected = false;
    try {
        return fsmc::sim::parseSchedule(in, "fuzz");
    } catch (const std::invalid_argument& e) {
        const std::string m = e.what();
        if (m.empty() || m.find('\n') != std::string::npos || m.find("fuzz") == std::string::npos) {
            std::fprintf(stderr, "message: %s\n", m.c_str());
            die("the error message is not one line naming the source");
        }
        rejected = true;  // rejected with a sentence: fine
        return {};
    } catch (const std::exception& e) {
        std::fprintf(stderr, "%s\n", e.what());
        die("parseSchedule threw something other than std::invalid_argument");
    } catch (...) {
        die("parseSchedule threw a non-std exception");
    }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    bool rejected = false;
    const auto points = parseOrNull(std::string(reinterpret_cast<const char*>(data), size), rejected);
    if (rejected) return 0;
    if (points.empty()) die("an accepted schedule has no setpoints");
    std::string again;
    for (std::size_t i = 0; i < points.size(); ++i) {
        const auto& p = points[i];
        if (!std::isfinite(p.t) || p.t < 0 || p.t > fsmc::sim::kMaxScheduleTime) die("accepted a bad time");
        if (i > 0 && p.t < points[i - 1].t) die("accepted decreasing times");
        for (int k = 0; k < 3; ++k) {
            if (!std::isfinite(p.target(k)) || std::abs(p.target(k)) > fsmc::sim::kMaxSetpointAngle) {
                die("accepted an unsendable angle");
            }
        }
        if (std::abs(p.target(1)) >= M_PI / 2) die("accepted a pitch target at or beyond +-pi/2");
        if (!fsmc::sim::checkSetpointTarget(p.target).empty()) die("accepted a target checkSetpointTarget refuses");
        char line[160];
        std::snprintf(line, sizeof line, "%.17g %.17g %.17g %.17g\n", p.t, p.target(0), p.target(1), p.target(2));
        again += line;
    }
    const auto back = parseOrNull(again, rejected);
    if (rejected) die("a printed accepted schedule is refused");
    if (back.size() != points.size()) die("the round trip changed the number of setpoints");
    for (std::size_t i = 0; i < points.size(); ++i) {
        if (back[i].t != points[i].t || back[i].target != points[i].target) die("the round trip changed a setpoint");
    }
    return 0;
}
