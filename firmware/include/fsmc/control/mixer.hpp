// The motor mixer of a quadrotor: body moments (Mx roll, My pitch, Mz yaw) [N m] and a collective
// thrust [N] in, one thrust per motor [N] and its ESC command (esc.RawCommand units 0..8191) out.
//
// Frame and model. Body axes FRD (x forward, y right, z down), the plant's (l, m, n) = (Mx, My, Mz).
// Motor i sits at (x_i, y_i) in the body's xy-plane and pushes f_i [N] along -z, so
//
//   Mx = sum_i -y_i f_i        My = sum_i x_i f_i        Mz = sum_i k_yaw spin_i f_i        F = sum_i f_i
//
// with spin_i = +1 for a propeller turning counter-clockwise seen from above (its drag torque on the
// body is clockwise seen from above: +z, nose right) and -1 for a clockwise one; k_yaw = c_Q / c_T
// [m] where one rotor makes f = c_T w^2 and the drag torque c_Q w^2. This is ArduPilot's sign (the
// yaw factor of a CCW motor is +1, AP_MotorsMatrix) and PX4's (CA_ROTORn_KM > 0 for CCW). The
// forward matrix B (rows Mx, My, Mz, F; one column per motor) is built in double from the
// configuration, inverted in double (Eigen's 4x4 inverse) and rounded once into T, like
// controller_config.hpp's derived constants: a Q16 mixer built on the host and on the board holds
// the same bits.
//
// Motor order and spin (motor n is ESC / output n, index n-1 of every array here):
//
//   quad X          ArduPilot = PX4                      Betaflight
//     motor 1       front-right  CCW                     rear-right   CW
//     motor 2       rear-left    CCW                     front-right  CCW
//     motor 3       front-left   CW                      rear-left    CCW
//     motor 4       rear-right   CW                      front-left   CW
//   quad +
//     motor 1       right        CCW                     (no Betaflight quad +)
//     motor 2       left         CCW
//     motor 3       front        CW
//     motor 4       rear         CW
//
//   Sources: ArduPilot libraries/AP_Motors/AP_MotorsMatrix.cpp, setup_quad_matrix(): X is
//   {45 CCW, -135 CCW, -45 CW, 135 CW}, PLUS {90 CCW, -90 CCW, 0 CW, 180 CW}, BF_X {135 CW, 45 CCW,
//   -135 CCW, -45 CW} (angle clockwise from the nose, roll factor cos(angle + 90), pitch factor
//   cos(angle)); ardupilot.org/copter/docs/connect-escs-and-motors.html. PX4
//   src/lib/mixer/MultirotorMixer/geometries/quad_x.toml (front_right CCW, rear_left CCW, front_left
//   CW, rear_right CW) and quad_plus.toml (right CCW, left CCW, front CW, rear CW), the airframe
//   defaults CA_ROTOR0..3_PX/PY/KM (module.yaml: "positive value for a rotor with CCW rotation").
//   ArduPilot and PX4 number quad X and quad + the same way; MotorOrder keeps them apart anyway so
//   that a configuration says which convention it was written for.
//
// Thrust curve (ArduPilot's MOT_THST_EXPO, default 0.65, ardupilot.org/copter/docs/
// motor-thrust-scaling.html): a normalised command c in [0, 1] gives the normalised thrust
// t = f / f_max = (1 - e) c + e c^2, e in [0, 1]. The mixer inverts it in the stable form
// c = 2 t / ((1 - e) + sqrt((1 - e)^2 + 4 e t)) (no cancellation for small e, c = t for e = 0), and
// the raw command is round(8191 c). (ArduPilot's MOT_SPIN_MIN/MAX range is not modelled: c = 0 is
// zero thrust, c = 1 full thrust.)
//
// Desaturation, priorities roll/pitch > yaw > collective (each step in T, divisions only where the
// quotient is below 1, so a Q16 mixer never saturates an intermediate):
//   1. rp_i = (B^-1)_i0 Mx + (B^-1)_i1 My, y_i = (B^-1)_i2 Mz, c = (B^-1)_i3 F (the same for every
//      motor in both geometries).
//   2. If the spread max_i rp_i - min_i rp_i exceeds f_max, roll and pitch alone do not fit at any
//      collective: rp is scaled by f_max / spread (the direction of (Mx, My) is kept), flag
//      rollPitchScaled, output rollPitchScale.
//   3. Yaw is scaled by the largest g in [0, 1] for which rp + g y still fits in [0, f_max] at some
//      collective: for every pair of motors (i, j) with y_i > y_j, (rp_i - rp_j) + g (y_i - y_j) <=
//      f_max. g < 1: flag yawLimited, output yawScale.
//   4. The collective c is moved into the interval that keeps every f_i = c + rp_i + g y_i in
//      [0, f_max] (the nearest point to the commanded one); moved: flag thrustShifted.
//   5. f_i is clamped to [0, f_max] (only rounding can reach beyond) and turned into its command; the
//      moments and the total thrust actually produced are B f.
// A non-finite input (float only) counts as 0 and raises invalidInput.
//
// Q16: every step is a few saturating multiplies and adds of values below 64 (moments within the
// MOMENT_CMD range, thrusts within f_max), each within 0.5 LSB (1 LSB = 1.5e-5). For the defaults
// and no saturation, per-motor thrust is within 1e-4 N of the exact (double) mixer, the moments
// produced within 1e-4 N m of the commanded ones and the command within 2 counts; when it
// desaturates, the quantised scale factors put it within 5e-4 N (3 counts) of the float mix
// (tests/test_mixer.cpp). No intermediate saturates for moments in the MOMENT_CMD range.
//
// Pure: no I/O, no heap, no exceptions; fixed-size Eigen only. Templated on the scalar (float, Q16).
#pragma once

