// ahrs.RawIMU's latest samples alone: the flight controller's estimator takes rate_gyro_latest and
// accelerometer_latest (six float16) and nothing else of the message, so its decode reads those
// twelve bytes and checks the payload as the generated decoder (types.hpp's AhrsRawIMU through
// codec.hpp's decode) does, without decoding the timestamp, integration_interval, the integrals
// and the covariance (about 210 bytes written per transfer on the M3 for six values).
//
// RawIMU's layout (every field on a byte boundary, little-endian): timestamp uint56 (bytes 0-6),
// integration_interval float32 (7-10), rate_gyro_latest float16[3] (11-16), rate_gyro_integral
// float32[3] (17-28), accelerometer_latest float16[3] (29-34), accelerometer_integral float32[3]
// (35-46), covariance float16[<=36] as the tail array (47-: every whole item that remains).
#pragma once

#include "fsmc/dronecan/codec.hpp"
#include "fsmc/dronecan/dsdl.hpp"
#include "fsmc/dronecan/types.hpp"

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

namespace fsmc::dronecan {

/// The two samples of an ahrs.RawIMU the estimator takes (the generated message's fields).
struct RawImuLatest {
    std::array<float, 3> gyro{};   ///< rate_gyro_latest [rad/s]
    std::array<float, 3> accel{};  ///< accelerometer_latest [m/s^2]
};

inline constexpr std::size_t kRawImuFixedBytes = 47;  ///< the payload before the covariance
inline constexpr std::size_t kRawImuGyroByte = 11;
inline constexpr std::size_t kRawImuAccelByte = 29;

/// decode(payload, AhrsRawIMU&)'s verdict on `payload` and, when None, its rate_gyro_latest and
/// accelerometer_latest into `out` (bit for bit; `out` untouched on an error): Truncated below
/// the 47 fixed bytes, ArrayTooLong for more than 36 covariance items, TrailingBytes for an odd
/// byte after the last whole item (the tail array takes whole float16 only).
[[nodiscard]] constexpr Error decodeRawImuLatest(std::span<const std::uint8_t> payload, RawImuLatest& out) noexcept {
    const std::size_t n = payload.size();
    if (n < kRawImuFixedBytes) return Error::Truncated;
    const std::size_t tail = n - kRawImuFixedBytes;
    if (tail / 2 > AhrsRawIMU::kMaxCovariance) return Error::ArrayTooLong;
    if ((tail & 1u) != 0) return Error::TrailingBytes;
    for (std::size_t i = 0; i < 3; ++i) {
        const std::size_t g = kRawImuGyroByte + 2 * i;
        const std::size_t a = kRawImuAccelByte + 2 * i;
        out.gyro[i] = halfToFloat(static_cast<std::uint16_t>(payload[g] | (payload[g + 1] << 8)));
        out.accel[i] = halfToFloat(static_cast<std::uint16_t>(payload[a] | (payload[a + 1] << 8)));
    }
    return Error::None;
}

}  // namespace fsmc::dronecan
