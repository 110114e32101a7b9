// The fsmc-protocol node's settings in ticks (FcNodeConfig; fcNodeConfig() in fc_config.hpp makes
// them from an FcConfig) and what both nodes and the configuration share: the sensor source
// (SensorSource) and the estimator's fault bit in FC_STATUS (kEstimatorFault).
#pragma once

#include "fsmc/estimation/estimator_config.hpp"
#include "fsmc/loop/attitude_loop.hpp"

#include <cstdint>

namespace fsmc::node {

/// What the flight controller flies on (config.json `sensors`).
enum class SensorSource : std::uint8_t {
    /// A ready attitude and body rates (ATTITUDE + RATES, or ahrs.Solution): the paper's full-state
    /// feedback, the default for the paper's reproduction.
    State,
    /// Raw IMU and magnetometer samples (IMU_GYRO + IMU_ACCEL and MAG, or ahrs.RawIMU and
    /// ahrs.MagneticFieldStrength2): the FC's own estimator (estimation/) makes the attitude.
    Imu,
};

/// FC_STATUS faults bit 7 (can::fault's reserved bit) and NodeStatus vendor_specific_status_code
/// bit 7: the estimator reported a fault other than aligning since the last status (sensors imu:
/// estimation::kEst*; which one: EstimatedAttitude::faults(), the node's counters, on DroneCAN a
/// LogMessage per bit). With a fail-safe one (kEstFailsafeFaults) the loop has no attitude: zero
/// moments, mode FAILSAFE when armed.
inline constexpr std::uint8_t kEstimatorFault = 1u << 7;

/// The node's settings in ticks; fcNodeConfig() (fc_config.hpp) derives them from an FcConfig.
struct FcNodeConfig {
    std::uint64_t periodNs = 1'000'000;    ///< the control period the caller ticks at [ns]
    std::uint32_t statusDivider = 100;     ///< FC_STATUS, FC_E2E, FC_HEALTH, FC_CAN, FC_TARGET every N ticks (10 Hz at 1 kHz)
    std::uint32_t telemetryDivider = 10;   ///< TELEM_* every N ticks (100 Hz at 1 kHz); 0 = never
    bool armAtStart = false;               ///< a real FC starts disarmed
    std::uint8_t maxDeltaCounter = 2;      ///< E2E: largest counter step accepted on periodic frames
    std::uint32_t sensorTimeoutTicks = 3;  ///< a sample older than this many ticks is not used
    /// The status and telemetry frames must be on the wire within this of being sent [µs]
    /// (CanBus::sendBy; fcNodeConfig: ten periods, so a queue behind a bus-off holds no more than
    /// 10 ms of them); 0: no deadline.
    std::uint32_t frameDeadlineUs = 0;
    loop::LoopConfig loop{};               ///< the loop's actuator limits and command deadline
    /// What the loop flies on: ATTITUDE + RATES (State) or the estimate from IMU_GYRO + IMU_ACCEL
    /// and MAG (Imu); the other protocol's sensor frames are ignored and counted.
    SensorSource sensors = SensorSource::State;
    estimation::EstimatorConfig estimator{};  ///< the estimator's settings (sensors Imu)
    double imuPeriodS = 0.001;                ///< the IMU's sample period [s]: one pair per tick (dt)
};

}  // namespace fsmc::node
