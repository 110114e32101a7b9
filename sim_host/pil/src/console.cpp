// The console's marker lines and last line (fsmc/pil/console.hpp).
#include "fsmc/pil/console.hpp"

#include "fsmc/sim/config_fields.hpp"
#include "fsmc/sim/number_parse.hpp"

#include <algorithm>
#include <fstream>
#include <sstream>

namespace fsmc::pil {

std::string readFile(const std::filesystem::path& path) {
    std::ifstream f(path, std::ios::binary);
    std::ostringstream s;
    s << f.rdbuf();
    return s.str();
}

nlohmann::json consoleValue(std::string_view v) {
    if (const auto i = fsmc::sim::parseInteger(v)) return *i;
    if (const auto d = fsmc::sim::parseFiniteNumber(v)) return *d;
    return std::string(v);
}

std::optional<MarkerLine> findMarker(const std::string& console, const std::string& marker) {
    std::optional<MarkerLine> out;
    std::istringstream in(console);
    for (std::string line; std::getline(in, line);) {
        while (!line.empty() && (line.back() == '\r' || line.back() == '\n')) line.pop_back();
        const auto at = line.find(marker);
        if (at == std::string::npos) continue;
        const std::size_t after = at + marker.size();
        if (after < line.size() && line[after] != ' ' && line[after] != '\t') continue;  // FSMC-READYX
        MarkerLine m;
        std::istringstream words(line.substr(after));
        for (std::string w; words >> w;) {
            const auto eq = w.find('=');
            if (eq == std::string::npos || eq == 0) {
                m.words.push_back(w);
            } else {
                m.pairs[w.substr(0, eq)] = consoleValue(std::string_view(w).substr(eq + 1));
            }
        }
        out = std::move(m);
    }
    return out;
}

std::string reportedNumeric(const std::optional<MarkerLine>& ready, const std::optional<MarkerLine>& stats) {
    // The names of config.json's "numeric" choice.
    auto known = [](const std::string& v) {
        const auto names = sim::choiceNames("numeric");
        return std::find(names.begin(), names.end(), v) != names.end();
    };
    auto fromPairs = [&](const nlohmann::json& p) -> std::string {
        for (const char* key : {"numeric", "image"}) {
            if (p.contains(key) && p[key].is_string() && known(p[key].get<std::string>())) return p[key];
        }
        return {};
    };
    if (ready) {
        for (const auto& w : ready->words) {
            if (known(w)) return w;
        }
        if (auto v = fromPairs(ready->pairs); !v.empty()) return v;
    }
    if (stats) return fromPairs(stats->pairs);
    return {};
}

std::string lastLogLine(const std::filesystem::path& log) {
    const std::string text = readFile(log);
    std::string last;
    std::istringstream in(text);
    for (std::string line; std::getline(in, line);) {
        while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.pop_back();
        if (!line.empty()) last = line;
    }
    if (last.size() > 200) last = last.substr(0, 200) + "...";
    return last;
}

std::string consoleHint(const std::filesystem::path& log) {
    const std::string l = lastLogLine(log);
    return l.empty() ? " (QEMU printed nothing; see " + log.string() + ")" : " (last console line: \"" + l + "\")";
}

}  // namespace fsmc::pil
