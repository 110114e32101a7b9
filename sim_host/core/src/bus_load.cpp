#include "fsmc/sim/bus_load.hpp"

#include <cstdio>

namespace fsmc::sim {

std::size_t standardFrameBitsWorst(std::size_t n) noexcept {
    const std::size_t stuffed = 34 + 8 * n;  // SOF, arbitration, control, data, CRC
    return 47 + 8 * n + (stuffed - 1) / 4;
}

std::size_t extendedFrameBitsWorst(std::size_t n) noexcept {
    const std::size_t stuffed = 54 + 8 * n;  // SOF, arbitration, control, data, CRC
    return 67 + 8 * n + (stuffed - 1) / 4;
}

double totalLoad(const std::vector<BusLoadRow>& rows) noexcept {
    double s = 0;
    for (const BusLoadRow& r : rows) s += r.share;
    return s;
}

std::string busLoadMarkdown(const std::vector<BusLoadRow>& rows, std::string_view what) {
    std::string out = "| ";
    out.append(what).append(" | rate [Hz] | payload [B] | frames | bits (worst) | load |\n|---|---|---|---|---|---|\n");
    char buf[256];
    for (const BusLoadRow& r : rows) {
        std::snprintf(buf, sizeof buf, "| %s | %g | %zu | %zu | %zu | %.2f %% |\n", r.what.c_str(), r.hz, r.payload,
                      r.frames, r.bits, 100.0 * r.share);
        out += buf;
    }
    std::snprintf(buf, sizeof buf, "| **all** | | | | | **%.1f %%** |\n", 100.0 * totalLoad(rows));
    return out + buf;
}

}  // namespace fsmc::sim
