// The fsmc CAN protocol v1: every frame's ID, its raw signals, and a codec for each. The table this
// implements is docs/can-protocol.md (and tools/fsmc.dbc, which tests/test_dbc.cpp holds to it).
//
//   classic CAN 2.0A, 11-bit IDs, DLC 8 on every frame, 1 Mbit/s, little-endian signals
//   byte 6 bits 0-3 alive counter, bits 4-7 frame flags; byte 7 E2E CRC (fsmc/can/e2e.hpp)
//
//   0x080 ARM_CMD     tool -> FC        byte 0 request (1 arm, 0 disarm), bytes 1-5 zero
//   0x100 MOMENT_CMD  FC -> actuators   l, m, n int16 [1e-4 N m]; flags bits 4-6: sat_l/m/n
//   0x110 ATTITUDE    vehicle -> FC     phi, theta, psi int16 [1e-4 rad], psi in [-pi, pi)
//   0x111 RATES       vehicle -> FC     P, Q, R int16 [1e-3 rad/s]
//   0x112 IMU_GYRO    vehicle -> FC     p, q, r int16 [1e-3 rad/s] (raw gyro, `sensors` imu); flags
//                                       bits 4-6: clip_x/y/z (the sensor or the frame at its range)
//   0x113 IMU_ACCEL   vehicle -> FC     specific force ax, ay, az int16 [5e-3 m/s^2]; flags bits
//                                       4-6: clip_x/y/z. Shares IMU_GYRO's alive counter (a pair)
//   0x114 MAG         vehicle -> FC     bx, by, bz int16 [1e-4 gauss]; flags bits 4-6: clip_x/y/z;
//                                       its own alive counter, at the magnetometer's rate
//   0x120 SETPOINT    tool -> FC        phi0, theta0, psi0 int16 [1e-4 rad]
//   0x200 FC_STATUS   FC -> all         mode u8, faults u8, loop overruns u16, sensor frames rejected u16
//   0x201 FC_E2E      FC -> all         receive counts u8 (saturating): ok, repeated, ok-some-lost,
//                                       wrong-sequence, wrong-crc, wrong-length
//   0x202 FC_HEALTH   FC -> all         setpoints rejected u8 x3 (non-finite, pitch at limit, out of
//                                       range), non-finite ticks u8, saturated command frames u16
//   0x203 FC_TARGET   FC -> all         phi0, theta0, psi0 int16 [1e-4 rad]: the target the FC flies
//                                       (at start, on every accepted change, with each FC_STATUS)
//   0x204 FC_CAN      FC -> all         the FC's CAN controller: error state u8 (0..3), TEC u8, REC u8,
//                                       bus-off entries u8, frames timed out u8, RX frames lost u8
//                                       (the counts saturating), right after FC_HEALTH
//   0x300 TELEM_S     FC -> tools       S1, S2, S3 int16 [1e-3 rad/s]
//   0x301 TELEM_ETA   FC -> tools       eta1, eta2, eta3 int16 [1e-3 rad/s^2]
//   0x302 TELEM_SDOT  FC -> tools       Sdot1, Sdot2, Sdot3 int16 [1e-3 rad/s^2]
//
// One convention for every frame:
//  - XRaw is the frame's content in raw signal units;
//  - packX(raw, counter) lays out the bytes and protects the frame (e2eProtect with the counter a
//    sender takes from its AliveCounter); unpackX(frame) checks only the shape (ID, standard
//    format, DLC 8) and returns the raw signals; it does NOT check the CRC or the counter: that is
//    E2eReceiver's job, before unpacking;
//  - physical values enter through toScaledInt16 / scaleInt16x3 / scaleMomentCommand (saturating,
//    never wrapping, NaN -> 0; the saturation flags are returned) and leave through
//    physicalOf (raw * LSB, as every decoder has always computed it) or fromScaledInt16 (raw /
//    scale, correctly rounded: the target frames, whose decimal values must read back exactly);
//  - encodeX(physical, counter) = packX(scaleX(physical), counter), for the frames a node sends;
//  - each node's receive IDs are one list of hal::IdFilter here (kFcNodeFilters,
//    kVehicleNodeFilters), installed by every backend.
#pragma once

#include "fsmc/can/e2e.hpp"
#include "fsmc/hal/can.hpp"
#include "fsmc/hal/imu.hpp"
#include "fsmc/math/scalar.hpp"

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>
#include <string_view>

