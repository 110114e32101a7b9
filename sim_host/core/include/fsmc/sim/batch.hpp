// Monte Carlo campaigns: the paper's scenario over seeds, noise powers, plant-inertia mismatch and
// a product of inertia, run on all cores; every run is independent and seeded, so the results do
// not depend on the thread count.
#pragma once

#include "fsmc/sim/metrics.hpp"
#include "fsmc/sim/sil_config.hpp"

#include <cstddef>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace fsmc::sim {

struct BatchCase {
    control::ControllerKind controller = control::ControllerKind::Fsmc;
    std::optional<double> noiseDbw;   ///< nullopt: no noise
    double mismatch = 0.0;            ///< plant inertia = nominal * (1 +- mismatch) per axis
    double jxz = 0.0;                 ///< plant product of inertia [kg m^2]
    std::uint64_t seed = 1;
};

struct BatchRun {
    BatchCase c;
    Triple plantInertia{};            ///< what the plant had
    RunMetrics metrics;
    bool success = false;             ///< every Euler angle inside its +-2 % band from successBy to the end
    double worstSettling = 0.0;       ///< max over the Euler axes [s]; +inf when an axis never settled
    /// The frame-free view (metrics.hpp): tilt and yaw inside their bands from successBy to the end.
    bool tiltYawSuccess = false;
    double tiltYawSettling = 0.0;     ///< max of the tilt's and the yaw's settling [s]; +inf: never
    double totalVariation = 0.0;      ///< sum over the axes of sum |du| [N m]
    std::uint64_t saturatedTicks = 0; ///< ticks x axes the loop clamped a moment to its limit
};

/// Fills r's success, worstSettling, tiltYawSuccess, tiltYawSettling and totalVariation from its
/// metrics (what runBatch does after each run; runs.csv keeps the results).
void summarise(BatchRun& r, double successBy);

/// The per-axis signs of the mismatch of a seed: each axis +1 or -1, from splitmix64(seed).
[[nodiscard]] std::array<int, 3> mismatchSigns(std::uint64_t seed) noexcept;

/// Cartesian grid: controllers x noise levels x mismatches x jxz values x seeds [firstSeed, firstSeed + seeds).
[[nodiscard]] std::vector<BatchCase> batchGrid(const std::vector<control::ControllerKind>& controllers,
                                               const std::vector<std::optional<double>>& noise,
                                               const std::vector<double>& mismatches,
                                               const std::vector<double>& jxz, std::uint64_t firstSeed,
                                               std::uint64_t seeds);

/// Slice k of n (1 <= k <= n) of a campaign: the cases whose index i has i mod n = k - 1, in
/// order. Round robin, so every slice gets a share of each grid cell. Throws
/// std::invalid_argument for k outside [1, n].
[[nodiscard]] std::vector<BatchCase> shardOf(const std::vector<BatchCase>& cases, std::size_t k, std::size_t n);

/// Called after each finished run with the number done so far and the total, from the worker
/// threads (one call at a time is not guaranteed: the callee synchronises).
using BatchProgress = std::function<void(std::size_t done, std::size_t total)>;

/// Run every case on `threads` threads (0: all cores); results in the order of `cases`.
[[nodiscard]] std::vector<BatchRun> runBatch(const SilConfig& base, const std::vector<BatchCase>& cases,
                                             unsigned threads, double successBy = 8.0,
                                             const BatchProgress& progress = {});

}  // namespace fsmc::sim
