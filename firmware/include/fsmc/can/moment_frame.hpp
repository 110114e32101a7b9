// The moment command frame (flight controller -> propeller actuators). Layout, scaling and range
// are documented in docs/can-protocol.md; this file is the one implementation of that table.
//
//   ID 0x100, standard 11-bit, DLC 8, little-endian
//   byte 0-1  l  int16  0.1 mN m/LSB   [-3.2768, 3.2767] N m
//   byte 2-3  m  int16  0.1 mN m/LSB
//   byte 4-5  n  int16  0.1 mN m/LSB
//   byte 6    bits 0-3 alive counter (0..15, +1 per frame), bits 4-6 saturated flags l,m,n, bit 7 0
//   byte 7    CRC-8 SAE J1850, end-to-end protection in the manner of AUTOSAR profile 1 (e2e.hpp)
#pragma once

#include "fsmc/can/e2e.hpp"
#include "fsmc/hal/can.hpp"
#include "fsmc/math/scalar.hpp"

#include <array>
#include <cstdint>
#include <limits>
#include <optional>

namespace fsmc::can {

inline constexpr std::uint32_t kMomentCommandId = 0x100;
inline constexpr std::uint8_t kMomentCommandDlc = 8;
/// Scale of the moment signals: raw = round(moment / kMomentLsb).
inline constexpr double kMomentLsb = 1e-4;            // [N m]
inline constexpr std::int32_t kMomentRawPerNm = 10000;  // 1 / kMomentLsb

/// The frame's content in raw signal units.
struct MomentCommandRaw {
    std::array<std::int16_t, 3> moment{};  ///< l, m, n [0.1 mN m]
    std::uint8_t counter = 0;              ///< alive counter, 0..15
    std::uint8_t saturated = 0;            ///< bit i set: axis i was clamped on encode
    std::uint8_t crc = 0;                  ///< byte 7 as received (encodeMomentCommand computes it)
};

/// Saturate (never wrap) an int32 into int16; sets `clamped`.
[[nodiscard]] constexpr std::int16_t saturateToInt16(std::int32_t v, bool& clamped) noexcept {
    constexpr std::int32_t lo = std::numeric_limits<std::int16_t>::min();
    constexpr std::int32_t hi = std::numeric_limits<std::int16_t>::max();
    clamped = v < lo || v > hi;
    return static_cast<std::int16_t>(v < lo ? lo : (v > hi ? hi : v));
}

/// Pack raw signals into a frame.
[[nodiscard]] constexpr hal::CanFrame packMomentCommand(const MomentCommandRaw& raw) noexcept {
    hal::CanFrame f{};
    f.id = kMomentCommandId;
    f.dlc = kMomentCommandDlc;
    for (std::size_t i = 0; i < 3; ++i) {
        const auto u = static_cast<std::uint16_t>(raw.moment[i]);
        f.data[2 * i] = static_cast<std::uint8_t>(u & 0xFFu);
        f.data[2 * i + 1] = static_cast<std::uint8_t>(u >> 8);
    }
    f.data[6] = static_cast<std::uint8_t>((raw.counter & 0x0Fu) | ((raw.saturated & 0x07u) << 4));
    f.data[7] = raw.crc;
    return f;
}

/// The largest moment magnitudes a frame carries [N m]: +32767 and -32768 LSB.
template <class T>
inline constexpr T kMomentFrameHi = static_cast<T>(32767.0 / kMomentRawPerNm);
template <class T>
inline constexpr T kMomentFrameLo = static_cast<T>(-32768.0 / kMomentRawPerNm);

namespace detail {
/// Encode with per-axis limits lo(i) <= moment(i) <= hi(i) [N m], lo/hi inside the frame's range;
/// a moment beyond its limit is clamped and flagged.
template <class T>
[[nodiscard]] hal::CanFrame encodeMomentLimited(const math::Vec3<T>& moment, std::uint8_t counter,
                                                const math::Vec3<T>& lo, const math::Vec3<T>& hi) noexcept {
    using math::roundToInt32;
    MomentCommandRaw raw{};
    raw.counter = static_cast<std::uint8_t>(counter & 0x0Fu);
    // Limit in N m first, so the scaling multiply cannot leave a narrow scalar's range.
    constexpr T scale(kMomentRawPerNm);
    for (Eigen::Index i = 0; i < 3; ++i) {
        const auto idx = static_cast<std::size_t>(i);
        const T x = moment(i);
        const bool outOfRange = hi(i) < x || x < lo(i);
        const T limited = math::clamp(x, lo(i), hi(i));  // NaN passes through and rounds to 0
        bool clamped = false;
        raw.moment[idx] = saturateToInt16(roundToInt32(T(limited * scale)), clamped);
        if (outOfRange || clamped) raw.saturated = static_cast<std::uint8_t>(raw.saturated | (1u << idx));
    }
    hal::CanFrame f = packMomentCommand(raw);
    e2eProtect(f, raw.counter);
    return f;
}
}  // namespace detail

/// Encode moments [N m] in the controller's scalar type, end-to-end protected (counter, CRC);
/// values beyond the int16 range saturate and set their flag. The conversion uses only the
/// scalar's own multiply and rounding.
template <class T>
[[nodiscard]] hal::CanFrame encodeMomentCommand(const math::Vec3<T>& moment,
                                                std::uint8_t counter) noexcept {
    return detail::encodeMomentLimited<T>(moment, counter, math::Vec3<T>::Constant(kMomentFrameLo<T>),
                                          math::Vec3<T>::Constant(kMomentFrameHi<T>));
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

/// As above with actuator limits: a moment beyond its limit is clamped to it and its saturated
/// flag set.
template <class T>
[[nodiscard]] hal::CanFrame encodeMomentCommand(const math::Vec3<T>& moment, std::uint8_t counter,
                                                const MomentLimits<T>& limits) noexcept {
    return detail::encodeMomentLimited(moment, counter, limits.lo, limits.hi);
}

/// Decode a moment command frame; nullopt when the ID or DLC is not the moment command's.
[[nodiscard]] constexpr std::optional<MomentCommandRaw> decodeMomentCommand(
    const hal::CanFrame& f) noexcept {
    if (f.extended || f.id != kMomentCommandId || f.dlc != kMomentCommandDlc) return std::nullopt;
    MomentCommandRaw raw{};
    for (std::size_t i = 0; i < 3; ++i) {
        const auto u = static_cast<std::uint16_t>(f.data[2 * i] | (f.data[2 * i + 1] << 8));
        raw.moment[i] = static_cast<std::int16_t>(u);
    }
    raw.counter = static_cast<std::uint8_t>(f.data[6] & 0x0Fu);
    raw.saturated = static_cast<std::uint8_t>((f.data[6] >> 4) & 0x07u);
    raw.crc = f.data[7];
    return raw;
}

/// Raw moment signal to N m.
[[nodiscard]] constexpr double momentFromRaw(std::int16_t raw) noexcept {
    return static_cast<double>(raw) * kMomentLsb;
}

}  // namespace fsmc::can
