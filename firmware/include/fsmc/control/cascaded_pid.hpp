// A cascaded attitude controller after PX4's multicopter attitude and rate controllers
// (mc_att_control's AttitudeControl, mc_rate_control's RateControl; sources and releases in
// docs/design-choices.md), written from their published behaviour for this project's interface:
//
//   attitude loop  q, qd from the Euler angles (Z-Y-X); the reduced attitude qd_red turns the body
//                  z axis onto the desired one by the shortest rotation (tilt first); the remaining
//                  yaw rotation qd_red^-1 qd = (cos h, 0, 0, sin h) is weighted by yaw_weight;
//                  qe = q^-1 (qd_red (cos(w h), 0, 0, sin(w h))), eq = 2 sign(qe.w) imag(qe),
//                  rate setpoint = eq o K_att (K_att,z divided by yaw_weight, so that a small yaw
//                  error sees MC_YAW_P), limited to +-rate_limit.
//   rate loop      alpha = Kp o (w_sp - w) + I - Kd o w_dot_f + Kff o w_sp, with w_dot_f the
//                  backward difference of the MEASURED rate through a first-order low-pass (a
//                  setpoint step gives no derivative kick); moment = J o alpha. The loop limits it
//                  as it limits every law; the PID knows those limits (setMomentLimit) only for
//                  its anti-windup, as PX4's allocator reports its saturation to the rate loop:
//                  saturated = |moment| beyond the limit. The integrator is
//                  advanced after the output (as PX4): attenuated by
//                  i_factor = max(0, 1 - (e / 400 deg/s)^2), frozen in the direction of a
//                  saturated output (anti-windup), limited to +-integrator_limit.
//
// PX4's rate loop outputs a normalised torque; this one an angular acceleration [rad/s^2] times
// the nominal inertia, i.e. moments (l, m, n) [N m] as the sliding-mode law outputs. Its gains are
// in physical units; the defaults carry PX4's over on PX4's own torque scale (PidConfig, px4::).
// Pure: no I/O, no clock, no allocation, noexcept; one source for float and Q16.16 (integer-only:
// the trigonometry is fixed_math.hpp's sinCos/atan2/sqrt, every constant comes from the factory).
#pragma once

#include "fsmc/control/sliding_mode.hpp"
#include "fsmc/math/scalar.hpp"

#include <cstdint>
#include <limits>

