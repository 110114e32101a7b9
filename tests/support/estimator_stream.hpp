// The attitude estimator's recorded Q16 stream (tests/golden/estimator_q16_5000.fnv1a): exact float
// inputs (small integers times powers of two, the same on every processor), FNV-1a 64 over every
// output's raw bits, 5,000 samples of the default configuration. test_estimator checks the host
// against the record; the same function, built for the boards, must give it too.
#pragma once
#include "fsmc/estimation/attitude_estimator.hpp"
#include <array>
#include <cstdint>
namespace fsmc::estimation::golden {
inline std::uint64_t q16StreamHash(AttitudeEstimator<fixed::Q16>& e, int samples) noexcept {
    std::uint64_t h = 1469598103934665603ull;
    const auto mix = [&h](std::uint32_t v) noexcept {
        for (int b = 0; b < 4; ++b) {
            h ^= (v >> (8 * b)) & 0xFFu;
            h *= 1099511628211ull;
        }
    };
    const auto f = [](int k, int shift) noexcept { return static_cast<float>(k) / static_cast<float>(1 << shift); };
    for (int n = 0; n < samples; ++n) {
        if (n % 10 == 0) {
            e.updateMag(std::array<float, 3>{0.25f + f(n % 16, 12), f((n * 3) % 16 - 8, 12), 0.4375f});
        }
        const std::array<float, 3> g{f(n % 200 - 100, 10), f((n * 7) % 300 - 150, 11), f((n * 3) % 100 - 50, 9)};
        const std::array<float, 3> a{f((n * 5) % 64 - 32, 8), f((n * 11) % 64 - 32, 8), -9.8125f + f((n * 13) % 32 - 16, 9)};
        e.updateImu(g, a);
        const auto& o = e.output();
        for (int i = 0; i < 3; ++i) {
            mix(static_cast<std::uint32_t>(o.euler(i).raw()));
            mix(static_cast<std::uint32_t>(o.rates(i).raw()));
            mix(static_cast<std::uint32_t>(o.bias(i).raw()));
        }
        mix(static_cast<std::uint32_t>(o.q.w.raw()));
        mix(o.faults);
    }
    return h;
}
}  // namespace fsmc::estimation::golden