#include "fsmc/math/scalar.hpp"

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wconversion"
#pragma GCC diagnostic ignored "-Wsign-conversion"
#include <Eigen/LU>
#pragma GCC diagnostic pop

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <utility>

namespace fsmc::control {

inline constexpr std::size_t kMotorCount = 4;
/// Full scale of a DroneCAN esc.RawCommand value (int14; the mixer uses 0 .. 8191 only).
inline constexpr std::int16_t kEscRawMax = 8191;

/// The arrangement of the four arms.
enum class MixerGeometry : std::uint8_t {
    QuadX,     ///< arms at 45, 135, 225, 315 deg from the nose
    QuadPlus,  ///< arms at 0, 90, 180, 270 deg from the nose
};

/// Which autopilot's motor numbering (and spin directions) the outputs follow.
enum class MotorOrder : std::uint8_t {
    Ardupilot,   ///< AP_MotorsMatrix QUAD X / PLUS
    Px4,         ///< PX4 quad_x / quad_plus (the same numbering as ArduPilot)
    Betaflight,  ///< Betaflight quad X (ArduPilot's BF_X); quad X only
};

/// The mixer's configuration in physical units (plain doubles), with plausible defaults for the
/// paper's mini-UAV (Jx, Jy, Jz = 0.0144, 0.0254, 0.0312 kg m^2).
struct MixerConfig {
    MixerGeometry geometry = MixerGeometry::QuadX;
    MotorOrder order = MotorOrder::Ardupilot;
    /// Centre of mass to motor axis [m]. 0.25 m (a 500 mm motor-to-motor "450/500 class" frame):
    /// with the 1 kg mass below, Jz = 0.0312 kg m^2 is a radius of gyration sqrt(Jz / m) = 0.177 m =
    /// 0.25 m / sqrt(2), what four motors at 0.25 m and a central battery and body give.
    double armLength = 0.25;
    /// c_T: thrust per rotor speed squared [N / (rad/s)^2] (a 10-inch propeller, about 1e-5: hover
    /// 2.45 N at 495 rad/s = 4700 rpm).
    double thrustCoefficient = 1.0e-5;
    /// c_Q: drag torque per rotor speed squared [N m / (rad/s)^2]; k_yaw = c_Q / c_T = 0.016 m, in
    /// the usual 0.01 .. 0.02 m of such propellers.
    double torqueCoefficient = 1.6e-7;
    /// Largest thrust of one motor [N]. 5.5 N: hover (m g / 4 = 2.45 N) at 44.6 % of full thrust,
    /// a thrust-to-weight ratio of 2.2.
    double maxThrust = 5.5;
    /// Vehicle mass [kg] for the hover collective m g.
    double mass = 1.0;
    double gravity = 9.80665;  ///< [m/s^2]
    /// MOT_THST_EXPO: t = (1 - e) c + e c^2, e in [0, 1]; ArduPilot's default 0.65.
    double thrustExpo = 0.65;
    friend constexpr bool operator==(const MixerConfig&, const MixerConfig&) noexcept = default;
};

/// The verdict on a mixer configuration (the first failing check, in this order).
enum class MixerCheck : std::uint8_t {
    Ok = 0,
    ArmLength,          ///< arm length not in (0, 10] m
    Coefficients,       ///< c_T or c_Q not > 0, or k_yaw = c_Q / c_T not in (0, 1] m
    MaxThrust,          ///< maximum thrust not in (0, 1000] N
    Mass,               ///< mass or gravity not > 0
    HoverAboveMax,      ///< m g above 4 f_max: the vehicle cannot hover
    Expo,               ///< thrust expo not in [0, 1]
    OrderNotForFrame,   ///< the motor order has no numbering for this geometry
};

/// k_yaw = c_Q / c_T [m].
[[nodiscard]] constexpr double yawArm(const MixerConfig& c) noexcept { return c.torqueCoefficient / c.thrustCoefficient; }
/// m g [N].
[[nodiscard]] constexpr double hoverThrust(const MixerConfig& c) noexcept { return c.mass * c.gravity; }

[[nodiscard]] constexpr MixerCheck checkMixerConfig(const MixerConfig& c) noexcept {
    if (!(c.armLength > 0.0 && c.armLength <= 10.0)) return MixerCheck::ArmLength;
    if (!(c.thrustCoefficient > 0.0 && c.torqueCoefficient > 0.0)) return MixerCheck::Coefficients;
    const double k = yawArm(c);
    if (!(k > 0.0 && k <= 1.0)) return MixerCheck::Coefficients;
    if (!(c.maxThrust > 0.0 && c.maxThrust <= 1000.0)) return MixerCheck::MaxThrust;
    if (!(c.mass > 0.0 && c.gravity > 0.0)) return MixerCheck::Mass;
    if (!(hoverThrust(c) <= 4.0 * c.maxThrust)) return MixerCheck::HoverAboveMax;
    if (!(c.thrustExpo >= 0.0 && c.thrustExpo <= 1.0)) return MixerCheck::Expo;
    if (c.order == MotorOrder::Betaflight && c.geometry != MixerGeometry::QuadX) return MixerCheck::OrderNotForFrame;
    return MixerCheck::Ok;
}

/// Where one motor sits and which way it turns.
struct MotorPlacement {
    double x;  ///< forward of the centre of mass [m]
    double y;  ///< right of the centre of mass [m]
    int spin;  ///< +1 counter-clockwise seen from above, -1 clockwise
};

/// The four motors of the configuration, in its motor order (index 0 = motor 1). A configuration
/// that fails checkMixerConfig with OrderNotForFrame gets the ArduPilot numbering.
[[nodiscard]] constexpr std::array<MotorPlacement, kMotorCount> motorLayout(const MixerConfig& c) noexcept {
    const double l = c.armLength;
    if (c.geometry == MixerGeometry::QuadPlus) {
        return {{{0.0, l, +1}, {0.0, -l, +1}, {l, 0.0, -1}, {-l, 0.0, -1}}};
    }
    const double a = l * 0.70710678118654752440;  // l / sqrt(2)
    constexpr int ccw = +1, cw = -1;
    const MotorPlacement fr{a, a, ccw}, rl{-a, -a, ccw}, fl{a, -a, cw}, rr{-a, a, cw};
    if (c.order == MotorOrder::Betaflight) return {rr, fr, rl, fl};
    return {fr, rl, fl, rr};
}

/// The forward allocation matrix B [rows Mx, My, Mz, F; column i = motor i+1]: (Mx, My, Mz, F) = B f.
[[nodiscard]] inline Eigen::Matrix4d allocationMatrix(const MixerConfig& c) noexcept {
    const auto layout = motorLayout(c);
    const double k = yawArm(c);
    Eigen::Matrix4d b;
    for (Eigen::Index i = 0; i < 4; ++i) {
        const MotorPlacement& m = layout[static_cast<std::size_t>(i)];
        b(0, i) = -m.y;
        b(1, i) = m.x;
        b(2, i) = k * static_cast<double>(m.spin);
        b(3, i) = 1.0;
    }
    return b;
}

/// B^-1, in double: f = B^-1 (Mx, My, Mz, F).
[[nodiscard]] inline Eigen::Matrix4d allocationInverse(const MixerConfig& c) noexcept {
    return allocationMatrix(c).inverse();
}

/// A 4x4 matrix in double, row-major, usable in constant expressions (the board's compiled-in
/// configuration derives from it): rows Mx, My, Mz, F of B, or motors of B^-1.
using Matrix4 = std::array<std::array<double, 4>, 4>;

/// |x| in a constant expression (std::abs is constexpr only from C++23).
[[nodiscard]] constexpr double absConst(double x) noexcept { return x < 0.0 ? -x : x; }

/// B as a Matrix4 (allocationMatrix's entries, in a constant expression).
[[nodiscard]] constexpr Matrix4 allocationRows(const MixerConfig& c) noexcept {
    const auto layout = motorLayout(c);
    const double k = yawArm(c);
    Matrix4 b{};
    for (std::size_t i = 0; i < kMotorCount; ++i) {
        b[0][i] = -layout[i].y;
        b[1][i] = layout[i].x;
        b[2][i] = k * static_cast<double>(layout[i].spin);
        b[3][i] = 1.0;
    }
    return b;
}

/// B^-1 in a constant expression: the rows of B (roll, pitch and yaw arms, the collective) are
/// orthogonal for every geometry and motor order here (tests/test_mixer.cpp checks it and compares
/// the result with Eigen's inverse), so B B^T = D is diagonal and B^-1 = B^T D^-1: column j of
/// B^-1 is row j of B divided by its squared norm.
[[nodiscard]] constexpr Matrix4 allocationInverseRows(const MixerConfig& c) noexcept {
    const Matrix4 b = allocationRows(c);
    Matrix4 inv{};
    for (std::size_t j = 0; j < 4; ++j) {
        double norm2 = 0.0;
        for (std::size_t i = 0; i < kMotorCount; ++i) norm2 += b[j][i] * b[j][i];
        for (std::size_t i = 0; i < kMotorCount; ++i) inv[i][j] = norm2 > 0.0 ? b[j][i] / norm2 : 0.0;
    }
    return inv;
}

/// The airframe's moment authority about each axis at hover [N m]: the largest |Mx|, |My|, |Mz|
/// that, alone and with the collective held at m g, keeps every motor's thrust within
/// [0, f_max]. Each motor starts at its hover share h = m g / 4 and moves by (B^-1)_(i,axis) M, so
/// the authority is min(h, f_max - h) / max_i |(B^-1)_(i,axis)|. The default airframe: roll and
/// pitch 4 * 2.4517 N * 0.25 m / sqrt(2) = 1.7336 N m, yaw 4 * 2.4517 N * 0.016 m = 0.15691 N m.
/// (The mixer's desaturation may shift the collective to give up to f_max / max_i |(B^-1)_(i,axis)|,
/// 1.945 and 0.176 N m, at the cost of the vehicle's altitude: not counted here.)
[[nodiscard]] constexpr std::array<double, 3> hoverAuthority(const MixerConfig& c) noexcept {
    const Matrix4 inv = allocationInverseRows(c);
    const double h = hoverThrust(c) / static_cast<double>(kMotorCount);
    const double margin = std::min(h, c.maxThrust - h);
    std::array<double, 3> out{};
    for (std::size_t axis = 0; axis < 3; ++axis) {
        double largest = 0.0;
        for (std::size_t i = 0; i < kMotorCount; ++i) largest = std::max(largest, absConst(inv[i][axis]));
        out[axis] = largest > 0.0 ? margin / largest : 0.0;
    }
    return out;
}

/// The normalised thrust t in [0, 1] of a normalised command c in [0, 1] (double; the simulated ESC).
[[nodiscard]] inline double normalisedThrust(double command, double expo) noexcept {
    const double c = math::clamp(command, 0.0, 1.0);
    return (1.0 - expo) * c + expo * c * c;
}

/// The normalised command c in [0, 1] that gives the normalised thrust t (double reference).
[[nodiscard]] inline double normalisedCommand(double thrust, double expo) noexcept {
    const double t = math::clamp(thrust, 0.0, 1.0);
    if (!(t > 0.0)) return 0.0;
    const double a = 1.0 - expo;
    return math::clamp(2.0 * t / (a + std::sqrt(a * a + 4.0 * expo * t)), 0.0, 1.0);
}

/// The mixer's constants in T, derived once (makeMixer).
template <class T>
struct MixerParams {
    Eigen::Matrix<T, 4, 4> allocation;  ///< B
    Eigen::Matrix<T, 4, 4> inverse;     ///< B^-1
    T maxThrust;                        ///< f_max [N]
    T invMaxThrust;                     ///< 1 / f_max [1/N]
    T hoverThrust;                      ///< m g [N], the default collective
    T curveA;                           ///< 1 - e
    T curveA2;                          ///< (1 - e)^2
    T curve4E;                          ///< 4 e
    T rawMax;                           ///< 8191
};

/// One mix: what the motors are told and what they produce.
template <class T>
struct MixerOutput {
    std::array<T, kMotorCount> thrust{};              ///< per motor [N], in [0, f_max]
    std::array<std::int16_t, kMotorCount> command{};  ///< esc.RawCommand, 0 .. 8191
    math::Vec3<T> moment = math::Vec3<T>::Zero();     ///< (Mx, My, Mz) produced: B f [N m]
    T collective{};                                   ///< total thrust produced [N]
    T rollPitchScale = T(1);                          ///< factor on roll and pitch (1: none)
    T yawScale = T(1);                                ///< factor on yaw (1: none)
    bool rollPitchScaled = false;                     ///< roll and pitch did not fit: scaled
    bool yawLimited = false;                          ///< yaw reduced to what fits
    bool thrustShifted = false;                       ///< collective moved to make room
    bool invalidInput = false;                        ///< a non-finite input was taken as 0
};

template <class T>
class Mixer {
public:
    using Scalar = T;
    using Output = MixerOutput<T>;

