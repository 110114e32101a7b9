// Simulation clock, attitude sensor and raw IMU / magnetometer of the host HAL: the simulator sets the time and publishes
// the plant's attitude; the loop reads them through the ordinary Clock and AttitudeSensor interfaces.
#pragma once

#include "fsmc/hal/attitude_sensor.hpp"
#include "fsmc/hal/clock.hpp"
#include "fsmc/hal/imu.hpp"

#include <cstdint>

namespace fsmc::hal::host {

/// Simulation clock: time is whatever the simulator says it is.
class SimClock final : public Clock {
public:
    [[nodiscard]] std::uint64_t nowMicros() const noexcept override { return now_; }
    void set(std::uint64_t us) noexcept { now_ = us; }

private:
    std::uint64_t now_ = 0;
};

/// Attitude sensor fed by the simulator: it publishes, the loop reads the latest sample.
class SimAttitudeSensor final : public AttitudeSensor {
public:
    void publish(const AttitudeSample& s) noexcept {
        sample_ = s;
        fresh_ = true;
    }
    /// Make the next reads fail (a sensor outage) until the next publish.
    void invalidate() noexcept { fresh_ = false; }
    bool read(AttitudeSample& out) noexcept override {
        if (!fresh_) return false;
        out = sample_;
        return true;
    }

private:
    AttitudeSample sample_{};
    bool fresh_ = false;
};

/// Raw IMU and magnetometer fed by the simulator (sensors imu): it publishes each sample, the FC
/// reads each once (readImu / readMag false until the next publish), as a driver's data-ready.
class SimImuSensor final : public ImuSensor {
public:
    void publishImu(const ImuSample& s) noexcept {
        imu_ = s;
        imuFresh_ = true;
    }
    void publishMag(const MagSample& s) noexcept {
        mag_ = s;
        magFresh_ = true;
    }
    bool readImu(ImuSample& out) noexcept override {
        if (!imuFresh_) return false;
        out = imu_;
        imuFresh_ = false;
        return true;
    }
    bool readMag(MagSample& out) noexcept override {
        if (!magFresh_) return false;
        out = mag_;
        magFresh_ = false;
        return true;
    }

private:
    ImuSample imu_{};
    MagSample mag_{};
    bool imuFresh_ = false;
    bool magFresh_ = false;
};

}  // namespace fsmc::hal::host