namespace fsmc::can {

// ---- identifiers (lower = higher priority on the bus) ---------------------------------------------
inline constexpr std::uint32_t kArmCommandId = 0x080;
inline constexpr std::uint32_t kMomentCommandId = 0x100;
inline constexpr std::uint32_t kAttitudeId = 0x110;
inline constexpr std::uint32_t kRatesId = 0x111;
inline constexpr std::uint32_t kImuGyroId = 0x112;
inline constexpr std::uint32_t kImuAccelId = 0x113;
inline constexpr std::uint32_t kMagId = 0x114;
inline constexpr std::uint32_t kSetpointId = 0x120;
inline constexpr std::uint32_t kFcStatusId = 0x200;
inline constexpr std::uint32_t kFcE2eId = 0x201;
inline constexpr std::uint32_t kFcHealthId = 0x202;
inline constexpr std::uint32_t kFcTargetId = 0x203;
inline constexpr std::uint32_t kFcCanId = 0x204;
inline constexpr std::uint32_t kTelemSId = 0x300;
inline constexpr std::uint32_t kTelemEtaId = 0x301;
inline constexpr std::uint32_t kTelemSdotId = 0x302;
/// Every frame of the protocol has 8 data bytes.
inline constexpr std::uint8_t kFrameDlc = kE2eDlc;

/// Name and ID of every frame, in ID order (the DBC's BO_ names).
struct FrameInfo {
    std::uint32_t id;
    std::string_view name;
};
inline constexpr std::array<FrameInfo, 16> kFrames{{
    {kArmCommandId, "ARM_CMD"},
    {kMomentCommandId, "MOMENT_CMD"},
    {kAttitudeId, "ATTITUDE"},
    {kRatesId, "RATES"},
    {kImuGyroId, "IMU_GYRO"},
    {kImuAccelId, "IMU_ACCEL"},
    {kMagId, "MAG"},
    {kSetpointId, "SETPOINT"},
    {kFcStatusId, "FC_STATUS"},
    {kFcE2eId, "FC_E2E"},
    {kFcHealthId, "FC_HEALTH"},
    {kFcTargetId, "FC_TARGET"},
    {kFcCanId, "FC_CAN"},
    {kTelemSId, "TELEM_S"},
    {kTelemEtaId, "TELEM_ETA"},
    {kTelemSdotId, "TELEM_SDOT"},
}};

// ---- scaling: physical = raw * Lsb; raw = round(physical * RawPer) ---------------------------------
// The Lsb constants are for decoding in double; the integer RawPer constants are the exact scale
// for encoding in any scalar (a Q16 cannot hold 1e-4 exactly, but holds 10000 exactly).
inline constexpr double kMomentLsb = 1e-4;  ///< [N m] l, m, n
inline constexpr std::int32_t kMomentRawPerNm = 10000;
inline constexpr double kAttitudeLsb = 1e-4;  ///< [rad] phi, theta, psi
inline constexpr std::int32_t kAttitudeRawPerRad = 10000;
inline constexpr double kRateLsb = 1e-3;  ///< [rad/s] P, Q, R
inline constexpr std::int32_t kRateRawPerRadPerS = 1000;
inline constexpr double kSetpointLsb = 1e-4;  ///< [rad] phi0, theta0, psi0
inline constexpr std::int32_t kSetpointRawPerRad = 10000;
inline constexpr double kSlidingLsb = 1e-3;  ///< [rad/s] S1, S2, S3
inline constexpr std::int32_t kSlidingRawPerRadPerS = 1000;
inline constexpr double kEtaLsb = 1e-3;  ///< [rad/s^2] eta1, eta2, eta3
inline constexpr std::int32_t kEtaRawPerRadPerS2 = 1000;
inline constexpr double kSdotLsb = 1e-3;  ///< [rad/s^2] Sdot1, Sdot2, Sdot3 (as fed to the fuzzy bound)
inline constexpr std::int32_t kSdotRawPerRadPerS2 = 1000;
inline constexpr double kTargetLsb = 1e-4;  ///< [rad] FC_TARGET phi0, theta0, psi0 (as SETPOINT)
inline constexpr std::int32_t kTargetRawPerRad = 10000;
/// [rad/s] IMU_GYRO p, q, r: +-32.767 rad/s (+-1,877 deg/s); the ICM-42688-P's LSB at +-2000 dps
/// is 1/16.4 deg/s = 1.064e-3 rad/s (datasheet, section 3.1), so the frame loses nothing of it.
inline constexpr double kImuGyroLsb = 1e-3;
inline constexpr std::int32_t kImuGyroRawPerRadPerS = 1000;
/// [m/s^2] IMU_ACCEL ax, ay, az: +-163.8 m/s^2 (+-16.7 g), beyond the ICM-42688-P's +-16 g range,
/// whose LSB is 9.80665 / 2048 = 4.79e-3 m/s^2 (datasheet, section 3.2).
inline constexpr double kImuAccelLsb = 5e-3;
inline constexpr std::int32_t kImuAccelRawPerMPerS2 = 200;
/// [gauss] MAG bx, by, bz: +-3.2767 G, 1e-4 G = 10 nT (the RM3100's LSB at 200 cycles is 13 nT, the
/// IST8310's 0.3 uT; the Earth's field is 0.25-0.65 G).
inline constexpr double kMagLsb = 1e-4;
inline constexpr std::int32_t kMagRawPerGauss = 10000;

/// The largest moment magnitudes a MOMENT_CMD carries [N m]: +32767 and -32768 LSB.
template <class T>
inline constexpr T kMomentFrameHi = static_cast<T>(32767.0 / kMomentRawPerNm);
template <class T>
inline constexpr T kMomentFrameLo = static_cast<T>(-32768.0 / kMomentRawPerNm);

// ---- receive filters: the frames each node takes ---------------------------------------------------
/// The flight controller: ARM_CMD, ATTITUDE and RATES (0x110-0x111), IMU_GYRO and IMU_ACCEL
/// (0x112-0x113), MAG, SETPOINT: exactly those seven IDs, in two bxCAN filter banks (the three
/// exact IDs in one 16-bit list bank, the two pairs in one 16-bit mask bank).
inline constexpr std::array<hal::IdFilter, 5> kFcNodeFilters{{
    {kArmCommandId, 0x7FF, false},
    {kAttitudeId, 0x7FE, false},
    {kImuGyroId, 0x7FE, false},
    {kMagId, 0x7FF, false},
    {kSetpointId, 0x7FF, false},
}};
/// The vehicle (actuators and recorder): MOMENT_CMD (0x100-0x10F), FC_TARGET, telemetry (0x300-0x30F).
inline constexpr std::array<hal::IdFilter, 3> kVehicleNodeFilters{{
    {kMomentCommandId, 0x7F0, false},
    {kFcTargetId, 0x7FF, false},
    {kTelemSId, 0x7F0, false},
}};

/// Saturate (never wrap) an int32 into int16; sets `clamped`.
[[nodiscard]] constexpr std::int16_t saturateToInt16(std::int32_t v, bool& clamped) noexcept {
    constexpr std::int32_t lo = std::numeric_limits<std::int16_t>::min();
    constexpr std::int32_t hi = std::numeric_limits<std::int16_t>::max();
    clamped = v < lo || v > hi;
    return static_cast<std::int16_t>(v < lo ? lo : (v > hi ? hi : v));
}

/// `value` limited to [lo, hi] (physical units) and then scaled: round(value * scale) half away
/// from zero, saturating at the int16 limits; `clamped` tells whether either limit acted. NaN
/// gives 0 (not clamped). Limiting first keeps the multiply inside a narrow scalar's range.
template <class T>
[[nodiscard]] constexpr std::int16_t toScaledInt16(T value, T scale, T lo, T hi, bool& clamped) noexcept {
    using math::roundToInt32;
    const bool outOfRange = hi < value || value < lo;
    const T limited = math::clamp(value, lo, hi);  // NaN passes through and rounds to 0
    bool saturated = false;
    const std::int16_t raw = saturateToInt16(roundToInt32(T(limited * scale)), saturated);
    clamped = outOfRange || saturated;
    return raw;
}

/// `value * scale` rounded half away from zero to int16, SATURATING at [-32768, 32767] (never
/// wrapping); `clamped` tells whether it had to. NaN gives 0 (not clamped); +-inf the limits.
/// `scale` is raw units per physical unit (> 0), e.g. T(kAttitudeRawPerRad). The value is limited in
/// physical units first, so the multiply cannot leave a narrow scalar's range (Q16: no overflow
/// flag for any input). Works for float, double and fixed::Q16 (integer-only for Q16).
template <class T>
[[nodiscard]] constexpr std::int16_t toScaledInt16(T value, T scale, bool& clamped) noexcept {
    const T hi = T(std::numeric_limits<std::int16_t>::max()) / scale;
    const T lo = T(std::numeric_limits<std::int16_t>::min()) / scale;
    return toScaledInt16(value, scale, lo, hi, clamped);
}

/// raw * lsb in T: how every receiver turns a signal into physical units (the FC's sensor and
/// setpoint in float, the host's decoders in double).
template <class T>
[[nodiscard]] constexpr T physicalOf(std::int16_t raw, double lsb) noexcept {
    return static_cast<T>(raw) * static_cast<T>(lsb);
}

/// raw / scale in T (a correctly rounded division, exact for integers in double).
template <class T>
[[nodiscard]] constexpr T fromScaledInt16(std::int16_t raw, T scale) noexcept {
    return T(static_cast<std::int32_t>(raw)) / scale;
}

/// x wrapped into [-pi, pi) (for psi). Uses floor found by argument-dependent lookup (std::floor
/// for float/double, fixed::floor for Q16).
template <class T>
[[nodiscard]] constexpr T wrapPi(T x) noexcept {
    using std::floor;
    constexpr T pi = T(3.14159265358979323846);
    constexpr T twoPi = T(6.28318530717958647692);
    if (!(x < pi) || x < -pi) return T(x - T(twoPi * floor(T(T(x + pi) / twoPi))));
    return x;
}

// ---- raw frame contents --------------------------------------------------------------------------
/// Three int16 signals in bytes 0-1, 2-3, 4-5 (the ID makes each a distinct type).
template <std::uint32_t Id>
struct Int16x3Raw {
    std::array<std::int16_t, 3> value{};
    friend constexpr bool operator==(const Int16x3Raw&, const Int16x3Raw&) noexcept = default;
};
using AttitudeRaw = Int16x3Raw<kAttitudeId>;  ///< phi, theta, psi [1e-4 rad]
using RatesRaw = Int16x3Raw<kRatesId>;        ///< P, Q, R [1e-3 rad/s]
using SetpointRaw = Int16x3Raw<kSetpointId>;  ///< phi0, theta0, psi0 [1e-4 rad]
using TelemSRaw = Int16x3Raw<kTelemSId>;      ///< S1, S2, S3 [1e-3 rad/s]
using TelemEtaRaw = Int16x3Raw<kTelemEtaId>;  ///< eta1, eta2, eta3 [1e-3 rad/s^2]
using TelemSdotRaw = Int16x3Raw<kTelemSdotId>;  ///< Sdot1, Sdot2, Sdot3 [1e-3 rad/s^2]
using FcTargetRaw = Int16x3Raw<kFcTargetId>;    ///< phi0, theta0, psi0 [1e-4 rad]

/// A raw sensor frame (IMU_GYRO, IMU_ACCEL, MAG): three int16 signals in bytes 0-5 and the clip
/// flags in byte 6 bits 4-6 (bit i: axis i at the end of the sensor's range, or clamped to the
/// frame's). The ID makes each a distinct type.
template <std::uint32_t Id>
struct SensorRaw {
    std::array<std::int16_t, 3> value{};
    std::uint8_t clipped = 0;  ///< bits 0-2: x, y, z clipped
    friend constexpr bool operator==(const SensorRaw&, const SensorRaw&) noexcept = default;
};
using ImuGyroRaw = SensorRaw<kImuGyroId>;    ///< p, q, r [1e-3 rad/s]
using ImuAccelRaw = SensorRaw<kImuAccelId>;  ///< ax, ay, az specific force [5e-3 m/s^2]
using MagRaw = SensorRaw<kMagId>;            ///< bx, by, bz [1e-4 gauss]

/// MOMENT_CMD: l, m, n [1e-4 N m] and the saturation flags (byte 6 bits 4-6).
struct MomentCommandRaw {
    std::array<std::int16_t, 3> moment{};  ///< l, m, n [0.1 mN m]
    std::uint8_t saturated = 0;            ///< bit i set: axis i was clamped (actuator limit or frame range)
    friend constexpr bool operator==(const MomentCommandRaw&, const MomentCommandRaw&) noexcept = default;
};

/// ARM_CMD byte 0. Only 0 and 1 are commands; any other value (or non-zero bytes 1-5) is invalid.
enum class ArmRequest : std::uint8_t { Disarm = 0, Arm = 1 };
struct ArmCommandRaw {
    std::uint8_t request = 0;  ///< byte 0 as sent (see armRequestOf for validity)
    friend constexpr bool operator==(const ArmCommandRaw&, const ArmCommandRaw&) noexcept = default;
};

/// FC_STATUS byte 0. Failsafe: armed, but the last tick had no usable sample (the sensor timed out,
/// or a sample or output was NaN/Inf), so it commanded zero moments; the next good tick is Armed.
enum class FcMode : std::uint8_t { Init = 0, Disarmed = 1, Armed = 2, Failsafe = 3 };
/// FC_STATUS byte 1 bits.
namespace fault {
inline constexpr std::uint8_t kSensorTimeout = 1u << 0;
inline constexpr std::uint8_t kSetpointRejected = 1u << 1;
inline constexpr std::uint8_t kArithmeticOverflow = 1u << 2;
inline constexpr std::uint8_t kActuatorSaturated = 1u << 3;
inline constexpr std::uint8_t kPitchLimited = 1u << 4;
inline constexpr std::uint8_t kLoopOverrun = 1u << 5;
inline constexpr std::uint8_t kNonFinite = 1u << 6;  ///< a NaN/Inf sample or output was replaced by 0
inline constexpr std::uint8_t kDefinedMask = 0x7F;   ///< bit 7 reserved, sent as 0
}  // namespace fault
struct FcStatusRaw {
    std::uint8_t mode = 0;                   ///< FcMode as a byte
    std::uint8_t faults = 0;                 ///< fault:: bits
    std::uint16_t loopOverruns = 0;          ///< saturating count
    std::uint16_t sensorFramesRejected = 0;  ///< saturating count
    friend constexpr bool operator==(const FcStatusRaw&, const FcStatusRaw&) noexcept = default;
};

/// FC_E2E: the FC's receive classification counts, each saturating at 255.
struct FcE2eRaw {
    std::uint8_t ok = 0;
    std::uint8_t repeated = 0;
    std::uint8_t okSomeLost = 0;
    std::uint8_t wrongSequence = 0;
    std::uint8_t wrongCrc = 0;
    std::uint8_t wrongLength = 0;
    friend constexpr bool operator==(const FcE2eRaw&, const FcE2eRaw&) noexcept = default;
};

/// FC_HEALTH: the fail-safes' counts since start, each saturating.
struct FcHealthRaw {
    std::uint8_t setpointsNonFinite = 0;    ///< SETPOINTs (or API targets) refused: NaN/Inf
    std::uint8_t setpointsPitchAtLimit = 0; ///< refused: |theta0| at or beyond the pitch limit
    std::uint8_t setpointsOutOfRange = 0;   ///< refused: |phi0| or |psi0| beyond pi
    std::uint8_t nonFiniteTicks = 0;        ///< ticks whose sample or output had a NaN/Inf
    std::uint16_t saturatedFrames = 0;      ///< MOMENT_CMD frames with a moment at its limit
    friend constexpr bool operator==(const FcHealthRaw&, const FcHealthRaw&) noexcept = default;
};

[[nodiscard]] constexpr std::uint8_t saturateToUint8(std::uint64_t v) noexcept {
    return v > 0xFFu ? std::uint8_t{0xFF} : static_cast<std::uint8_t>(v);
}
[[nodiscard]] constexpr std::uint16_t saturateToUint16(std::uint64_t v) noexcept {
    return v > 0xFFFFu ? std::uint16_t{0xFFFF} : static_cast<std::uint16_t>(v);
}

/// FC_CAN: the flight controller's own CAN controller, as its bus reports it (hal::BusCounters).
struct FcCanRaw {
    std::uint8_t errorState = 0;     ///< hal::BusErrorState: 0 active, 1 warning, 2 passive, 3 bus-off
    std::uint8_t txErrorCount = 0;   ///< transmit error counter (TEC) now
    std::uint8_t rxErrorCount = 0;   ///< receive error counter (REC) now
    std::uint8_t busOffEntries = 0;  ///< times the controller went bus-off since start, saturating
    std::uint8_t txTimedOut = 0;     ///< frames dropped unsent at their deadline since start, saturating
    std::uint8_t rxFramesLost = 0;   ///< frames lost to a full receive queue since start, saturating
    friend constexpr bool operator==(const FcCanRaw&, const FcCanRaw&) noexcept = default;
};

/// FC_CAN content from a bus's counters.
[[nodiscard]] constexpr FcCanRaw fcCanFromCounters(const hal::BusCounters& c) noexcept {
    return FcCanRaw{static_cast<std::uint8_t>(c.errorState), c.txErrorCount,
                    c.rxErrorCount,                          saturateToUint8(c.busOffEntries),
                    saturateToUint8(c.txTimedOut),           saturateToUint8(c.rxOverflows)};
}

/// FC_E2E content from receiver counts (e.g. the sum of all the FC's receivers, see accumulate()).
/// Initial frames are not reported; framesLost neither (okSomeLost counts the events).
[[nodiscard]] constexpr FcE2eRaw fcE2eFromCounters(const E2eCounters& c) noexcept {
    return FcE2eRaw{saturateToUint8(c.ok),           saturateToUint8(c.repeated),
                    saturateToUint8(c.okSomeLost),   saturateToUint8(c.wrongSequence),
                    saturateToUint8(c.wrongCrc),     saturateToUint8(c.wrongLength)};
}

// ---- byte helpers ----------------------------------------------------------------------------------
namespace detail {
[[nodiscard]] constexpr hal::CanFrame blankFrame(std::uint32_t id) noexcept {
    hal::CanFrame f{};
    f.id = id;
    f.dlc = kFrameDlc;
    return f;
}
/// True when `f` has the shape of frame `id`: standard format, that ID, DLC 8.
[[nodiscard]] constexpr bool isFrame(const hal::CanFrame& f, std::uint32_t id) noexcept {
    return !f.extended && f.id == id && f.dlc == kFrameDlc;
}
constexpr void putU16(hal::CanFrame& f, std::size_t at, std::uint16_t v) noexcept {
    f.data[at] = static_cast<std::uint8_t>(v & 0xFFu);
    f.data[at + 1] = static_cast<std::uint8_t>(v >> 8);
}
constexpr void putI16(hal::CanFrame& f, std::size_t at, std::int16_t v) noexcept {
    putU16(f, at, static_cast<std::uint16_t>(v));  // two's complement, well defined since C++20
}
[[nodiscard]] constexpr std::uint16_t getU16(const hal::CanFrame& f, std::size_t at) noexcept {
    return static_cast<std::uint16_t>(f.data[at] | (f.data[at + 1] << 8));
}
[[nodiscard]] constexpr std::int16_t getI16(const hal::CanFrame& f, std::size_t at) noexcept {
    return static_cast<std::int16_t>(getU16(f, at));
}

/// A three-signal frame of `id` with `value` in bytes 0-5, protected with `counter`. One function
/// for every three-signal frame (not one per ID), so a node that sends several shares its code.
[[nodiscard]] constexpr hal::CanFrame packTriple(std::uint32_t id, const std::array<std::int16_t, 3>& value,
                                                 std::uint8_t counter) noexcept {
    hal::CanFrame f = blankFrame(id);
    for (std::size_t i = 0; i < 3; ++i) putI16(f, 2 * i, value[i]);
    e2eProtect(f, counter);
    return f;
}
template <std::uint32_t Id>
[[nodiscard]] constexpr hal::CanFrame packInt16x3(const Int16x3Raw<Id>& raw, std::uint8_t counter) noexcept {
    return packTriple(Id, raw.value, counter);
}
template <std::uint32_t Id>
[[nodiscard]] constexpr std::optional<Int16x3Raw<Id>> unpackInt16x3(const hal::CanFrame& f) noexcept {
    if (!isFrame(f, Id)) return std::nullopt;
    Int16x3Raw<Id> raw{};
    for (std::size_t i = 0; i < 3; ++i) raw.value[i] = getI16(f, 2 * i);
    return raw;
}
}  // namespace detail

// ---- ARM_CMD (0x080) -------------------------------------------------------------------------------
[[nodiscard]] constexpr hal::CanFrame packArmCommand(const ArmCommandRaw& raw, std::uint8_t counter) noexcept {
    hal::CanFrame f = detail::blankFrame(kArmCommandId);
    f.data[0] = raw.request;
    e2eProtect(f, counter);
    return f;
}
[[nodiscard]] constexpr hal::CanFrame packArmCommand(ArmRequest request, std::uint8_t counter) noexcept {
    return packArmCommand(ArmCommandRaw{static_cast<std::uint8_t>(request)}, counter);
}
[[nodiscard]] constexpr std::optional<ArmCommandRaw> unpackArmCommand(const hal::CanFrame& f) noexcept {
    if (!detail::isFrame(f, kArmCommandId)) return std::nullopt;
    return ArmCommandRaw{f.data[0]};
}
/// The command an ARM_CMD frame carries, or nullopt when it is not a valid one: wrong shape, byte 0
/// other than 0 or 1, a non-zero byte among 1-5 or a non-zero flag nibble. (CRC and counter are the
/// receiver's to check first.)
[[nodiscard]] constexpr std::optional<ArmRequest> armRequestOf(const hal::CanFrame& f) noexcept {
    if (!detail::isFrame(f, kArmCommandId) || f.data[0] > 1 || e2eFlagsOf(f) != 0) return std::nullopt;
    for (std::size_t i = 1; i <= 5; ++i)
        if (f.data[i] != 0) return std::nullopt;
    return static_cast<ArmRequest>(f.data[0]);
}

// ---- MOMENT_CMD (0x100) ----------------------------------------------------------------------------
[[nodiscard]] constexpr hal::CanFrame packMomentCommand(const MomentCommandRaw& raw, std::uint8_t counter) noexcept {
    hal::CanFrame f = detail::blankFrame(kMomentCommandId);
    for (std::size_t i = 0; i < 3; ++i) detail::putI16(f, 2 * i, raw.moment[i]);
    f.data[kE2eCounterByte] = static_cast<std::uint8_t>((raw.saturated & 0x07u) << 4);
    e2eProtect(f, counter);
    return f;
}
[[nodiscard]] constexpr std::optional<MomentCommandRaw> unpackMomentCommand(const hal::CanFrame& f) noexcept {
    if (!detail::isFrame(f, kMomentCommandId)) return std::nullopt;
    MomentCommandRaw raw{};
    for (std::size_t i = 0; i < 3; ++i) raw.moment[i] = detail::getI16(f, 2 * i);
    raw.saturated = static_cast<std::uint8_t>(e2eFlagsOf(f) & 0x07u);
    return raw;
}

/// Per-axis actuator limits as the encoder uses them: lo(i) <= moment(i) <= hi(i) [N m].
template <class T>
struct MomentLimits {
    math::Vec3<T> lo, hi;
    /// x limited to the limits (per axis).
    [[nodiscard]] math::Vec3<T> clamp(const math::Vec3<T>& x) const noexcept {
        math::Vec3<T> y;
        for (Eigen::Index i = 0; i < 3; ++i) y(i) = math::clamp(x(i), lo(i), hi(i));
        return y;
    }
};

/// Limits from |moment(i)| <= limit(i) [N m]. A limit at or above the frame's range (3.2767 N m)
/// means the frame's range (-3.2768 ... 3.2767); a limit <= 0 (or NaN) holds the axis at zero.
template <class T>
[[nodiscard]] MomentLimits<T> momentLimits(const math::Vec3<T>& limit) noexcept {
    MomentLimits<T> m;
    for (Eigen::Index i = 0; i < 3; ++i) {
        const T l = limit(i);
        if (!(l < kMomentFrameHi<T>) && l == l) {  // at or beyond the frame's range
            m.hi(i) = kMomentFrameHi<T>;
            m.lo(i) = kMomentFrameLo<T>;
        } else {
            m.hi(i) = T(0) < l ? l : T(0);
            m.lo(i) = -m.hi(i);
        }
    }
    return m;
}

/// The frame's whole range as limits.
template <class T>
[[nodiscard]] MomentLimits<T> momentFrameRange() noexcept {
    return {math::Vec3<T>::Constant(kMomentFrameLo<T>), math::Vec3<T>::Constant(kMomentFrameHi<T>)};
}

/// Moments [N m] in the controller's scalar to raw, each limited to its actuator limit: a moment
/// beyond it is clamped and its saturated flag set. Uses only the scalar's own multiply and rounding.
template <class T>
[[nodiscard]] MomentCommandRaw scaleMomentCommand(const math::Vec3<T>& moment, const MomentLimits<T>& limits) noexcept {
    MomentCommandRaw raw{};
    constexpr T scale(kMomentRawPerNm);
    for (Eigen::Index i = 0; i < 3; ++i) {
        bool clamped = false;
        raw.moment[static_cast<std::size_t>(i)] = toScaledInt16(T(moment(i)), scale, limits.lo(i), limits.hi(i), clamped);
        if (clamped) raw.saturated = static_cast<std::uint8_t>(raw.saturated | (1u << static_cast<unsigned>(i)));
    }
    return raw;
}

/// MOMENT_CMD from moments [N m] within the frame's range (values beyond saturate and set their flag).
template <class T>
[[nodiscard]] hal::CanFrame encodeMomentCommand(const math::Vec3<T>& moment, std::uint8_t counter) noexcept {
    return packMomentCommand(scaleMomentCommand(moment, momentFrameRange<T>()), counter);
}
/// The same with actuator limits.
template <class T>
[[nodiscard]] hal::CanFrame encodeMomentCommand(const math::Vec3<T>& moment, std::uint8_t counter,
                                                const MomentLimits<T>& limits) noexcept {
    return packMomentCommand(scaleMomentCommand(moment, limits), counter);
}

/// Raw moment signal to N m.
[[nodiscard]] constexpr double momentFromRaw(std::int16_t raw) noexcept { return physicalOf<double>(raw, kMomentLsb); }

// ---- ATTITUDE (0x110), RATES (0x111), SETPOINT (0x120), TELEM_S/_ETA/_SDOT (0x300-0x302) ---------
[[nodiscard]] constexpr hal::CanFrame packAttitude(const AttitudeRaw& raw, std::uint8_t counter) noexcept {
    return detail::packInt16x3(raw, counter);
}
[[nodiscard]] constexpr std::optional<AttitudeRaw> unpackAttitude(const hal::CanFrame& f) noexcept {
    return detail::unpackInt16x3<kAttitudeId>(f);
}
[[nodiscard]] constexpr hal::CanFrame packRates(const RatesRaw& raw, std::uint8_t counter) noexcept {
    return detail::packInt16x3(raw, counter);
}
[[nodiscard]] constexpr std::optional<RatesRaw> unpackRates(const hal::CanFrame& f) noexcept {
    return detail::unpackInt16x3<kRatesId>(f);
}
[[nodiscard]] constexpr hal::CanFrame packSetpoint(const SetpointRaw& raw, std::uint8_t counter) noexcept {
    return detail::packInt16x3(raw, counter);
}
[[nodiscard]] constexpr std::optional<SetpointRaw> unpackSetpoint(const hal::CanFrame& f) noexcept {
    return detail::unpackInt16x3<kSetpointId>(f);
}
[[nodiscard]] constexpr hal::CanFrame packTelemS(const TelemSRaw& raw, std::uint8_t counter) noexcept {
    return detail::packInt16x3(raw, counter);
}
[[nodiscard]] constexpr std::optional<TelemSRaw> unpackTelemS(const hal::CanFrame& f) noexcept {
    return detail::unpackInt16x3<kTelemSId>(f);
}
[[nodiscard]] constexpr hal::CanFrame packTelemEta(const TelemEtaRaw& raw, std::uint8_t counter) noexcept {
    return detail::packInt16x3(raw, counter);
}
[[nodiscard]] constexpr std::optional<TelemEtaRaw> unpackTelemEta(const hal::CanFrame& f) noexcept {
    return detail::unpackInt16x3<kTelemEtaId>(f);
}
[[nodiscard]] constexpr hal::CanFrame packTelemSdot(const TelemSdotRaw& raw, std::uint8_t counter) noexcept {
    return detail::packInt16x3(raw, counter);
}
[[nodiscard]] constexpr std::optional<TelemSdotRaw> unpackTelemSdot(const hal::CanFrame& f) noexcept {
    return detail::unpackInt16x3<kTelemSdotId>(f);
}
[[nodiscard]] constexpr hal::CanFrame packFcTarget(const FcTargetRaw& raw, std::uint8_t counter) noexcept {
    return detail::packInt16x3(raw, counter);
}
[[nodiscard]] constexpr std::optional<FcTargetRaw> unpackFcTarget(const hal::CanFrame& f) noexcept {
    return detail::unpackInt16x3<kFcTargetId>(f);
}

namespace detail {
/// Three physical values in T scaled by RawPer raw units per unit (toScaledInt16 each, the limits
/// folded at compile time); bit i of `mask` is set when value i was clamped. One function per
/// scalar and scale, not per frame: the encoders of frames with the same scale share it.
template <std::int32_t RawPer, class T>
[[nodiscard]] std::array<std::int16_t, 3> scaleTriple(const math::Vec3<T>& v, std::uint8_t& mask) noexcept {
    constexpr T scale = T(RawPer);
    constexpr T hi = T(std::numeric_limits<std::int16_t>::max()) / scale;
    constexpr T lo = T(std::numeric_limits<std::int16_t>::min()) / scale;
    std::array<std::int16_t, 3> raw{};
    mask = 0;
    for (Eigen::Index i = 0; i < 3; ++i) {
        bool clamped = false;
        raw[static_cast<std::size_t>(i)] = toScaledInt16(T(v(i)), scale, lo, hi, clamped);
        if (clamped) mask = static_cast<std::uint8_t>(mask | (1u << static_cast<unsigned>(i)));
    }
    return raw;
}
}  // namespace detail

/// Physical three-signal frame content in T (SI units) to raw at RawPer raw units per unit (e.g.
/// kRateRawPerRadPerS), saturating each axis (as toScaledInt16); bit i of the returned mask is set
/// when axis i was clamped.
template <std::uint32_t Id, std::int32_t RawPer, class T>
[[nodiscard]] Int16x3Raw<Id> scaleInt16x3(const math::Vec3<T>& v, std::uint8_t* clampedMask = nullptr) noexcept {
    std::uint8_t mask = 0;
    const Int16x3Raw<Id> raw{detail::scaleTriple<RawPer>(v, mask)};
    if (clampedMask != nullptr) *clampedMask = mask;
    return raw;
}

/// ATTITUDE from (phi, theta, psi) [rad]; psi is wrapped into [-pi, pi) first.
template <class T>
[[nodiscard]] hal::CanFrame encodeAttitude(const math::Vec3<T>& euler, std::uint8_t counter) noexcept {
    math::Vec3<T> e = euler;
    e(2) = wrapPi(T(e(2)));
    return packAttitude(scaleInt16x3<kAttitudeId, kAttitudeRawPerRad>(e), counter);
}
/// RATES from (P, Q, R) [rad/s].
template <class T>
[[nodiscard]] hal::CanFrame encodeRates(const math::Vec3<T>& pqr, std::uint8_t counter) noexcept {
    return packRates(scaleInt16x3<kRatesId, kRateRawPerRadPerS>(pqr), counter);
}
/// SETPOINT from (phi0, theta0, psi0) [rad].
template <class T>
[[nodiscard]] hal::CanFrame encodeSetpoint(const math::Vec3<T>& target, std::uint8_t counter) noexcept {
    return packSetpoint(scaleInt16x3<kSetpointId, kSetpointRawPerRad>(target), counter);
}
/// TELEM_S from the sliding variables S [rad/s].
template <class T>
[[nodiscard]] hal::CanFrame encodeTelemS(const math::Vec3<T>& s, std::uint8_t counter) noexcept {
    return packTelemS(scaleInt16x3<kTelemSId, kSlidingRawPerRadPerS>(s), counter);
}
/// TELEM_ETA from the fuzzy bounds eta [rad/s^2].
template <class T>
[[nodiscard]] hal::CanFrame encodeTelemEta(const math::Vec3<T>& eta, std::uint8_t counter) noexcept {
    return packTelemEta(scaleInt16x3<kTelemEtaId, kEtaRawPerRadPerS2>(eta), counter);
}
/// TELEM_SDOT from the Sdot estimate the fuzzy bound received [rad/s^2].
template <class T>
[[nodiscard]] hal::CanFrame encodeTelemSdot(const math::Vec3<T>& sdot, std::uint8_t counter) noexcept {
    return packTelemSdot(scaleInt16x3<kTelemSdotId, kSdotRawPerRadPerS2>(sdot), counter);
}
/// FC_TARGET from the controller's target (phi0, theta0, psi0) [rad].
template <class T>
[[nodiscard]] hal::CanFrame encodeFcTarget(const math::Vec3<T>& target, std::uint8_t counter) noexcept {
    return packFcTarget(scaleInt16x3<kFcTargetId, kTargetRawPerRad>(target), counter);
}
/// The three signals of a frame in physical units, raw * lsb (see physicalOf).
template <class T, std::uint32_t Id>
[[nodiscard]] math::Vec3<T> physicalOf(const Int16x3Raw<Id>& raw, double lsb) noexcept {
    return math::Vec3<T>(physicalOf<T>(raw.value[0], lsb), physicalOf<T>(raw.value[1], lsb),
                         physicalOf<T>(raw.value[2], lsb));
}

// ---- IMU_GYRO (0x112), IMU_ACCEL (0x113), MAG (0x114) ----------------------------------------------
namespace detail {
template <std::uint32_t Id>
[[nodiscard]] constexpr hal::CanFrame packSensor(const SensorRaw<Id>& raw, std::uint8_t counter) noexcept {
    hal::CanFrame f = blankFrame(Id);
    for (std::size_t i = 0; i < 3; ++i) putI16(f, 2 * i, raw.value[i]);
    f.data[kE2eCounterByte] = static_cast<std::uint8_t>((raw.clipped & 0x07u) << 4);
    e2eProtect(f, counter);
    return f;
}
template <std::uint32_t Id>
[[nodiscard]] constexpr std::optional<SensorRaw<Id>> unpackSensor(const hal::CanFrame& f) noexcept {
    if (!isFrame(f, Id)) return std::nullopt;
    SensorRaw<Id> raw{};
    for (std::size_t i = 0; i < 3; ++i) raw.value[i] = getI16(f, 2 * i);
    raw.clipped = static_cast<std::uint8_t>(e2eFlagsOf(f) & 0x07u);
    return raw;
}
/// Three physical values in T to a sensor frame's raw at RawPer units per unit; an axis clamped to
/// the frame's range gets its clip flag, beside the ones the sender gives (`clipped`).
template <std::uint32_t Id, std::int32_t RawPer, class T>
[[nodiscard]] SensorRaw<Id> scaleSensor(const math::Vec3<T>& v, std::uint8_t clipped) noexcept {
    std::uint8_t mask = 0;
    SensorRaw<Id> raw{scaleTriple<RawPer>(v, mask), 0};
    raw.clipped = static_cast<std::uint8_t>((mask | clipped) & 0x07u);
    return raw;
}
[[nodiscard]] inline math::Vec3<float> vec3Of(const std::array<float, 3>& a) noexcept {
    return math::Vec3<float>(a[0], a[1], a[2]);
}
template <std::uint32_t Id>
[[nodiscard]] constexpr std::array<float, 3> floatsOf(const SensorRaw<Id>& raw, double lsb) noexcept {
    return {physicalOf<float>(raw.value[0], lsb), physicalOf<float>(raw.value[1], lsb),
            physicalOf<float>(raw.value[2], lsb)};
}
}  // namespace detail

[[nodiscard]] constexpr hal::CanFrame packImuGyro(const ImuGyroRaw& raw, std::uint8_t counter) noexcept {
    return detail::packSensor(raw, counter);
}
[[nodiscard]] constexpr std::optional<ImuGyroRaw> unpackImuGyro(const hal::CanFrame& f) noexcept {
    return detail::unpackSensor<kImuGyroId>(f);
}
[[nodiscard]] constexpr hal::CanFrame packImuAccel(const ImuAccelRaw& raw, std::uint8_t counter) noexcept {
    return detail::packSensor(raw, counter);
}
[[nodiscard]] constexpr std::optional<ImuAccelRaw> unpackImuAccel(const hal::CanFrame& f) noexcept {
    return detail::unpackSensor<kImuAccelId>(f);
}
[[nodiscard]] constexpr hal::CanFrame packMag(const MagRaw& raw, std::uint8_t counter) noexcept {
    return detail::packSensor(raw, counter);
}
[[nodiscard]] constexpr std::optional<MagRaw> unpackMag(const hal::CanFrame& f) noexcept {
    return detail::unpackSensor<kMagId>(f);
}

/// IMU_GYRO from (p, q, r) [rad/s] in T; `clipped` (bits 0-2) are the axes the sensor reported at
/// its range's end. Values beyond the frame's +-32.767 rad/s saturate and set their flag too.
template <class T>
[[nodiscard]] hal::CanFrame encodeImuGyro(const math::Vec3<T>& radS, std::uint8_t counter,
                                          std::uint8_t clipped = 0) noexcept {
    return packImuGyro(detail::scaleSensor<kImuGyroId, kImuGyroRawPerRadPerS>(radS, clipped), counter);
}
/// IMU_ACCEL from the specific force (ax, ay, az) [m/s^2] in T (level at rest: (0, 0, -g)).
template <class T>
[[nodiscard]] hal::CanFrame encodeImuAccel(const math::Vec3<T>& mS2, std::uint8_t counter,
                                           std::uint8_t clipped = 0) noexcept {
    return packImuAccel(detail::scaleSensor<kImuAccelId, kImuAccelRawPerMPerS2>(mS2, clipped), counter);
}
/// MAG from the flux density (bx, by, bz) [gauss] in T.
template <class T>
[[nodiscard]] hal::CanFrame encodeMag(const math::Vec3<T>& gauss, std::uint8_t counter,
                                      std::uint8_t clipped = 0) noexcept {
    return packMag(detail::scaleSensor<kMagId, kMagRawPerGauss>(gauss, clipped), counter);
}
/// The same from a hal::ImuSample's / hal::MagSample's arrays (float, SI units).
[[nodiscard]] inline hal::CanFrame encodeImuGyro(const std::array<float, 3>& radS, std::uint8_t counter,
                                                 std::uint8_t clipped = 0) noexcept {
    return encodeImuGyro(detail::vec3Of(radS), counter, clipped);
}
[[nodiscard]] inline hal::CanFrame encodeImuAccel(const std::array<float, 3>& mS2, std::uint8_t counter,
                                                  std::uint8_t clipped = 0) noexcept {
    return encodeImuAccel(detail::vec3Of(mS2), counter, clipped);
}
[[nodiscard]] inline hal::CanFrame encodeMag(const std::array<float, 3>& gauss, std::uint8_t counter,
                                             std::uint8_t clipped = 0) noexcept {
    return encodeMag(detail::vec3Of(gauss), counter, clipped);
}

/// A sensor frame's signals in physical units as float, raw * LSB: [rad/s], [m/s^2], [gauss].
[[nodiscard]] constexpr std::array<float, 3> physicalOf(const ImuGyroRaw& raw) noexcept {
    return detail::floatsOf(raw, kImuGyroLsb);
}
[[nodiscard]] constexpr std::array<float, 3> physicalOf(const ImuAccelRaw& raw) noexcept {
    return detail::floatsOf(raw, kImuAccelLsb);
}
[[nodiscard]] constexpr std::array<float, 3> physicalOf(const MagRaw& raw) noexcept {
    return detail::floatsOf(raw, kMagLsb);
}
/// The IMU sample an IMU_GYRO + IMU_ACCEL pair (same alive counter) carries, stamped `stampUs`.
[[nodiscard]] constexpr hal::ImuSample imuSampleOf(const ImuGyroRaw& gyro, const ImuAccelRaw& accel,
                                                   std::uint64_t stampUs) noexcept {
    return hal::ImuSample{physicalOf(gyro), physicalOf(accel), stampUs};
}
/// The magnetometer sample a MAG frame carries, stamped `stampUs`.
[[nodiscard]] constexpr hal::MagSample magSampleOf(const MagRaw& mag, std::uint64_t stampUs) noexcept {
    return hal::MagSample{physicalOf(mag), stampUs};
}

// ---- FC_STATUS (0x200) -----------------------------------------------------------------------------
[[nodiscard]] constexpr hal::CanFrame packFcStatus(const FcStatusRaw& raw, std::uint8_t counter) noexcept {
    hal::CanFrame f = detail::blankFrame(kFcStatusId);
    f.data[0] = raw.mode;
    f.data[1] = raw.faults;
    detail::putU16(f, 2, raw.loopOverruns);
    detail::putU16(f, 4, raw.sensorFramesRejected);
    e2eProtect(f, counter);
    return f;
}
[[nodiscard]] constexpr std::optional<FcStatusRaw> unpackFcStatus(const hal::CanFrame& f) noexcept {
    if (!detail::isFrame(f, kFcStatusId)) return std::nullopt;
    return FcStatusRaw{f.data[0], f.data[1], detail::getU16(f, 2), detail::getU16(f, 4)};
}

// ---- FC_E2E (0x201) --------------------------------------------------------------------------------
[[nodiscard]] constexpr hal::CanFrame packFcE2e(const FcE2eRaw& raw, std::uint8_t counter) noexcept {
    hal::CanFrame f = detail::blankFrame(kFcE2eId);
    f.data[0] = raw.ok;
    f.data[1] = raw.repeated;
    f.data[2] = raw.okSomeLost;
    f.data[3] = raw.wrongSequence;
    f.data[4] = raw.wrongCrc;
    f.data[5] = raw.wrongLength;
    e2eProtect(f, counter);
    return f;
}
[[nodiscard]] constexpr std::optional<FcE2eRaw> unpackFcE2e(const hal::CanFrame& f) noexcept {
    if (!detail::isFrame(f, kFcE2eId)) return std::nullopt;
    return FcE2eRaw{f.data[0], f.data[1], f.data[2], f.data[3], f.data[4], f.data[5]};
}

// ---- FC_HEALTH (0x202) -----------------------------------------------------------------------------
[[nodiscard]] constexpr hal::CanFrame packFcHealth(const FcHealthRaw& raw, std::uint8_t counter) noexcept {
    hal::CanFrame f = detail::blankFrame(kFcHealthId);
    f.data[0] = raw.setpointsNonFinite;
    f.data[1] = raw.setpointsPitchAtLimit;
    f.data[2] = raw.setpointsOutOfRange;
    f.data[3] = raw.nonFiniteTicks;
    detail::putU16(f, 4, raw.saturatedFrames);
    e2eProtect(f, counter);
    return f;
}
[[nodiscard]] constexpr std::optional<FcHealthRaw> unpackFcHealth(const hal::CanFrame& f) noexcept {
    if (!detail::isFrame(f, kFcHealthId)) return std::nullopt;
    return FcHealthRaw{f.data[0], f.data[1], f.data[2], f.data[3], detail::getU16(f, 4)};
}

// ---- FC_CAN (0x204) --------------------------------------------------------------------------------
[[nodiscard]] constexpr hal::CanFrame packFcCan(const FcCanRaw& raw, std::uint8_t counter) noexcept {
    hal::CanFrame f = detail::blankFrame(kFcCanId);
    f.data[0] = raw.errorState;
    f.data[1] = raw.txErrorCount;
    f.data[2] = raw.rxErrorCount;
    f.data[3] = raw.busOffEntries;
    f.data[4] = raw.txTimedOut;
    f.data[5] = raw.rxFramesLost;
    e2eProtect(f, counter);
    return f;
}
[[nodiscard]] constexpr std::optional<FcCanRaw> unpackFcCan(const hal::CanFrame& f) noexcept {
    if (!detail::isFrame(f, kFcCanId)) return std::nullopt;
    return FcCanRaw{f.data[0], f.data[1], f.data[2], f.data[3], f.data[4], f.data[5]};
}

}  // namespace fsmc::can