namespace fsmc::control {

/// A Hamilton quaternion (w first) in the law's scalar: the rotation body -> level frame.
template <class T>
struct Quat {
    T w, x, y, z;
};

template <class T>
[[nodiscard]] Quat<T> quatMul(const Quat<T>& a, const Quat<T>& b) noexcept {
    return {a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z, a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
            a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x, a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w};
}

template <class T>
[[nodiscard]] Quat<T> quatConj(const Quat<T>& q) noexcept {
    return {q.w, T(-q.x), T(-q.y), T(-q.z)};
}

/// qz(psi) qy(theta) qx(phi) of the Euler angles (phi, theta, psi) [rad]: one sinCos per half angle.
template <class T>
[[nodiscard]] Quat<T> quatFromEuler(const Vec3<T>& e, T half) noexcept {
    using math::sinCos;
    const auto r = sinCos(T(e(0) * half));
    const auto p = sinCos(T(e(1) * half));
    const auto y = sinCos(T(e(2) * half));
    const T cpcy = p.cos * y.cos, spsy = p.sin * y.sin, cpsy = p.cos * y.sin, spcy = p.sin * y.cos;
    return {r.cos * cpcy + r.sin * spsy, r.sin * cpcy - r.cos * spsy, r.cos * spcy + r.sin * cpsy,
            r.cos * cpsy - r.sin * spcy};
}

/// The body z axis in the level frame: the third column of the rotation matrix of q.
template <class T>
[[nodiscard]] Vec3<T> quatZAxis(const Quat<T>& q) noexcept {
    const T two(2);
    return Vec3<T>(two * (q.x * q.z + q.w * q.y), two * (q.y * q.z - q.w * q.x),
                   q.w * q.w - q.x * q.x - q.y * q.y + q.z * q.z);
}

/// q / |q| (q non-zero).
template <class T>
[[nodiscard]] Quat<T> quatNormalised(const Quat<T>& q) noexcept {
    using std::sqrt;
    const T n = sqrt(T(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z));
    return {q.w / n, q.x / n, q.y / n, q.z / n};
}

/// The attitude loop's result: the error vector and the rate setpoint.
template <class T>
struct AttitudeErrorResult {
    Vec3<T> eq;            ///< 2 sign(qe.w) imag(qe): the weighted attitude error [rad, small-angle]
    Vec3<T> rateSetpoint;  ///< eq o K_att, limited [rad/s]
    bool fullAttitude;     ///< the antiparallel corner: qd used as the reduced attitude
};

/// The controller's constants in T, computed in double by the factory (pidParams) and rounded once.
template <class T>
struct PidParams {
    Vec3<T> attitudeGain;     ///< K_att, the yaw entry already divided by yawWeight [1/s]
    T yawWeight;              ///< MC_YAW_WEIGHT, in [0, 1]
    Vec3<T> rateLimit;        ///< |rate setpoint| limits [rad/s]
    Vec3<T> rateP;            ///< [1/s] (rad/s^2 per rad/s)
    Vec3<T> rateIDt;          ///< Ki dt [1/s] (the integrator's step gain)
    Vec3<T> rateD;            ///< [-] (rad/s^2 per rad/s^2)
    Vec3<T> rateFf;           ///< [1/s]
    Vec3<T> integratorLimit;  ///< [rad/s^2]
    Vec3<T> inertia;          ///< nominal Jx, Jy, Jz [kg m^2]
    T invDt;                  ///< 1 / dt [1/s]
    T accelAlpha;             ///< dt / (tau + dt) of the derivative's low-pass (1: none)
    T iFactorScale;           ///< 1 / (400 deg/s) [s/rad]
    T antiparallel;           ///< |e_z x e_z,d| below which an opposite tilt takes the full attitude
    T half;                   ///< 1/2 (a constant of the type, made by the factory)
    T pitchLimit;             ///< the target check's |theta0| limit [rad] (no singularity here)
};

/// The attitude loop alone: measured q, target qd (both unit) to the weighted error and the rate
/// setpoint. Exposed for the tests (hand-computed cases).
template <class T>
[[nodiscard]] AttitudeErrorResult<T> attitudeRateSetpoint(const PidParams<T>& p, const Quat<T>& q,
                                                         const Quat<T>& qd) noexcept {
    using std::abs;
    using std::atan2;
    using math::sinCos;
    const T zero(0);
    const Vec3<T> ez = quatZAxis(q);
    const Vec3<T> ezd = quatZAxis(qd);
    const T c = ez(0) * ezd(0) + ez(1) * ezd(1) + ez(2) * ezd(2);
    const Vec3<T> cr(ez(1) * ezd(2) - ez(2) * ezd(1), ez(2) * ezd(0) - ez(0) * ezd(2),
                     ez(0) * ezd(1) - ez(1) * ezd(0));
    const bool corner = c < zero && abs(cr(0)) < p.antiparallel && abs(cr(1)) < p.antiparallel &&
                        abs(cr(2)) < p.antiparallel;
    // Tilt first: the shortest rotation (in the level frame) of e_z onto e_z,d, half-way form
    // (1 + c, e_z x e_z,d) normalised, applied to q. At the antiparallel corner the shortest
    // rotation has no defined axis: the full attitude is flown (as PX4).
    const Quat<T> qdRed = corner ? qd : quatMul(quatNormalised(Quat<T>{T(T(1) + c), cr(0), cr(1), cr(2)}), q);
    // What remains is a rotation about the desired z axis: (cos h, 0, 0, sin h), taken with w >= 0.
    Quat<T> dyaw = quatMul(quatConj(qdRed), qd);
    if (dyaw.w < zero) dyaw = {T(-dyaw.w), T(-dyaw.x), T(-dyaw.y), T(-dyaw.z)};
    const T h = atan2(dyaw.z, dyaw.w);  // in [-pi/2, pi/2]
    const auto sc = sinCos(T(p.yawWeight * h));
    const Quat<T> qdMix = quatMul(qdRed, Quat<T>{sc.cos, zero, zero, sc.sin});
    const Quat<T> qe = quatMul(quatConj(q), qdMix);
    const T two = qe.w < zero ? T(-2) : T(2);  // the shorter of q and -q (w = 0: either)
    AttitudeErrorResult<T> r{};
    r.eq = Vec3<T>(two * qe.x, two * qe.y, two * qe.z);
    r.fullAttitude = corner;
    for (Eigen::Index i = 0; i < 3; ++i) {
        r.rateSetpoint(i) = math::clamp(T(r.eq(i) * p.attitudeGain(i)), T(-p.rateLimit(i)), p.rateLimit(i));
    }
    return r;
}

/// Everything one update computed. The rows the sliding-mode law fills have PID equivalents:
///   s    = w - w_sp, the rate loop's error with the sign of S (S = Theta_dot + lambda (Theta - Theta0)
///          is, to first order, w - w_sp for K_att = lambda) [rad/s];
///   sdot = the filtered angular acceleration the D term acts on [rad/s^2];
///   eta  = the integrator, the rate loop's estimate of the lumped disturbance [rad/s^2] (signed).
/// pitchLimited is always false: the quaternion error has no singularity.
template <class T>
struct PidOutput {
    Vec3<T> moment = Vec3<T>::Zero();        ///< commanded (l, m, n) [N m], before the loop's limits
    Vec3<T> s = Vec3<T>::Zero();             ///< w - w_sp [rad/s]
    Vec3<T> sdot = Vec3<T>::Zero();          ///< filtered w_dot [rad/s^2]
    Vec3<T> eta = Vec3<T>::Zero();           ///< integrator [rad/s^2] (its value for this output)
    bool pitchLimited = false;
    Vec3<T> eq = Vec3<T>::Zero();            ///< weighted attitude error [rad]
    Vec3<T> rateSetpoint = Vec3<T>::Zero();  ///< [rad/s]
    std::uint8_t saturated = 0;              ///< bit i: moment i beyond its limit this update
};

/// The cascaded PX4-style attitude controller in scalar T.
template <class T>
class CascadedPid {
public:
    using Scalar = T;
    using Output = PidOutput<T>;

