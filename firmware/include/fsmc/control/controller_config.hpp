// The controller's parameters in physical units (plain doubles), with the defaults of the paper's
// scenario and of the project's documented choices (docs/design-choices.md): the one description
// of a controller for the board (compiled in), the host programs (config.json) and the tests.
// make*() turn it into the law's scalar once, at start: every value converted from double, the
// derived constants computed in double first and rounded once, so a Q16 controller built on the
// host and on the board holds the same bits.
#pragma once

#include "fsmc/control/cascaded_pid.hpp"
#include "fsmc/control/fuzzy_bound.hpp"
#include "fsmc/control/mixer.hpp"
#include "fsmc/control/sliding_mode.hpp"
#include "fsmc/math/scalar.hpp"

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <type_traits>

namespace fsmc::control {

/// Which law flies: the sliding-mode law with the paper's fuzzy bound (15), with its constant-bound
/// comparison (SMC), or the cascaded PX4-style attitude/rate controller (cascaded_pid.hpp).
enum class ControllerKind : std::uint8_t { Fsmc, Smc, Pid };

/// The fuzzy mechanism's tuning (15).
struct FuzzyConfig {
    std::array<double, 3> sGain{4.0, 4.0, 4.0};     ///< S scaling into [-8, 8] [1/(rad/s)]
    std::array<double, 3> sdotGain{1.0, 1.0, 1.0};  ///< Sdot scaling into [-8, 8] [1/(rad/s^2)]
    /// Output centres PH, PB, PM, PS, ZE, NS, NM, NB, NH [rad/s^2].
    std::array<double, 9> centres{6.0, 4.0, 2.0, 1.0, 0.0, -1.0, -2.0, -4.0, -6.0};
    Conjunction conjunction = Conjunction::Product;
    friend constexpr bool operator==(const FuzzyConfig&, const FuzzyConfig&) noexcept = default;
};

/// PX4's defaults (docs/design-choices.md gives the files and releases) and the carry-over of its
/// normalised rate-loop gains into physical ones on PX4's own scale. PX4's rate loop outputs a
/// torque setpoint normalised by its control allocator (ControlAllocationPseudoInverse,
/// updateControlAllocationMatrixScale and normalizeControlAllocationMatrix): the allocator's mix is
/// the pseudo-inverse of the effectiveness E = B f_max (an actuator u in [0, 1] gives the thrust
/// f_max u, PX4's CA_ROTORn_CT), its roll and pitch columns divided by
/// s_rp = sqrt(max(|col_roll|^2, |col_pitch|^2) / (n / 2)) and its yaw column by its largest entry
/// s_y. Torque setpoint 1 on axis j then makes E mix_j / s_j = e_j / s_j: PX4's unit of torque
/// about axis j is tau_j = 1 / s_j [N m], and a PX4 gain k becomes k tau_j / J_j here (an angular
/// acceleration per rate error; the law multiplies by J again). The default airframe (MixerConfig{}:
/// quad X, 0.25 m arms, f_max 5.5 N, k_yaw = 0.016 m): roll and pitch tau = 2 * 0.25 m * 5.5 N =
/// 2.75 N m, yaw 4 * 0.016 m * 5.5 N = 0.352 N m (tests/test_cascaded_pid.cpp recomputes both with
/// Eigen's inverse).
namespace px4 {
inline constexpr std::array<double, 3> kAttitudeP{6.5, 6.5, 2.8};  ///< MC_ROLL_P, MC_PITCH_P, MC_YAW_P [1/s]
inline constexpr double kYawWeight = 0.4;                         ///< MC_YAW_WEIGHT
inline constexpr double kDegToRad = 0.017453292519943295;
/// MC_ROLLRATE_MAX, MC_PITCHRATE_MAX, MC_YAWRATE_MAX: 220, 220, 200 deg/s [rad/s].
inline constexpr std::array<double, 3> kRateMax{220.0 * kDegToRad, 220.0 * kDegToRad, 200.0 * kDegToRad};
inline constexpr std::array<double, 3> kRateP{0.15, 0.15, 0.2};     ///< MC_*RATE_P [torque/(rad/s)]
inline constexpr std::array<double, 3> kRateI{0.2, 0.2, 0.1};       ///< MC_*RATE_I
inline constexpr std::array<double, 3> kRateD{0.003, 0.003, 0.0};   ///< MC_*RATE_D
inline constexpr std::array<double, 3> kIntLimit{0.3, 0.3, 0.3};    ///< MC_RR/PR/YR_INT_LIM
inline constexpr double kDtermCutoffHz = 30.0;                      ///< IMU_DGYRO_CUTOFF [Hz]
/// The paper's nominal inertia [kg m^2] (ControllerConfig::inertia's default).
inline constexpr std::array<double, 3> kInertia{0.0144, 0.0254, 0.0312};

/// sqrt(x) for x >= 0 in a constant expression (Newton's iteration to the last bit).
[[nodiscard]] constexpr double sqrtConst(double x) noexcept {
    if (!(x > 0.0)) return 0.0;
    double r = x > 1.0 ? x : 1.0;
    for (int i = 0; i < 200; ++i) {
        const double next = 0.5 * (r + x / r);
        if (next >= r) break;  // monotone from above: stops where it no longer decreases
        r = next;
    }
    return r;
}

/// PX4's unit of normalised torque about roll, pitch, yaw for the airframe `m` [N m] (above).
[[nodiscard]] constexpr std::array<double, 3> torqueUnit(const MixerConfig& m) noexcept {
    const Matrix4 inv = allocationInverseRows(m);  // B^-1: motor thrust [N] per (Mx, My, Mz, F)
    double roll = 0.0, pitch = 0.0, yawMax = 0.0;
    for (std::size_t i = 0; i < kMotorCount; ++i) {
        const double r = inv[i][0] / m.maxThrust, p = inv[i][1] / m.maxThrust, y = inv[i][2] / m.maxThrust;
        roll += r * r;  // the mix E^-1 = B^-1 / f_max, column by column
        pitch += p * p;
        yawMax = std::max(yawMax, y);
    }
    const double sRp = sqrtConst(std::max(roll, pitch) / (static_cast<double>(kMotorCount) / 2.0));
    return {sRp > 0.0 ? 1.0 / sRp : 0.0, sRp > 0.0 ? 1.0 / sRp : 0.0, yawMax > 0.0 ? 1.0 / yawMax : 0.0};
}

/// The default airframe's units (MixerConfig{}): 2.75, 2.75, 0.352 N m.
inline constexpr std::array<double, 3> kTorqueUnit = torqueUnit(MixerConfig{});

/// PX4 gain k of axis i carried over for the airframe of `unit` and the inertia J: k tau_i / J_i.
[[nodiscard]] constexpr std::array<double, 3> carryOver(const std::array<double, 3>& k,
                                                        const std::array<double, 3>& unit = kTorqueUnit,
                                                        const std::array<double, 3>& inertia = kInertia) noexcept {
    return {k[0] * unit[0] / inertia[0], k[1] * unit[1] / inertia[1], k[2] * unit[2] / inertia[2]};
}
}  // namespace px4

/// The cascaded controller's tuning in physical units, PX4's defaults carried over.
struct PidConfig {
    std::array<double, 3> attitudeP = px4::kAttitudeP;  ///< rate setpoint per attitude error [1/s]
    double yawWeight = px4::kYawWeight;                 ///< yaw's share of the reduced attitude, [0, 1]
    std::array<double, 3> rateLimit = px4::kRateMax;    ///< rate setpoint limits [rad/s]
    std::array<double, 3> rateP = px4::carryOver(px4::kRateP);  ///< [1/s]: 28.65, 16.24, 2.256
    std::array<double, 3> rateI = px4::carryOver(px4::kRateI);  ///< [1/s^2]: 38.19, 21.65, 1.128
    std::array<double, 3> rateD = px4::carryOver(px4::kRateD);  ///< [-]: 0.573, 0.325, 0
    std::array<double, 3> rateFf{0.0, 0.0, 0.0};                ///< feed-forward of the setpoint [1/s]; off
    std::array<double, 3> integratorLimit = px4::carryOver(px4::kIntLimit);  ///< [rad/s^2]: 57.29, 32.48, 3.385
    double dtermCutoff = px4::kDtermCutoffHz;                   ///< derivative low-pass [Hz]; 0: none
    friend constexpr bool operator==(const PidConfig&, const PidConfig&) noexcept = default;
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
    PidConfig pid{};                                   ///< the cascaded controller (kind Pid)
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

/// The cascaded controller's constants: every derived value computed in double, rounded once.
template <class T>
[[nodiscard]] PidParams<T> pidParams(const ControllerConfig& c) noexcept {
    const PidConfig& g = c.pid;
    PidParams<T> p{};
    std::array<double, 3> att = g.attitudeP;
    if (g.yawWeight > 1e-4) att[2] /= g.yawWeight;  // PX4: a small yaw error still sees MC_YAW_P
    p.attitudeGain = toVec3<T>(att);
    p.yawWeight = static_cast<T>(g.yawWeight);
    p.rateLimit = toVec3<T>(g.rateLimit);
    p.rateP = toVec3<T>(g.rateP);
    p.rateIDt = toVec3<T>({g.rateI[0] * c.dt, g.rateI[1] * c.dt, g.rateI[2] * c.dt});
    p.rateD = toVec3<T>(g.rateD);
    p.rateFf = toVec3<T>(g.rateFf);
    p.integratorLimit = toVec3<T>(g.integratorLimit);
    p.inertia = toVec3<T>(c.inertia);
    p.invDt = static_cast<T>(1.0 / c.dt);
    const double tau = g.dtermCutoff > 0.0 ? 1.0 / (2.0 * 3.141592653589793 * g.dtermCutoff) : 0.0;
    p.accelAlpha = static_cast<T>(c.dt / (tau + c.dt));
    p.iFactorScale = static_cast<T>(1.0 / (400.0 * px4::kDegToRad));
    p.antiparallel = static_cast<T>(1.0 / 1024.0);  // sin of 0.056 deg; exact in Q16
    p.half = static_cast<T>(0.5);
    p.pitchLimit = static_cast<T>(c.pitchLimit);
    return p;
}

template <class C>
inline constexpr bool isCascadedPid = false;
template <class T>
inline constexpr bool isCascadedPid<CascadedPid<T>> = true;

/// The sliding-mode controller (FuzzySmc<T> or Smc<T>) of the configuration, its target set.
template <class Controller>
[[nodiscard]] Controller makeSlidingMode(const ControllerConfig& c) noexcept {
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

/// The controller `Controller` (FuzzySmc<T>, Smc<T> or CascadedPid<T>) of the configuration, its
/// target set. The configuration's kind is not consulted: the type says which law. The target must
/// pass checkTarget (validated configurations do); otherwise the controller keeps a zero target.
template <class Controller>
[[nodiscard]] Controller makeController(const ControllerConfig& c) noexcept {
    using T = typename Controller::Scalar;
    if constexpr (isCascadedPid<Controller>) {
        Controller ctl(pidParams<T>(c));
        (void)ctl.setTarget(toVec3<T>(c.target));
        return ctl;
    } else {
        return makeSlidingMode<Controller>(c);
    }
}

/// Gives `ctl` the parameters of `c` between two updates, converted exactly as makeController
/// converts them (so a retuned Q16 controller holds the bits a fresh one would), keeping its state
/// and its target (a target changes through setTarget()).
template <class Controller>
void retuneController(Controller& ctl, const ControllerConfig& c) noexcept {
    if constexpr (isCascadedPid<Controller>) {
        ctl.retune(pidParams<typename Controller::Scalar>(c));
    } else {
        const Controller fresh = makeController<Controller>(c);
        ctl.retune(fresh.params(), fresh.bound(), smcDerived<typename Controller::Scalar>(c));
    }
}

/// The controller type of a kind, for a program that fixes the kind at compile time (the board).
template <class T, ControllerKind K>
using ControllerOf = std::conditional_t<K == ControllerKind::Pid, CascadedPid<T>,
                                        std::conditional_t<K == ControllerKind::Smc, Smc<T>, FuzzySmc<T>>>;

/// The kind of a controller type (ControllerOf's inverse).
template <class C>
inline constexpr ControllerKind kKindOf =
    std::is_same_v<C, CascadedPid<typename C::Scalar>> ? ControllerKind::Pid
    : std::is_same_v<C, Smc<typename C::Scalar>>       ? ControllerKind::Smc
                                                        : ControllerKind::Fsmc;

/// Calls f(controller) with the controller the configuration's kind names, in scalar T; returns
/// what f returns (both branches must return the same type).
template <class T, class F>
decltype(auto) visitController(const ControllerConfig& c, F&& f) {
    if (c.kind == ControllerKind::Smc) {
        Smc<T> ctl = makeController<Smc<T>>(c);
        return f(ctl);
    }
    if (c.kind == ControllerKind::Pid) {
        CascadedPid<T> ctl = makeController<CascadedPid<T>>(c);
        return f(ctl);
    }
    FuzzySmc<T> ctl = makeController<FuzzySmc<T>>(c);
    return f(ctl);
}

}  // namespace fsmc::control
