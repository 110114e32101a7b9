// Raw inertial and magnetic samples (the flight controller's own estimate of attitude is made from
// these: firmware/include/fsmc/estimation/). SI units, body frame (x forward, y right, z down, the
// paper's and DroneCAN's), as the sensor reports them after its own scaling: the FC corrects none
// of the sensor's errors but the gyro bias it estimates.
#pragma once

#include <array>
#include <cstdint>

namespace fsmc::hal {

/// One IMU sample: the gyro's and the accelerometer's latest output.
struct ImuSample {
    std::array<float, 3> gyro{};   ///< angular rate p, q, r [rad/s]
    /// Specific force (what an accelerometer measures: acceleration minus gravity) [m/s^2]; level
    /// and at rest it is (0, 0, -g).
    std::array<float, 3> accel{};
    std::uint64_t stampUs = 0;  ///< time of the measurement on the loop's clock [µs]
};

/// One magnetometer sample.
struct MagSample {
    std::array<float, 3> field{};  ///< magnetic flux density [gauss] (DroneCAN's unit; 1 G = 100 µT)
    std::uint64_t stampUs = 0;     ///< time of the measurement on the loop's clock [µs]
};

/// Raw inertial source (an IMU on SPI on the board, the simulated sensors on the host).
class ImuSensor {
public:
    virtual ~ImuSensor() = default;
    /// The IMU sample not read yet into `out`; false when there is none (not yet, or failed).
    virtual bool readImu(ImuSample& out) noexcept = 0;
    /// The magnetometer sample not read yet into `out`; false when there is none (it runs slower).
    virtual bool readMag(MagSample& out) noexcept = 0;

protected:
    ImuSensor() = default;
    ImuSensor(const ImuSensor&) = default;
    ImuSensor& operator=(const ImuSensor&) = default;
};

}  // namespace fsmc::hal
