// The board's own composition flown on the host: the bxCAN image's link (firmware/board/links/
// bxcan.hpp), its protocol header, the bxCAN driver (hal/stm32f4/src/bxcan.cpp) and the flight
// node, compiled for the host with the same sources, against the register-level model of the
// peripheral (bxcan_model.hpp), which puts the frames on the in-process virtual bus where the
// simulated vehicle flies the scenario. QEMU has no bxCAN: this is the test of the real-bus
// image (tests/test_board_bxcan.cpp).
//
// The run is lock-step as the SIL's: at step k the vehicle publishes its sample, the model
// receives it (the driver's RX interrupt into its ring), the superloop's rule (TickSchedule:
// a tick per sample, or per period without one) polls and ticks the node, and the model sends
// what the node queued within the period, bit time by bit time, the TX interrupt refilling the
// mailboxes; the vehicle applies the command that arrived. The node's clock is the board's
// free-running one, here the simulated time. Faults act on the model: bit errors on transmit, the
// bus stuck dominant, an interface disconnected.
#pragma once

#include "fsmc/hal/can.hpp"
#include "fsmc/sim/sil_config.hpp"
#include "fsmc/sim/sil_runner.hpp"

#include <cstdint>
#include <vector>

namespace fsmc::sim {

struct BoardBusFault {
    enum class Kind : std::uint8_t {
        BitErrors,      ///< the next `count` transmit attempts from t0 fail with a bit error
        StuckDominant,  ///< [t0, t1): the bus held dominant (no frame either way, no recovery)
        Disconnected,   ///< [t0, t1): the interface's wire cut (its frames reach nobody, none reach it)
    };
    Kind kind = Kind::BitErrors;
    int interface = 0;  ///< 0: CAN1, 1: CAN2
    double t0 = 0.0;    ///< [s]
    double t1 = 0.0;    ///< [s] (not for BitErrors)
    int count = 0;      ///< BitErrors only
};

/// Which board's composition: its clock plan, so its bit timing (the STM32F405's APB1 42 MHz, the
/// STM32F205's 30 MHz).
enum class BoardKind : std::uint8_t { Stm32f405, Stm32f205 };

struct BoardRunOptions {
    std::vector<BoardBusFault> faults;
    BoardKind board = BoardKind::Stm32f405;
};

/// One interface as the run ends.
struct BoardInterfaceReport {
    hal::BusCounters driver{};        ///< the driver's counters (its error state, TEC/REC, bus-off entries, timeouts)
    std::uint64_t framesSent = 0;     ///< frames the model put on the wire
    std::uint64_t framesReceived = 0; ///< frames the model took into a FIFO
    std::uint64_t busOffEntries = 0;  ///< the model's count
    std::uint64_t recoveries = 0;     ///< bus-off left by the 128 x 11 recessive bits
    std::uint8_t maxTec = 0;          ///< the highest transmit error count seen
    /// From the end of the last fault to the end of this interface's first frame on the wire
    /// after it [s]; negative when none came (or no fault).
    double firstFrameSeconds = -1.0;
};

struct BoardRunResult {
    SilResult sil;                              ///< as a SIL run's (rows, the loop, the vehicle, the digest's tap)
    std::vector<BoardInterfaceReport> interfaces;
    std::uint64_t ticks = 0;                    ///< the node's ticks
    std::uint64_t sampleLessTicks = 0;          ///< ticks without a fresh sample (TickSchedule's timed ticks)
    std::uint64_t failsafeTicks = 0;            ///< ticks the FC spent in its fail-safe mode
    /// From the end of the last fault window (or the time of the bit errors) to the next command
    /// the vehicle applied [s] (it applies a command at the end of its step); negative when none came.
    double recoverySeconds = -1.0;
    /// From the same instant to the end of the first frame the board put on the wire again, on any
    /// interface [s], to the model's step (1/40 of a period); negative when none came.
    double firstFrameSeconds = -1.0;
    std::uint64_t commandsApplied = 0;
};

/// Fly `cfg` (its protocol and numeric: the image fsmc-fw-bxcan-[dronecan-]<numeric>) through the
/// board's composition. The configuration must be the image's compiled-in one (board::kFcConfig
/// at the protocol's rate: cfg.fc equal to it), transport can, no setpoint schedule, no SIL
/// faults: throws std::invalid_argument naming what differs.
[[nodiscard]] BoardRunResult runBoard(const SilConfig& cfg, const BoardRunOptions& o = {}, const RunTaps& taps = {});

}  // namespace fsmc::sim