    explicit Mixer(const MixerParams<T>& p) noexcept : p_(p) {}

    /// Motor thrusts and commands for the moments (Mx, My, Mz) [N m] and the collective [N].
    const Output& mix(const math::Vec3<T>& momentIn, T collectiveIn) noexcept {
        using std::isfinite;
        // Written in place (out_), every field below, instead of a zeroed local copied at the end.
        math::Vec3<T> m = momentIn;  // a copy first: momentIn may be out_.moment
        Output& o = out_;
        o.rollPitchScale = T(1);
        o.yawScale = T(1);
        o.rollPitchScaled = false;
        o.yawLimited = false;
        o.invalidInput = false;
        for (Eigen::Index i = 0; i < 3; ++i) {
            if (!isfinite(m(i))) {
                m(i) = T(0);
                o.invalidInput = true;
            }
        }
        T collective = collectiveIn;
        if (!isfinite(collective)) {
            collective = T(0);
            o.invalidInput = true;
        }
        const T zero(0);
        const T fMax = p_.maxThrust;

        std::array<T, kMotorCount> rp{}, yaw{};
        for (std::size_t i = 0; i < kMotorCount; ++i) {
            const auto r = static_cast<Eigen::Index>(i);
            rp[i] = p_.inverse(r, 0) * m(0) + p_.inverse(r, 1) * m(1);
            yaw[i] = p_.inverse(r, 2) * m(2);
        }
        // 2. Roll and pitch alone must fit in [0, f_max].
        const T spread = maxOf(rp) - minOf(rp);
        if (fMax < spread) {
            const T s = fMax / spread;  // < 1
            for (T& v : rp) v = v * s;
            o.rollPitchScale = s;
            o.rollPitchScaled = true;
        }
        // 3. The largest yaw factor g in [0, 1] that still fits beside roll and pitch.
        T g(1);
        for (std::size_t i = 0; i < kMotorCount; ++i) {
            for (std::size_t j = 0; j < kMotorCount; ++j) {
                const T dy = yaw[i] - yaw[j];
                if (!(zero < dy)) continue;
                const T drp = rp[i] - rp[j];
                if (fMax < drp + dy) {  // this pair limits: (fMax - drp) / dy < 1
                    const T room = fMax - drp;
                    const T gij = room < zero ? zero : room / dy;
                    if (gij < g) g = gij;
                }
            }
        }
        if (g < T(1)) {
            for (T& v : yaw) v = v * g;
            o.yawScale = g;
            o.yawLimited = true;
        }
        // 4. The collective per motor, moved into the interval that fits.
        std::array<T, kMotorCount> d{};
        for (std::size_t i = 0; i < kMotorCount; ++i) d[i] = rp[i] + yaw[i];
        const T wanted = p_.inverse(0, 3) * collective;
        const T lo = -minOf(d);
        const T hi = fMax - maxOf(d);
        T c = wanted;
        if (c < lo) c = lo;
        if (hi < c) c = hi;
        o.thrustShifted = !(c == wanted);
        // 5. Thrusts, commands, and what they produce.
        for (std::size_t i = 0; i < kMotorCount; ++i) {
            const T f = math::clamp(T(c + d[i]), zero, fMax);
            o.thrust[i] = f;
            o.command[i] = rawCommand(f);
        }
        for (Eigen::Index r = 0; r < 3; ++r) {
            T sum = zero;
            for (std::size_t i = 0; i < kMotorCount; ++i) sum += p_.allocation(r, static_cast<Eigen::Index>(i)) * o.thrust[i];
            o.moment(r) = sum;
        }
        T total = zero;
        for (const T& f : o.thrust) total += f;
        o.collective = total;
        return out_;
    }

