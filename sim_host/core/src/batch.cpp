#include "fsmc/sim/batch.hpp"

#include "fsmc/sim/sil_runner.hpp"

#include <atomic>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <thread>

namespace fsmc::sim {

std::array<int, 3> mismatchSigns(std::uint64_t seed) noexcept {
    std::uint64_t z = seed + 0x9E3779B97F4A7C15ull;  // splitmix64
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    z ^= z >> 31;
    return {(z & 1u) ? 1 : -1, (z & 2u) ? 1 : -1, (z & 4u) ? 1 : -1};
}

std::vector<BatchCase> batchGrid(const std::vector<control::ControllerKind>& controllers,
                                 const std::vector<std::optional<double>>& noise,
                                 const std::vector<double>& mismatches, const std::vector<double>& jxz,
                                 std::uint64_t firstSeed, std::uint64_t seeds) {
    std::vector<BatchCase> out;
    for (const auto& c : controllers)
        for (const auto& n : noise)
            for (double m : mismatches)
                for (double j : jxz)
                    for (std::uint64_t s = firstSeed; s < firstSeed + seeds; ++s) out.push_back({c, n, m, j, s});
    return out;
}

std::vector<BatchCase> shardOf(const std::vector<BatchCase>& cases, std::size_t k, std::size_t n) {
    if (n == 0 || k == 0 || k > n) {
        throw std::invalid_argument("shard " + std::to_string(k) + "/" + std::to_string(n) + " is not a slice (need 1 <= K <= N)");
    }
    std::vector<BatchCase> out;
    for (std::size_t i = k - 1; i < cases.size(); i += n) out.push_back(cases[i]);
    return out;
}

void summarise(BatchRun& r, double successBy) {
    constexpr double kNever = std::numeric_limits<double>::infinity();
    r.success = true;
    r.worstSettling = 0.0;
    r.totalVariation = 0.0;
    for (const AxisMetrics& a : r.metrics.axes) {
        const double t = a.settlingTime.value_or(kNever);
        r.worstSettling = std::max(r.worstSettling, t);
        r.totalVariation += a.momentTotalVariation;
        r.success = r.success && t <= successBy + 1e-9;
    }
    r.tiltYawSettling = std::max(r.metrics.tilt.settlingTime.value_or(kNever), r.metrics.yaw.settlingTime.value_or(kNever));
    r.tiltYawSuccess = r.tiltYawSettling <= successBy + 1e-9;
}

namespace {

BatchRun runOne(const SilConfig& base, const BatchCase& bc, double successBy) {
    SilConfig cfg = base;
    cfg.controller().kind = bc.controller;
    cfg.noiseDbw = bc.noiseDbw;
    cfg.seed = bc.seed;
    cfg.plant.jxz = bc.jxz;
    const auto signs = mismatchSigns(bc.seed);
    for (std::size_t i = 0; i < 3; ++i) {
        cfg.plant.inertia[i] = base.controller().inertia[i] * (1.0 + signs[i] * bc.mismatch);
    }
    BatchRun r;
    r.c = bc;
    r.plantInertia = cfg.plant.inertia;
    const SilResult run = runSil(cfg);
    r.metrics = computeMetrics(run.rows);
    for (const std::uint64_t n : run.loopStatus.saturatedAxis) r.saturatedTicks += n;
    summarise(r, successBy);
    return r;
}

}  // namespace

std::vector<BatchRun> runBatch(const SilConfig& base, const std::vector<BatchCase>& cases, unsigned threads,
                               double successBy, const BatchProgress& progress) {
    validate(base);
    std::vector<BatchRun> out(cases.size());
    if (threads == 0) threads = std::max(1u, std::thread::hardware_concurrency());
    std::atomic<std::size_t> next{0}, done{0};
    auto work = [&] {
        for (std::size_t i = next++; i < cases.size(); i = next++) {
            out[i] = runOne(base, cases[i], successBy);
            const std::size_t d = ++done;
            if (progress) progress(d, cases.size());
        }
    };
    std::vector<std::thread> pool;
    for (unsigned t = 1; t < threads; ++t) pool.emplace_back(work);
    work();
    for (auto& t : pool) t.join();
    return out;
}

}  // namespace fsmc::sim
