// The controller's parameters on the board: the project's defaults (sim_host defaultConfig(),
// docs/design-choices.md), compiled in. tests/test_board_params.cpp checks that they equal the
// host's defaults, and they are converted exactly as the host converts them (each value from
// double, the derived constants computed in double first), so the Q16 image computes the same
// bits as the host's Q16 loop.
#pragma once

#include "fsmc/control/sliding_mode.hpp"

#include <array>

namespace fsmc::board {

struct BoardParams {
    double dt = 0.001;
    std::array<double, 3> inertia{0.0144, 0.0254, 0.0312};
    std::array<double, 3> lambda{5.0, 5.0, 5.0};
    std::array<double, 3> epsilon{0.5, 0.5, 0.5};
    double delta = 0.1;
    bool signSwitching = false;
    double sdotFilterTau = 0.02;
    double pitchLimit = 1.3962634015954636;
    std::array<double, 3> sGain{4.0, 4.0, 4.0};
    std::array<double, 3> sdotGain{1.0, 1.0, 1.0};
    std::array<double, 9> centres{6.0, 4.0, 2.0, 1.0, 0.0, -1.0, -2.0, -4.0, -6.0};
    std::array<double, 3> target{0.3, 0.7, 1.2};
    double telemetryHz = 100.0;
    double statusHz = 10.0;
    /// Independent-watchdog timeout [ms]: a superloop that stops for this long (a hung tick, a
    /// parser that never returns) resets the board. 50 ms = 50 control periods; the LSI's spread
    /// makes it 34-94 ms in practice (hal/stm32f4/README.md).
    unsigned watchdogMs = 50;
};

inline constexpr BoardParams kBoardParams{};

template <class T>
math::Vec3<T> vec3(const std::array<double, 3>& a) noexcept {
    return math::Vec3<T>(static_cast<T>(a[0]), static_cast<T>(a[1]), static_cast<T>(a[2]));
}

template <class T>
control::SmcParams<T> smcParams(const BoardParams& b) noexcept {
    control::SmcParams<T> p{};
    p.inertia = vec3<T>(b.inertia);
    p.lambda = vec3<T>(b.lambda);
    p.epsilon = vec3<T>(b.epsilon);
    p.delta = static_cast<T>(b.delta);
    p.switching = b.signSwitching ? control::Switching::Sign : control::Switching::Tanh;
    p.dt = static_cast<T>(b.dt);
    p.sdotFilterTau = static_cast<T>(b.sdotFilterTau);
    p.pitchLimit = static_cast<T>(b.pitchLimit);
    return p;
}

template <class T>
control::SmcDerived<T> smcDerived(const BoardParams& b) noexcept {
    const control::SmcDerived<double> d = control::deriveConstants(smcParams<double>(b));
    return {static_cast<T>(d.invDt), static_cast<T>(d.sdotAlpha), static_cast<T>(d.tanhGain)};
}

template <class T>
control::FuzzyParams<T> fuzzyParams(const BoardParams& b) noexcept {
    control::FuzzyParams<T> f{};
    f.sGain = vec3<T>(b.sGain);
    f.sdotGain = vec3<T>(b.sdotGain);
    for (std::size_t i = 0; i < f.centres.size(); ++i) f.centres[i] = static_cast<T>(b.centres[i]);
    f.conjunction = control::Conjunction::Product;
    return f;
}

}  // namespace fsmc::board