    /// The same at the hover collective m g.
    const Output& mix(const math::Vec3<T>& moment) noexcept { return mix(moment, p_.hoverThrust); }

    /// The normalised command c in [0, 1] for a motor thrust f [N] (the inverse thrust curve).
    [[nodiscard]] T normalisedCommand(T thrust) const noexcept {
        using std::sqrt;
        const T zero(0), one(1);
        const T t = math::clamp(T(thrust * p_.invMaxThrust), zero, one);
        if (!(zero < t)) return zero;
        const T c = T(t + t) / T(p_.curveA + sqrt(T(p_.curveA2 + p_.curve4E * t)));
        return math::clamp(c, zero, one);
    }

    /// The esc.RawCommand value 0 .. 8191 for a motor thrust f [N].
    [[nodiscard]] std::int16_t rawCommand(T thrust) const noexcept {
        using math::roundToInt32;
        const std::int32_t r = roundToInt32(T(normalisedCommand(thrust) * p_.rawMax));
        return static_cast<std::int16_t>(r < 0 ? 0 : (r > kEscRawMax ? kEscRawMax : r));
    }

    [[nodiscard]] const Output& lastOutput() const noexcept { return out_; }
    [[nodiscard]] const MixerParams<T>& params() const noexcept { return p_; }

private:
    static T maxOf(const std::array<T, kMotorCount>& v) noexcept {
        T r = v[0];
        for (const T& x : v) r = r < x ? x : r;
        return r;
    }
    static T minOf(const std::array<T, kMotorCount>& v) noexcept {
        T r = v[0];
        for (const T& x : v) r = x < r ? x : r;
        return r;
    }