    explicit CascadedPid(const PidParams<T>& p) noexcept : p_(p) { reset(); }

    [[nodiscard]] TargetCheck checkTarget(const Vec3<T>& target) const noexcept {
        return control::checkTarget(target, p_.pitchLimit);
    }
    bool setTarget(const Vec3<T>& target) noexcept {
        if (checkTarget(target) != TargetCheck::Accepted) return false;
        target_ = target;
        qd_ = quatFromEuler(target, p_.half);
        return true;
    }
    [[nodiscard]] const Vec3<T>& target() const noexcept { return target_; }

    /// The actuator limits |l|, |m|, |n| [N m] the caller enforces after the law (the loop's, from
    /// AttitudeLoop::setConfig): the integrator does not grow into them (the output is not limited
    /// here). Until told, none (the type's largest value). Kept across retune() and reset().
    void setMomentLimit(const Vec3<T>& limit) noexcept { momentLimit_ = limit; }
    [[nodiscard]] const Vec3<T>& momentLimit() const noexcept { return momentLimit_; }

    /// New parameters between two updates, keeping the integrator, the filter, the target and the
    /// moment limit.
    void retune(const PidParams<T>& p) noexcept {
        p_ = p;
        qd_ = quatFromEuler(target_, p_.half);
    }

    /// Forget the integrator and the derivative's history.
    void reset() noexcept {
        havePrev_ = false;
        prevOmega_.setZero();
        accel_.setZero();
        integral_.setZero();
    }

    /// One update from the measured attitude (phi, theta, psi) [rad] and body rates (P, Q, R) [rad/s].
    const Output& update(const Vec3<T>& euler, const Vec3<T>& omega) noexcept {
        using std::abs;
        const T zero(0), one(1);
        const AttitudeErrorResult<T> att = attitudeRateSetpoint(p_, quatFromEuler(euler, p_.half), qd_);
        if (havePrev_) accel_ += ((omega - prevOmega_) * p_.invDt - accel_) * p_.accelAlpha;
        prevOmega_ = omega;
        havePrev_ = true;

        out_.saturated = 0;
        for (Eigen::Index i = 0; i < 3; ++i) {
            const T err = att.rateSetpoint(i) - omega(i);
            const T alpha = p_.rateP(i) * err + integral_(i) - p_.rateD(i) * accel_(i) +
                            p_.rateFf(i) * att.rateSetpoint(i);
            const T m = p_.inertia(i) * alpha;
            const T lim = momentLimit_(i);
            const bool satPos = lim < m;
            const bool satNeg = m < T(-lim);
            out_.moment(i) = m;  // the loop limits it (and flags it), as for every law
            if (satPos || satNeg) out_.saturated = static_cast<std::uint8_t>(out_.saturated | (1u << i));
            out_.eta(i) = integral_(i);
            // The integrator after the output (the next update's): no growth into a saturation.
            T e = err;
            if (satPos && zero < e) e = zero;
            if (satNeg && e < zero) e = zero;
            const T f = e * p_.iFactorScale;
            T iFactor = one - f * f;
            if (iFactor < zero) iFactor = zero;
            integral_(i) = math::clamp(T(integral_(i) + iFactor * p_.rateIDt(i) * e), T(-p_.integratorLimit(i)),
                                       p_.integratorLimit(i));
        }
        out_.s = omega - att.rateSetpoint;
        out_.sdot = accel_;
        out_.eq = att.eq;
        out_.rateSetpoint = att.rateSetpoint;
        out_.pitchLimited = false;
        return out_;
    }

    [[nodiscard]] const Output& lastOutput() const noexcept { return out_; }
    [[nodiscard]] const PidParams<T>& params() const noexcept { return p_; }
    [[nodiscard]] const Vec3<T>& integral() const noexcept { return integral_; }

private:
    PidParams<T> p_;
    Vec3<T> target_ = Vec3<T>::Zero();
    Quat<T> qd_{T(1), T(0), T(0), T(0)};
    Vec3<T> prevOmega_ = Vec3<T>::Zero();
    Vec3<T> accel_ = Vec3<T>::Zero();
    Vec3<T> integral_ = Vec3<T>::Zero();
    Vec3<T> momentLimit_ = Vec3<T>::Constant(std::numeric_limits<T>::max());
    bool havePrev_ = false;
    Output out_{};
};

}  // namespace fsmc::control
