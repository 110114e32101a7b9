#include "fsmc/sim/batch_outputs.hpp"

#include "fsmc/sim/config_fields.hpp"
#include "fsmc/sim/config_json.hpp"
#include "fsmc/sim/number_parse.hpp"
#include "fsmc/sim/run_outputs.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string_view>
#include <tuple>

namespace fsmc::sim {
namespace {

/// The shortest text that reads back to the same double ("0.3", "1e-05", "2.4220000000000002").
std::string exact(double v) {
    char b[32];
    const auto r = std::to_chars(b, b + sizeof b, v);
    return std::string(b, r.ptr);
}

/// Summary numbers: 4 significant digits, "never" for +inf.
std::string num(double v) {
    if (std::isinf(v)) return "never";
    char b[32];
    std::snprintf(b, sizeof b, "%.4g", v);
    return b;
}

/// A share as a percentage: "5.332 %", "never" for +inf.
std::string pct(double v) { return std::isinf(v) ? "never" : num(100 * v) + " %"; }

std::string noiseText(const std::optional<double>& n) { return n ? exact(*n) : "off"; }

double percentile(std::vector<double> v, double p) {
    if (v.empty()) return NAN;
    std::sort(v.begin(), v.end());
    const auto i = static_cast<std::size_t>(std::ceil(p * static_cast<double>(v.size()))) - 1;
    return v[std::min(i, v.size() - 1)];
}

constexpr std::size_t kColumns = 35;

bool sameCase(const BatchCase& a, const BatchCase& b) {
    return a.controller == b.controller && a.noiseDbw == b.noiseDbw && a.mismatch == b.mismatch && a.jxz == b.jxz &&
           a.seed == b.seed;
}


struct Cell {
    std::string_view controller;
    std::string noise;
    double mismatch;
    double jxz;
    std::vector<const BatchRun*> runs;
};

/// The grid cells in summary order (controller name, noise text, mismatch, Jxz).
std::vector<Cell> cellsOf(const std::vector<BatchRun>& runs) {
    using Key = std::tuple<std::string_view, std::string, double, double>;
    std::map<Key, std::vector<const BatchRun*>> cells;
    for (const auto& r : runs) {
        cells[{nameOf(r.c.controller), r.c.noiseDbw ? num(*r.c.noiseDbw) : "off", r.c.mismatch, r.c.jxz}].push_back(&r);
    }
    std::vector<Cell> out;
    out.reserve(cells.size());
    for (auto& [k, v] : cells) out.push_back({std::get<0>(k), std::get<1>(k), std::get<2>(k), std::get<3>(k), std::move(v)});
    return out;
}

struct CellStats {
    double rate, s50, s90, smax, tv50, tv90, rms50, rms90, peak50, hf50, hf90;
    double tyRate, ty50, ty90, tyMax, tyRms50, sat50;  ///< the tilt/yaw view; saturated ticks
};

/// The worst axis of an optional per-axis figure: +inf when an axis has none (never settled).
template <class F>
double worstAxis(const BatchRun& r, F get) {
    double w = 0.0;
    for (const auto& a : r.metrics.axes) {
        const std::optional<double> v = get(a);
        w = std::max(w, v.value_or(std::numeric_limits<double>::infinity()));
    }
    return w;
}

CellStats statsOf(const Cell& c) {
    std::vector<double> settle, tv, rms, peak, hf, ty, tyRms, sat;
    std::size_t ok = 0, tyOk = 0;
    for (const auto* r : c.runs) {
        ty.push_back(r->tiltYawSettling);
        tyRms.push_back(std::max(r->metrics.tilt.rmsAfterSettling.value_or(std::numeric_limits<double>::infinity()),
                                 r->metrics.yaw.rmsAfterSettling.value_or(std::numeric_limits<double>::infinity())));
        sat.push_back(static_cast<double>(r->saturatedTicks));
        tyOk += r->tiltYawSuccess ? 1 : 0;
        settle.push_back(r->worstSettling);
        tv.push_back(r->totalVariation);
        rms.push_back(worstAxis(*r, [](const AxisMetrics& a) { return a.rmsErrorAfterSettling; }));
        peak.push_back(worstAxis(*r, [](const AxisMetrics& a) { return std::optional<double>(a.peakMoment); }));
        hf.push_back(worstAxis(*r, [](const AxisMetrics& a) { return a.momentHfShare; }));
        ok += r->success ? 1 : 0;
    }
    return {static_cast<double>(ok) / static_cast<double>(c.runs.size()),
            percentile(settle, 0.5), percentile(settle, 0.9), percentile(settle, 1.0),
            percentile(tv, 0.5), percentile(tv, 0.9),
            percentile(rms, 0.5), percentile(rms, 0.9),
            percentile(peak, 0.5),
            percentile(hf, 0.5), percentile(hf, 0.9),
            static_cast<double>(tyOk) / static_cast<double>(c.runs.size()),
            percentile(ty, 0.5), percentile(ty, 0.9), percentile(ty, 1.0), percentile(tyRms, 0.5),
            percentile(sat, 0.5)};
}

std::vector<std::string_view> split(std::string_view line) {
    std::vector<std::string_view> out;
    std::size_t start = 0;
    for (;;) {
        const std::size_t comma = line.find(',', start);
        out.push_back(line.substr(start, comma == std::string_view::npos ? std::string_view::npos : comma - start));
        if (comma == std::string_view::npos) return out;
        start = comma + 1;
    }
}

}  // namespace

const std::string& runsCsvHeader() {
    static const std::string h =
        "controller,noise_dbw,mismatch,jxz,seed,jx,jy,jz,settle_phi,settle_theta,settle_psi,worst_settle,"
        "success,final_err_phi,final_err_theta,final_err_psi,tv_l,tv_m,tv_n,peak_l,peak_m,peak_n,"
        "rms_settled_phi,rms_settled_theta,rms_settled_psi,hf_share_l,hf_share_m,hf_share_n,"
        "settle_tilt,settle_yaw,success_tilt_yaw,rms_settled_tilt,rms_settled_yaw,final_err_yaw,saturated_ticks";
    return h;
}

void writeRunsCsv(std::ostream& os, const std::vector<BatchRun>& runs) {
    os << runsCsvHeader() << '\n';
    for (const auto& r : runs) {
        os << nameOf(r.c.controller) << ',' << noiseText(r.c.noiseDbw) << ',' << exact(r.c.mismatch) << ','
           << exact(r.c.jxz) << ',' << r.c.seed;
        for (double j : r.plantInertia) os << ',' << exact(j);
        for (const auto& a : r.metrics.axes) os << ',' << (a.settlingTime ? exact(*a.settlingTime) : "never");
        os << ',' << (std::isinf(r.worstSettling) ? "never" : exact(r.worstSettling)) << ',' << (r.success ? 1 : 0);
        for (const auto& a : r.metrics.axes) os << ',' << exact(a.finalError);
        for (const auto& a : r.metrics.axes) os << ',' << exact(a.momentTotalVariation);
        for (const auto& a : r.metrics.axes) os << ',' << exact(a.peakMoment);
        for (const auto& a : r.metrics.axes) os << ',' << (a.rmsErrorAfterSettling ? exact(*a.rmsErrorAfterSettling) : "never");
        for (const auto& a : r.metrics.axes) os << ',' << (a.momentHfShare ? exact(*a.momentHfShare) : "never");
        const auto opt = [](const std::optional<double>& v) { return v ? exact(*v) : std::string("never"); };
        os << ',' << opt(r.metrics.tilt.settlingTime) << ',' << opt(r.metrics.yaw.settlingTime) << ','
           << (r.tiltYawSuccess ? 1 : 0) << ',' << opt(r.metrics.tilt.rmsAfterSettling) << ','
           << opt(r.metrics.yaw.rmsAfterSettling) << ',' << exact(r.metrics.yaw.finalError) << ',' << r.saturatedTicks;
        os << '\n';
    }
}

std::vector<BatchRun> readRunsCsv(std::istream& is, const std::string& name) {
    std::string line;
    std::size_t lineNo = 1;
    auto bad = [&](const std::string& what) {
        return std::invalid_argument(name + " line " + std::to_string(lineNo) + ": " + what);
    };
    if (!std::getline(is, line)) throw bad("empty file (expected the runs.csv header)");
    if (line != runsCsvHeader()) throw bad("not fsmc-batch's runs.csv header");
    std::vector<BatchRun> runs;
    while (std::getline(is, line)) {
        ++lineNo;
        const auto f = split(line);
        if (f.size() != kColumns) {
            throw bad(std::to_string(f.size()) + " columns, expected " + std::to_string(kColumns));
        }
        std::size_t col = 0;  // the next field
        auto number = [&]() {
            const std::string_view text = f[col++];
            const auto v = parseFiniteNumber(text);
            if (!v) throw bad("column " + std::to_string(col) + " '" + std::string(text) + "' is not a number");
            return *v;
        };
        auto settle = [&]() {
            if (f[col] != "never") return number();
            ++col;
            return std::numeric_limits<double>::infinity();
        };
        BatchRun r;
        try {
            r.c.controller = parseControllerKind(f[col]);
        } catch (const std::exception&) {
            throw bad("unknown controller '" + std::string(f[col]) + "'");
        }
        ++col;
        if (f[col] == "off") {
            ++col;
        } else {
            r.c.noiseDbw = number();
        }
        r.c.mismatch = number();
        r.c.jxz = number();
        const auto seed = parseInteger(f[col]);
        if (!seed || *seed < 0) throw bad("seed '" + std::string(f[col]) + "' is not a whole number");
        r.c.seed = static_cast<std::uint64_t>(*seed);
        ++col;
        for (double& j : r.plantInertia) j = number();
        for (auto& a : r.metrics.axes) {
            const double t = settle();
            if (!std::isinf(t)) a.settlingTime = t;
        }
        r.worstSettling = settle();
        if (f[col] != "0" && f[col] != "1") throw bad("success '" + std::string(f[col]) + "' is not 0 or 1");
        r.success = f[col++] == "1";
        for (auto& a : r.metrics.axes) a.finalError = number();
        for (auto& a : r.metrics.axes) a.momentTotalVariation = number();
        for (auto& a : r.metrics.axes) a.peakMoment = number();
        for (auto& a : r.metrics.axes) {
            if (const double v = settle(); !std::isinf(v)) a.rmsErrorAfterSettling = v;
        }
        for (auto& a : r.metrics.axes) {
            if (const double v = settle(); !std::isinf(v)) a.momentHfShare = v;
        }
        if (const double v = settle(); !std::isinf(v)) r.metrics.tilt.settlingTime = v;
        if (const double v = settle(); !std::isinf(v)) r.metrics.yaw.settlingTime = v;
        r.tiltYawSettling = std::max(r.metrics.tilt.settlingTime.value_or(std::numeric_limits<double>::infinity()),
                                     r.metrics.yaw.settlingTime.value_or(std::numeric_limits<double>::infinity()));
        if (f[col] != "0" && f[col] != "1") throw bad("success_tilt_yaw '" + std::string(f[col]) + "' is not 0 or 1");
        r.tiltYawSuccess = f[col++] == "1";
        if (const double v = settle(); !std::isinf(v)) r.metrics.tilt.rmsAfterSettling = v;
        if (const double v = settle(); !std::isinf(v)) r.metrics.yaw.rmsAfterSettling = v;
        r.metrics.yaw.finalError = number();
        const auto sat = parseInteger(f[col]);
        if (!sat || *sat < 0) throw bad("saturated_ticks '" + std::string(f[col]) + "' is not a whole number");
        r.saturatedTicks = static_cast<std::uint64_t>(*sat);
        ++col;
        for (const auto& a : r.metrics.axes) r.totalVariation += a.momentTotalVariation;  // as runBatch sums
        runs.push_back(r);
    }
    return runs;
}

std::string summaryMarkdown(const std::vector<BatchRun>& runs, double successBy) {
    std::ostringstream md;
    md << "| controller | noise [dBW] | inertia mismatch | Jxz [kg m²] | runs | success (±2 % by " << num(successBy)
       << " s) | worst-axis settling p50 / p90 / max [s] | moment TV p50 / p90 [N m] | worst-axis RMS after "
          "settling p50 / p90 [rad] | peak moment p50 [N m] | moment power above 50 Hz p50 / p90 | success, tilt and "
          "yaw | tilt/yaw settling p50 / p90 / max [s] | tilt/yaw RMS after settling p50 [rad] | saturated ticks p50 |\n"
          "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    for (const Cell& c : cellsOf(runs)) {
        const CellStats s = statsOf(c);
        md << "| " << c.controller << " | " << c.noise << " | ±" << num(100 * c.mismatch) << " % | " << num(c.jxz)
           << " | " << c.runs.size() << " | " << num(100 * s.rate) << " % | " << num(s.s50) << " / " << num(s.s90)
           << " / " << num(s.smax) << " | " << num(s.tv50) << " / " << num(s.tv90) << " | " << num(s.rms50) << " / "
           << num(s.rms90) << " | " << num(s.peak50) << " | " << pct(s.hf50) << " / " << pct(s.hf90) << " | "
           << num(100 * s.tyRate) << " % | " << num(s.ty50) << " / " << num(s.ty90) << " / " << num(s.tyMax) << " | "
           << num(s.tyRms50) << " | " << num(s.sat50) << " |\n";
    }
    return md.str();
}

