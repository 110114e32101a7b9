// The vehicle's step loop, the same for every way a flight controller is attached: in the same
// process over the virtual bus or the host HAL (fsmc-sil), in the same process over a real
// interface (fsmc-sil --bus), in another process (fsmc-plant), in QEMU (fsmc-pil). Each step k:
//
//   before(k)            the caller's bookkeeping at the start of the step (clock, fault windows)
//   publishSensors()     the vehicle puts step k's sensor sample out
//   controller(k)        the flight controller's turn: an in-process node polls and ticks; for a
//                        remote one, nothing (or, paced in real time, the wait for the period)
//   poll() / await(k)    the vehicle takes step k's command; while none has come, await(k) says
//                        whether to look again (true: it waited for input) or to go on without one
//                        (false: the previous command is held); it throws to abort the run
//   step()               the row of step k is logged, the plant advances by dt
//
// In lock-step (await waits for the command) the run is deterministic and as fast as the
// transport allows; the same configuration gives the same trajectory.csv over every transport
// that carries the same frames.
#pragma once

#include "fsmc/sim/vehicle_node.hpp"

#include <atomic>
#include <cstdint>

namespace fsmc::sim {

/// Runs steps [vehicle.stepIndex(), steps) or until `stop` becomes true; returns the steps run.
template <class Before, class Controller, class Await>
std::int64_t runSteps(VehicleNode& vehicle, std::int64_t steps, Before&& before, Controller&& controller,
                      Await&& await, const std::atomic<bool>* stop = nullptr) {
    std::int64_t run = 0;
    for (std::int64_t k = vehicle.stepIndex(); k < steps; ++k) {
        if (stop != nullptr && stop->load()) break;
        before(k);
        vehicle.publishSensors();
        controller(k);
        while (!vehicle.poll() && !vehicle.commandPending()) {
            if (!await(k)) break;
        }
        vehicle.step();
        ++run;
    }
    return run;
}

/// For `before` or `controller`: nothing to do.
inline constexpr auto kNothing = [](std::int64_t) {};
/// For `await`: do not wait, hold the previous command (the in-process buses deliver at once, so
/// a command that is not there was lost).
inline constexpr auto kNoWait = [](std::int64_t) { return false; };

}  // namespace fsmc::sim