    MixerParams<T> p_;
    Output out_{};
};

/// The mixer's constants: B and B^-1 computed in double and rounded once into T.
template <class T>
[[nodiscard]] MixerParams<T> mixerParams(const MixerConfig& c) noexcept {
    const Eigen::Matrix4d b = allocationMatrix(c);
    const Eigen::Matrix4d inv = allocationInverse(c);
    MixerParams<T> p{};
    for (Eigen::Index r = 0; r < 4; ++r) {
        for (Eigen::Index k = 0; k < 4; ++k) {
            p.allocation(r, k) = static_cast<T>(b(r, k));
            p.inverse(r, k) = static_cast<T>(inv(r, k));
        }
    }
    p.maxThrust = static_cast<T>(c.maxThrust);
    p.invMaxThrust = static_cast<T>(1.0 / c.maxThrust);
    p.hoverThrust = static_cast<T>(hoverThrust(c));
    const double a = 1.0 - c.thrustExpo;
    p.curveA = static_cast<T>(a);
    p.curveA2 = static_cast<T>(a * a);
    p.curve4E = static_cast<T>(4.0 * c.thrustExpo);
    p.rawMax = static_cast<T>(static_cast<double>(kEscRawMax));
    return p;
}

/// The mixer of a configuration (which must pass checkMixerConfig).
template <class T>
[[nodiscard]] Mixer<T> makeMixer(const MixerConfig& c) noexcept {
    return Mixer<T>(mixerParams<T>(c));
}

}  // namespace fsmc::control