void writeBatchOutputs(const std::string& dir, const std::vector<BatchRun>& runs, double successBy) {
    const std::filesystem::path d(dir);
    std::ostringstream rc;
    writeRunsCsv(rc, runs);
    writeTextFile(d / "runs.csv", rc.str());

    std::ostringstream sc;
    sc << "controller,noise_dbw,mismatch,jxz,runs,success_rate,settle_p50,settle_p90,settle_max,tv_p50,tv_p90,"
          "rms_settled_p50,rms_settled_p90,peak_p50,hf_share_p50,hf_share_p90,success_rate_tilt_yaw,"
          "tilt_yaw_settle_p50,tilt_yaw_settle_p90,tilt_yaw_settle_max,tilt_yaw_rms_settled_p50,saturated_ticks_p50\n";
    for (const Cell& c : cellsOf(runs)) {
        const CellStats s = statsOf(c);
        sc << c.controller << ',' << c.noise << ',' << c.mismatch << ',' << c.jxz << ',' << c.runs.size() << ','
           << s.rate << ',' << num(s.s50) << ',' << num(s.s90) << ',' << num(s.smax) << ',' << s.tv50 << ',' << s.tv90
           << ',' << num(s.rms50) << ',' << num(s.rms90) << ',' << s.peak50 << ',' << num(s.hf50) << ',' << num(s.hf90)
           << ',' << s.tyRate << ',' << num(s.ty50) << ',' << num(s.ty90) << ',' << num(s.tyMax) << ',' << num(s.tyRms50)
           << ',' << s.sat50 << '\n';
    }
    writeTextFile(d / "summary.csv", sc.str());
    writeTextFile(d / "summary.md", summaryMarkdown(runs, successBy));
}

