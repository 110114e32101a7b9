// What the composition's translation units (board_composition.cpp, one per image) share with the
// run around them (board_run.cpp): the harness that owns the register blocks, the models, the
// virtual buses, the vehicle and the step loop. Internal to sim_host/board/.
#pragma once

#include "fsmc/hal/can.hpp"
#include "fsmc/hal/clock.hpp"
#include "fsmc/hal/stm32f4/clock.hpp"
#include "fsmc/loop/attitude_loop.hpp"
#include "fsmc/node/estimated_attitude.hpp"
#include "fsmc/node/fc_config.hpp"
#include "fsmc/sim/board_run.hpp"

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>

namespace fsmc::sim::detail {

/// The interrupt lines of one controller, as the composition's handlers take them.
namespace BxCanIrq {
inline constexpr std::uint32_t kTx = 1u << 0;
inline constexpr std::uint32_t kRx0 = 1u << 1;
inline constexpr std::uint32_t kRx1 = 1u << 2;
inline constexpr std::uint32_t kSce = 1u << 3;
}  // namespace BxCanIrq

/// Throws std::invalid_argument naming what differs when `cfg` is not what the image flies.
void requireImageConfig(const SilConfig& cfg, const node::FcConfig& image, bool q16);

class BoardHarness {
public:
    BoardHarness(const SilConfig& cfg, const BoardRunOptions& o, const RunTaps& taps, std::size_t interfaces,
                 const hal::stm32f4::ClockPlan& plan);
    ~BoardHarness();
    BoardHarness(const BoardHarness&) = delete;
    BoardHarness& operator=(const BoardHarness&) = delete;

    /// What configureClocks reports on the F405 with its crystal: the plan's frequencies.
    [[nodiscard]] hal::stm32f4::ClockResult clocks() const noexcept;
    /// The board's free-running clock: the simulated time of the model and the vehicle.
    [[nodiscard]] const hal::Clock& nodeClock() const noexcept;
    /// Throws std::runtime_error when the link did not come up (a controller did not start).
    void requireUp(bool up) const;
    void noteTick(bool withSample, bool failsafe) noexcept;
    /// sensors imu: the FC's estimate after its tick, into the vehicle's row of the step (as the
    /// in-process run's rows have it: trajectory.csv's phi_est ... br_est).
    void noteEstimate(const node::EstimateReport& e) noexcept;

    using Superloop = std::function<void()>;
    using Irqs = std::function<void(std::size_t interface, std::uint32_t lines)>;
    using LoopStatusOf = std::function<loop::LoopStatus()>;
    using BusCountersOf = std::function<hal::BusCounters(std::size_t interface)>;
    /// The scenario, step by step (board_run.hpp).
    void fly(const Superloop& superloop, const Irqs& irqs, const LoopStatusOf& status, const BusCountersOf& counters);
    [[nodiscard]] BoardRunResult finish();

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

// The images' entries (board_composition.cpp, one translation unit each).
BoardRunResult runBoardFsmcFloat(const SilConfig& cfg, const BoardRunOptions& o, const RunTaps& taps);
BoardRunResult runBoardFsmcQ16(const SilConfig& cfg, const BoardRunOptions& o, const RunTaps& taps);
BoardRunResult runBoardDronecanFloat(const SilConfig& cfg, const BoardRunOptions& o, const RunTaps& taps);
BoardRunResult runBoardDronecanQ16(const SilConfig& cfg, const BoardRunOptions& o, const RunTaps& taps);
BoardRunResult runBoardFsmcQ16F205(const SilConfig& cfg, const BoardRunOptions& o, const RunTaps& taps);
BoardRunResult runBoardDronecanQ16F205(const SilConfig& cfg, const BoardRunOptions& o, const RunTaps& taps);
BoardRunResult runBoardDronecanQ16Imu(const SilConfig& cfg, const BoardRunOptions& o, const RunTaps& taps);

}  // namespace fsmc::sim::detail
