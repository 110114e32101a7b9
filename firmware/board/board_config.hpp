// The board's compiled-in configuration: the firmware's own defaults (node::FcConfig, the paper's
// scenario and the choices of docs/design-choices.md, the same struct the host programs read from
// config.json), armed at start (the processor-in-the-loop run flies from t = 0), its sensor source
// (the image's: FSMC_FW_SENSORS_IMU), and what only the board has: its watchdog. Change a
// parameter here, or in FcConfig's defaults for every program at once. A protocol's images may fly
// it at their protocol's rate (protocols/<protocol>.hpp: DroneCAN's node::kDronecanPeriodS).
#pragma once

#include "fsmc/node/fc_config.hpp"

#include <cstddef>
#include <cstdint>

// The sensor source is compiled in, an image per choice (firmware/CMakeLists.txt: the variants
// named *-imu set FSMC_FW_SENSORS_IMU=1): 0, a ready attitude (config.json `sensors` "state":
// ATTITUDE + RATES, ahrs.Solution); 1, raw IMU and magnetometer samples and the FC's own estimator
// (`sensors` "imu"). A translation unit without the define (the host's tests) gets the default, state.
#ifndef FSMC_FW_SENSORS_IMU
#define FSMC_FW_SENSORS_IMU 0
#endif
#if FSMC_FW_SENSORS_IMU
/// config.json's name of the image's sensor source (the image's FSMC-SENSORS= text, fsmc-pil's check).
#define FSMC_FW_SENSORS_NAME "imu"
/// FSMC-READY's word for it ("FSMC-READY q16 dronecan imu"); none for state, the default.
#define FSMC_FW_SENSORS_WORDS " imu"
#else
#define FSMC_FW_SENSORS_NAME "state"
#define FSMC_FW_SENSORS_WORDS ""
#endif

namespace fsmc::board {

inline constexpr node::FcConfig kFcConfig = [] {
    node::FcConfig c;
    c.armAtStart = true;
    c.sensors = FSMC_FW_SENSORS_IMU ? node::SensorSource::Imu : node::SensorSource::State;
    return c;
}();

/// Independent-watchdog timeout [ms]: a superloop that stops for this long (a hung tick, a parser
/// that never returns) resets the board. 50 ms = 50 control periods; the LSI's spread makes it
/// 34-94 ms in practice (hal/stm32f4/README.md).
inline constexpr unsigned kWatchdogMs = 50;

/// SysTick's reload in the superloop: a period of 2^18 cycles, 1.56 ms at 168 MHz and 16.4 ms on
/// the HSI's 16 MHz. The idle loop sleeps in WFI and wakes at least this often to reload the
/// watchdog; a measured tick must be shorter than one period.
inline constexpr std::uint32_t kSysTickReload = (1u << 18) - 1u;
static_assert((kSysTickReload + 1u) / 16'000u * 2u < 34u,
              "the idle wake-up must come well within the watchdog's shortest timeout (34 ms) on the HSI");

/// The idle superloop's wake-up rate [Hz] (SysTick's periodic interrupt): with no byte arriving
/// the core sleeps in WFI and wakes this often to reload the watchdog, well within kWatchdogMs.
inline constexpr unsigned kWakeHz = 100;
static_assert(1000u / kWakeHz * 2u < kWatchdogMs, "the idle wake-up must come well within the watchdog timeout");

// ---- MAVLink telemetry on USART2 (firmware/board/telemetry.hpp): a telemetry radio's line.
// The baud rate is compiled in: 57600 (the SiK radios' default, e.g. RFD900 and 3DR/Holybro
// telemetry radios) or 115200 (cmake -DFSMC_TELEMETRY_BAUD=115200, firmware/CMakeLists.txt; the
// radio's serial speed must match).
#ifndef FSMC_TELEMETRY_BAUD
#define FSMC_TELEMETRY_BAUD 57600
#endif

/// The telemetry line's baud rate [bit/s], 8N1: 10 bits a byte, so 5,760 B/s at 57600.
inline constexpr std::uint32_t kTelemetryBaud = FSMC_TELEMETRY_BAUD;
static_assert(kTelemetryBaud == 57600u || kTelemetryBaud == 115200u,
              "FSMC_TELEMETRY_BAUD: a telemetry radio's 57600 or 115200");
/// The telemetry line's receive ring [bytes]: what a ground station sends between two superloop
/// passes (a PARAM_SET is 35 bytes, a COMMAND_LONG 45; 4 ms of the line at 115200 is 46 bytes).
inline constexpr std::size_t kTelemetryRxRingBytes = 256;
/// The telemetry line's transmit ring [bytes]: what the endpoint queues ahead of the line; the TXE
/// interrupt drains it (at 57600, 1 KiB is 178 ms of the line). A packet that does not fit is
/// dropped whole and counted (the endpoint's next message goes out when there is room).
inline constexpr std::size_t kTelemetryTxRingBytes = 1024;

}  // namespace fsmc::board