void writeShardManifest(const std::string& path, const ShardManifest& m) {
    const nlohmann::json j{{"format", "fsmc-batch shard 1"}, {"shard", m.shard}, {"of", m.of},
                           {"cases", m.cases}, {"campaign", m.campaign}};
    writeTextFile(path, j.dump(2) + "\n");
}

ShardManifest readShardManifest(const std::string& path) {
    std::ifstream f(path);
    if (!f) throw std::invalid_argument("cannot read " + path + " (is it a folder written by fsmc-batch --shard?)");
    nlohmann::json j;
    try {
        j = nlohmann::json::parse(f);
    } catch (const nlohmann::json::exception&) {
        throw std::invalid_argument(path + " is not valid JSON");
    }
    auto field = [&](const char* key) -> const nlohmann::json& {
        if (!j.is_object() || !j.contains(key)) throw std::invalid_argument(path + " has no \"" + key + "\"");
        return j.at(key);
    };
    if (field("format") != "fsmc-batch shard 1") throw std::invalid_argument(path + " is not an fsmc-batch shard manifest");
    ShardManifest m;
    auto count = [&](const char* key) {
        const auto& v = field(key);
        if (!v.is_number_unsigned()) throw std::invalid_argument(path + ": \"" + key + "\" is not a whole number");
        return v.get<std::size_t>();
    };
    m.shard = count("shard");
    m.of = count("of");
    m.cases = count("cases");
    m.campaign = field("campaign");
    if (m.of == 0 || m.shard == 0 || m.shard > m.of) {
        throw std::invalid_argument(path + ": shard " + std::to_string(m.shard) + " of " + std::to_string(m.of) +
                                    " is not a slice");
    }
    return m;
}

