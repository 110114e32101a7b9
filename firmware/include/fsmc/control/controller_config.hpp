// The controller's parameters in physical units (plain doubles), with the defaults of the paper's
// scenario and of the project's documented choices (docs/design-choices.md): the one description
// of a controller for the board (compiled in), the host programs (config.json) and the tests.
// make*() turn it into the law's scalar once, at start: every value converted from double, the
// derived constants computed in double first and rounded once, so a Q16 controller built on the
// host and on the board holds the same bits.
#pragma once

#include "fsmc/control/fuzzy_bound.hpp"
#include "fsmc/control/sliding_mode.hpp"
#include "fsmc/math/scalar.hpp"

#include <array>
#include <cstddef>
#include <cstdint>
#include <type_traits>

namespace fsmc::control {

/// Which bound the sliding-mode law uses: the paper's fuzzy bound (15) or its constant-bound
/// comparison SMC.
enum class ControllerKind : std::uint8_t { Fsmc, Smc };

/// The fuzzy mechanism's tuning (15).
struct FuzzyConfig {
    std::array<double, 3> sGain{4.0, 4.0, 4.0};     ///< S scaling into [-8, 8] [1/(rad/s)]
    std::array<double, 3> sdotGain{1.0, 1.0, 1.0};  ///< Sdot scaling into [-8, 8] [1/(rad/s^2)]
    /// Output centres PH, PB, PM, PS, ZE, NS, NM, NB, NH [rad/s^2].
    std::array<double, 9> centres{6.0, 4.0, 2.0, 1.0, 0.0, -1.0, -2.0, -4.0, -6.0};
    Conjunction conjunction = Conjunction::Product;
    friend constexpr bool operator==(const FuzzyConfig&, const FuzzyConfig&) noexcept = default;
};

struct ControllerConfig {
    ControllerKind kind = ControllerKind::Fsmc;
    double dt = 0.001;                                 ///< control period [s] (1 kHz)
    std::array<double, 3> inertia{0.0144, 0.0254, 0.0312};  ///< nominal Jx, Jy, Jz the law cancels [kg m^2]
    std::array<double, 3> lambda{5.0, 5.0, 5.0};            ///< sliding-surface slopes [1/s]
    std::array<double, 3> epsilon{0.5, 0.5, 0.5};           ///< reaching margins [rad/s^2]
    double delta = 0.1;                                ///< tanh boundary layer [rad/s]
    Switching switching = Switching::Tanh;
    std::array<double, 3> etaConst{0.05, 0.05, 0.05};  ///< the comparison SMC's constant bound [rad/s^2]
    FuzzyConfig fuzzy{};
    double sdotFilterTau = 0.02;                       ///< low-pass time constant on Sdot [s]; 0: none
    double pitchLimit = 1.3962634015954636;            ///< |theta| limit inside the law, 80 deg [rad]
    std::array<double, 3> target{0.3, 0.7, 1.2};       ///< target attitude phi0, theta0, psi0 [rad]
    friend constexpr bool operator==(const ControllerConfig&, const ControllerConfig&) noexcept = default;
};

/// (a, b, c) [double] in T.
template <class T>
[[nodiscard]] math::Vec3<T> toVec3(const std::array<double, 3>& a) noexcept {
    return math::Vec3<T>(static_cast<T>(a[0]), static_cast<T>(a[1]), static_cast<T>(a[2]));
}

template <class T>
[[nodiscard]] SmcParams<T> smcParams(const ControllerConfig& c) noexcept {
    SmcParams<T> p{};
    p.inertia = toVec3<T>(c.inertia);
    p.lambda = toVec3<T>(c.lambda);
    p.epsilon = toVec3<T>(c.epsilon);
    p.delta = static_cast<T>(c.delta);
    p.switching = c.switching;
    p.dt = static_cast<T>(c.dt);
    p.sdotFilterTau = static_cast<T>(c.sdotFilterTau);
    p.pitchLimit = static_cast<T>(c.pitchLimit);
    return p;
}

/// The derived constants computed in double and rounded once into T.
template <class T>
[[nodiscard]] SmcDerived<T> smcDerived(const ControllerConfig& c) noexcept {
    const SmcDerived<double> d = deriveConstants(smcParams<double>(c));
    return {static_cast<T>(d.sdotKeep), static_cast<T>(d.sdotGain), static_cast<T>(d.tanhGain)};
}

template <class T>
[[nodiscard]] FuzzyParams<T> fuzzyParams(const ControllerConfig& c) noexcept {
    FuzzyParams<T> f{};
    f.sGain = toVec3<T>(c.fuzzy.sGain);
    f.sdotGain = toVec3<T>(c.fuzzy.sdotGain);
    for (std::size_t i = 0; i < f.centres.size(); ++i) f.centres[i] = static_cast<T>(c.fuzzy.centres[i]);
    f.conjunction = c.fuzzy.conjunction;
    return f;
}

/// The controller `Controller` (FuzzySmc<T> or Smc<T>) of the configuration, its target set. The
/// configuration's kind is not consulted: the type says which bound. The target must pass
/// checkTarget (validated configurations do); otherwise the controller keeps a zero target.
template <class Controller>
[[nodiscard]] Controller makeController(const ControllerConfig& c) noexcept {
    using T = typename Controller::Scalar;
    using Bound = typename Controller::BoundType;
    Bound bound = [&] {
        if constexpr (std::is_same_v<Bound, FuzzyBound<T>>) {
            return FuzzyBound<T>(fuzzyParams<T>(c));
        } else {
            static_assert(std::is_same_v<Bound, ConstantBound<T>>, "a bound this configuration describes");
            return ConstantBound<T>(toVec3<T>(c.etaConst));
        }
    }();
    Controller ctl(smcParams<T>(c), bound, smcDerived<T>(c));
    (void)ctl.setTarget(toVec3<T>(c.target));
    return ctl;
}

/// Gives `ctl` the parameters of `c` between two updates, converted exactly as makeController
/// converts them (so a retuned Q16 controller holds the bits a fresh one would), keeping its state
/// and its target (a target changes through setTarget()).
template <class Controller>
void retuneController(Controller& ctl, const ControllerConfig& c) noexcept {
    const Controller fresh = makeController<Controller>(c);
    ctl.retune(fresh.params(), fresh.bound(), smcDerived<typename Controller::Scalar>(c));
}

/// Calls f(controller) with the controller the configuration's kind names, in scalar T; returns
/// what f returns (both branches must return the same type).
template <class T, class F>
decltype(auto) visitController(const ControllerConfig& c, F&& f) {
    if (c.kind == ControllerKind::Smc) {
        Smc<T> ctl = makeController<Smc<T>>(c);
        return f(ctl);
    }
    FuzzySmc<T> ctl = makeController<FuzzySmc<T>>(c);
    return f(ctl);
}

}  // namespace fsmc::control
