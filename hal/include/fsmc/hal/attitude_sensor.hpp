// Attitude and body-rate source of the loop (an AHRS on the board, the simulated plant on the host).
#pragma once

#include <array>
#include <cstdint>

namespace fsmc::hal {

/// One attitude estimate, SI units. Euler angles in the ZYX (yaw-pitch-roll) convention.
struct AttitudeSample {
    float phi = 0.0f;    ///< bank [rad]
    float theta = 0.0f;  ///< pitch [rad], (-pi/2, pi/2)
    float psi = 0.0f;    ///< heading [rad]
    float p = 0.0f;      ///< roll rate [rad/s]
    float q = 0.0f;      ///< pitch rate [rad/s]
    float r = 0.0f;      ///< yaw rate [rad/s]
    std::uint64_t stampUs = 0;  ///< time of the measurement on the loop's clock [µs]
};

/// A sample as Q16 raw values (2^-16 rad, 2^-16 rad/s), for a sensor whose estimate is Q16
/// already (the FC's estimator): the loop of a Q16 law takes it without the float round trip.
struct AttitudeSampleQ16 {
    std::array<std::int32_t, 3> euler{};  ///< phi, theta, psi [2^-16 rad]
    std::array<std::int32_t, 3> rates{};  ///< p, q, r [2^-16 rad/s]
    std::uint64_t stampUs = 0;            ///< as AttitudeSample::stampUs
};

/// What readQ16() gave.
enum class Q16Read : std::uint8_t {
    UseFloat,  ///< no Q16 sample here (or none a float carries exactly): call read()
    None,      ///< no sample, as read() returning false
    Sample,    ///< `out` holds it, the values read() would give exactly (each |raw| < 2^24)
};

class AttitudeSensor {
public:
    virtual ~AttitudeSensor() = default;
    /// Latest sample into `out`; false when the sensor has none (not yet, or failed).
    virtual bool read(AttitudeSample& out) noexcept = 0;
    /// The latest sample in Q16 when the sensor has it so and a float carries it exactly (then
    /// the same as read() converted to Q16, bit for bit); UseFloat by default.
    virtual Q16Read readQ16(AttitudeSampleQ16& out) noexcept {
        (void)out;
        return Q16Read::UseFloat;
    }

protected:
    AttitudeSensor() = default;
    AttitudeSensor(const AttitudeSensor&) = default;
    AttitudeSensor& operator=(const AttitudeSensor&) = default;
};

}  // namespace fsmc::hal