/// The campaign as JSON: what shard.nlohmann::json records and the merge rebuilds the cases from.
nlohmann::json campaignJson(const SilConfig& base, const std::vector<std::string>& controllers,
                  const std::vector<std::optional<double>>& noise, const std::vector<double>& mismatch,
                  const std::vector<double>& jxz, std::uint64_t firstSeed, std::uint64_t seeds, double successBy) {
    nlohmann::json n = nlohmann::json::array();
    for (const auto& v : noise) n.push_back(v ? nlohmann::json(*v) : nlohmann::json(nullptr));
    return nlohmann::json{{"config", toJson(base)}, {"controllers", controllers}, {"noise_dbw", n},
                {"mismatch", mismatch}, {"jxz", jxz}, {"first_seed", firstSeed}, {"seeds", seeds},
                {"success_by", successBy}};
}

/// Every case of the campaign, in the order of an unsharded run.
std::vector<BatchCase> campaignCases(const nlohmann::json& c) {
    std::vector<fsmc::control::ControllerKind> kinds;
    for (const auto& k : c.at("controllers")) kinds.push_back(parseControllerKind(k.get<std::string>()));
    std::vector<std::optional<double>> noise;
    for (const auto& v : c.at("noise_dbw")) noise.push_back(v.is_null() ? std::nullopt : std::optional<double>(v.get<double>()));
    return batchGrid(kinds, noise, c.at("mismatch").get<std::vector<double>>(),
                                c.at("jxz").get<std::vector<double>>(), c.at("first_seed").get<std::uint64_t>(),
                                c.at("seeds").get<std::uint64_t>());
}


/// Joins the slices in `dirs` into the runs of the whole campaign, checking that they are one
/// campaign's slices 1..N, each once and complete.
std::vector<BatchRun> mergeShards(const std::vector<std::string>& dirs, double& successBy) {
    std::vector<ShardManifest> manifests;
    manifests.reserve(dirs.size());
    for (const auto& d : dirs) manifests.push_back(readShardManifest((std::filesystem::path(d) / "shard.json").string()));
    const auto& first = manifests.front();
    if (manifests.size() != first.of) {
        throw std::invalid_argument("the campaign has " + std::to_string(first.of) + " shards; " +
                                    std::to_string(manifests.size()) + " folders given");
    }
    std::vector<int> seen(first.of, -1);
    for (std::size_t i = 0; i < manifests.size(); ++i) {
        const auto& m = manifests[i];
        if (m.of != first.of || m.cases != first.cases || m.campaign != first.campaign) {
            throw std::invalid_argument(dirs[i] + " is a slice of another campaign than " + dirs[0]);
        }
        if (seen[m.shard - 1] >= 0) {
            throw std::invalid_argument(dirs[i] + " and " + dirs[static_cast<std::size_t>(seen[m.shard - 1])] +
                                        " are both shard " + std::to_string(m.shard) + "/" + std::to_string(m.of));
        }
        seen[m.shard - 1] = static_cast<int>(i);
    }
    const auto cases = campaignCases(first.campaign);
    if (cases.size() != first.cases) throw std::invalid_argument(dirs[0] + "/shard.json: its grid does not have its case count");
    successBy = first.campaign.at("success_by").get<double>();
    std::vector<BatchRun> runs(cases.size());
    for (std::size_t k = 1; k <= first.of; ++k) {
        const std::string& dir = dirs[static_cast<std::size_t>(seen[k - 1])];
        const std::string file = (std::filesystem::path(dir) / "runs.csv").string();
        std::ifstream in(file);
        if (!in) throw std::invalid_argument("cannot read " + file);
        const auto part = readRunsCsv(in, file);
        const auto want = shardOf(cases, k, first.of);
        if (part.size() != want.size()) {
            throw std::invalid_argument(file + " has " + std::to_string(part.size()) + " runs; shard " + std::to_string(k) +
                                        "/" + std::to_string(first.of) + " has " + std::to_string(want.size()));
        }
        for (std::size_t j = 0; j < part.size(); ++j) {
            if (!sameCase(part[j].c, want[j])) {
                throw std::invalid_argument(file + " line " + std::to_string(j + 2) + " is not the case shard " +
                                            std::to_string(k) + "/" + std::to_string(first.of) + " runs there");
            }
            runs[(k - 1) + j * first.of] = part[j];
        }
    }
    return runs;
}


}  // namespace fsmc::sim
